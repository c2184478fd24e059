#include "bomhe/solvers/identification/identified_model.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <sstream>

namespace bomhe {

Mat definite_covariance(const Mat& M) {
  const Mat S = 0.5 * (M + M.transpose());
  Eigen::SelfAdjointEigenSolver<Mat> eig(S);
  const Vec lambda = eig.eigenvalues();
  const double floor = std::max(1e-6 * lambda.cwiseAbs().maxCoeff(), 1e-12);
  const Vec clamped = lambda.cwiseMax(floor);
  return eig.eigenvectors() * clamped.asDiagonal() * eig.eigenvectors().transpose();
}

FreeRunFit fit_free_run(const Mat& A, const Mat& C, const Mat& u, const Mat& y, bool offset,
                        bool feedthrough) {
  const Eigen::Index n = A.rows(), m = u.rows(), l = y.rows(), T = y.cols();
  if (A.cols() != n || C.rows() != l || C.cols() != n || (m > 0 && u.cols() != T))
    throw InvalidInput("fit_free_run: A, C, u and y do not agree in size");
  // θ = (x0, vec(B) column by column, c, vec(D) column by column): the simulated state is linear in
  // θ, x_k = S_k θ with S_0 = [I 0 0], S_{k+1} = A S_k + [0, u_kᵀ ⊗ I, I]; each observed y_k adds
  // the rows C S_k (and u_kᵀ ⊗ e_i for D).
  const Eigen::Index state_p = n + n * m + (offset ? n : 0);
  const Eigen::Index p = state_p + (feedthrough ? l * m : 0);
  Eigen::Index rows = 0;
  for (Eigen::Index k = 0; k < T; ++k)
    for (Eigen::Index i = 0; i < l; ++i) rows += std::isfinite(y(i, k)) ? 1 : 0;
  if (rows < p)
    throw InvalidInput("fit_free_run: " + std::to_string(rows) + " observed outputs for " +
                       std::to_string(p) + " unknowns (x0, B" + (offset ? ", c" : "") +
                       (feedthrough ? ", D" : "") + ")");
  Mat Phi = Mat::Zero(rows, p);
  Vec target(rows);
  Mat S = Mat::Zero(n, state_p), CS(l, state_p);
  S.leftCols(n).setIdentity();
  Eigen::Index r = 0;
  for (Eigen::Index k = 0; k < T; ++k) {
    CS.noalias() = C * S;
    for (Eigen::Index i = 0; i < l; ++i)
      if (std::isfinite(y(i, k))) {
        Phi.row(r).head(state_p) = CS.row(i);
        for (Eigen::Index j = 0; j < m && feedthrough; ++j) Phi(r, state_p + j * l + i) = u(j, k);
        target[r++] = y(i, k);
      }
    Mat next = A * S;
    for (Eigen::Index j = 0; j < m; ++j) next.middleCols(n + j * n, n).diagonal().array() += u(j, k);
    if (offset) next.rightCols(n).diagonal().array() += 1.0;
    S.swap(next);
  }
  // Column scaling, then a rank-revealing QR with a relative threshold of 1e-8: with one output
  // and an offset, a combination of c and x0 whose effect on y nearly cancels (C (I − A)⁻¹ c ≈ 0
  // and its transient) is determined only by the noise; below the threshold it is left out (the
  // least-norm solution) instead of growing without bound (c ~ 1e11 on the DaISy exchanger).
  Vec scale = Phi.colwise().norm().transpose();
  for (Eigen::Index j = 0; j < p; ++j) scale[j] = scale[j] > 0.0 ? 1.0 / scale[j] : 1.0;
  Eigen::CompleteOrthogonalDecomposition<Mat> cod;
  cod.setThreshold(1e-8);
  cod.compute(Phi * scale.asDiagonal());
  const Vec theta = scale.asDiagonal() * cod.solve(target);
  FreeRunFit out;
  out.x0 = theta.head(n);
  out.B = Mat(n, m);
  for (Eigen::Index j = 0; j < m; ++j) out.B.col(j) = theta.segment(n + j * n, n);
  out.c = offset ? Vec(theta.segment(n + n * m, n)) : Vec::Zero(n);
  out.D = Mat::Zero(l, m);
  for (Eigen::Index j = 0; j < m && feedthrough; ++j) out.D.col(j) = theta.segment(state_p + j * l, l);
  out.rms = std::sqrt((Phi * theta - target).squaredNorm() / static_cast<double>(rows));
  return out;
}

FeedthroughCheck check_feedthrough(const Mat& A, const Mat& C, const Mat& u, const Mat& y, bool offset) {
  FeedthroughCheck out;
  out.D = Mat::Zero(y.rows(), u.rows());
  if (u.rows() == 0) return out;
  const FreeRunFit without = fit_free_run(A, C, u, y, offset, false);
  const FreeRunFit with = fit_free_run(A, C, u, y, offset, true);
  out.rms_without = without.rms;
  out.rms_with = with.rms;
  out.D = with.D;
  out.reduction = without.rms > 0.0 ? 1.0 - with.rms / without.rms : 0.0;
  return out;
}

IdentifiedModel identify_model(const Mat& u, const Mat& y, const SubspaceOptions& options, bool detrend) {
  const Eigen::Index nu = u.rows(), ny = y.rows();
  IdentifiedModel out;
  out.u_mean = nu > 0 && detrend ? Vec(u.rowwise().mean()) : Vec::Zero(nu);
  out.y_mean = Vec::Zero(ny);
  if (detrend)  // the mean of each output over its observed samples (NaN = missing)
    for (Eigen::Index i = 0; i < ny; ++i) {
      if (y.row(i).allFinite()) {
        out.y_mean(i) = y.row(i).mean();
        continue;
      }
      double sum = 0.0;
      int count = 0;
      for (Eigen::Index k = 0; k < y.cols(); ++k)
        if (std::isfinite(y(i, k))) {
          sum += y(i, k);
          ++count;
        }
      out.y_mean(i) = count ? sum / count : 0.0;
    }
  out.subspace = identify_subspace(u.colwise() - out.u_mean, y.colwise() - out.y_mean, options);
  SubspaceResult& r = out.subspace;
  const int n = r.order;

  // The model file's form x+ = A x + B u + c, y = C x. With detrending, A, C (and Q, R, K) are
  // those of the detrended data, and B, c and x0 are refitted together on the raw record by least
  // squares of the free-run output error (fit_free_run): the mean-based offset c = (I − A) x_s − B ū
  // (C x_s = ȳ) puts the steady state at the record's mean, which is right for a stationary record
  // but not for one that starts in a transient (a plant started away from equilibrium), where the
  // mean is not the steady state. Without detrending: SLICOT's B and x0 (IB01CD), no offset.
  out.B = r.B;
  out.c = Vec::Zero(n);
  out.x0 = r.x0;
  if (detrend) {
    const FreeRunFit fit = fit_free_run(r.A, r.C, u, y, true);
    out.B = fit.B;
    out.c = fit.c;
    out.x0 = fit.x0;
  }
  if (nu > 0) {
    // The feedthrough the record asks for, judged like with like: the free-run fits with and without
    // a direct term D on the same data (check_feedthrough), not SLICOT's D against the output range
    // (an unconstrained D and B trade off when the input is band-limited, so a large D proves nothing).
    const FeedthroughCheck f = check_feedthrough(r.A, r.C, u, y, detrend);
    if (f.reduction > 0.1) {
      std::ostringstream os;
      os << "the record suggests a direct feedthrough: a fitted D (max |D| = " << f.D.cwiseAbs().maxCoeff()
         << ") reduces the free-run RMS error from " << f.rms_without << " to " << f.rms_with << " ("
         << std::round(100.0 * f.reduction) << " %); the model y = C x has none (D = 0)";
      r.warnings.push_back(os.str());
    }
  }
  out.Q = definite_covariance(r.Q);
  out.R = definite_covariance(r.R);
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
