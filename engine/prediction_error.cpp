#include "bomhe/engine/prediction_error.hpp"

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "bomhe/models/validation.hpp"
#include "bomhe/solvers/identification/identified_model.hpp"

namespace bomhe {

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kLog2Pi = 1.8378770664093453;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

}  // namespace

double stability_limit(double margin, double start_rho) {
  if (!(start_rho < 1.0)) return start_rho;
  return start_rho < 1.0 - margin ? 1.0 - margin : 0.5 * (1.0 + start_rho);
}

ErrorObjective::ErrorObjective(const Record& record, const ModelParametrization& param,
                               LearnObjective objective, Mat K0)
    : y_(record.y), u_(record.u), param_(&param), objective_(objective), K0_(std::move(K0)) {
  record.validate();
  const LinearModel& base = param.base();
  const int nx = base.nx(), ny = base.ny();
  if (record.ny() != ny || record.nu() != base.nu())
    throw InvalidInput("error objective: the record's sizes do not match the model's");
  if (objective != LearnObjective::prediction_error && objective != LearnObjective::simulation)
    throw InvalidInput("error objective: the objective must be prediction-error or simulation");
  if (param.has_noise())
    throw InvalidInput(
        "learner: noise log-variances in θ need the likelihood objective (the prediction-error and "
        "simulation objectives take the error covariance from the residuals)");
  if (objective == LearnObjective::simulation && param.has_gain())
    throw InvalidInput("learner: predictor-gain entries (K) in θ need the prediction-error objective");
  if (K0_.size() == 0) K0_ = Mat::Zero(nx, ny);
  if (K0_.rows() != nx || K0_.cols() != ny)
    throw InvalidInput("error objective: the predictor gain K must be " + std::to_string(nx) + "x" +
                       std::to_string(ny));
  require_finite(K0_, "error objective: predictor gain K");
  if (u_.rows() != base.nu()) u_.resize(base.nu(), y_.cols());
  int entries = 0;
  for (Eigen::Index k = 0; k < y_.cols(); ++k) {
    const int m = static_cast<int>(y_.col(k).array().isFinite().count());
    observations_ += m > 0;
    entries += m;
  }
  if (observations_ == 0)
    throw InvalidInput("learner: the record has no observed output (every y is missing)");
  constant_ = 0.5 * observations_ * ny + 0.5 * entries * kLog2Pi;
}

int ErrorObjective::dimension() const { return param_->dimension() + param_->base().nx(); }

LinearModel ErrorObjective::model(const Vec& z) const { return param_->model(z.head(param_->dimension())); }

Mat ErrorObjective::gain(const Vec& z) const {
  if (objective_ == LearnObjective::simulation) return Mat::Zero(param_->base().nx(), param_->base().ny());
  return param_->gain(z.head(param_->dimension()), K0_);
}

