#pragma once
// The BOMHE learner (the paper's Algorithm 1, SPEC §5): Bayesian optimisation over θ, the free
// entries of a linear model, minimising J(θ), the summed MHE cost of a full pass over the record.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bomhe/engine/model_parametrization.hpp"
#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/solvers/bo/bayesian_optimizer.hpp"

namespace bomhe {

enum class LearnObjective {
  mhe_cost,    // the paper's J(θ) = Σ_t J'_t (default)
  likelihood,  // Σ_k ½(e_kᵀS_k⁻¹e_k + log det S_k) of the same pass's innovations
};

enum class RefineMethod {
  lbfgs,   // NLopt LD_LBFGS with the analytic gradient (KalmanObjective), inside the box (default)
  bobyqa,  // NLopt LN_BOBYQA, derivative-free
};
// The largest number of evaluation threads (the spec's "threads", `--threads`).
inline constexpr int kMaxThreads = 64;

struct LearnerOptions {
  MheOptions mhe;  // Q, R, P0, x0, horizon (bounds ignored: J uses the fast path)
  LearnObjective objective = LearnObjective::mhe_cost;
  int budget = 200;                // BO evaluations, the initial design included
  int initial_points = -1;         // -1: max(10, d+1) Latin-hypercube points
  std::vector<Vec> initial_theta;  // user-supplied θ (the paper's D = {θ_0, J(θ_0)})
  double xi = 0.01;                // EI exploration in standardised units
  bool log_transform = true;       // fit the GP to log(J − J_min + ε)
  // Global GP-EI (the paper's loop) or the trust region; automatic: the trust region when d >
  // BayesOptOptions::trust_region_threshold (default 0: at every d).
  BayesOptOptions::Strategy bo_strategy = BayesOptOptions::Strategy::automatic;
  std::uint64_t seed = 1;
  int threads = 1;     // 2: batches of 2 proposals evaluated on two threads
  bool refine = true;  // local refinement from the best BO points after the budget
  int refine_starts = 5;
  // Refinement budget (objective evaluations, shared by the starts); 0: automatic,
  // min(100·d², 20000). Every local run also stops on convergence (relative change of the
  // objective below 1e-12 or of θ below 1e-10), which is what usually ends it.
  int refine_evaluations = 0;
  RefineMethod refine_method = RefineMethod::lbfgs;
  // Stability as a constraint (SPEC §8): θ whose A has spectral radius >= 1 − stability_margin is
  // infeasible: it is not passed to the MHE, its value is +inf in the history and the checkpoint,
  // and the GP sees it at the worst feasible value (the BO's rule for non-finite values, SPEC §4).
  double stability_margin = 1e-3;
  bool allow_unstable = false;
  std::string checkpoint;  // JSONL file appended after every evaluation ("" = none)
  bool resume = false;     // continue from `checkpoint`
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

struct LearnResult {
  LearnObjective objective = LearnObjective::mhe_cost;
  Vec bo_theta;  // best θ of the paper-faithful BO phase
  double bo_value = 0.0;
  Vec theta;  // final θ (refined when refinement is on and improved)
  double value = 0.0;
  std::shared_ptr<const LinearModel> model;  // model(theta)
  MheResult estimates;                       // the MHE pass with the final model
  MheResult bo_estimates;                    // the MHE pass with bo_theta
  std::vector<LearnEvaluation> history;
  double bo_seconds = 0.0, refine_seconds = 0.0;
  int bo_infeasible = 0, refine_infeasible = 0;  // proposals rejected by the stability constraint
  double spectral_radius = 0.0;                  // of the final model's A
  // ‖x − Π(x − g)‖∞ at the final θ (Π: projection on the box), the local-minimum check, with g = ∇f,
  // or ∇f + μ∇ρ(A) when the stability constraint is active there (μ ≥ 0, least squares over the
  // entries inside their bounds); NaN when the objective is not finite there (computed with or
  // without the refinement).
  double projected_gradient = 0.0;
  std::string refine_method;        // "L-BFGS (analytic gradient)", "BOBYQA" or "" (no refinement)
  bool similarity_freedom = false;  // the parametrization leaves a change of state coordinates free
  Mat Q, R;                         // the noise covariances of the final model (learned when in θ)
  // Split of the BO phase (this process): GP hyperparameter fits, acquisition maximisation, objective.
  double fit_seconds = 0.0, acquisition_seconds = 0.0, evaluation_seconds = 0.0;
  int gp_fits = 0;  // hyperparameter fits of the BO phase (the refit schedule, bayesian_optimizer.hpp)
  bool trust_region = false;      // the BO phase ran the trust-region strategy (bo_strategy)
  int trust_region_restarts = 0;  // its collapsed regions restarted
  // The likelihood convention of bomhe validate (SPEC §8) for the final model on the record: its full
  // Gaussian log-likelihood, ½ log 2π per observed output included (from the final estimator's
  // innovations: the Kalman filter's for a linear model without bounds), the free parameters (the θ
  // entries), N (the samples with an observed output), AIC = −2 log L + 2 p and BIC = −2 log L + p log N.
  // objective_constant is what the likelihood objective's values (value, bo_value, history: the sum
  // Σ_k ½(log det S_k + e_kᵀS_k⁻¹e_k) as minimised) leave out of −log L: ½ log 2π per observed output
  // (0 for mhe-cost); the reports add it.
  double log_likelihood = 0.0;
  int parameters = 0, observations = 0;
  double aic = 0.0, bic = 0.0;
  double objective_constant = 0.0;
  std::string brief_report() const;
  std::string full_report() const;
};

class BomheLearner {
 public:
  BomheLearner(ModelParametrization parametrization, LearnerOptions options);
  // Progress callback: called after every evaluation with the running best.
  void on_progress(std::function<void(const LearnEvaluation&, double best)> callback);
  LearnResult learn(const Record& record);
  const LearnerOptions& options() const { return options_; }
  // The refinement's evaluation budget (an upper bound: BOBYQA may stop earlier); 0 without refinement.
  int refinement_budget() const;

 private:
  ModelParametrization param_;
  LearnerOptions options_;
  std::function<void(const LearnEvaluation&, double)> progress_;
};

}  // namespace bomhe
