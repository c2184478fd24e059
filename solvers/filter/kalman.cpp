#include "bomhe/solvers/filter/kalman.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <string>

#include "bomhe/models/validation.hpp"
#include "diffuse_phase.hpp"

namespace bomhe {

namespace {

Mat symmetrised(const Mat& M) { return 0.5 * (M + M.transpose()); }

void validate(const Model& model, const Mat& u, const Mat& y, const KalmanOptions& opt) {
  const int nx = model.nx(), nu = model.nu(), ny = model.ny();
  require_spd(opt.Q, "kalman_filter: process covariance Q", nx);
  require_spd(opt.R, "kalman_filter: measurement covariance R", ny);
  if (opt.prior == KalmanPrior::given) require_spd(opt.P0, "kalman_filter: prior covariance P0", nx);
  if (opt.prior == KalmanPrior::diffuse && !model.as_linear())
    throw InvalidInput("kalman_filter: the exact diffuse prior needs a linear model");
  if (opt.prior != KalmanPrior::diffuse || opt.x0.size() > 0) {
    require_size(opt.x0, nx, "kalman_filter: prior mean x0");
    require_finite(opt.x0, "kalman_filter: prior mean x0");
  }
  if (y.rows() != ny || y.cols() < 1)
    throw InvalidInput("kalman_filter: y must have " + std::to_string(ny) +
                       " rows and at least one column, got " + std::to_string(y.rows()) + "x" +
                       std::to_string(y.cols()));
  for (Eigen::Index k = 0; k < y.cols(); ++k)
    for (Eigen::Index i = 0; i < ny; ++i)
      if (std::isinf(y(i, k)))
        throw InvalidInput("kalman_filter: y has an infinite entry at sample " + std::to_string(k) +
                           " (missing values must be NaN)");
  if (nu > 0) {
    require_size(u, nu, static_cast<int>(y.cols()), "kalman_filter: input u");
  } else if (u.rows() != 0) {
    throw InvalidInput("kalman_filter: the model has no input but u has " + std::to_string(u.rows()) +
                       " rows");
  }
  require_finite(u, "kalman_filter: input u");
}

Vec input_at(const Mat& u, int nu, Eigen::Index k) { return nu > 0 ? Vec(u.col(k)) : Vec(); }

}  // namespace

void observed_indices_into(const Vec& y, std::vector<int>& idx) {
  idx.clear();
  for (Eigen::Index i = 0; i < y.size(); ++i)
    if (std::isfinite(y[i])) idx.push_back(static_cast<int>(i));
}

double log_likelihood_constant(const Mat& y) {
  return 0.5 * kLog2Pi * static_cast<double>(y.array().isFinite().count());
}

std::vector<int> observed_indices(const Vec& y) {
  std::vector<int> idx;
  observed_indices_into(y, idx);
  return idx;
}

namespace {

// ws.Ho = rows obs of H, ws.Ro = R_oo, ws.S = sym(H_o P⁻ H_oᵀ + R_oo) and its factor in ws.llt.
void factor_innovation_covariance(KalmanWorkspace& ws, const Mat& P_pred, const Mat& H, const Mat& R,
                                  const std::vector<int>& obs, const char* what) {
  const auto m = static_cast<Eigen::Index>(obs.size());
  ws.Ho.resize(m, H.cols());
  ws.Ro.resize(m, m);
  for (Eigen::Index a = 0; a < m; ++a) {
    ws.Ho.row(a) = H.row(obs[static_cast<std::size_t>(a)]);
    for (Eigen::Index b = 0; b < m; ++b)
      ws.Ro(a, b) = R(obs[static_cast<std::size_t>(a)], obs[static_cast<std::size_t>(b)]);
  }
  ws.HP.noalias() = ws.Ho * P_pred;
  ws.T1.noalias() = ws.HP * ws.Ho.transpose();
  ws.T1 += ws.Ro;
  ws.S = 0.5 * (ws.T1 + ws.T1.transpose());
  ws.llt.compute(ws.S);
  if (ws.llt.info() != Eigen::Success) throw NumericalFailure(std::string(what) + ": not positive definite");
}

}  // namespace

void covariance_update_into(KalmanWorkspace& ws, const Mat& P_pred, const Mat& H, const Mat& R,
                            const std::vector<int>& obs, Mat& out, const char* what) {
  if (obs.empty()) {
    out = P_pred;
    return;
  }
  factor_innovation_covariance(ws, P_pred, H, R, obs, what);
  // K = P⁻H_oᵀS⁻¹, computed as (S⁻¹ H_o P⁻)ᵀ since S and P⁻ are symmetric.
  ws.T1 = ws.HP;
  ws.llt.solveInPlace(ws.T1);
  ws.K = ws.T1.transpose();
  ws.IKH.setIdentity(P_pred.rows(), P_pred.cols());
  ws.IKH.noalias() -= ws.K * ws.Ho;
  // Joseph form: (I − KH) P⁻ (I − KH)ᵀ + K R_oo Kᵀ, symmetrised.
  ws.T1.noalias() = ws.IKH * P_pred;
  ws.T2.noalias() = ws.T1 * ws.IKH.transpose();
  ws.T1.noalias() = ws.K * ws.Ro;
  ws.T2.noalias() += ws.T1 * ws.K.transpose();
  out = 0.5 * (ws.T2 + ws.T2.transpose());
}

void covariance_predict_into(KalmanWorkspace& ws, const Mat& P_filt, const Mat& F, const Mat& Q, Mat& out) {
  ws.T1.noalias() = F * P_filt;
  ws.T2.noalias() = ws.T1 * F.transpose();
  ws.T2 += Q;
  out = 0.5 * (ws.T2 + ws.T2.transpose());
}

namespace {

// ws.e = the observed innovation y_o − h_o.
void observed_innovation(KalmanWorkspace& ws, const Vec& y, const Vec& h_pred, const std::vector<int>& obs) {
  const auto m = static_cast<Eigen::Index>(obs.size());
  ws.e.resize(m);
  for (Eigen::Index a = 0; a < m; ++a) {
    const int i = obs[static_cast<std::size_t>(a)];
    ws.e[a] = y[i] - h_pred[i];
  }
}

// ½(eᵀS⁻¹e + log det S) from the factor of S in ws.llt and the innovation in ws.e.
double nll_from_factor(KalmanWorkspace& ws) {
  ws.z = ws.e;
  ws.llt.matrixL().solveInPlace(ws.z);  // eᵀS⁻¹e = ‖L⁻¹e‖²
  const double log_det = 2.0 * ws.llt.matrixLLT().diagonal().array().log().sum();
  return 0.5 * (ws.z.squaredNorm() + log_det);
}

}  // namespace

double innovation_nll(KalmanWorkspace& ws, const Vec& y, const Vec& h_pred, const Mat& H, const Mat& P_pred,
                      const Mat& R, const std::vector<int>& obs) {
  if (obs.empty()) return 0.0;
  factor_innovation_covariance(ws, P_pred, H, R, obs, "innovation_nll: innovation covariance");
  observed_innovation(ws, y, h_pred, obs);
  return nll_from_factor(ws);
}

Mat covariance_update(const Mat& P_pred, const Mat& H, const Mat& R, const std::vector<int>& obs) {
  KalmanWorkspace ws;
  Mat out;
  covariance_update_into(ws, P_pred, H, R, obs, out);
  return out;
}

Mat covariance_predict(const Mat& P_filt, const Mat& F, const Mat& Q) {
  KalmanWorkspace ws;
  Mat out;
  covariance_predict_into(ws, P_filt, F, Q, out);
  return out;
}

double innovation_nll(const Vec& y, const Vec& h_pred, const Mat& H, const Mat& P_pred, const Mat& R,
                      const std::vector<int>& obs) {
  KalmanWorkspace ws;
  return innovation_nll(ws, y, h_pred, H, P_pred, R, obs);
}

// ---- square-root form

Mat psd_square_root(const Mat& M, const char* what) {
  if (!M.allFinite()) throw NumericalFailure(std::string(what) + ": not finite (the covariance overflowed)");
  const Mat S = symmetrised(M);
  const Eigen::LLT<Mat> llt(S);
  if (llt.info() == Eigen::Success) return llt.matrixL();
  // Semi-definite (or indefinite by rounding): V diag(√max(λ, 0)), then made triangular by a QR.
  const Eigen::SelfAdjointEigenSolver<Mat> eig(S);
  const Mat root = eig.eigenvectors() * eig.eigenvalues().cwiseMax(0.0).cwiseSqrt().asDiagonal();
  const Eigen::HouseholderQR<Mat> qr(root.transpose());
  return qr.matrixQR().triangularView<Eigen::Upper>().toDenseMatrix().transpose();
}

double SquareRootKalmanStep::update(const Vec& y, const Vec& h_pred, const Mat& H, const Mat& R,
                                    const std::vector<int>& obs, Vec& x, Mat& L) {
  const auto m = static_cast<Eigen::Index>(obs.size());
  const Eigen::Index n = L.rows();
  if (m == 0) return 0.0;
  Ro_.resize(m, m);
  e.resize(m);
  for (Eigen::Index a = 0; a < m; ++a) {
    const int i = obs[static_cast<std::size_t>(a)];
    e[a] = y[i] - h_pred[i];
    for (Eigen::Index b = 0; b < m; ++b) Ro_(a, b) = R(i, obs[static_cast<std::size_t>(b)]);
  }
  const Eigen::LLT<Mat> r_llt(Ro_);
  if (r_llt.info() != Eigen::Success)
    throw NumericalFailure("square-root Kalman update: measurement covariance not positive definite");
  // Pre-array (transposed) [R_oo^½ H_o L; 0 L]ᵀ = Q_h R_h; the post-array R_hᵀ = [S^½ 0; K̄ L⁺], with
  // S^½ (S^½)ᵀ = S, K̄ (S^½)ᵀ = P⁻H_oᵀ and L⁺ L⁺ᵀ = P⁺ (Kailath, Sayed & Hassibi, "Linear
  // Estimation", §12.3).
  pre_.setZero(m + n, m + n);
  pre_.topLeftCorner(m, m) = r_llt.matrixL().transpose();
  for (Eigen::Index a = 0; a < m; ++a)
    pre_.block(m, a, n, 1).noalias() = L.transpose() * H.row(obs[static_cast<std::size_t>(a)]).transpose();
  pre_.bottomRightCorner(n, n) = L.transpose();
  qr_.compute(pre_);
  const Mat post = qr_.matrixQR().triangularView<Eigen::Upper>().toDenseMatrix().transpose();
  S_sqrt = post.topLeftCorner(m, m);
  Kbar_ = post.bottomLeftCorner(n, m);
  L = post.bottomRightCorner(n, n);
  for (Eigen::Index a = 0; a < m; ++a)  // a positive diagonal: the signs of the columns are free
    if (S_sqrt(a, a) < 0.0) {
      S_sqrt.col(a) = -S_sqrt.col(a);
      Kbar_.col(a) = -Kbar_.col(a);
    }
  if (!(S_sqrt.diagonal().minCoeff() > 0.0) || !post.allFinite())
    throw NumericalFailure("square-root Kalman update: innovation covariance singular or not finite");
  z = S_sqrt.triangularView<Eigen::Lower>().solve(e);
  x.noalias() += Kbar_ * z;
  // K = K̄ S^−½ (the filter gain, for callers that propagate sensitivities).
  K = S_sqrt.triangularView<Eigen::Lower>().solve<Eigen::OnTheRight>(Kbar_);
  return 0.5 * (z.squaredNorm() + 2.0 * S_sqrt.diagonal().array().log().sum());
}

void SquareRootKalmanStep::predict(const Mat& F, const Mat& Q_sqrt, Mat& L) {
  const Eigen::Index n = L.rows();
  // [F L⁺  Q^½]ᵀ = Q_h R_h: R_hᵀ is a (lower) square root of F P⁺ Fᵀ + Q.
  pre_.resize(2 * n, n);
  pre_.topRows(n).noalias() = (F * L).transpose();
  pre_.bottomRows(n) = Q_sqrt.transpose();
  qr_.compute(pre_);
  L = qr_.matrixQR().topRows(n).triangularView<Eigen::Upper>().toDenseMatrix().transpose();
  if (!L.allFinite()) throw NumericalFailure("square-root Kalman prediction: the covariance overflowed");
}

namespace {

// The square-root filter over samples first..T from the prediction (x_pred, L) at `first`.
void square_root_pass(const Model& model, const Mat& u, const Mat& y, const KalmanOptions& opt,
                      Eigen::Index first, Vec x_pred, Mat L, KalmanResult& res) {
  const int nu = model.nu();
  const Eigen::Index n = y.cols();
  const Mat Q_sqrt = Eigen::LLT<Mat>(opt.Q).matrixL();
  SquareRootKalmanStep step;
  std::vector<int> obs;
  for (Eigen::Index k = first; k < n; ++k) {
    if (k > first) {
      // Predict from the previous filtered estimate; EKF: F = ∂f/∂x at x̂_{k-1|k-1}.
      const Vec x_prev = res.x_filtered.col(k - 1);
      const Vec u_prev = input_at(u, nu, k - 1);
      x_pred = model.f(x_prev, u_prev);
      step.predict(model.f_jacobian(x_prev, u_prev), Q_sqrt, L);
    }
    res.x_predicted.col(k) = x_pred;
    res.P_predicted.push_back(symmetrised(L * L.transpose()));
    const Vec yk = y.col(k);
    observed_indices_into(yk, obs);
    Vec x = x_pred;
    if (!obs.empty()) {
      // EKF: H = ∂h/∂x at the prediction x̂_{k|k-1}.
      const double nll = step.update(yk, model.h(x_pred), model.h_jacobian(x_pred), opt.R, obs, x, L);
      res.neg_log_likelihood += nll;
      res.sample_log_likelihood[k] = -(nll + 0.5 * static_cast<double>(obs.size()) * kLog2Pi);
    }
    res.x_filtered.col(k) = x;
    res.P_filtered.push_back(symmetrised(L * L.transpose()));
  }
}

}  // namespace

KalmanResult kalman_filter(const Model& model, const Mat& u, const Mat& y, const KalmanOptions& opt) {
  validate(model, u, y, opt);
  const int nx = model.nx();
  const Eigen::Index n = y.cols();
  KalmanResult res;
  res.x_filtered.resize(nx, n);
  res.x_predicted.resize(nx, n);
  res.P_filtered.reserve(static_cast<std::size_t>(n));
  res.P_predicted.reserve(static_cast<std::size_t>(n));
  res.sample_log_likelihood = Vec::Zero(n);
  res.diffuse_updates.assign(static_cast<std::size_t>(n), 0);
  const Vec x0 = opt.x0.size() ? opt.x0 : Vec(Vec::Zero(nx));
  Eigen::Index first = 0;
  Vec x_pred = x0;
  Mat L = Mat::Zero(nx, nx);
  if (opt.prior == KalmanPrior::given) {
    L = psd_square_root(opt.P0, "kalman_filter: prior covariance P0");
  } else if (opt.prior == KalmanPrior::diffuse) {
    Mat P_star;
    first = detail::exact_diffuse_phase(*model.as_linear(), u, y, opt.Q, opt.R, x0, res, x_pred, P_star);
    if (first < n) L = psd_square_root(P_star, "kalman_filter: covariance after the diffuse phase");
  }
  if (!x_pred.allFinite()) throw NumericalFailure("kalman_filter: the state estimate is not finite");
  square_root_pass(model, u, y, opt, first, x_pred, L, res);
  res.log_likelihood = res.sample_log_likelihood.sum();
  for (int d : res.diffuse_updates) res.diffuse_samples += d > 0 ? 1 : 0;
  if (!std::isfinite(res.log_likelihood) || !res.x_filtered.allFinite())
    throw NumericalFailure("kalman_filter: the filter diverged (a value is not finite)");
  return res;
}

SmootherResult rts_smoother(const Model& model, const Mat& u, const Mat& y, const KalmanOptions& opt) {
  if (opt.prior == KalmanPrior::diffuse) {
    validate(model, u, y, opt);
    KalmanOptions known = opt;
    known.prior = KalmanPrior::known_state;
    known.x0 = diffuse_initial_state(*model.as_linear(), u, y, opt.Q, opt.R);
    return rts_smoother(model, u, y, known);
  }
  const KalmanResult kf = kalman_filter(model, u, y, opt);
  const int nu = model.nu();
  const Eigen::Index n = y.cols();
  SmootherResult res;
  res.x_smoothed.resize(kf.x_filtered.rows(), n);
  res.P_smoothed.resize(static_cast<std::size_t>(n));
  res.x_smoothed.col(n - 1) = kf.x_filtered.col(n - 1);
  res.P_smoothed.back() = kf.P_filtered.back();
  for (Eigen::Index k = n - 2; k >= 0; --k) {
    const auto ku = static_cast<std::size_t>(k);
    const Mat& Pf = kf.P_filtered[ku];
    const Mat& Pp = kf.P_predicted[ku + 1];
    const Mat F = model.f_jacobian(kf.x_filtered.col(k), input_at(u, nu, k));
    // Smoother gain G = P⁺_k Fᵀ (P⁻_{k+1})⁻¹ = ((P⁻_{k+1})⁻¹ F P⁺_k)ᵀ.
    const Eigen::LLT<Mat> llt(Pp);
    if (llt.info() != Eigen::Success)
      throw NumericalFailure("rts_smoother: predicted covariance not positive definite");
    const Mat G = llt.solve(F * Pf).transpose();
    res.x_smoothed.col(k) =
        kf.x_filtered.col(k) + G * (res.x_smoothed.col(k + 1) - kf.x_predicted.col(k + 1));
    res.P_smoothed[ku] = symmetrised(Pf + G * (res.P_smoothed[ku + 1] - Pp) * G.transpose());
  }
  if (!res.x_smoothed.allFinite()) throw NumericalFailure("rts_smoother: the smoothed state is not finite");
  return res;
}

}  // namespace bomhe
