#include "bomhe/engine/kalman_objective.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>

#include "bomhe/models/validation.hpp"
#include "engine/window_arrival.hpp"

namespace bomhe {

KalmanObjective::KalmanObjective(const Record& record, const MheOptions& options,
                                 const ModelParametrization& param)
    : y_(record.y), u_(record.u), options_(options), param_(&param) {
  record.validate();
  const LinearModel& base = param.base();
  const int nx = base.nx();
  if (record.ny() != base.ny() || record.nu() != base.nu())
    throw InvalidInput("KalmanObjective: the record's sizes do not match the model's");
  if (options.horizon < 1)
    throw InvalidInput("MHE horizon N must be >= 1, got " + std::to_string(options.horizon));
  require_spd(options.Q, "process noise covariance Q", nx);
  require_spd(options.R, "measurement noise covariance R", record.ny());
  require_spd(options.P0, "prior covariance P0", nx);
  require_size(options.x0, nx, "prior mean x0");
  if (u_.rows() != base.nu()) u_.resize(base.nu(), y_.cols());
}

const KalmanObjectiveOutput& KalmanObjective::evaluate(const Vec& theta, bool gradient) {
  const ModelParametrization& p = *param_;
  const LinearModel model = p.model(theta);
  const Mat Q = p.noise_Q(theta, options_.Q), R = p.noise_R(theta, options_.R);
  const int nx = model.nx(), nu = model.nu();
  const int n = static_cast<int>(y_.cols());
  const int N = options_.horizon;
  const int d = gradient ? p.dimension() : 0;
  const Mat& A = model.A();
  const Mat& B = model.B();
  const Mat& C = model.C();
  const std::vector<FreeEntry>& free = p.free_entries();
  KalmanObjectiveOutput& out = out_;
  out.J = 0.0;
  out.nll = 0.0;
  out.success = true;
  out.dJ = Vec::Zero(d);
  out.dnll = Vec::Zero(d);
  auto fail = [&]() -> const KalmanObjectiveOutput& {
    out.success = false;
    out.J = out.nll = std::numeric_limits<double>::quiet_NaN();
    out.dJ.setConstant(out.J);
    out.dnll.setConstant(out.J);
    return out;
  };

  Vec x = options_.x0;
  Mat P = options_.P0;
  std::vector<Vec> dx(static_cast<std::size_t>(d), Vec::Zero(nx));
  std::vector<Mat> dP(static_cast<std::size_t>(d), Mat::Zero(nx, nx));
  std::vector<int> obs;
  std::vector<int> pos(static_cast<std::size_t>(C.rows()));
  Mat Co, PC, S, Sinv, K, CP, G, dS, dPC, dK, dPf;
  Vec e, alpha, de, dxf;
  Eigen::LLT<Mat> llt;
  for (int k = 0; k < n; ++k) {
    obs.clear();
    for (int i = 0; i < y_.rows(); ++i) {
      pos[static_cast<std::size_t>(i)] = -1;
      if (!std::isnan(y_(i, k))) {
        pos[static_cast<std::size_t>(i)] = static_cast<int>(obs.size());
        obs.push_back(i);
      }
    }
    const int m = static_cast<int>(obs.size());
    Vec xf = x;
    Mat Pf = P;
    std::vector<Vec> dxf_all;
    std::vector<Mat> dPf_all;
    if (m > 0) {
      Co.resize(m, nx);
      e.resize(m);
      Mat Roo(m, m);
      for (int a = 0; a < m; ++a) {
        Co.row(a) = C.row(obs[static_cast<std::size_t>(a)]);
        e[a] = y_(obs[static_cast<std::size_t>(a)], k);
        for (int b = 0; b < m; ++b)
          Roo(a, b) = R(obs[static_cast<std::size_t>(a)], obs[static_cast<std::size_t>(b)]);
      }
      e.noalias() -= Co * x;
      PC.noalias() = P * Co.transpose();
      S = Roo;
      S.noalias() += Co * PC;
      llt.compute(S);
      if (llt.info() != Eigen::Success) return fail();
      const double logdet = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
      Sinv = llt.solve(Mat::Identity(m, m));
      alpha = Sinv * e;
      const double q = e.dot(alpha);
      const double w = static_cast<double>(windows_containing(k, N, n));
      out.J += w * q;
      out.nll += 0.5 * (q + logdet);
      K.noalias() = PC * Sinv;
      xf.noalias() += K * e;
      CP = PC.transpose();
      Pf.noalias() -= K * CP;
      for (int i = 0; i < d; ++i) {
        const FreeEntry& fe = free[static_cast<std::size_t>(i)];
        Vec& dxi = dx[static_cast<std::size_t>(i)];
        Mat& dPi = dP[static_cast<std::size_t>(i)];
        de.noalias() = -Co * dxi;
        dPC.noalias() = dPi * Co.transpose();
        dS.noalias() = Co * dPC;
        int pr = -1;
        if (fe.matrix == 'C') pr = pos[static_cast<std::size_t>(fe.row)];
        if (pr >= 0) {
          de[pr] -= x[fe.col];
          dS.row(pr) += PC.row(fe.col);
          dS.col(pr) += PC.row(fe.col).transpose();
          dPC.col(pr) += P.col(fe.col);
        }
        if (fe.matrix == 'R') {
          const int r = pos[static_cast<std::size_t>(fe.row)];
          if (r >= 0) dS(r, r) += R(fe.row, fe.row);
        }
        const double dq = 2.0 * alpha.dot(de) - alpha.dot(dS * alpha);
        const double dlogdet = Sinv.cwiseProduct(dS).sum();
        out.dJ[i] += w * dq;
        out.dnll[i] += 0.5 * (dq + dlogdet);
        dK.noalias() = dPC * Sinv;
        dK.noalias() -= K * dS * Sinv;
        dxi.noalias() += dK * e;
        dxi.noalias() += K * de;
        dPf = dPi;
        dPf.noalias() -= dK * CP;
        dPf.noalias() -= K * (Co * dPi);
        if (pr >= 0) dPf.noalias() -= K.col(pr) * P.row(fe.col);
        dPi = 0.5 * (dPf + dPf.transpose());
      }
    }
    // Prediction: x⁻ = A x̂ + B u + c, P⁻ = A P̂ Aᵀ + Q, and their derivatives.
    G.noalias() = A * Pf;
    for (int i = 0; i < d; ++i) {
      const FreeEntry& fe = free[static_cast<std::size_t>(i)];
      Vec& dxi = dx[static_cast<std::size_t>(i)];
      Mat& dPi = dP[static_cast<std::size_t>(i)];
      dxf = A * dxi;
      dPf.noalias() = A * dPi * A.transpose();
      switch (fe.matrix) {
        case 'A':
          dxf[fe.row] += xf[fe.col];
          dPf.row(fe.row) += G.col(fe.col).transpose();
          dPf.col(fe.row) += G.col(fe.col);
          break;
        case 'B':
          dxf[fe.row] += u_(fe.col, k);
          break;
        case 'c':
          dxf[fe.row] += 1.0;
          break;
        case 'Q':
          dPf(fe.row, fe.row) += Q(fe.row, fe.row);
          break;
        default:
          break;
      }
      dxi = dxf;
      dPi = dPf;
    }
    x = model.c();
    if (nu > 0) x.noalias() += B * u_.col(k);
    x.noalias() += A * xf;
    P = Q;
    P.noalias() += G * A.transpose();
    P = 0.5 * (P + P.transpose()).eval();
    if (!x.allFinite() || !P.allFinite()) return fail();
  }
  if (!std::isfinite(out.J) || !std::isfinite(out.nll)) return fail();
  return out;
}

}  // namespace bomhe