const ErrorObjectiveOutput& ErrorObjective::evaluate(const Vec& z, bool jacobian) {
  const ModelParametrization& p = *param_;
  const int d = p.dimension(), D = dimension();
  if (z.size() != D)
    throw InvalidInput("error objective: z has " + std::to_string(z.size()) + " entries, expected " +
                       std::to_string(D));
  const LinearModel m = model(z);
  const Mat K = gain(z);
  const bool feedback = objective_ == LearnObjective::prediction_error;
  const Mat &A = m.A(), &B = m.B(), &C = m.C();
  const int nx = m.nx(), ny = m.ny(), nu = m.nu();
  const auto T = y_.cols();
  const std::vector<FreeEntry>& fe = p.free_entries();
  ErrorObjectiveOutput& out = out_;
  out.success = true;
  out.errors.setZero(ny, T);
  if (jacobian) out.jacobian.setZero(ny * T, D);
  out.gradient.resize(jacobian ? D : 0);
  Vec x = z.tail(nx), xn(nx), e(ny);
  Mat Dx, Dxn, De;
  if (jacobian) {
    Dx = Mat::Zero(nx, D);
    Dx.rightCols(nx).setIdentity();
  }
  for (Eigen::Index k = 0; k < T; ++k) {
    e.noalias() = -C * x;
    for (int i = 0; i < ny; ++i) e[i] = std::isfinite(y_(i, k)) ? e[i] + y_(i, k) : 0.0;
    out.errors.col(k) = e;
    if (jacobian) {
      De.noalias() = -C * Dx;
      for (int j = 0; j < d; ++j)
        if (fe[static_cast<std::size_t>(j)].matrix == 'C')
          De(fe[static_cast<std::size_t>(j)].row, j) -= x[fe[static_cast<std::size_t>(j)].col];
      for (int i = 0; i < ny; ++i)
        if (!std::isfinite(y_(i, k))) De.row(i).setZero();
      out.jacobian.middleRows(k * ny, ny) = De;
    }
    xn = m.c();
    xn.noalias() += A * x;
    if (nu > 0) xn.noalias() += B * u_.col(k);
    if (feedback) xn.noalias() += K * e;
    if (jacobian) {
      Dxn.noalias() = A * Dx;
      if (feedback) Dxn.noalias() += K * De;
      for (int j = 0; j < d; ++j) {
        const FreeEntry& f = fe[static_cast<std::size_t>(j)];
        switch (f.matrix) {
          case 'A':
            Dxn(f.row, j) += x[f.col];
            break;
          case 'B':
            Dxn(f.row, j) += u_(f.col, k);
            break;
          case 'c':
            Dxn(f.row, j) += 1.0;
            break;
          case 'K':
            Dxn(f.row, j) += e[f.col];
            break;
          default:
            break;
        }
      }
      Dx.swap(Dxn);
    }
    x.swap(xn);
  }
  auto fail = [&]() -> const ErrorObjectiveOutput& {
    out.success = false;
    out.value = kNaN;
    out.gradient.setConstant(kNaN);
    return out;
  };
  if (!out.errors.allFinite() || (jacobian && !out.jacobian.allFinite())) return fail();
  out.sigma.noalias() = out.errors * out.errors.transpose();
  out.sigma /= static_cast<double>(observations_);
  const Eigen::LLT<Mat> llt(out.sigma);
  if (llt.info() != Eigen::Success) return fail();
  const double logdet = 2.0 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
  if (!std::isfinite(logdet)) return fail();
  out.value = 0.5 * observations_ * logdet;
  if (jacobian) {
    const Mat W = llt.solve(out.errors);  // Σ̂⁻¹ ε_k, column k
    out.gradient.noalias() = out.jacobian.transpose() * Eigen::Map<const Vec>(W.data(), W.size());
  }
  return out;
}

namespace {

// The Gauss–Newton quantities at z with Σ̂ held: H = Σ_k J_kᵀ Σ̂⁻¹ J_k (g is the output's gradient).
Mat gauss_newton_hessian(const Mat& jacobian, const Mat& sigma, int ny) {
  const Eigen::LLT<Mat> llt(sigma);
  const Mat L = llt.matrixL();
  Mat Jw(jacobian.rows(), jacobian.cols());
  for (Eigen::Index k = 0; k * ny < jacobian.rows(); ++k)
    Jw.middleRows(k * ny, ny) = L.triangularView<Eigen::Lower>().solve(jacobian.middleRows(k * ny, ny));
  Mat H(Jw.cols(), Jw.cols());
  H.setZero();
  H.selfadjointView<Eigen::Lower>().rankUpdate(Jw.transpose());
  return H.selfadjointView<Eigen::Lower>();
}

// Copies of what a later evaluation overwrites.
struct Point {
  Vec z;
  double value = kNaN;
  Mat jacobian, sigma;
  Vec gradient;
};

Point point_of(const Vec& z, const ErrorObjectiveOutput& o) {
  return {z, o.value, o.jacobian, o.sigma, o.gradient};
}

}  // namespace

