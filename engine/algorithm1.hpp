#pragma once
// Algorithm 1 (the paper's BOMHE loop, with the refinement; docs/design.md, "Algorithm 1: one
// skeleton") as one skeleton of named steps that both learners run. A learner supplies a Problem — its
// θ box, J(θ), the bytes that identify its run, its local search and its last two steps — and run()
// takes the steps in order:
//   1. check the inputs         the problem's constructor (record, estimator settings) and the
//                               learner's (check_options: the shared options and the box)
//   2. the objectives           the problem's constructor: J(θ) with one workspace per concurrent call
//   3. the fingerprint          run_fingerprint: what the checkpoint is tied to
//   4. the BO phase             bo_phase: Bayesian optimisation, checkpointed after every evaluation
//   5. the refinement           refinement: local searches from the best BO points
//   6. the local-minimum check  Problem::local_minimum_check
//   7. the estimates            Problem::estimates
// Internal to engine/.

#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "bomhe/engine/learner_options.hpp"
#include "bomhe/solvers/bo/bayesian_optimizer.hpp"
#include "learner_support.hpp"

namespace bomhe::algorithm1 {

using Progress = std::function<void(const LearnEvaluation&, double best)>;
using learner_support::Fingerprint;
using learner_support::LocalEvaluation;

// A learner's side of the skeleton, shared by every step. const methods may be called from several
// threads at once (the BO batch, the per-start local searches).
class Problem {
 public:
  virtual ~Problem() = default;
  virtual std::string name() const = 0;  // the prefix of its messages ("learner", "grey-box learner")
  virtual Vec lower() const = 0;
  virtual Vec upper() const = 0;
  // J(θ) for the BO phase (the objective the options name); NaN/inf when the pass failed.
  virtual double evaluate(const Vec& theta) const = 0;
  // A known constraint: an infeasible θ is not evaluated (its value is +inf).
  virtual bool feasible(const Vec& theta) const {
    (void)theta;
    return true;
  }
  // The problem's settings of the BO phase (the known constraint's violation).
  virtual void configure(BayesOptOptions& bo) const { (void)bo; }
  // Adds the bytes that identify the run to `fp`, calling `shared()` where the shared settings go
  // (the order is part of the checkpoint format: every change changes every fingerprint).
  virtual void fingerprint(Fingerprint& fp, const std::function<void()>& shared) const = 0;
  // The message when no BO evaluation had a finite value.
  virtual std::string no_finite_value(const std::vector<LearnEvaluation>& history) const = 0;
  virtual std::string refine_method() const = 0;
  // One bounded local search from `start` with at most `evaluations` evaluations (a derivative-free
  // method's first step: step_fraction of the box), every evaluation returned in order. polish: a
  // restart from the best point so far (after the per-start searches).
  virtual std::vector<LocalEvaluation> local_search(const Vec& start, int evaluations, double step_fraction,
                                                    bool polish) const = 0;
};

template <class Result>
class LearningProblem : public Problem {
 public:
  virtual void local_minimum_check(Result& result) const = 0;
  virtual void estimates(Result& result) const = 0;
};

// The running best the progress callback is given.
class Reporter {
 public:
  explicit Reporter(const Progress& progress) : progress_(progress) {}
  void operator()(const LearnEvaluation& e);

 private:
  const Progress& progress_;
  double best_ = std::numeric_limits<double>::infinity();
};

// Step 1's shared part, for the learners' constructors: budget, batch, threads, the refinement's
// settings, resume, xi, the strategy's name, the initial design and the box (lo, hi; describe(i)
// names θ_i). InvalidInput prefixed with `name`.
void check_options(const LearnerBaseOptions& options, const std::string& name, const Vec& lo, const Vec& hi,
                   const std::function<std::string(int)>& describe);
// The refinement's evaluation budget: refine_evaluations, or min(100·d², 20000); 0 without refinement.
int refinement_budget(const LearnerBaseOptions& options, int d);

// Step 2, the BO side: the shared settings, the problem's constraint, one executor for the run.
BayesOptOptions bo_settings(const Problem& problem, const LearnerBaseOptions& options,
                            std::shared_ptr<Executor> executor);
// Step 3: the fingerprint of everything that determines the BO sequence (docs/design.md, "Checkpoint
// and resume").
std::string run_fingerprint(const Problem& problem, const LearnerBaseOptions& options,
                            const BayesOptOptions& bo);
// Step 4: the BO phase, checkpointed; fills the result's BO fields and history, returns the BO's own
// result (its records feed the refinement's starts). InvalidInput when no value was finite.
BayesOptResult bo_phase(const Problem& problem, const LearnerBaseOptions& options, const BayesOptOptions& bo,
                        const std::string& fingerprint, Reporter& report, LearnerBaseResult& result);
// Step 5: the refinement; appends its evaluations to the history and keeps the best point.
void refinement(const Problem& problem, const LearnerBaseOptions& options, Executor& executor,
                const std::vector<BayesOptEvaluation>& bo_history, Reporter& report,
                LearnerBaseResult& result);

// Steps 2–7 (step 1 and the objectives are the problem's construction).
template <class Result>
Result run(const LearningProblem<Result>& problem, const LearnerBaseOptions& options,
           const Progress& progress) {
  const std::shared_ptr<Executor> executor = executor_or_threads(options.executor, options.threads);
  const BayesOptOptions bo = bo_settings(problem, options, executor);     // 2
  const std::string fingerprint = run_fingerprint(problem, options, bo);  // 3
  Result result;
  Reporter report(progress);
  const BayesOptResult bo_result = bo_phase(problem, options, bo, fingerprint, report, result);    // 4
  if (options.refine) refinement(problem, options, *executor, bo_result.history, report, result);  // 5
  problem.local_minimum_check(result);                                                             // 6
  problem.estimates(result);                                                                       // 7
  return result;
}

}  // namespace bomhe::algorithm1
