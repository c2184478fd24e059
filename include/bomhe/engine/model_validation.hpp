#pragma once
// Validation of a linear model on a record (docs/conventions.md, "Identification and validation"), the way
// system-identification users judge a model without a true state (MATLAB compare / resid, statsmodels' llf):
// - fit % of the free-run simulation: 100 (1 − ‖y − ŷ‖₂ / ‖y − mean(y)‖₂) per output, ŷ the noise-free
//   simulation from the free-run x0 (initial_state.hpp, or the given one);
// - simulation RMS of y − ŷ (free run) and one-step RMS of the innovations e_k = y_k − C x̂_{k|k−1}
//   of the Kalman predictor (from the smoothed x0, or the given one, with prior covariance P0);
// - whiteness: the normalised autocorrelation r(τ)/r(0) of each output's innovations (mean removed)
//   at lags 1..max_lag; the fraction of lags inside the 99 % band ±2.58/√T (T: the number of
//   innovations used);
// - input–innovation cross-correlation: the normalised cross-correlation of u_j,k and e_i,k+τ
//   (means removed) at lags τ = 0..max_lag, same band; per output, the fraction inside over all
//   inputs and lags (empty when the model has no input);
// - log-likelihood: −½ Σ_k (n_y,k log 2π + log det S_k + e_kᵀ S_k⁻¹ e_k), S_k = C P⁻_k Cᵀ + R, over the
//   observed components (a sample with no observed y adds nothing), from the square-root Kalman
//   filter (solvers/filter/kalman.hpp). With the diffuse prior (P0_diffuse) the filter's exact diffuse
//   initialisation (Koopman–Durbin) is used: each diffuse component adds −½ (log 2π + log F∞) — the
//   diffuse log-likelihood statsmodels reports with its exact diffuse initialisation — and the
//   samples with a diffuse update (counted in `diffuse_samples`) are left out of the innovation
//   statistics (their innovations carry the unknown initial state, not the model's errors);
// - information criteria: AIC = −2 log L + 2 p, BIC = −2 log L + p log N, p the model's free
//   parameters (model_parameter_count, or the given count: a learn result's free θ entries) and N
//   the samples with an observed output outside the diffuse samples.

#include <string>

#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/types.hpp"

namespace bomhe {

// 100 (1 − ‖y − ŷ‖₂/‖y − mean(y)‖₂) over the entries where y is finite; NaN when y is constant.
double fit_percent(const Vec& y, const Vec& y_hat);
// sqrt(mean (y − ŷ)²) over the entries where both are finite.
double rms_difference(const Vec& y, const Vec& y_hat);
// r(τ)/r(0) for τ = 1..max_lag, r(τ) = Σ_k (e_k − ē)(e_{k+τ} − ē) over the pairs where both are finite.
Vec normalized_autocorrelation(const Vec& e, int max_lag);
// Σ_k (u_k − ū)(e_{k+τ} − ē) / sqrt(Σ(u − ū)² Σ(e − ē)²) for τ = 0..max_lag (finite pairs only).
Vec normalized_cross_correlation(const Vec& u, const Vec& e, int max_lag);
// The fraction of the entries of r with |r| ≤ band (NaN entries count as outside).
double fraction_inside(const Vec& r, double band);

// The free parameters of a linear model whose structure is not known (docs/data-jobs.md): those of its
// input–output behaviour and its Kalman predictor up to a change of state coordinates, as in an
// observable canonical form: n·l for A and C, n·m for B, n·l for the predictor gain K (of Q, R), n for
// the offset c when it is not zero, and n for x0 when x0 is estimated for the record (not with
// the diffuse prior, whose likelihood accounts for the unknown x0 itself). The innovation
// covariance (the same l(l+1)/2 at every order) is not counted. This is identify's count
// n (2l + m + 1) for a model without offset.
int model_parameter_count(const LinearModel& model, bool x0_estimated);

struct ValidationOptions {
  Mat Q, R;                 // the model's covariances (SPD)
  Mat P0;                   // the Kalman predictor's prior covariance (SPD; unused when diffuse)
  bool P0_diffuse = false;  // the exact diffuse prior instead of P0 (see the header comment)
  Vec x0;                   // given initial state for both the free run and the predictor; empty = estimated
  int max_lag = 25;         // lags of the whiteness and cross-correlation tests
  int parameters = -1;      // the model's free parameters for AIC/BIC; -1: model_parameter_count
  // The predictor gain of an innovation-form model (nx x ny; a prediction-error learn's "K"): the one-step
  // prediction is then x̂_{k+1} = A x̂_k + B u_k + c + K e_k (the observed components of e_k), with the
  // innovation covariance R in the log-likelihood, and x0 (unless given) the least-squares x0 of these
  // innovations (linear in x0; also with P0_diffuse, which this predictor has no use for). Empty: the
  // Kalman filter of Q, R.
  Mat K = Mat();
};

struct ValidationResult {
  Vec fit_percent, simulation_rms, one_step_rms;  // one entry per output
  Vec whiteness_fraction_inside;                  // per output
  Vec cross_correlation_fraction_inside;          // per output (size 0 without input)
  double log_likelihood = 0.0;                    // full Gaussian (exact diffuse with P0_diffuse)
  int diffuse_samples = 0;                        // samples with a diffuse update (exact diffuse prior)
  int parameters = 0;                             // p of AIC and BIC
  int observations = 0;                           // N of BIC
  double aic = 0.0, bic = 0.0;
  int innovation_samples = 0;                // T used in the band ±2.58/√T
  double band = 0.0;                         // 2.58/√T
  Mat autocorrelation;                       // ny x max_lag (lags 1..max_lag)
  Mat cross_correlation;                     // (ny·nu) x (max_lag+1), row i·nu + j: u_j vs e_i
  Vec x0_simulation, x0_predictor;           // the initial states used
  Mat y_simulated, y_one_step, innovations;  // ny x (T+1); innovations NaN where y is missing
  std::string report() const;                // a per-output table
};

// Throws InvalidInput on sizes that do not fit, a non-SPD Q/R/P0, a record with u missing, or
// max_lag < 1 or too large for the record; NumericalFailure when the Kalman filter breaks down.
ValidationResult validate_model(const LinearModel& model, const Record& record,
                                const ValidationOptions& options);
// Any model (a symbolic one, docs/user-guide.md): a linear model as above; a nonlinear one with the
// free run of f and h from x0 and the EKF predictor (e_k = y_k − h(x̂_{k|k−1}), S_k = H_k P⁻_k H_kᵀ + R,
// H_k = ∂h/∂x at x̂_{k|k−1}; the diffuse part judged with H_k in place of C). x0 is required for a
// nonlinear model (InvalidInput otherwise): its initial state is not estimated.
ValidationResult validate_model(const Model& model, const Record& record, const ValidationOptions& options);

}  // namespace bomhe
