#pragma once
// The error objectives of the linear learner (docs/conventions.md, "Learning objectives";
// docs/learning-from-data.md, "Which objective when"): prediction error (what pem/ssest minimise) and
// output error (what oe minimises), with their exact Jacobians, and the Levenberg–Marquardt learner.
//
// For z = (θ, x0), θ the parametrization's entries (A, B, C, c and, for the prediction error, the
// predictor gain K), the errors ε_k of
//   prediction error: x̂_0 = x0, x̂_{k+1} = A x̂_k + B u_k + c + K ε_k, ε_k = y_k − C x̂_k
//                     (the innovation form x⁺ = A x + B u + c + K e, y = C x + e and its predictor);
//   simulation:       x̂_0 = x0, x̂_{k+1} = A x̂_k + B u_k + c,       ε_k = y_k − C x̂_k (the free run)
// (a missing output component: ε_ik = 0, it feeds nothing back) give the objective
//   V(z) = ½ N log det Σ̂(z),   Σ̂ = (1/N) Σ_k ε_k ε_kᵀ,   N = the samples with an observed output,
// the Gaussian −log L with the innovation covariance concentrated out, up to the constant
// N ny / 2 + (M/2) log 2π (M the observed entries): objective_constant(). For one output it is the
// log of the sum of squares; for several it weighs each output by its own error level (the sum of
// squares would weigh them by their units). Its gradient is Σ_k dε_kᵀ Σ̂⁻¹ ε_k: the Gauss–Newton
// step of the residuals Σ̂^{-1/2} ε_k with Σ̂ held at the current z.
//
// The Jacobian dε/dz comes from the sensitivity recursion (the derivative of the predictor,
// propagated forward with it: O(T · nx² · dim z)); tests/engine/test_prediction_error.cpp checks it
// against central differences.

#include <string>
#include <vector>

#include "bomhe/engine/bomhe_learner.hpp"
#include "bomhe/engine/model_parametrization.hpp"

namespace bomhe {

struct ErrorObjectiveOutput {
  double value = 0.0;  // V(z); NaN when not finite or Σ̂ is singular
  Mat errors;          // ny x samples, ε_k (0 where y is missing)
  Mat jacobian;        // (ny · samples) x dim z: row k·ny + i is dε_ik/dz (zero where y is missing)
  Vec gradient;        // dV/dz
  Mat sigma;           // Σ̂
  bool success = true;
};

class ErrorObjective {
 public:
  // objective: prediction_error or simulation (InvalidInput otherwise, or for a parametrization with
  // noise entries, with gain entries under simulation). K0: the gain entries θ does not hold (nx x ny;
  // empty: zero).
  ErrorObjective(const Record& record, const ModelParametrization& param, LearnObjective objective,
                 Mat K0 = Mat());
  int dimension() const;  // dim θ + nx
  // V at z = (θ, x0); with jacobian also the errors' Jacobian and dV/dz.
  const ErrorObjectiveOutput& evaluate(const Vec& z, bool jacobian);
  LinearModel model(const Vec& z) const;
  Mat gain(const Vec& z) const;  // K (zero under simulation)
  // N ny / 2 + (M / 2) log 2π: what V leaves out of the Gaussian −log L with Σ̂ as the covariance.
  double objective_constant() const { return constant_; }
  int observations() const { return observations_; }  // N

 private:
  Mat y_, u_;
  const ModelParametrization* param_;
  LearnObjective objective_;
  Mat K0_;
  double constant_ = 0.0;
  int observations_ = 0;
  ErrorObjectiveOutput out_;
};

// The prediction-error or simulation learner (BomheLearner::learn with those objectives): from the
// start θ (options.initial_theta's first point, else the base's θ with options.gain as K), x0 by
// least squares for it, projected Levenberg–Marquardt on z = (θ, x0) inside θ's box, keeping
// ρ(A) (and for the prediction error ρ(A − K C)) below the stability limit (stability_limit). Each
// step is accepted only when it lowers V, so the result is never worse than the start.
LearnResult learn_by_error(const Record& record, const ModelParametrization& param,
                           const LearnerOptions& options);

// The stability limit a learner keeps ρ below: 1 − margin, or halfway from the start's ρ to 1 when the
// start lies beyond that (so the identified start is always admitted); the start's ρ when it is
// unstable (the search may not make it worse).
double stability_limit(double margin, double start_rho);

}  // namespace bomhe
