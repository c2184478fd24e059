// Expected improvement: closed form against numerical integration, log EI against log(EI) and its
// asymptote where EI underflows, gradients against central finite differences.
#include <gtest/gtest.h>

#include <cmath>

#include "bomhe/models/random.hpp"
#include "bomhe/solvers/bo/acquisition.hpp"
#include "support/finite_difference.hpp"

namespace bomhe {
namespace {

using testing::fd_gradient;
using testing::scaled_error;

// E[max(best − ξ − f, 0)] for f ~ N(mean, sd²) by composite Simpson over ±12 sd.
double ei_by_quadrature(double mean, double sd, double best, double xi) {
  const int m = 20000;
  // The integrand has a kink at f = best − ξ: integrate up to it only.
  const double a = mean - 12.0 * sd, b = std::min(mean + 12.0 * sd, best - xi), h = (b - a) / m;
  double s = 0.0;
  for (int i = 0; i <= m; ++i) {
    const double f = a + i * h;
    const double g = std::max(best - xi - f, 0.0) * std::exp(-0.5 * (f - mean) * (f - mean) / (sd * sd)) /
                     (sd * std::sqrt(2.0 * M_PI));
    s += g * (i == 0 || i == m ? 1.0 : (i % 2 ? 4.0 : 2.0));
  }
  return s * h / 3.0;
}

GaussianProcess small_gp() {
  Rng rng(17);
  const int d = 2, n = 12;
  Mat X(d, n);
  Vec y(n);
  for (int j = 0; j < n; ++j) {
    X(0, j) = rng.uniform();
    X(1, j) = rng.uniform();
    y[j] = std::sin(6.0 * X(0, j)) + 2.0 * (X(1, j) - 0.4) * (X(1, j) - 0.4);
  }
  GaussianProcess gp(d);
  Vec p(d + 2);
  p << std::log(1.2), std::log(0.3), std::log(0.45), std::log(1e-5);
  gp.set_log_parameters(p);
  gp.set_data(X, y);
  return gp;
}

TEST(ExpectedImprovement, ClosedFormMatchesQuadrature) {
  const double cases[][4] = {
      {0.0, 1.0, 0.5, 0.01}, {1.0, 0.3, 0.2, 0.0}, {-0.5, 2.0, -0.4, 0.1}, {2.0, 0.5, 0.0, 0.01}};
  for (const auto& c : cases) {
    const double q = ei_by_quadrature(c[0], c[1], c[2], c[3]);
    EXPECT_NEAR(expected_improvement(c[0], c[1], c[2], c[3]), q, 1e-9 * std::max(1.0, q));
  }
  EXPECT_EQ(expected_improvement(0.0, 0.0, 1.0, 0.01), 0.0);  // σ = 0
  EXPECT_EQ(log_expected_improvement(0.0, 0.0, 1.0, 0.01), -INFINITY);
}

TEST(ExpectedImprovement, LogFactorMatchesLogWhereNoUnderflow) {
  for (double z = -25.0; z <= 6.0; z += 0.37) {
    const double h = z * normal_cdf(z) + normal_pdf(z);
    ASSERT_GT(h, 0.0);
    // The direct formula itself loses ~z²·ε relative accuracy to cancellation for z < 0.
    EXPECT_NEAR(log_ei_factor(z), std::log(h), 1e-12 + 1e-14 * z * z) << "z = " << z;
  }
  EXPECT_NEAR(log_expected_improvement(0.3, 0.7, 0.1, 0.01),
              std::log(expected_improvement(0.3, 0.7, 0.1, 0.01)), 1e-13);
}

TEST(ExpectedImprovement, LogFactorFiniteAndAsymptoticInUnderflowRegion) {
  for (double z : {-40.0, -60.0, -100.0, -1e3, -1e5, -1e7}) {
    EXPECT_EQ(z * normal_cdf(z) + normal_pdf(z), 0.0) << "EI must underflow at z = " << z;
    const double v = log_ei_factor(z);
    ASSERT_TRUE(std::isfinite(v));
    // h(z) = φ(z) (1/z² − 3/z⁴ + …): log h ≈ −z²/2 − ½ log 2π − 2 log|z| − 3/z²
    const double asym = -0.5 * z * z - 0.5 * std::log(2.0 * M_PI) - 2.0 * std::log(-z) - 3.0 / (z * z);
    EXPECT_NEAR(v, asym, 1e-9 * std::abs(asym) + 20.0 / std::pow(z, 4)) << "z = " << z;
  }
  // Continuity across the branch switches (z = −1 and z = −35).
  for (double zs : {-1.0, -35.0}) {
    double d1 = 0.0, d2 = 0.0;
    const double a = log_ei_factor(zs * (1 + 1e-12), &d1), b = log_ei_factor(zs * (1 - 1e-12), &d2);
    EXPECT_NEAR(a, b, 1e-10 * std::abs(a));
    EXPECT_NEAR(d1, d2, 1e-9 * std::abs(d1));
  }
}

TEST(ExpectedImprovement, LogFactorDerivativeMatchesFiniteDifferences) {
  for (double z : {3.0, 0.5, -0.5, -1.5, -7.0, -20.0, -34.0, -36.0, -80.0, -500.0}) {
    double d = 0.0;
    log_ei_factor(z, &d);
    const double h = 1e-6 * std::max(1.0, std::abs(z));
    const double fd = (log_ei_factor(z + h) - log_ei_factor(z - h)) / (2.0 * h);
    EXPECT_NEAR(d, fd, 1e-6 * std::max(1.0, std::abs(d))) << "z = " << z;
  }
}

TEST(ExpectedImprovement, GradientsMatchFiniteDifferences) {
  const GaussianProcess gp = small_gp();
  const ExpectedImprovement ei(gp, 0.01);
  Rng rng(2);
  for (int t = 0; t < 8; ++t) {
    Vec x(2);
    x << rng.uniform(), rng.uniform();
    Vec g, lg;
    const double v = ei.value(x, &g);
    const double lv = ei.log_value(x, &lg);
    EXPECT_NEAR(lv, std::log(v), 1e-10 * std::max(1.0, std::abs(lv)));
    const Vec fd = fd_gradient([&](const Vec& z) { return ei.value(z); }, x);
    const Vec lfd = fd_gradient([&](const Vec& z) { return ei.log_value(z); }, x);
    EXPECT_LT(scaled_error(g, fd), 1e-7);
    EXPECT_LT(scaled_error(lg, lfd), 1e-6 * std::max(1.0, lg.norm()));
  }
}

TEST(ExpectedImprovement, LogValueFiniteWithGradientWhereEiUnderflows) {
  const GaussianProcess gp = small_gp();
  const ExpectedImprovement ei(gp, gp.best_standardised_target() - 60.0, 0.01);  // an unreachable target
  Rng rng(8);
  for (int t = 0; t < 5; ++t) {
    Vec x(2);
    x << rng.uniform(), rng.uniform();
    EXPECT_EQ(ei.value(x), 0.0);
    Vec lg;
    const double lv = ei.log_value(x, &lg);
    ASSERT_TRUE(std::isfinite(lv));
    EXPECT_LT(lv, -700.0);
    const Vec lfd = fd_gradient([&](const Vec& z) { return ei.log_value(z); }, x, 1e-7);
    EXPECT_LT(scaled_error(lg, lfd), 1e-5 * std::max(1.0, lg.norm()))
        << lg.transpose() << " vs " << lfd.transpose();
  }
}

TEST(ExpectedImprovement, RejectsBadXi) {
  const GaussianProcess gp = small_gp();
  EXPECT_THROW(ExpectedImprovement(gp, -0.1), InvalidInput);
  EXPECT_THROW(ExpectedImprovement(gp, NAN), InvalidInput);
}

}  // namespace
}  // namespace bomhe
