#pragma once
// What the two learners (BomheLearner over a linear θ, GreyBoxLearner over a parametrised nonlinear
// model) share: the objective, one options block for the MHE pass, the BO phase, the refinement and
// the checkpoint, the evaluation record their progress callbacks see, and the result fields of the
// steps of Algorithm 1 they have in common (docs/design.md, "Algorithm 1: one skeleton").

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/solvers/bo/executor.hpp"

namespace bomhe {

enum class LearnObjective {
  mhe_cost,    // the paper's J(θ) = Σ_t J'_t (default)
  likelihood,  // Σ_k ½(e_kᵀS_k⁻¹e_k + log det S_k) of the same pass's innovations
  // The linear learner only (engine/prediction_error.hpp, docs/conventions.md "Learning objectives"):
  prediction_error,  // ½ N log det of the one-step prediction errors' covariance, innovation form with K
  simulation,        // the same of the free-run (output) errors, x0 estimated
};

// "mhe-cost", "likelihood", "prediction-error" or "simulation" (the learn spec's names).
inline const char* learn_objective_name(LearnObjective o) {
  switch (o) {
    case LearnObjective::mhe_cost:
      return "mhe-cost";
    case LearnObjective::likelihood:
      return "likelihood";
    case LearnObjective::prediction_error:
      return "prediction-error";
    case LearnObjective::simulation:
      return "simulation";
  }
  return "mhe-cost";
}

// The largest number of evaluation threads (the spec's "threads", `--threads`).
inline constexpr int kMaxThreads = 64;
// The largest BO batch (the spec's "batch").
inline constexpr int kMaxBatch = 1024;

struct LearnerBaseOptions {
  MheOptions mhe;  // Q, R, P0, x0, horizon (each learner's options say which parts it uses)
  LearnObjective objective = LearnObjective::mhe_cost;
  int budget = 200;                // BO evaluations, the initial design included
  int initial_points = -1;         // -1: max(10, d+1) Latin-hypercube points
  std::vector<Vec> initial_theta;  // user-supplied θ, first in the design (the paper's D = {θ_0, J(θ_0)})
  double xi = 0.01;                // EI exploration in standardised units
  bool log_transform = true;       // fit the GP to log(J − J_min + ε)
  // The BO strategy by name (bo_strategy_names(): "automatic", "global" — the paper's GP-EI loop —,
  // "trust-region"); automatic: the trust region when d > BayesOptOptions::trust_region_threshold
  // (default 0: at every d).
  std::string bo_strategy = "automatic";
  std::uint64_t seed = 1;
  // Proposals per BO iteration (the kriging believer beyond the first). With the seed it fixes the
  // sequence of θ: the result depends on it, not on where the evaluations run.
  int batch = 1;
  // How many evaluations run at once (the BO batch's, the refinement's per-start local searches):
  // changes how fast the result comes, never the result.
  int threads = 1;
  // Where the evaluations run; empty: `threads` threads of this process (executor.hpp).
  std::shared_ptr<Executor> executor;
  bool refine = true;  // local refinement from the best BO points after the budget
  int refine_starts = 5;
  // Refinement budget (objective evaluations, shared by the starts); 0: automatic,
  // min(100·d², 20000). Every local run also stops on convergence, which is what usually ends it.
  int refine_evaluations = 0;
  std::string checkpoint;  // JSONL file appended after every BO evaluation ("" = none)
  bool resume = false;     // continue from `checkpoint`
  // false: `checkpoint` is only read (resume; no lock) and never written. The ranks of an SPMD run
  // (docs/design.md, "Where evaluations run") other than the one that writes: each replays the same
  // records, which the writer appends to only after every rank took part in the next evaluation.
  bool write_checkpoint = true;
};

struct LearnEvaluation {
  int iteration = 0;
  Vec theta;
  double value = 0.0;  // J(θ) (or the likelihood), NaN/inf when the pass failed
  bool finite = true;
  double fit_seconds = 0.0, acquisition_seconds = 0.0, evaluation_seconds = 0.0;
  bool refit = false;       // fit_seconds is a hyperparameter refit (else the O(n²) appends)
  bool refinement = false;  // true for the refinement's evaluations
  bool feasible = true;     // false: A had spectral radius >= 1 − margin, not evaluated
  bool resumed = false;     // replayed from the checkpoint (not evaluated by this process)
};

struct LearnerBaseResult {
  LearnObjective objective = LearnObjective::mhe_cost;
  Vec bo_theta;  // best θ of the BO phase (the paper's result)
  double bo_value = 0.0;
  Vec theta;  // final θ (refined when refinement is on and improved)
  double value = 0.0;
  std::vector<LearnEvaluation> history;  // BO evaluations (resumed ones first), then the refinement's
  double bo_seconds = 0.0, refine_seconds = 0.0;
  // Split of the BO phase (this process): GP hyperparameter fits, acquisition maximisation, objective.
  double fit_seconds = 0.0, acquisition_seconds = 0.0, evaluation_seconds = 0.0;
  int gp_fits = 0;                // hyperparameter fits of the BO phase (bayesian_optimizer.hpp)
  std::string bo_strategy;        // the strategy that ran ("automatic" resolved)
  bool trust_region = false;      // it was the trust region
  int trust_region_restarts = 0;  // its collapsed regions restarted
  int bo_infeasible = 0, refine_infeasible = 0;  // proposals rejected by a known constraint
  std::string refine_method;                     // the local method, "" without refinement
};

}  // namespace bomhe
