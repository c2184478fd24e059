#include "bomhe/engine/kalman_objective.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "bomhe/models/validation.hpp"
#include "bomhe/solvers/filter/kalman.hpp"

namespace bomhe {

namespace {

// One sample's measurement update in the square-root form (solvers/filter/kalman.hpp: P = L Lᵀ stays
// positive semi-definite however small R is against P), with what the sensitivity recursion needs:
// S⁻¹, α = S⁻¹e, q = eᵀS⁻¹e, log det S, K = P⁻C_oᵀS⁻¹ and P⁻C_oᵀ (the last four only with
// `sensitivities`: the value alone needs q and log det S). Updates L to the filtered factor and xf
// to the filtered state. Returns false when S is singular or a value is not finite.
struct SampleUpdate {
  Mat Sinv, K, PC;
  Vec alpha;
  double q = 0.0, logdet = 0.0;
};

bool square_root_update(SquareRootKalmanStep& step, const Mat& y, int k, const Mat& C, const Mat& R,
                        const std::vector<int>& obs, const Mat& P, bool sensitivities, Vec& xf, Mat& L,
                        SampleUpdate& out) {
  const Vec yk = y.col(k);
  try {
    step.update(yk, C * xf, C, R, obs, xf, L);
  } catch (const NumericalFailure&) {
    return false;
  }
  out.q = step.z.squaredNorm();
  out.logdet = 2.0 * step.S_sqrt.diagonal().array().log().sum();
  if (!sensitivities) return std::isfinite(out.q) && std::isfinite(out.logdet) && xf.allFinite();
  const auto m = static_cast<Eigen::Index>(obs.size());
  Mat Co(m, C.cols());
  for (Eigen::Index a = 0; a < m; ++a) Co.row(a) = C.row(obs[static_cast<std::size_t>(a)]);
  const Mat St = step.S_sqrt.transpose();
  const Mat Linv = step.S_sqrt.triangularView<Eigen::Lower>().solve(Mat::Identity(m, m));
  out.Sinv = St.triangularView<Eigen::Upper>().solve(Linv);
  out.alpha = St.triangularView<Eigen::Upper>().solve(step.z);
  out.K = step.K;
  out.PC.noalias() = P * Co.transpose();
  return std::isfinite(out.q) && std::isfinite(out.logdet) && xf.allFinite();
}

}  // namespace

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
  Mat L, Q_sqrt;
  try {
    L = psd_square_root(P, "KalmanObjective: P0");
    Q_sqrt = psd_square_root(Q, "KalmanObjective: Q");
  } catch (const NumericalFailure&) {
    return fail();
  }
  SquareRootKalmanStep step;
  SampleUpdate su;
  std::vector<Vec> dx(static_cast<std::size_t>(d), Vec::Zero(nx));
  std::vector<Mat> dP(static_cast<std::size_t>(d), Mat::Zero(nx, nx));
  std::vector<int> obs;
  std::vector<int> pos(static_cast<std::size_t>(C.rows()));
  Mat Co, PC, Sinv, K, CP, G, dS, dPC, dK, dPf;
  Vec e, alpha, de, dxf;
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
    if (m > 0) {
      Co.resize(m, nx);
      e.resize(m);
      for (int a = 0; a < m; ++a) {
        Co.row(a) = C.row(obs[static_cast<std::size_t>(a)]);
        e[a] = y_(obs[static_cast<std::size_t>(a)], k);
      }
      e.noalias() -= Co * x;
      if (!square_root_update(step, y_, k, C, R, obs, P, d > 0, xf, L, su)) return fail();
      PC = su.PC;
      Sinv = su.Sinv;
      alpha = su.alpha;
      const double q = su.q;
      const double logdet = su.logdet;
      const double w = static_cast<double>(std::min(N + 1, n - k));
      out.J += w * q;
      out.nll += 0.5 * (q + logdet);
      K = su.K;
      CP = PC.transpose();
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
    const Mat Pf = d > 0 ? Mat(L * L.transpose()) : Mat();
    // Prediction: x⁻ = A x̂ + B u + c, P⁻ = A P̂ Aᵀ + Q (its square root from the QR form), and their
    // derivatives.
    if (d > 0) G.noalias() = A * Pf;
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
    try {
      step.predict(A, Q_sqrt, L);
    } catch (const NumericalFailure&) {
      return fail();
    }
    if (d > 0) {  // P itself only for the sensitivities
      P = L * L.transpose();
      P = 0.5 * (P + P.transpose()).eval();
    }
    if (!x.allFinite() || !L.allFinite()) return fail();
  }
  if (!std::isfinite(out.J) || !std::isfinite(out.nll)) return fail();
  return out;
}

}  // namespace bomhe
