#pragma once
// The initial state of a record (SPEC §8): x0 estimated for the record at hand, and the diffuse
// prior. A model file's x0 belongs to the record it was estimated on; on a new record the state at
// k = 0 is estimated from that record instead (unless the user asks for a given x0).
//
// Two estimates, one per use:
// - free run (validation's simulation, fit %): x0 = argmin Σ_k Σ_i (y_ik − ŷ_ik(x0))² / R_ii over the
//   observed entries, ŷ_k(x0) = C (A^k x0 + s_k) with s_k the zero-initial-state response to u and c.
//   The output-error least squares MATLAB's `compare` does for an 'estimate' initial condition.
// - state estimation (Kalman predictor, MHE, KF): x0 = x̂_{0|T}, the Rauch–Tung–Striebel smoothed
//   state at k = 0 under a diffuse prior (prior mean 0, P0 = diffuse_covariance), i.e. what the whole
//   record says about x_0 through the model and its Q, R.
//
// Diffuse prior: the large-κ form P0 = κ I, κ = 1e7 · max(1, max_i mean_k y_ik²) (the data scale:
// the largest mean square of an output over its observed samples). Checked against the exact
// diffuse Kalman filter on the local-level model (tests/engine/test_model_validation.cpp).

#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/types.hpp"

namespace bomhe {

// κ of the diffuse prior for measurements y (ny x (T+1), NaN = missing).
double diffuse_kappa(const Mat& y);
Mat diffuse_covariance(int nx, const Mat& y);

// ŷ_k = C x_k with x_0 = x0, x_{k+1} = A x_k + B u_k + c (no noise), k = 0..T; u is nu x (T+1).
Mat free_run_outputs(const LinearModel& model, const Mat& u, const Vec& x0, Eigen::Index samples);

// The free-run least-squares x0 above; R gives the per-output weights 1/R_ii. Throws InvalidInput
// when no measurement is observed or the sizes do not fit.
Vec free_run_initial_state(const LinearModel& model, const Mat& u, const Mat& y, const Mat& R);

// The smoothed x̂_{0|T} under the diffuse prior (Q, R the model's covariances). When the smoother
// cannot run to the end (a covariance overflows: an unstable mode the outputs do not see), the
// free-run least-squares x0, and 0 if that is not finite either: an estimate never aborts a run.
Vec smoothed_initial_state(const LinearModel& model, const Mat& u, const Mat& y, const Mat& Q, const Mat& R);

}  // namespace bomhe
