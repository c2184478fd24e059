#include "bomhe/engine/model_validation.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "bomhe/engine/initial_state.hpp"
#include "bomhe/models/validation.hpp"
#include "bomhe/solvers/filter/kalman.hpp"

namespace bomhe {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double finite_mean(const Vec& v) {
  double sum = 0.0;
  int n = 0;
  for (Eigen::Index k = 0; k < v.size(); ++k)
    if (std::isfinite(v[k])) {
      sum += v[k];
      ++n;
    }
  return n ? sum / n : kNaN;
}

int count_finite(const Vec& v) {
  int n = 0;
  for (Eigen::Index k = 0; k < v.size(); ++k) n += std::isfinite(v[k]) ? 1 : 0;
  return n;
}

}  // namespace

double fit_percent(const Vec& y, const Vec& y_hat) {
  if (y.size() != y_hat.size()) throw InvalidInput("fit_percent: y and y_hat differ in length");
  const double m = finite_mean(y);
  double err = 0.0, dev = 0.0;
  for (Eigen::Index k = 0; k < y.size(); ++k) {
    if (!std::isfinite(y[k])) continue;
    err += (y[k] - y_hat[k]) * (y[k] - y_hat[k]);
    dev += (y[k] - m) * (y[k] - m);
  }
  if (!(dev > 0.0)) return kNaN;
  return 100.0 * (1.0 - std::sqrt(err) / std::sqrt(dev));
}

double rms_difference(const Vec& y, const Vec& y_hat) {
  if (y.size() != y_hat.size()) throw InvalidInput("rms_difference: y and y_hat differ in length");
  double sum = 0.0;
  int n = 0;
  for (Eigen::Index k = 0; k < y.size(); ++k)
    if (std::isfinite(y[k]) && std::isfinite(y_hat[k])) {
      sum += (y[k] - y_hat[k]) * (y[k] - y_hat[k]);
      ++n;
    }
  return n ? std::sqrt(sum / n) : kNaN;
}

Vec normalized_autocorrelation(const Vec& e, int max_lag) {
  const double m = finite_mean(e);
  double r0 = 0.0;
  for (Eigen::Index k = 0; k < e.size(); ++k)
    if (std::isfinite(e[k])) r0 += (e[k] - m) * (e[k] - m);
  Vec r(max_lag);
  for (int tau = 1; tau <= max_lag; ++tau) {
    double s = 0.0;
    for (Eigen::Index k = 0; k + tau < e.size(); ++k)
      if (std::isfinite(e[k]) && std::isfinite(e[k + tau])) s += (e[k] - m) * (e[k + tau] - m);
    r[tau - 1] = r0 > 0.0 ? s / r0 : kNaN;
  }
  return r;
}

Vec normalized_cross_correlation(const Vec& u, const Vec& e, int max_lag) {
  if (u.size() != e.size()) throw InvalidInput("normalized_cross_correlation: u and e differ in length");
  // Means and norms over the samples where e is finite (u is always finite).
  Vec uu = u;
  for (Eigen::Index k = 0; k < e.size(); ++k)
    if (!std::isfinite(e[k])) uu[k] = kNaN;
  const double mu = finite_mean(uu), me = finite_mean(e);
  double su = 0.0, se = 0.0;
  for (Eigen::Index k = 0; k < e.size(); ++k)
    if (std::isfinite(e[k])) {
      su += (uu[k] - mu) * (uu[k] - mu);
      se += (e[k] - me) * (e[k] - me);
    }
  const double norm = std::sqrt(su * se);
  Vec r(max_lag + 1);
  for (int tau = 0; tau <= max_lag; ++tau) {
    double s = 0.0;
    for (Eigen::Index k = 0; k + tau < e.size(); ++k)
      if (std::isfinite(uu[k]) && std::isfinite(e[k + tau])) s += (uu[k] - mu) * (e[k + tau] - me);
    r[tau] = norm > 0.0 ? s / norm : kNaN;
  }
  return r;
}

