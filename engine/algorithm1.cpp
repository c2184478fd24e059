#include "algorithm1.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace bomhe::algorithm1 {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// The automatic refinement budget is min(100·d², this): 4.41 M evaluations for d = 210 were never
// useful, the local runs stop on convergence long before.
constexpr long long kAutomaticRefineCap = 20000;

// A BO record as the learners report it, with its feasibility.
LearnEvaluation to_learn(const Problem& problem, const BayesOptEvaluation& b) {
  LearnEvaluation e = learner_support::learn_evaluation(b);
  e.feasible = problem.feasible(b.x);
  return e;
}

// A local search's evaluations appended to the history (numbered on), reported, the best kept.
void merge(const std::vector<LocalEvaluation>& run, Reporter& report, LearnerBaseResult& r) {
  for (const LocalEvaluation& l : run) {
    LearnEvaluation e;
    e.iteration = static_cast<int>(r.history.size());
    e.theta = l.theta;
    e.value = l.value;
    e.finite = std::isfinite(l.value);
    e.feasible = l.feasible;
    e.evaluation_seconds = l.seconds;
    e.refinement = true;
    r.history.push_back(e);
    r.refine_infeasible += !e.feasible;
    report(e);
    if (e.finite && l.value < r.value) {
      r.value = l.value;
      r.theta = l.theta;
    }
  }
}

}  // namespace

void Reporter::operator()(const LearnEvaluation& e) {
  if (e.finite) best_ = std::min(best_, e.value);
  if (progress_) progress_(e, best_);
}

void check_options(const LearnerBaseOptions& o, const std::string& name, const Vec& lo, const Vec& hi,
                   const std::function<std::string(int)>& describe) {
  auto fail = [&](const std::string& what) { throw InvalidInput(name + ": " + what); };
  if (o.budget < 1) fail("budget must be >= 1");
  if (o.batch < 1 || o.batch > kMaxBatch) fail("batch must be in 1.." + std::to_string(kMaxBatch));
  if (o.threads < 1 || o.threads > kMaxThreads) fail("threads must be in 1.." + std::to_string(kMaxThreads));
  if (o.refine_starts < 1) fail("refine_starts must be >= 1");
  if (o.refine_evaluations < 0) fail("refine_evaluations must be >= 0 (0: automatic)");
  if (o.resume && o.checkpoint.empty()) fail("resume needs a checkpoint file");
  if (!std::isfinite(o.xi) || o.xi < 0) fail("xi must be finite and >= 0");
  const std::vector<std::string> strategies = bo_strategy_names();
  if (std::find(strategies.begin(), strategies.end(), o.bo_strategy) == strategies.end())
    fail("bo_strategy \"" + o.bo_strategy + "\" is not a strategy");
  // Everything that can be bad input is checked before the checkpoint is touched: a run that fails
  // with exit 2 leaves an existing checkpoint as it was.
  for (Eigen::Index i = 0; i < lo.size(); ++i)
    if (!std::isfinite(lo[i]) || !std::isfinite(hi[i]) || !(lo[i] < hi[i]) || !std::isfinite(hi[i] - lo[i]))
      fail("the bounds of " + describe(static_cast<int>(i)) +
           " must be finite with lo < hi and a finite width hi - lo");
  if (static_cast<int>(o.initial_theta.size()) > o.budget)
    fail("initial_theta holds " + std::to_string(o.initial_theta.size()) + " points, more than the budget " +
         std::to_string(o.budget));
  if (o.initial_points > 0 && o.initial_points < static_cast<int>(o.initial_theta.size()))
    fail("initial_points is smaller than the number of initial_theta points");
  for (const Vec& t : o.initial_theta)
    if (t.size() != lo.size() || !t.allFinite())
      fail("every initial_theta point needs " + std::to_string(lo.size()) + " finite numbers");
}

int refinement_budget(const LearnerBaseOptions& o, int d) {
  if (!o.refine) return 0;
  return o.refine_evaluations > 0 ? o.refine_evaluations
                                  : static_cast<int>(std::min<long long>(100LL * d * d, kAutomaticRefineCap));
}

