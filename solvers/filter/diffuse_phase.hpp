#pragma once
// Internal to solvers/filter: the exact diffuse phase of kalman_filter (kalman.hpp, KalmanPrior::diffuse).

#include "bomhe/solvers/filter/kalman.hpp"

namespace bomhe::detail {

// Runs the univariate exact diffuse filter (Koopman & Durbin) from sample 0 until the diffuse phase
// ends; fills res's columns, covariances, likelihood terms and diffuse counts for those samples,
// and returns the first sample not processed (y.cols() when the phase lasted the whole record),
// with its prediction in x_pred and P_star (the finite covariance; P∞ is zero from there on).
Eigen::Index exact_diffuse_phase(const LinearModel& model, const Mat& u, const Mat& y, const Mat& Q,
                                 const Mat& R, const Vec& x0, KalmanResult& res, Vec& x_pred, Mat& P_star);

}  // namespace bomhe::detail
