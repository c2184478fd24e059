// The exact diffuse initialisation of the Kalman filter (Koopman & Durbin) and the diffuse x̂_{0|T}
// (de Jong's augmented filter); kalman.hpp documents both.
#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <string>

#include "bomhe/models/validation.hpp"
#include "bomhe/solvers/filter/kalman.hpp"
#include "diffuse_phase.hpp"

namespace bomhe {

namespace {

// F∞ below this fraction of ‖z‖² ‖W‖²_F is rounding: the component sees no diffuse direction.
constexpr double kDiffuseTolerance = 1e-20;

// The observed components of one sample, decorrelated: R_oo = G Gᵀ (Cholesky), L_R = G diag(G)⁻¹
// (unit lower triangular), D = diag(G)²; y* = L_R⁻¹ y_o and Z = L_R⁻¹ C_o have independent errors
// with variances D (the log-likelihood is unchanged: det L_R = 1).
struct Decorrelated {
  Mat Z;
  Vec y, d;
};

Decorrelated decorrelate(const Mat& C, const Mat& R, const Vec& yk, const std::vector<int>& obs) {
  const auto m = static_cast<Eigen::Index>(obs.size());
  Mat Ro(m, m), Co(m, C.cols());
  Vec yo(m);
  for (Eigen::Index a = 0; a < m; ++a) {
    const int i = obs[static_cast<std::size_t>(a)];
    Co.row(a) = C.row(i);
    yo[a] = yk[i];
    for (Eigen::Index b = 0; b < m; ++b) Ro(a, b) = R(i, obs[static_cast<std::size_t>(b)]);
  }
  const Eigen::LLT<Mat> llt(Ro);
  if (llt.info() != Eigen::Success)
    throw NumericalFailure("exact diffuse filter: R_oo not positive definite");
  const Mat G = llt.matrixL();
  const Vec g = G.diagonal();
  const Mat LR = G * g.cwiseInverse().asDiagonal();
  Decorrelated out;
  out.Z = LR.triangularView<Eigen::UnitLower>().solve(Co);
  out.y = LR.triangularView<Eigen::UnitLower>().solve(yo);
  out.d = g.cwiseAbs2();
  return out;
}

// The state of the diffuse phase: a, P* and P∞ = W Wᵀ (W: nx x r, r the diffuse rank left).
struct DiffuseState {
  Vec a;
  Mat P_star, W;
};

// One scalar observation y = z a + ε, var ε = d (Durbin & Koopman §5.2.1, univariate form §6.4).
// Returns its log-likelihood term; `diffuse` tells which kind of update it was.
double scalar_update(DiffuseState& s, const Eigen::RowVectorXd& z, double y, double d, bool& diffuse) {
  const double v = y - z.dot(s.a);
  const Vec M_star = s.P_star * z.transpose();
  const double F_star = z.dot(M_star) + d;
  const Vec w = s.W.transpose() * z.transpose();
  const double F_inf = w.squaredNorm();
  diffuse = s.W.cols() > 0 && F_inf > kDiffuseTolerance * z.squaredNorm() * s.W.squaredNorm();
  if (diffuse) {
    const Vec M_inf = s.W * w;
    s.a += M_inf * (v / F_inf);
    s.P_star += M_inf * M_inf.transpose() * (F_star / (F_inf * F_inf)) -
                (M_star * M_inf.transpose() + M_inf * M_star.transpose()) / F_inf;
    s.P_star = 0.5 * (s.P_star + s.P_star.transpose()).eval();
    // P∞ − M∞M∞ᵀ/F∞ = W (I − w wᵀ/‖w‖²) Wᵀ: a Householder reflection H with H e₁ ∝ w, then W H
    // without its first column (rank r − 1, positive semi-definite by construction).
    Vec h = w;
    h[0] += (w[0] >= 0.0 ? 1.0 : -1.0) * std::sqrt(F_inf);
    const Mat WH = s.W - (s.W * h) * (2.0 / h.squaredNorm()) * h.transpose();
    s.W = WH.rightCols(WH.cols() - 1);
    return -0.5 * (kLog2Pi + std::log(F_inf));
  }
  if (!(F_star > 0.0)) throw NumericalFailure("exact diffuse filter: innovation variance not positive");
  s.a += M_star * (v / F_star);
  s.P_star -= M_star * M_star.transpose() / F_star;
  s.P_star = 0.5 * (s.P_star + s.P_star.transpose()).eval();
  return -0.5 * (kLog2Pi + std::log(F_star) + v * v / F_star);
}

}  // namespace

namespace detail {

Eigen::Index exact_diffuse_phase(const LinearModel& model, const Mat& u, const Mat& y, const Mat& Q,
                                 const Mat& R, const Vec& x0, KalmanResult& res, Vec& x_pred, Mat& P_star) {
  const int nx = model.nx();
  const Eigen::Index n = y.cols();
  DiffuseState s{x0, Mat::Zero(nx, nx), Mat::Identity(nx, nx)};
  int quiet = 0;  // samples in a row without a diffuse update
  std::vector<int> obs;
  Eigen::Index k = 0;
  for (; k < n; ++k) {
    res.x_predicted.col(k) = s.a;
    res.P_predicted.push_back(s.P_star);
    const Vec yk = y.col(k);
    observed_indices_into(yk, obs);
    int updates = 0;
    if (!obs.empty()) {
      const Decorrelated dc = decorrelate(model.C(), R, yk, obs);
      double ll = 0.0;
      for (Eigen::Index i = 0; i < dc.Z.rows(); ++i) {
        bool diffuse = false;
        const double term = scalar_update(s, dc.Z.row(i), dc.y[i], dc.d[i], diffuse);
        ll += term;
        // The part without 2π: ½ log F∞ for a diffuse component, ½ (log F* + v²/F*) otherwise.
        res.neg_log_likelihood += -term - 0.5 * kLog2Pi;
        updates += diffuse ? 1 : 0;
      }
      res.sample_log_likelihood[k] = ll;
    }
    res.diffuse_updates[static_cast<std::size_t>(k)] = updates;
    res.x_filtered.col(k) = s.a;
    res.P_filtered.push_back(s.P_star);
    res.P_filtered_diffuse.push_back(s.W * s.W.transpose());
    quiet = updates > 0 ? 0 : quiet + 1;
    if (!s.a.allFinite() || !s.P_star.allFinite())
      throw NumericalFailure("exact diffuse filter: the state or its covariance is not finite");
    // Predict: a⁺ = A a + B u + c, P∞ → A P∞ Aᵀ (W → A W), P* → A P* Aᵀ + Q.
    s.a = model.A() * s.a + (model.nu() > 0 ? model.drive(u.col(k)) : model.c());
    s.W = model.A() * s.W;
    s.P_star = model.A() * s.P_star * model.A().transpose() + Q;
    s.P_star = 0.5 * (s.P_star + s.P_star.transpose()).eval();
    if (s.W.cols() == 0 || quiet >= nx) {
      ++k;
      break;
    }
  }
  res.diffuse_phase = static_cast<int>(k);
  x_pred = s.a;
  P_star = s.P_star;
  return k;
}

}  // namespace detail

Vec diffuse_initial_state(const LinearModel& model, const Mat& u, const Mat& y, const Mat& Q, const Mat& R) {
  const int nx = model.nx(), nu = model.nu();
  require_spd(Q, "diffuse initial state: Q", nx);
  require_spd(R, "diffuse initial state: R", model.ny());
  if (y.rows() != model.ny() || y.cols() < 1)
    throw InvalidInput("diffuse initial state: y must have " + std::to_string(model.ny()) +
                       " rows and at least one sample");
  if (nu > 0) require_size(u, nu, static_cast<int>(y.cols()), "diffuse initial state: input u");
  require_finite(u, "diffuse initial state: input u");
  const Eigen::Index n = y.cols();
  const Mat Q_sqrt = Eigen::LLT<Mat>(Q).matrixL();
  SquareRootKalmanStep step;
  Vec x = Vec::Zero(nx);      // the filter from the known state x_0 = 0 ...
  Mat L = Mat::Zero(nx, nx);  // ... (P0 = 0)
  Mat Psi = Mat::Identity(nx, nx);
  Eigen::Index rows = 0;
  for (Eigen::Index k = 0; k < n; ++k)
    for (Eigen::Index i = 0; i < y.rows(); ++i) rows += std::isfinite(y(i, k)) ? 1 : 0;
  Mat X(rows, nx);
  Vec target(rows);
  Eigen::Index r = 0;
  std::vector<int> obs;
  for (Eigen::Index k = 0; k < n; ++k) {
    if (k > 0) {
      x = model.A() * x + (nu > 0 ? model.drive(u.col(k - 1)) : model.c());
      step.predict(model.A(), Q_sqrt, L);
      Psi = model.A() * Psi;
    }
    const Vec yk = y.col(k);
    observed_indices_into(yk, obs);
    if (obs.empty()) continue;
    const auto m = static_cast<Eigen::Index>(obs.size());
    Mat Co(m, nx);
    for (Eigen::Index a = 0; a < m; ++a) Co.row(a) = model.C().row(obs[static_cast<std::size_t>(a)]);
    step.update(yk, model.C() * x, model.C(), R, obs, x, L);
    // The rows of x_0 = b: whitened innovations z_k − S_k^−½ C_o Ψ_k b.
    X.middleRows(r, m) = step.S_sqrt.triangularView<Eigen::Lower>().solve(Co * Psi);
    target.segment(r, m) = step.z;
    r += m;
    Psi -= step.K * (Co * Psi);  // Ψ⁺ = (I − K C_o) Ψ⁻
    if (!Psi.allFinite()) break;
  }
  if (!X.allFinite() || !target.allFinite()) {
    // The filter's state error grows without bound (a mode the outputs do not see): fit on the
    // rows before that.
    Eigen::Index last = 0;
    while (last < r && X.row(last).allFinite() && std::isfinite(target[last])) ++last;
    r = last;
  }
  if (r == 0) throw NumericalFailure("diffuse initial state: no usable measurement");
  const Mat Xr = X.topRows(r);
  Vec scale = Xr.colwise().norm().transpose();
  for (Eigen::Index j = 0; j < nx; ++j) scale[j] = scale[j] > 0.0 ? 1.0 / scale[j] : 1.0;
  Eigen::CompleteOrthogonalDecomposition<Mat> cod;
  cod.setThreshold(1e-10);
  cod.compute(Xr * scale.asDiagonal());
  const Vec b = scale.asDiagonal() * cod.solve(target.head(r));
  if (!b.allFinite()) throw NumericalFailure("diffuse initial state: the estimate is not finite");
  return b;
}

}  // namespace bomhe
