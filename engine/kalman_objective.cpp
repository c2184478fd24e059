#include "bomhe/engine/kalman_objective.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include "bomhe/models/validation.hpp"
#include "bomhe/solvers/filter/kalman.hpp"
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

// One filter pass at θ with the sensitivities (dx̂, dP) of every free parameter: the measurement
// update of step k (with the innovation terms of J and NLL and their derivatives), then the
// prediction to k + 1. The recursion of kalman_objective.hpp, split into its two halves; the filter
// itself runs in the square-root form (P = L Lᵀ), P only formed for the sensitivities.
class SensitivityPass {
 public:
  SensitivityPass(const LinearModel& model, const Mat& Q, const Mat& R, const std::vector<FreeEntry>& free,
                  const MheOptions& options, int d, int samples, KalmanObjectiveOutput& out)
      : model_(model),
        Q_(Q),
        R_(R),
        free_(free),
        d_(d),
        n_(samples),
        N_(options.horizon),
        out_(out),
        x_(options.x0),
        P_(options.P0),
        L_(psd_square_root(options.P0, "KalmanObjective: P0")),
        Q_sqrt_(psd_square_root(Q, "KalmanObjective: Q")),
        dx_(static_cast<std::size_t>(d), Vec::Zero(model.nx())),
        dP_(static_cast<std::size_t>(d), Mat::Zero(model.nx(), model.nx())),
        pos_(static_cast<std::size_t>(model.C().rows())) {}

  // The filtered estimate and covariance at k from the prediction: the measurement update with the
  // outputs observed at k (none: the prediction). False when S_k is not positive definite.
  bool update(const Mat& y, int k) {
    xf_ = x_;
    select_observed(y, k);
    if (obs_.empty()) return true;
    if (!innovation(y, k)) return false;
    for (int i = 0; i < d_; ++i) update_sensitivity(i);
    return true;
  }

  // Prediction: x⁻ = A x̂ + B u + c, P⁻ = A P̂ Aᵀ + Q, and their derivatives. False when they are not
  // finite.
  bool predict(const Mat& u, int k) {
    const Mat& A = model_.A();
    if (d_ > 0) {
      G_.noalias() = A * (L_ * L_.transpose());
      for (int i = 0; i < d_; ++i) predict_sensitivity(u, k, i);
    }
    x_ = model_.c();
    if (model_.nu() > 0) x_.noalias() += model_.B() * u.col(k);
    x_.noalias() += A * xf_;
    try {
      step_.predict(A, Q_sqrt_, L_);
    } catch (const NumericalFailure&) {
      return false;
    }
    if (d_ > 0) {  // P itself only for the sensitivities
      P_ = L_ * L_.transpose();
      P_ = 0.5 * (P_ + P_.transpose()).eval();
    }
    return x_.allFinite() && L_.allFinite();
  }

 private:
  void select_observed(const Mat& y, int k) {
    obs_.clear();
    for (int i = 0; i < y.rows(); ++i) {
      pos_[static_cast<std::size_t>(i)] = -1;
      if (!std::isnan(y(i, k))) {
        pos_[static_cast<std::size_t>(i)] = static_cast<int>(obs_.size());
        obs_.push_back(i);
      }
    }
  }

  // e_k, S_k, the gain and the filtered (x̂, P̂); J and NLL accumulate e_kᵀS_k⁻¹e_k (J weighted by the
  // min(N + 1, T + 1 − k) windows holding sample k) and log det S_k.
  bool innovation(const Mat& y, int k) {
    const int m = static_cast<int>(obs_.size()), nx = model_.nx();
    const Mat& C = model_.C();
    Co_.resize(m, nx);
    e_.resize(m);
    for (int a = 0; a < m; ++a) {
      Co_.row(a) = C.row(obs_[static_cast<std::size_t>(a)]);
      e_[a] = y(obs_[static_cast<std::size_t>(a)], k);
    }
    e_.noalias() -= Co_ * x_;
    if (!square_root_update(step_, y, k, C, R_, obs_, P_, d_ > 0, xf_, L_, su_)) return false;
    w_ = static_cast<double>(windows_containing(k, N_, n_));
    out_.J += w_ * su_.q;
    out_.nll += 0.5 * (su_.q + su_.logdet);
    if (d_ == 0) return true;
    PC_ = su_.PC;
    Sinv_ = su_.Sinv;
    alpha_ = su_.alpha;
    K_ = su_.K;
    CP_ = PC_.transpose();
    return true;
  }

