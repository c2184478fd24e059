#include "bomhe/solvers/identification/identified_model.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

namespace bomhe {

Mat definite_covariance(const Mat& M) {
  const Mat S = 0.5 * (M + M.transpose());
  Eigen::SelfAdjointEigenSolver<Mat> eig(S);
  const Vec lambda = eig.eigenvalues();
  const double floor = std::max(1e-6 * lambda.cwiseAbs().maxCoeff(), 1e-12);
  const Vec clamped = lambda.cwiseMax(floor);
  return eig.eigenvectors() * clamped.asDiagonal() * eig.eigenvectors().transpose();
}

IdentifiedModel identify_model(const Mat& u, const Mat& y, const SubspaceOptions& options, bool detrend) {
  const Eigen::Index nu = u.rows(), ny = y.rows();
  IdentifiedModel out;
  out.u_mean = nu > 0 && detrend ? Vec(u.rowwise().mean()) : Vec::Zero(nu);
  out.y_mean = Vec::Zero(ny);
  if (detrend) {  // the mean of the outputs (NaN stays NaN: the identification refuses it)
    for (Eigen::Index i = 0; i < ny; ++i) out.y_mean(i) = y.row(i).mean();
    if (!out.y_mean.allFinite()) out.y_mean = Vec::Zero(ny);
  }
  out.subspace = identify_subspace(u.colwise() - out.u_mean, y.colwise() - out.y_mean, options);
  SubspaceResult& r = out.subspace;
  const int n = r.order;

  // The model file's form: x+ = A x + B u + c, y = C x with the deviation model
  // z = x - x_s, C x_s = ybar (x_s = C^+ ybar), c = (I - A) x_s - B ubar.
  Vec xs = Vec::Zero(n);
  out.c = Vec::Zero(n);
  if (detrend) {
    xs = r.C.completeOrthogonalDecomposition().solve(out.y_mean);
    out.c = xs - r.A * xs - r.B * out.u_mean;
    if ((r.C * xs - out.y_mean).norm() > 1e-8 * std::max(1.0, out.y_mean.norm()))
      r.warnings.push_back("the output mean is not in the range of C: the offset reproduces it only in part");
  }
  out.Q = definite_covariance(r.Q);
  out.R = definite_covariance(r.R);
  out.x0 = r.x0 + xs;
  // P0: the steady-state prediction covariance of the written model (Q, R; S dropped),
  // what the Kalman filter on this model converges to.
  out.gain_difference = NAN;
  try {
    out.P0 =
        definite_covariance(steady_state_prediction_covariance(r.A, r.C, out.Q, out.R, Mat::Zero(n, ny)));
    const Mat Kw = r.A * out.P0 * r.C.transpose() * (r.C * out.P0 * r.C.transpose() + out.R).inverse();
    out.gain_difference = (Kw - r.K).norm() / std::max(r.K.norm(), 1e-300);
  } catch (const InvalidInput&) {
    out.P0 = Mat::Identity(n, n) * std::max(100.0 * out.Q.trace() / n, 1e-6);
    r.warnings.push_back("the Riccati recursion of the written model did not converge: P0 = 100 tr(Q)/n I");
  }
  return out;
}

}  // namespace bomhe