// Step 2, the BO side: the shared settings, the problem's constraint, one executor for the whole run.
BayesOptOptions bo_settings(const Problem& problem, const LearnerBaseOptions& options,
                            std::shared_ptr<Executor> executor) {
  BayesOptOptions bo = learner_support::bo_options(options);
  bo.executor = std::move(executor);
  problem.configure(bo);
  return bo;
}

// Step 3: everything that determines the BO sequence. The budget and the refinement settings are not
// in it (a finished run can be resumed with a larger budget), nor are `threads` and the executor,
// which never change the sequence.
std::string run_fingerprint(const Problem& problem, const LearnerBaseOptions& o, const BayesOptOptions& bo) {
  Fingerprint fp;
  problem.fingerprint(fp, [&] {
    fp.add_value(o.initial_points);
    for (const Vec& v : o.initial_theta) fp.add(v);
    fp.add_value(o.xi);
    fp.add_value(o.log_transform);
    // The strategy unless it is the paper's loop: global runs keep the fingerprints they had before
    // strategies existed, so their checkpoints still resume.
    const std::string strategy = bo_strategy_name(bo, static_cast<int>(problem.lower().size()));
    if (strategy != "global") fp.add(strategy);
    fp.add_value(o.seed);
    // The batch stands where the thread count stood when it set the batch, as an int: a checkpoint
    // of a one-thread run is one of batch 1, one of two threads one of batch 2.
    fp.add_value(o.batch);
  });
  return fp.hex();
}

// Step 4: Bayesian optimisation (the paper's sections 3–4), checkpointed after every evaluation.
BayesOptResult bo_phase(const Problem& problem, const LearnerBaseOptions& options, const BayesOptOptions& bo,
                        const std::string& fingerprint, Reporter& report, LearnerBaseResult& r) {
  const learner_support::CheckpointedBo phase = learner_support::run_checkpointed_bo(
      bo, [&problem](const Vec& theta) { return problem.evaluate(theta); }, problem.lower(), problem.upper(),
      options.checkpoint, options.resume, fingerprint,
      [&](const BayesOptEvaluation& b, bool resumed) {
        LearnEvaluation e = to_learn(problem, b);
        e.resumed = resumed;
        report(e);
      },
      options.write_checkpoint);
  const BayesOptResult& bo_result = phase.result;
  r.objective = options.objective;
  r.bo_seconds = phase.seconds;
  r.fit_seconds = bo_result.fit_seconds;
  r.acquisition_seconds = bo_result.acquisition_seconds;
  r.evaluation_seconds = bo_result.evaluation_seconds;
  r.gp_fits = bo_result.fits;
  r.bo_strategy = bo_result.strategy;
  r.trust_region = bo_result.trust_region;
  r.trust_region_restarts = bo_result.trust_region_restarts;
  for (const BayesOptEvaluation& b : bo_result.history) r.history.push_back(to_learn(problem, b));
  if (bo_result.best_x.size() == 0) throw InvalidInput(problem.no_finite_value(r.history));
  r.bo_theta = r.theta = bo_result.best_x;
  r.bo_value = r.value = bo_result.best_value;
  for (const LearnEvaluation& e : r.history) r.bo_infeasible += !e.feasible;
  return bo_result;
}

// Step 5: local searches from the best distinct BO points inside the box (docs/learning-from-data.md);
// their evaluations are reported after the BO phase's, and the best point is kept.
void refinement(const Problem& problem, const LearnerBaseOptions& options, Executor& executor,
                const std::vector<BayesOptEvaluation>& bo_history, Reporter& report, LearnerBaseResult& r) {
  const auto start = Clock::now();
  r.refine_method = problem.refine_method();
  const Vec width = problem.upper() - problem.lower();
  const int d = static_cast<int>(width.size());
  learner_support::refinement_schedule(
      learner_support::refinement_starts(bo_history, width, options.refine_starts),
      refinement_budget(options, d), d, executor,
      [&problem](const Vec& from, int evaluations, double step, bool polish) {
        return problem.local_search(from, evaluations, step, polish);
      },
      [&](const std::vector<LocalEvaluation>& run) { merge(run, report, r); },
      [&] { return std::make_pair(r.theta, r.value); });
  r.refine_seconds = seconds_since(start);
}

}  // namespace bomhe::algorithm1