LearnResult learn_by_error(const Record& record, const ModelParametrization& param,
                           const LearnerOptions& options) {
  const auto t_start = Clock::now();
  const LinearModel& base = param.base();
  const int d = param.dimension(), nx = base.nx(), ny = base.ny();
  const Mat K0 = options.gain.size() ? options.gain : Mat::Zero(nx, ny);
  ErrorObjective objective(record, param, options.objective, K0);
  const int D = objective.dimension();
  const Vec lo = param.lower(), hi = param.upper();
  const bool prediction = options.objective == LearnObjective::prediction_error;
  const Vec theta0 = options.initial_theta.empty()
                         ? param.theta(base, nullptr, nullptr, &K0).cwiseMax(lo).cwiseMin(hi).eval()
                         : options.initial_theta.front();
  Vec z(D);
  z.head(d) = theta0;
  z.tail(nx) = options.mhe.x0.size() == nx ? options.mhe.x0 : Vec::Zero(nx);

  LearnResult result;
  result.objective = options.objective;
  result.bo_strategy = "none";
  auto record_evaluation = [&](const Vec& at, double value, bool feasible, double secs, bool refinement) {
    LearnEvaluation e;
    e.iteration = static_cast<int>(result.history.size());
    e.theta = at.head(d);
    e.value = feasible ? value : std::numeric_limits<double>::infinity();
    e.finite = std::isfinite(e.value);
    e.evaluation_seconds = secs;
    e.refinement = refinement;
    e.feasible = feasible;
    result.history.push_back(e);
  };

  // The stability limits admit the start (stability_limit).
  const Mat KC0 = objective.gain(z) * base.C();
  const LinearModel m0 = objective.model(z);
  const double limit_A = stability_limit(options.stability_margin, spectral_radius(m0.A()));
  const double limit_P = stability_limit(options.stability_margin, spectral_radius(m0.A() - KC0));
  auto feasible = [&](const Vec& at) {
    if (options.allow_unstable) return true;
    const LinearModel m = objective.model(at);
    if (!(spectral_radius(m.A()) < limit_A)) return false;
    return !prediction || spectral_radius(m.A() - objective.gain(at) * m.C()) < limit_P;
  };

  // The start: x0 by least squares for θ0 (the errors are affine in x0; with Σ̂ held this is the
  // Gauss–Newton step in x0 alone, which lowers V: log det is concave).
  auto t0 = Clock::now();
  const ErrorObjectiveOutput& first = objective.evaluate(z, true);
  if (!first.success)
    throw InvalidInput("learner: the " + std::string(learn_objective_name(options.objective)) +
                       " objective is not finite at the start (its errors diverge: an unstable " +
                       (prediction ? "predictor A − K C" : "A") + ")");
  record_evaluation(z, first.value, true, seconds_since(t0), false);
  Point cur = point_of(z, first);
  {
    const Eigen::LLT<Mat> llt(cur.sigma);
    const Mat L = llt.matrixL();
    const auto T = record.samples();
    Mat Jx(ny * T, nx);
    Vec r(ny * T);
    for (Eigen::Index k = 0; k < T; ++k) {
      Jx.middleRows(k * ny, ny) =
          L.triangularView<Eigen::Lower>().solve(cur.jacobian.block(k * ny, d, ny, nx));
      r.segment(k * ny, ny) = L.triangularView<Eigen::Lower>().solve(first.errors.col(k));
    }
    Eigen::ColPivHouseholderQR<Mat> qr(Jx);
    qr.setThreshold(1e-10);
    const Vec step = qr.solve(-r);
    if (step.allFinite()) {
      Vec trial = z;
      trial.tail(nx) += step;
      t0 = Clock::now();
      const ErrorObjectiveOutput& o = objective.evaluate(trial, true);
      record_evaluation(trial, o.value, true, seconds_since(t0), false);
      if (o.success && o.value < cur.value) cur = point_of(trial, o);
    }
  }
  result.bo_theta = cur.z.head(d);
  result.bo_value = cur.value;
  result.start_value = cur.value;
  result.bo_seconds = seconds_since(t_start);

  // Projected Levenberg–Marquardt on z inside θ's box (x0 unbounded).
  const auto t_refine = Clock::now();
  if (options.refine) {
    result.refine_method = "Levenberg–Marquardt (Gauss–Newton on the residuals, analytic Jacobian)";
    const int budget = options.refine_evaluations > 0 ? options.refine_evaluations : 1000;
    double lambda = 1e-3;
    int evaluations = 0, small_steps = 0;
    while (evaluations < budget && lambda < 1e12) {
      const Mat H = gauss_newton_hessian(cur.jacobian, cur.sigma, ny);
      std::vector<int> freeset;
      for (int j = 0; j < D; ++j) {
        const bool held = j < d && ((cur.z[j] <= lo[j] && cur.gradient[j] > 0.0) ||
                                    (cur.z[j] >= hi[j] && cur.gradient[j] < 0.0));
        if (!held) freeset.push_back(j);
      }
      if (freeset.empty()) break;
      const int f = static_cast<int>(freeset.size());
      Mat Hf(f, f);
      Vec gf(f);
      double hmax = 0.0;
      for (int a = 0; a < f; ++a) hmax = std::max(hmax, H(freeset[a], freeset[a]));
      for (int a = 0; a < f; ++a) {
        gf[a] = cur.gradient[freeset[a]];
        for (int b = 0; b < f; ++b) Hf(a, b) = H(freeset[a], freeset[b]);
      }
      if (!(hmax > 0.0)) break;
      Mat M = Hf;
      for (int a = 0; a < f; ++a) M(a, a) += lambda * std::max(Hf(a, a), 1e-12 * hmax);
      const Vec step = M.ldlt().solve(-gf);
      Vec trial = cur.z;
      for (int a = 0; a < f; ++a) trial[freeset[a]] += step[a];
      trial.head(d) = trial.head(d).cwiseMax(lo).cwiseMin(hi);
      const double moved = (trial - cur.z).cwiseAbs().maxCoeff();
      if (!step.allFinite() || moved <= 1e-14 * (1.0 + cur.z.cwiseAbs().maxCoeff())) break;
      ++evaluations;
      t0 = Clock::now();
      if (!feasible(trial)) {
        record_evaluation(trial, kNaN, false, seconds_since(t0), true);
        ++result.refine_infeasible;
        lambda *= 10.0;
        continue;
      }
      const ErrorObjectiveOutput& o = objective.evaluate(trial, true);
      record_evaluation(trial, o.value, true, seconds_since(t0), true);
      if (!o.success || !(o.value < cur.value)) {
        lambda *= 10.0;
        continue;
      }
      const double decrease = cur.value - o.value;
      cur = point_of(trial, o);
      lambda = std::max(lambda / 10.0, 1e-12);
      // Converged: V changes by less than 1e-10 per sample (Σ̂ by a relative 2e-10) on three accepted
      // steps in a row (one small step may only be a short one while λ is large).
      small_steps = decrease < 1e-10 * objective.observations() ? small_steps + 1 : 0;
      if (small_steps >= 3) break;
    }
  }
  result.refine_seconds = seconds_since(t_refine);

  // The result: θ, the model, its gain, x0 and the estimator's covariances.
  result.theta = cur.z.head(d);
  result.value = cur.value;
  result.x0 = cur.z.tail(nx);
  const LinearModel learned = objective.model(cur.z);
  result.model = std::make_shared<LinearModel>(learned);
  result.spectral_radius = spectral_radius(learned.A());
  result.similarity_freedom = param.has_similarity_freedom();
  result.R = definite_covariance(cur.sigma);
  if (prediction) {
    result.K = objective.gain(cur.z);
    // The estimator's weights of the innovation form without its cross-covariance K Σ̂ (the model file
    // keeps K for the predictor: docs/conventions.md, "Learning objectives").
    result.Q = definite_covariance(result.K * cur.sigma * result.K.transpose());
  } else {
    result.Q =
        options.mhe.Q.size() ? options.mhe.Q : Mat(1e-6 * result.R.trace() / ny * Mat::Identity(nx, nx));
  }
  const Vec g = cur.gradient;
  Vec stepped = cur.z - g;
  stepped.head(d) = stepped.head(d).cwiseMax(lo).cwiseMin(hi);
  result.projected_gradient = (cur.z - stepped).cwiseAbs().maxCoeff();
  for (int i = 0; i < d; ++i) {
    const double tol = 1e-9 * (hi[i] - lo[i]);
    if (result.theta[i] <= lo[i] + tol) result.on_bound.push_back(param.describe(i) + " (lower)");
    if (result.theta[i] >= hi[i] - tol) result.on_bound.push_back(param.describe(i) + " (upper)");
  }
  MheOptions mhe = options.mhe;
  mhe.Q = result.Q;
  mhe.R = result.R;
  mhe.x0 = result.x0;
  if (mhe.P0.rows() != nx) mhe.P0 = Mat::Identity(nx, nx);
  mhe.bounds = Bounds();
  mhe.arrival = ArrivalUpdate::filtering;
  result.estimates = MovingHorizonEstimator(result.model, mhe).run(record);
  result.bo_estimates =
      MovingHorizonEstimator(std::make_shared<LinearModel>(param.model(result.bo_theta)), mhe).run(record);
  // The Gaussian likelihood of the errors with Σ̂ as their covariance (docs/conventions.md): the free
  // parameters are θ and x0.
  result.objective_constant = objective.objective_constant();
  result.log_likelihood = -(result.value + result.objective_constant);
  result.parameters = D;
  result.observations = objective.observations();
  result.aic = -2.0 * result.log_likelihood + 2.0 * result.parameters;
  result.bic =
      -2.0 * result.log_likelihood + result.parameters * std::log(static_cast<double>(result.observations));
  return result;
}

}  // namespace bomhe