double fraction_inside(const Vec& r, double band) {
  if (r.size() == 0) return kNaN;
  int inside = 0;
  for (Eigen::Index k = 0; k < r.size(); ++k) inside += std::abs(r[k]) <= band ? 1 : 0;
  return static_cast<double>(inside) / static_cast<double>(r.size());
}

int model_parameter_count(const LinearModel& model, bool x0_estimated) {
  const int n = model.nx(), l = model.ny(), m = model.nu();
  const bool offset = model.c().cwiseAbs().maxCoeff() > 0.0;
  return n * (2 * l + m) + (offset ? n : 0) + (x0_estimated ? n : 0);
}

namespace {

// p, N, AIC and BIC of a validation whose log-likelihood and diffuse samples are set.
// parameters: the count when the options do not give it.
void information_criteria(int parameters, const Record& record, const ValidationOptions& opt,
                          ValidationResult& res) {
  res.parameters = opt.parameters >= 0 ? opt.parameters : parameters;
  int observed = 0;
  for (Eigen::Index k = 0; k < record.samples(); ++k) observed += record.y.col(k).array().isFinite().any();
  res.observations = observed - res.diffuse_samples;
  const double p = res.parameters;
  res.aic = -2.0 * res.log_likelihood + 2.0 * p;
  res.bic = res.observations > 0
                ? -2.0 * res.log_likelihood + p * std::log(static_cast<double>(res.observations))
                : kNaN;
}

// Fit %, RMS, whiteness and input–innovation correlation from res.y_simulated and res.innovations.
void finish_validation(const Record& record, const Mat& u, int max_lag, ValidationResult& res) {
  const int ny = record.ny(), nu = static_cast<int>(u.rows());
  const Eigen::Index n = record.samples();
  ValidationOptions opt;
  opt.max_lag = max_lag;
  res.fit_percent.resize(ny);
  res.simulation_rms.resize(ny);
  res.one_step_rms.resize(ny);
  res.whiteness_fraction_inside.resize(ny);
  res.autocorrelation.resize(ny, opt.max_lag);
  for (int i = 0; i < ny; ++i) {
    const Vec yi = record.y.row(i).transpose();
    res.fit_percent[i] = fit_percent(yi, res.y_simulated.row(i).transpose());
    res.simulation_rms[i] = rms_difference(yi, res.y_simulated.row(i).transpose());
    // The innovations, not y − ŷ: the diffuse part is left out of them.
    res.one_step_rms[i] = rms_difference(res.innovations.row(i).transpose(), Vec::Zero(n));
    res.innovation_samples =
        std::max(res.innovation_samples, count_finite(res.innovations.row(i).transpose()));
  }
  res.band =
      res.innovation_samples > 0 ? 2.58 / std::sqrt(static_cast<double>(res.innovation_samples)) : kNaN;
  for (int i = 0; i < ny; ++i) {
    res.autocorrelation.row(i) = normalized_autocorrelation(res.innovations.row(i).transpose(), opt.max_lag);
    res.whiteness_fraction_inside[i] = fraction_inside(res.autocorrelation.row(i).transpose(), res.band);
  }
  res.cross_correlation.resize(ny * nu, opt.max_lag + 1);
  res.cross_correlation_fraction_inside.resize(nu > 0 ? ny : 0);
  for (int i = 0; i < ny && nu > 0; ++i) {
    Vec all(nu * (opt.max_lag + 1));
    for (int j = 0; j < nu; ++j) {
      const Vec r =
          normalized_cross_correlation(u.row(j).transpose(), res.innovations.row(i).transpose(), opt.max_lag);
      res.cross_correlation.row(i * nu + j) = r.transpose();
      all.segment(j * (opt.max_lag + 1), opt.max_lag + 1) = r;
    }
    res.cross_correlation_fraction_inside[i] = fraction_inside(all, res.band);
  }
}

// The checks both forms share.
void check_validation_input(const Model& model, const Record& record, const ValidationOptions& opt) {
  record.validate();
  const int nx = model.nx(), ny = model.ny(), nu = model.nu();
  if (record.ny() != ny || record.nu() != nu)
    throw InvalidInput("validate_model: the record has " + std::to_string(record.nu()) + " inputs and " +
                       std::to_string(record.ny()) + " outputs, the model " + std::to_string(nu) + " and " +
                       std::to_string(ny));
  require_spd(opt.Q, "validate_model: process covariance Q", nx);
  require_spd(opt.R, "validate_model: measurement covariance R", ny);
  if (!opt.P0_diffuse) require_spd(opt.P0, "validate_model: prior covariance P0", nx);
  if (opt.x0.size()) {
    require_size(opt.x0, nx, "validate_model: initial state x0");
    require_finite(opt.x0, "validate_model: initial state x0");
  }
  if (opt.parameters < -1) throw InvalidInput("validate_model: parameters must be >= 0 (-1: counted)");
  const Eigen::Index n = record.samples();
  if (opt.max_lag < 1 || opt.max_lag >= n)
    throw InvalidInput("validate_model: max_lag must be in 1.." + std::to_string(n - 1) + ", got " +
                       std::to_string(opt.max_lag));
}

}  // namespace

