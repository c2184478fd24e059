#pragma once
// The learner's objectives and their exact gradients with respect to θ, from the Kalman filter.
//
// For a linear model without bounds and the filtering arrival cost, the MHE window at t is a
// least-squares problem whose prior (x̄_s, P_s) is the global Kalman filter's prediction at s, so
// its optimal cost is J'_t = Σ_{k=s..t} e_kᵀ S_k⁻¹ e_k with e_k, S_k the global filter's
// innovations and their covariances (a sample without measurement adds nothing). Hence
//   J(θ)   = Σ_t J'_t = Σ_k min(N + 1, T + 1 − k) · e_kᵀ S_k⁻¹ e_k,
//   NLL(θ) = Σ_k ½ (e_kᵀ S_k⁻¹ e_k + log det S_k),
// the same numbers LinearMhePass computes window by window (tests/engine/test_kalman_objective.cpp checks
// the identity to 1e-9). The gradient is the derivative of the filter recursion, propagated forward
// (one sensitivity (dx̂, dP) per free parameter; O(d · T · nx³)).

#include "bomhe/engine/model_parametrization.hpp"
#include "bomhe/engine/moving_horizon_estimator.hpp"

namespace bomhe {

struct KalmanObjectiveOutput {
  double J = 0.0;       // the paper's summed window cost
  double nll = 0.0;     // innovation negative log-likelihood (no 2π constant)
  Vec dJ, dnll;         // gradients with respect to θ (empty unless asked for)
  bool success = true;  // false when S_k or P was not positive definite or a value is not finite
};

class KalmanObjective {
 public:
  // `options` supplies the horizon N, P0, x0 and the Q, R that the θ entries 'Q'/'R' (diagonal
  // log-variances) do not replace. Validates sizes against the parametrization's base model.
  KalmanObjective(const Record& record, const MheOptions& options, const ModelParametrization& param);

  // J and NLL at θ; with gradient = true also dJ/dθ and dNLL/dθ.
  const KalmanObjectiveOutput& evaluate(const Vec& theta, bool gradient);

 private:
  Mat y_, u_;
  MheOptions options_;
  const ModelParametrization* param_;
  KalmanObjectiveOutput out_;
};

}  // namespace bomhe
