#pragma once
// The initial state of a record (docs/conventions.md, "Identification and validation"): x0 estimated for the
// record at hand, and the diffuse prior. A model file's x0 belongs to the record it was estimated on; on a
// new record the state at k = 0 is estimated from that record instead (unless the user asks for a given x0).
//
// Two estimates, one per use:
// - free run (validation's simulation, fit %): x0 = argmin Σ_k Σ_i (y_ik − ŷ_ik(x0))² / R_ii over the
//   observed entries, ŷ_k(x0) = C (A^k x0 + s_k) with s_k the zero-initial-state response to u and c.
//   The output-error least squares MATLAB's `compare` does for an 'estimate' initial condition.
// - state estimation (Kalman predictor, MHE, KF): x0 = x̂_{0|T}, the smoothed state at k = 0 under the
//   exact diffuse prior, i.e. what the whole record says about x_0 through the model and its Q, R:
//   the generalised least squares of x_0 on the whitened innovations of the square-root filter
//   (de Jong's augmented filter, diffuse_initial_state in solvers/filter/kalman.hpp), solved by a
//   rank-revealing QR of the stacked regressor. It replaced the Rauch–Tung–Striebel smoother under
//   P0 = κ I, which on nearly noise-free high-order models lost every digit of x0 (docs/data-jobs.md).
//
// Large-κ diffuse prior (the MHE's arrival prior for --P0 diffuse): P0 = κ I,
// κ = 1e7 · max(1, max_i mean_k y_ik²) (the data scale: the largest mean square of an output over its
// observed samples). The Kalman filter and validation use the exact diffuse prior instead
// (KalmanPrior::diffuse); tests/engine/test_model_validation.cpp checks both against the exact diffuse filter
// of the local-level model.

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

// The smoothed x̂_{0|T} under the exact diffuse prior (Q, R the model's covariances). When the filter
// cannot run to the end (a covariance overflows: an unstable mode the outputs do not see), the
// free-run least-squares x0, and 0 if that is not finite either: an estimate never aborts a run.
Vec smoothed_initial_state(const LinearModel& model, const Mat& u, const Mat& y, const Mat& Q, const Mat& R);

}  // namespace bomhe