ValidationResult validate_model(const LinearModel& model, const Record& record,
                                const ValidationOptions& opt) {
  check_validation_input(model, record, opt);
  const int nu = model.nu();
  const Eigen::Index n = record.samples();
  const Mat u = nu > 0 ? record.u : Mat(0, n);

  ValidationResult res;
  // Free run.
  res.x0_simulation = opt.x0.size() ? opt.x0 : free_run_initial_state(model, u, record.y, opt.R);
  res.y_simulated = free_run_outputs(model, u, res.x0_simulation, n);

  // Kalman predictor (square-root form; the exact diffuse initialisation with a diffuse P0).
  res.x0_predictor = opt.x0.size() ? opt.x0 : smoothed_initial_state(model, u, record.y, opt.Q, opt.R);
  KalmanOptions ko{opt.Q, opt.R, opt.P0, res.x0_predictor};
  if (opt.P0_diffuse) ko.prior = KalmanPrior::diffuse;
  const KalmanResult kf = kalman_filter(model, u, record.y, ko);
  res.y_one_step = model.C() * kf.x_predicted;
  res.innovations = record.y - res.y_one_step;  // NaN where y is missing
  for (Eigen::Index k = 0; k < n; ++k)
    if (kf.diffuse_updates[static_cast<std::size_t>(k)] > 0) res.innovations.col(k).setConstant(kNaN);
  res.log_likelihood = kf.log_likelihood;
  res.diffuse_samples = kf.diffuse_samples;
  information_criteria(model_parameter_count(model, opt.x0.size() == 0 && !opt.P0_diffuse), record, opt, res);

  finish_validation(record, u, opt.max_lag, res);
  return res;
}

