#pragma once
// The BOMHE learner (the paper's Algorithm 1; docs/design.md, "Algorithm 1: one skeleton"): Bayesian
// optimisation over θ, the free entries of a linear model, minimising J(θ), the summed MHE cost of a
// full pass over the record (or the innovation likelihood), then a local refinement.

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "bomhe/engine/learner_options.hpp"
#include "bomhe/engine/model_parametrization.hpp"
#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/solvers/bo/bayesian_optimizer.hpp"

namespace bomhe {

enum class RefineMethod {
  lbfgs,   // NLopt LD_LBFGS with the analytic gradient (KalmanObjective), inside the box (default)
  bobyqa,  // NLopt LN_BOBYQA, derivative-free
};

// The shared block (learner_options.hpp: mhe, objective, budget, initial design, xi, log_transform,
// bo_strategy, seed, batch, threads, refine, refine_starts, refine_evaluations, checkpoint, resume)
// and the settings of the linear learner. mhe: Q, R, P0, x0, horizon (bounds ignored: J uses the
// fast path). Every local run of the refinement stops on convergence (relative change of the
// objective below 1e-12 or of θ below 1e-10).
struct LearnerOptions : LearnerBaseOptions {
  RefineMethod refine_method = RefineMethod::lbfgs;
  // Stability as a constraint (docs/learning-from-data.md): θ whose A has spectral radius >= 1 −
  // stability_margin is infeasible: it is not passed to the MHE, its value is +inf in the history and
  // the checkpoint, and the GP sees it at the worst feasible value (the BO's rule for non-finite values).
  // (When the start, options' first initial_theta, lies beyond the margin, the limit is halfway from its
  // ρ to 1: engine/prediction_error.hpp, stability_limit.)
  double stability_margin = 1e-3;
  bool allow_unstable = false;
  // The prediction-error objective's start for the predictor gain K (nx x ny) of the innovation form,
  // the entries θ does not hold included (empty: zero).
  Mat gain;
};

struct LearnResult : LearnerBaseResult {
  std::shared_ptr<const LinearModel> model;  // model(theta)
  MheResult estimates;                       // the MHE pass with the final model
  MheResult bo_estimates;                    // the MHE pass with bo_theta
  double spectral_radius = 0.0;              // of the final model's A
  // ‖x − Π(x − g)‖∞ at the final θ (Π: projection on the box), the local-minimum check, with g = ∇f,
  // or ∇f + μ∇ρ(A) when the stability constraint is active there (μ ≥ 0, least squares over the
  // entries inside their bounds); NaN when the objective is not finite there (computed with or
  // without the refinement).
  double projected_gradient = 0.0;
  bool similarity_freedom = false;  // the parametrization leaves a change of state coordinates free
  Mat Q, R;                         // the noise covariances of the final model (learned when in θ)
  // The likelihood convention of bomhe validate (docs/conventions.md, Identification and validation) for the
  // final model on the record: its full Gaussian log-likelihood, ½ log 2π per observed output included (from
  // the final estimator's innovations: the Kalman filter's for a linear model without bounds), the free
  // parameters (the θ entries), N (the samples with an observed output), AIC = −2 log L + 2 p and BIC = −2
  // log L + p log N. objective_constant is what the likelihood objective's values (value, bo_value, history:
  // the sum Σ_k ½(log det S_k + e_kᵀS_k⁻¹e_k) as minimised) leave out of −log L: ½ log 2π per observed output
  // (0 for mhe-cost); the reports add it.
  double log_likelihood = 0.0;
  int parameters = 0, observations = 0;
  double aic = 0.0, bic = 0.0;
  double objective_constant = 0.0;
  // The start's objective (the first point of the initial design, or the error objectives' start;
  // NaN without one), the predictor gain of the prediction-error objective (empty otherwise) and
  // the initial state the error objectives estimated (empty otherwise).
  double start_value = std::numeric_limits<double>::quiet_NaN();
  Mat K;
  Vec x0;
  // The θ entries that end on a bound of their box (describe names; each a warning for the user).
  std::vector<std::string> on_bound;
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
  bool error_objective() const;  // prediction-error or simulation (engine/prediction_error.hpp)
  ModelParametrization param_;
  LearnerOptions options_;
  std::function<void(const LearnEvaluation&, double)> progress_;
};

}  // namespace bomhe
