#include "bomhe/solvers/bo/acquisition.hpp"

#include <cmath>
#include <limits>
#include <string>

namespace bomhe {

namespace {

const double kInvSqrt2Pi = 1.0 / std::sqrt(2.0 * M_PI);
const double kHalfLog2Pi = 0.5 * std::log(2.0 * M_PI);
const double kSqrtHalfPi = std::sqrt(0.5 * M_PI);
constexpr double kSeriesBelow = -35.0;  // below: asymptotic series; above: exp(z²/2)·erfc

// g(z) = 1 + z Φ(z)/φ(z) = h(z)/φ(z), for z ≤ −1, and r(z) = Φ(z)/φ(z).
void ratio_terms(double z, double& g, double& r) {
  if (z < kSeriesBelow) {
    // g(z) = Σ_{k≥1} (−1)^{k+1} (2k−1)!! / z^{2k}; 8 terms leave a relative error < 1e−15 for z < −35.
    const double q = 1.0 / (z * z);
    double term = q, sum = 0.0;
    for (int k = 1; k <= 8; ++k) {
      sum += term;
      term *= -static_cast<double>(2 * k + 1) * q;
    }
    g = sum;
    r = (g - 1.0) / z;
  } else {
    // Φ(z)/φ(z) = √(π/2) erfcx(−z/√2); erfc is accurate in its tail and exp(z²/2) ≤ e^613 here.
    r = kSqrtHalfPi * std::exp(0.5 * z * z) * std::erfc(-z / M_SQRT2);
    g = 1.0 + z * r;
  }
}

}  // namespace

double normal_pdf(double z) { return kInvSqrt2Pi * std::exp(-0.5 * z * z); }
double normal_cdf(double z) { return 0.5 * std::erfc(-z / M_SQRT2); }

double log_ei_factor(double z, double* derivative) {
  if (z > -1.0) {
    const double Phi = normal_cdf(z);
    const double h = z * Phi + normal_pdf(z);
    if (derivative != nullptr) *derivative = Phi / h;
    return std::log(h);
  }
  double g, r;
  ratio_terms(z, g, r);
  if (derivative != nullptr) *derivative = r / g;  // Φ/h = (Φ/φ)/(h/φ)
  return -0.5 * z * z - kHalfLog2Pi + std::log(g);
}

double expected_improvement(double mean, double sd, double best, double xi) {
  if (!(sd > 0.0)) return 0.0;
  const double u = best - mean - xi;
  const double z = u / sd;
  return u * normal_cdf(z) + sd * normal_pdf(z);
}

double log_expected_improvement(double mean, double sd, double best, double xi) {
  if (!(sd > 0.0)) return -std::numeric_limits<double>::infinity();
  return std::log(sd) + log_ei_factor((best - mean - xi) / sd);
}

ExpectedImprovement::ExpectedImprovement(const GaussianProcess& gp, double xi)
    : ExpectedImprovement(gp, gp.best_standardised_target(), xi) {}

ExpectedImprovement::ExpectedImprovement(const GaussianProcess& gp, double best, double xi)
    : gp_(gp), best_(best), xi_(xi) {
  if (!(xi >= 0.0) || !std::isfinite(xi))
    throw InvalidInput("ExpectedImprovement: xi must be finite and >= 0, got " + std::to_string(xi));
  if (!std::isfinite(best)) throw InvalidInput("ExpectedImprovement: best target must be finite");
}

double ExpectedImprovement::value(const Vec& x, Vec* gradient) const {
  const GpPrediction p = gp_.predict(x, gradient != nullptr);
  const double sd = std::sqrt(p.variance);
  if (!(sd > 0.0)) {
    if (gradient != nullptr) gradient->setZero(dim());
    return 0.0;
  }
  const double u = best_ - p.mean - xi_;
  const double z = u / sd;
  const double Phi = normal_cdf(z), phi = normal_pdf(z);
  if (gradient != nullptr) {
    // dEI = φ(z) dσ − Φ(z) dμ, dσ = dσ²/(2σ)
    *gradient = (0.5 * phi / sd) * p.variance_gradient - Phi * p.mean_gradient;
  }
  return u * Phi + sd * phi;
}

double ExpectedImprovement::log_value(const Vec& x, Vec* gradient) const {
  const GpPrediction p = gp_.predict(x, gradient != nullptr);
  const double sd = std::sqrt(p.variance);
  if (!(sd > 0.0)) {
    if (gradient != nullptr) gradient->setZero(dim());
    return -std::numeric_limits<double>::infinity();
  }
  const double z = (best_ - p.mean - xi_) / sd;
  double dlogh = 0.0;
  const double logh = log_ei_factor(z, gradient != nullptr ? &dlogh : nullptr);
  if (gradient != nullptr) {
    // dσ = dσ²/(2σ), dz = (−dμ − z dσ)/σ
    const Vec dsd = (0.5 / sd) * p.variance_gradient;
    *gradient = dsd / sd + dlogh * ((-p.mean_gradient - z * dsd) / sd);
  }
  return std::log(sd) + logh;
}

}  // namespace bomhe