ValidationResult validate_model(const Model& model, const Record& record, const ValidationOptions& opt) {
  if (const LinearModel* linear = model.as_linear()) return validate_model(*linear, record, opt);
  check_validation_input(model, record, opt);
  if (!opt.x0.size())
    throw InvalidInput(
        "validate_model: a nonlinear model needs x0 (its initial state is not estimated for the record)");
  const int ny = model.ny(), nu = model.nu();
  const Eigen::Index n = record.samples();
  const Mat u = nu > 0 ? record.u : Mat(0, n);

  ValidationResult res;
  // Free run of the model itself from x0.
  res.x0_simulation = opt.x0;
  res.y_simulated.resize(ny, n);
  Vec x = opt.x0, y;
  for (Eigen::Index k = 0; k < n; ++k) {
    model.h_into(x, y);
    res.y_simulated.col(k) = y;
    if (k + 1 < n) x = model.f(x, nu > 0 ? Vec(u.col(k)) : Vec());
  }

  // EKF predictor: e_k = y_k − h(x̂_{k|k−1}), S_k = H_k P⁻_k H_kᵀ + R with H_k = ∂h/∂x at x̂_{k|k−1}.
  res.x0_predictor = opt.x0;
  const KalmanResult kf = kalman_filter(model, u, record.y, KalmanOptions{opt.Q, opt.R, opt.P0, opt.x0});
  res.y_one_step.resize(ny, n);
  for (Eigen::Index k = 0; k < n; ++k) res.y_one_step.col(k) = model.h(kf.x_predicted.col(k));
  res.innovations = record.y - res.y_one_step;  // NaN where y is missing

  for (Eigen::Index k = 0; k < n; ++k) {
    const Vec yk = record.y.col(k);
    const std::vector<int> obs = observed_indices(yk);
    if (obs.empty()) continue;
    const auto& Pp = kf.P_predicted[static_cast<std::size_t>(k)];
    const Mat H = model.h_jacobian(kf.x_predicted.col(k));
    if (opt.P0_diffuse) {
      const double threshold = 1e-4 * opt.P0.diagonal().maxCoeff() * H.rowwise().squaredNorm().maxCoeff();
      const Mat S = H * Pp * H.transpose() + opt.R;
      if (Eigen::SelfAdjointEigenSolver<Mat>(S, Eigen::EigenvaluesOnly).eigenvalues().maxCoeff() >
          threshold) {
        ++res.diffuse_samples;
        res.innovations.col(k).setConstant(kNaN);
        continue;
      }
    }
    res.log_likelihood -= innovation_nll(yk, res.y_one_step.col(k), H, Pp, opt.R, obs) +
                          0.5 * static_cast<double>(obs.size()) * kLog2Pi;
  }
  information_criteria(0, record, opt, res);  // a nonlinear model's parameters: as the options give them
  finish_validation(record, u, opt.max_lag, res);
  return res;
}

std::string ValidationResult::report() const {
  std::ostringstream os;
  os << "output    fit %   sim RMS  1-step RMS  whiteness  u-e corr\n";
  for (Eigen::Index i = 0; i < fit_percent.size(); ++i) {
    os << std::left << std::setw(6) << ("y" + std::to_string(i + 1)) << std::right << std::fixed
       << std::setprecision(2) << std::setw(9);
    if (std::isfinite(fit_percent[i]))
      os << fit_percent[i];
    else
      os << "-";  // undefined: the output does not vary (explained below)
    os << std::defaultfloat << std::setprecision(4) << std::setw(10) << simulation_rms[i] << std::setw(12)
       << one_step_rms[i] << std::fixed << std::setprecision(2) << std::setw(11)
       << whiteness_fraction_inside[i];
    if (cross_correlation_fraction_inside.size())
      os << std::setw(10) << cross_correlation_fraction_inside[i];
    else
      os << std::setw(10) << "-";
    os << std::defaultfloat << "\n";
  }
  for (Eigen::Index i = 0; i < fit_percent.size(); ++i)
    if (!std::isfinite(fit_percent[i]))
      os << "y" << i + 1
         << ": fit % undefined (the measured output does not vary; fit compares with its mean)\n";
  os << std::setprecision(10) << "log-likelihood " << log_likelihood << " (full Gaussian, "
     << innovation_samples << " innovations";
  if (diffuse_samples) os << ", " << diffuse_samples << " diffuse samples: exact diffuse";
  os << "); 99 % band +-" << std::setprecision(3) << band << " over " << autocorrelation.cols() << " lags\n";
  os << std::setprecision(10) << "parameters " << parameters << ", AIC " << aic << ", BIC " << bic
     << " (N = " << observations << ")\n";
  return os.str();
}

}  // namespace bomhe