  // The update's derivatives for free parameter i (C and R entries enter the innovation directly).
  void update_sensitivity(int i) {
    const FreeEntry& fe = free_[static_cast<std::size_t>(i)];
    Vec& dxi = dx_[static_cast<std::size_t>(i)];
    Mat& dPi = dP_[static_cast<std::size_t>(i)];
    de_.noalias() = -Co_ * dxi;
    dPC_.noalias() = dPi * Co_.transpose();
    dS_.noalias() = Co_ * dPC_;
    int pr = -1;
    if (fe.matrix == 'C') pr = pos_[static_cast<std::size_t>(fe.row)];
    if (pr >= 0) {
      de_[pr] -= x_[fe.col];
      dS_.row(pr) += PC_.row(fe.col);
      dS_.col(pr) += PC_.row(fe.col).transpose();
      dPC_.col(pr) += P_.col(fe.col);
    }
    if (fe.matrix == 'R') {
      const int r = pos_[static_cast<std::size_t>(fe.row)];
      if (r >= 0) dS_(r, r) += R_(fe.row, fe.row);
    }
    const double dq = 2.0 * alpha_.dot(de_) - alpha_.dot(dS_ * alpha_);
    const double dlogdet = Sinv_.cwiseProduct(dS_).sum();
    out_.dJ[i] += w_ * dq;
    out_.dnll[i] += 0.5 * (dq + dlogdet);
    dK_.noalias() = dPC_ * Sinv_;
    dK_.noalias() -= K_ * dS_ * Sinv_;
    dxi.noalias() += dK_ * e_;
    dxi.noalias() += K_ * de_;
    dPf_ = dPi;
    dPf_.noalias() -= dK_ * CP_;
    dPf_.noalias() -= K_ * (Co_ * dPi);
    if (pr >= 0) dPf_.noalias() -= K_.col(pr) * P_.row(fe.col);
    dPi = 0.5 * (dPf_ + dPf_.transpose());
  }

  // The prediction's derivatives for free parameter i (A, B, c and Q entries enter it directly).
  void predict_sensitivity(const Mat& u, int k, int i) {
    const Mat& A = model_.A();
    const FreeEntry& fe = free_[static_cast<std::size_t>(i)];
    Vec& dxi = dx_[static_cast<std::size_t>(i)];
    Mat& dPi = dP_[static_cast<std::size_t>(i)];
    dxf_ = A * dxi;
    dPf_.noalias() = A * dPi * A.transpose();
    switch (fe.matrix) {
      case 'A':
        dxf_[fe.row] += xf_[fe.col];
        dPf_.row(fe.row) += G_.col(fe.col).transpose();
        dPf_.col(fe.row) += G_.col(fe.col);
        break;
      case 'B':
        dxf_[fe.row] += u(fe.col, k);
        break;
      case 'c':
        dxf_[fe.row] += 1.0;
        break;
      case 'Q':
        dPf_(fe.row, fe.row) += Q_(fe.row, fe.row);
        break;
      default:
        break;
    }
    dxi = dxf_;
    dPi = dPf_;
  }

  const LinearModel& model_;
  const Mat &Q_, &R_;
  const std::vector<FreeEntry>& free_;
  const int d_, n_, N_;
  KalmanObjectiveOutput& out_;
  Vec x_;           // the prediction x⁻_k, then x⁻_{k+1}
  Mat P_;           // its covariance (formed only for the sensitivities)
  Mat L_, Q_sqrt_;  // P = L Lᵀ (the prediction's, then the filtered one), Q = Q_sqrt Q_sqrtᵀ
  Vec xf_;          // the filtered x̂_k
  SquareRootKalmanStep step_;
  SampleUpdate su_;
  std::vector<Vec> dx_;
  std::vector<Mat> dP_;
  std::vector<int> obs_, pos_;  // the observed outputs at k; pos_[i]: output i's place among them (−1)
  double w_ = 0.0;              // windows holding sample k
  Mat Co_, PC_, Sinv_, K_, CP_, G_, dS_, dPC_, dK_, dPf_;
  Vec e_, alpha_, de_, dxf_;
};

}  // namespace

const KalmanObjectiveOutput& KalmanObjective::evaluate(const Vec& theta, bool gradient) {
  const ModelParametrization& p = *param_;
  const LinearModel model = p.model(theta);
  const Mat Q = p.noise_Q(theta, options_.Q), R = p.noise_R(theta, options_.R);
  const int n = static_cast<int>(y_.cols());
  const int d = gradient ? p.dimension() : 0;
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
  std::optional<SensitivityPass> pass;
  try {
    pass.emplace(model, Q, R, p.free_entries(), options_, d, n, out);
  } catch (const NumericalFailure&) {
    return fail();
  }
  for (int k = 0; k < n; ++k)
    if (!pass->update(y_, k) || !pass->predict(u_, k)) return fail();
  if (!std::isfinite(out.J) || !std::isfinite(out.nll)) return fail();
  return out;
}

}  // namespace bomhe
