#include "bomhe/solvers/filter/kalman.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <string>

#include "bomhe/models/validation.hpp"

namespace bomhe {

namespace {

Mat symmetrised(const Mat& M) { return 0.5 * (M + M.transpose()); }

Eigen::LLT<Mat> factor_spd(const Mat& S, const char* what) {
  Eigen::LLT<Mat> llt(S);
  if (llt.info() != Eigen::Success) throw InvalidInput(std::string(what) + ": not positive definite");
  return llt;
}

void validate(const Model& model, const Mat& u, const Mat& y, const KalmanOptions& opt) {
  const int nx = model.nx(), nu = model.nu(), ny = model.ny();
  require_spd(opt.Q, "kalman_filter: process covariance Q", nx);
  require_spd(opt.R, "kalman_filter: measurement covariance R", ny);
  require_spd(opt.P0, "kalman_filter: prior covariance P0", nx);
  require_size(opt.x0, nx, "kalman_filter: prior mean x0");
  require_finite(opt.x0, "kalman_filter: prior mean x0");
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
  if (ws.llt.info() != Eigen::Success) throw InvalidInput(std::string(what) + ": not positive definite");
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

KalmanResult kalman_filter(const Model& model, const Mat& u, const Mat& y, const KalmanOptions& opt) {
  validate(model, u, y, opt);
  const int nx = model.nx(), nu = model.nu();
  const Eigen::Index n = y.cols();
  KalmanResult res;
  res.x_filtered.resize(nx, n);
  res.x_predicted.resize(nx, n);
  res.P_filtered.reserve(static_cast<std::size_t>(n));
  res.P_predicted.reserve(static_cast<std::size_t>(n));

  Vec x_pred = opt.x0;
  Mat P_pred = opt.P0;
  KalmanWorkspace ws;
  for (Eigen::Index k = 0; k < n; ++k) {
    if (k > 0) {
      // Predict from the previous filtered estimate; EKF: F = ∂f/∂x at x̂_{k-1|k-1}.
      const Vec x_prev = res.x_filtered.col(k - 1);
      const Vec u_prev = input_at(u, nu, k - 1);
      x_pred = model.f(x_prev, u_prev);
      P_pred = covariance_predict(res.P_filtered.back(), model.f_jacobian(x_prev, u_prev), opt.Q);
    }
    res.x_predicted.col(k) = x_pred;
    res.P_predicted.push_back(P_pred);

    const Vec yk = y.col(k);
    const std::vector<int> obs = observed_indices(yk);
    if (obs.empty()) {
      res.x_filtered.col(k) = x_pred;
      res.P_filtered.push_back(P_pred);
      continue;
    }
    // EKF: H = ∂h/∂x at the prediction x̂_{k|k-1}. One factorisation of S serves the covariance
    // update, the gain (left in ws.K) and the innovation likelihood.
    const Mat H = model.h_jacobian(x_pred);
    const Vec h_pred = model.h(x_pred);
    res.P_filtered.emplace_back();
    covariance_update_into(ws, P_pred, H, opt.R, obs, res.P_filtered.back(),
                           "kalman_filter: innovation covariance");
    observed_innovation(ws, yk, h_pred, obs);
    res.x_filtered.col(k) = x_pred + ws.K * ws.e;
    res.neg_log_likelihood += nll_from_factor(ws);
  }
  return res;
}

SmootherResult rts_smoother(const Model& model, const Mat& u, const Mat& y, const KalmanOptions& opt) {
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
    const Mat G = factor_spd(Pp, "rts_smoother: predicted covariance").solve(F * Pf).transpose();
    res.x_smoothed.col(k) =
        kf.x_filtered.col(k) + G * (res.x_smoothed.col(k + 1) - kf.x_predicted.col(k + 1));
    res.P_smoothed[ku] = symmetrised(Pf + G * (res.P_smoothed[ku + 1] - Pp) * G.transpose());
  }
  return res;
}

}  // namespace bomhe
