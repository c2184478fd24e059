#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <string>
#include <unsupported/Eigen/MatrixFunctions>

#include "bomhe/models/random.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "support/finite_difference.hpp"

namespace {

using bomhe::InvalidInput;
using bomhe::Mat;
using bomhe::ReferenceSystem;
using bomhe::Rng;
using bomhe::Vec;
using bomhe::testing::fd_hessian_from_gradient;
using bomhe::testing::fd_jacobian;
using bomhe::testing::scaled_error;

Vec random_vec(Rng& rng, int n, double lo, double hi) {
  Vec v(n);
  for (int i = 0; i < n; ++i) v[i] = rng.uniform(lo, hi);
  return v;
}

// A state in the region where the system lives (the reactor's concentrations are positive).
Vec random_state(Rng& rng, const ReferenceSystem& s) {
  if (s.name == "reactor") return random_vec(rng, 3, 0.01, 2.0);
  if (s.name == "heat") return random_vec(rng, 3, 0.0, 120.0);
  return random_vec(rng, s.model->nx(), -20.0, 20.0);
}

TEST(ReferenceSystems, NamesAndLookup) {
  const auto names = bomhe::reference_system_names();
  ASSERT_EQ(names, (std::vector<std::string>{"leak", "heat", "reactor"}));
  for (const auto& n : names) {
    const ReferenceSystem s = bomhe::reference_system(n);
    EXPECT_EQ(s.name, n);
    ASSERT_TRUE(s.model);
    const int nx = s.model->nx(), ny = s.model->ny(), nu = s.model->nu();
    EXPECT_EQ(s.x0.size(), nx);
    EXPECT_EQ(s.x0_prior.size(), nx);
    EXPECT_EQ(s.process_noise.rows(), nx);
    EXPECT_EQ(s.measurement_noise.rows(), ny);
    EXPECT_EQ(s.Q.rows(), nx);
    EXPECT_EQ(s.R.rows(), ny);
    EXPECT_EQ(s.P0, (n == "reactor" ? 0.25 : 10.0) * Mat::Identity(nx, nx));
    EXPECT_EQ(s.inputs.rows(), nu);
    EXPECT_EQ(s.inputs.cols(), s.steps + 1);
    EXPECT_EQ(s.horizon, 10);
    for (int i : s.mae_states) {
      EXPECT_GE(i, 0);
      EXPECT_LT(i, nx);
    }
  }
}

TEST(ReferenceSystems, UnknownNameThrowsListingValidNames) {
  try {
    bomhe::reference_system("nope");
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    const std::string msg = e.what();
    for (const char* part : {"nope", "leak", "heat", "reactor"})
      EXPECT_NE(msg.find(part), std::string::npos) << msg;
  }
}

TEST(ReferenceSystems, DerivativesMatchFiniteDifferences) {
  Rng rng(2024);
  for (const auto& name : bomhe::reference_system_names()) {
    const ReferenceSystem s = bomhe::reference_system(name);
    const auto& m = *s.model;
    for (int trial = 0; trial < 5; ++trial) {
      const Vec x = random_state(rng, s);
      const Vec u = random_vec(rng, m.nu(), 0.0, 2.0);
      const Vec lambda = random_vec(rng, m.nx(), -1.0, 1.0), mu = random_vec(rng, m.ny(), -1.0, 1.0);
      const auto fx = [&](const Vec& z) { return m.f(z, u); };
      const auto hx = [&](const Vec& z) { return m.h(z); };
      const auto gf = [&](const Vec& z) -> Vec { return m.f_jacobian(z, u).transpose() * lambda; };
      const auto gh = [&](const Vec& z) -> Vec { return m.h_jacobian(z).transpose() * mu; };
      EXPECT_LT(scaled_error(m.f_jacobian(x, u), fd_jacobian(fx, x)), 1e-7) << name;
      EXPECT_LT(scaled_error(m.h_jacobian(x), fd_jacobian(hx, x)), 1e-7) << name;
      EXPECT_LT(scaled_error(m.f_hessian(x, u, lambda), fd_hessian_from_gradient(gf, x)), 1e-7) << name;
      EXPECT_LT(scaled_error(m.h_hessian(x, mu), fd_hessian_from_gradient(gh, x)), 1e-7) << name;
    }
  }
  // The reactor's map is genuinely nonlinear: its contracted Hessian is not zero.
  const ReferenceSystem r = bomhe::reactor_system();
  EXPECT_GT(r.model->f_hessian(r.x0, Vec(), Vec::Ones(3)).norm(), 1e-3);
}

TEST(LeakSystem, MatchesSpec) {
  const ReferenceSystem s = bomhe::leak_system();
  ASSERT_TRUE(s.linear);
  EXPECT_EQ(s.model.get(), s.linear.get());
  Mat A(5, 5);
  A << 0.89168, 0, 0, 0, 1.0, 0.10832, 0.90518, 0, 0.04306, 0, 0, 0.09482, 0.89524, 0, 0, 0, 0, 0.10476,
      0.89235, 0, 0, 0, 0, 0, 0;
  EXPECT_EQ(s.linear->A(), A);  // exact, entry by entry
  EXPECT_EQ((s.linear->A().array() != 0.0).count(), 9);
  EXPECT_EQ(s.linear->C(), Mat::Identity(5, 5));
  EXPECT_EQ(s.linear->nu(), 0);
  EXPECT_EQ(s.linear->c(), Vec::Zero(5));
  EXPECT_EQ(s.process_noise, Vec((Vec(5) << 0, 0, 5, 0, 15).finished()).asDiagonal().toDenseMatrix());
  EXPECT_EQ(s.measurement_noise, Vec((Vec(5) << 8, 8, 8, 8, 4).finished()).asDiagonal().toDenseMatrix());
  EXPECT_EQ(s.Q, Vec((Vec(5) << 5, 5, 5, 5, 15).finished()).asDiagonal().toDenseMatrix());
  EXPECT_EQ(s.R, s.measurement_noise);
  EXPECT_EQ(s.x0, Vec::Zero(5));
  EXPECT_EQ(s.x0_prior, Vec::Zero(5));
  EXPECT_EQ(s.steps, 90);
  EXPECT_EQ(s.dt, 1.0);
  EXPECT_EQ(s.mae_states, (std::vector<int>{2, 4}));
  EXPECT_EQ(s.theta_lo, 0.0);
  EXPECT_EQ(s.theta_hi, 5.0);
  EXPECT_EQ(s.x_lo.size(), 0);
}

TEST(HeatSystem, AffineModelReproducesTheRk4Map) {
  const ReferenceSystem s = bomhe::heat_system();
  ASSERT_TRUE(s.linear);
  EXPECT_EQ(s.model->as_linear(), nullptr);  // the nonlinear-path model stays the RK4 integrator
  EXPECT_EQ(s.linear->C(), (Mat(2, 3) << 1, 0, 0, 0, 0, 1).finished());
  Rng rng(9);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec x = random_vec(rng, 3, -100.0, 200.0), u = random_vec(rng, 1, -3.0, 3.0);
    const Vec fx = s.model->f(x, u);
    EXPECT_LT((s.linear->f(x, u) - fx).cwiseAbs().maxCoeff(),
              1e-13 * std::max(1.0, fx.cwiseAbs().maxCoeff()));
    EXPECT_LT((s.model->f_jacobian(x, u) - s.linear->A()).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_EQ(s.model->h(x), s.linear->h(x));
  }
}

TEST(HeatSystem, Rk4MapIsCloseToTheExactFlow) {
  // Exact sampled flow of dx/dt = A x + b u + e with u held: exp of the augmented generator.
  const double k1 = 0.3, k2 = 0.1, k3 = 0.2, ku = 2.0, Tenv = 25.0;
  const ReferenceSystem s = bomhe::heat_system();
  const Vec x = (Vec(3) << 50, 0, 100).finished();
  for (double u : {0.0, 1.7}) {
    Mat M = Mat::Zero(4, 4);
    M.topLeftCorner(3, 3) << -k1, 0, k2, 0, 0, 0, -k3, 0, 0;
    M.topRightCorner(3, 1) << k1 * Tenv + ku * u, 1.0, k3 * Tenv;
    const Mat E = (M * s.dt).exp();
    const Vec exact = E.topLeftCorner(3, 3) * x + E.topRightCorner(3, 1);
    const double err = (s.model->f(x, Vec::Constant(1, u)) - exact).cwiseAbs().maxCoeff();
    EXPECT_LT(err, 1e-8);  // measured 3.6e-10 and 6.1e-10
  }
}

TEST(HeatSystem, MatchesSpec) {
  const ReferenceSystem s = bomhe::heat_system();
  EXPECT_EQ(s.dt, 0.5);
  EXPECT_EQ(s.steps, 100);
  EXPECT_EQ(s.x0, (Vec(3) << 50, 0, 100).finished());
  EXPECT_EQ(s.x0_prior, s.x0);
  EXPECT_EQ(s.process_noise, (Mat(3, 3) << 0.5, 0, 0, 0, 0, 0, 0, 0, 0).finished());
  EXPECT_EQ(s.measurement_noise, 5.0 * Mat::Identity(2, 2));
  EXPECT_EQ(s.Q, Mat::Identity(3, 3));
  EXPECT_EQ(s.R, 5.0 * Mat::Identity(2, 2));
  for (int k = 0; k <= s.steps; ++k) ASSERT_EQ(s.inputs(0, k), 1.0 + std::sin(0.1 * k));
  EXPECT_EQ(s.mae_states, (std::vector<int>{0, 2}));
  EXPECT_EQ(s.theta_lo, -2.0);
  EXPECT_EQ(s.theta_hi, 2.0);
  // dx2/dt = 1: the second state is the clock.
  EXPECT_NEAR(s.model->f(s.x0, s.inputs.col(0))[1], 0.5, 1e-15);
}

// The reactor ODE written independently of the library, integrated with plain doubles.
std::array<double, 3> reactor_rhs(const std::array<double, 3>& c) {
  const double r1 = 0.5 * c[0] - 0.05 * c[1] * c[2];
  const double r2 = 0.2 * c[1] * c[1] - 0.01 * c[2];
  return {-r1, r1 - 2 * r2, r1 + r2};
}

std::array<double, 3> reactor_flow(std::array<double, 3> c, double dt, int substeps) {
  const double h = dt / substeps;
  auto axpy = [](const std::array<double, 3>& a, double s, const std::array<double, 3>& b) {
    return std::array<double, 3>{a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]};
  };
  for (int m = 0; m < substeps; ++m) {
    const auto a = reactor_rhs(c), b = reactor_rhs(axpy(c, h / 2, a)), d = reactor_rhs(axpy(c, h / 2, b)),
               e = reactor_rhs(axpy(c, h, d));
    for (int i = 0; i < 3; ++i) c[i] += h / 6 * (a[i] + 2 * b[i] + 2 * d[i] + e[i]);
  }
  return c;
}

TEST(ReactorSystem, MatchesSpec) {
  const ReferenceSystem s = bomhe::reactor_system();
  EXPECT_EQ(s.model->nx(), 3);
  EXPECT_EQ(s.model->nu(), 0);
  EXPECT_EQ(s.model->ny(), 1);
  EXPECT_EQ(s.linear, nullptr);
  EXPECT_EQ(s.dt, 0.25);
  EXPECT_EQ(s.steps, 120);
  EXPECT_EQ(s.x0, (Vec(3) << 0.5, 0.05, 0.0).finished());
  EXPECT_EQ(s.x0_prior, (Vec(3) << 1.0, 0.0, 4.0).finished());
  EXPECT_EQ(s.Q, 1e-6 * Mat::Identity(3, 3));
  EXPECT_EQ(s.R, Mat::Constant(1, 1, 0.0625));
  EXPECT_EQ(s.process_noise, s.Q);
  EXPECT_EQ(s.measurement_noise, s.R);
  EXPECT_EQ(s.x_lo, Vec::Zero(3));
  ASSERT_EQ(s.x_hi.size(), 3);
  EXPECT_TRUE(std::isinf(s.x_hi[0]) && std::isinf(s.x_hi[1]) && std::isinf(s.x_hi[2]));
  EXPECT_EQ(s.mae_states, (std::vector<int>{0, 1, 2}));
  EXPECT_TRUE(std::isnan(s.theta_lo) && std::isnan(s.theta_hi));
  const Vec c = (Vec(3) << 0.3, 0.7, 1.1).finished();
  EXPECT_NEAR(s.model->h(c)[0], 32.84 * 2.1, 1e-12);
  EXPECT_EQ(s.model->h_jacobian(c), Mat::Constant(1, 3, 32.84));
}

TEST(ReactorSystem, NoiseFreeTrajectoryMatchesFineIntegrationAndStaysNonNegative) {
  const ReferenceSystem s = bomhe::reactor_system();
  Vec x = s.x0;
  std::array<double, 3> ref{s.x0[0], s.x0[1], s.x0[2]};
  double worst = 0.0;
  for (int k = 0; k < s.steps; ++k) {
    x = s.model->f(x, Vec());
    ref = reactor_flow(ref, s.dt, 1000);
    ASSERT_GE(x.minCoeff(), 0.0) << "k = " << k + 1;
    for (int i = 0; i < 3; ++i) worst = std::max(worst, std::abs(x[i] - ref[i]));
  }
  EXPECT_LT(worst, 1e-6);  // measured 8.2e-8
  // Same map, written independently: agreement to rounding.
  std::array<double, 3> two{s.x0[0], s.x0[1], s.x0[2]};
  Vec y = s.x0;
  for (int k = 0; k < s.steps; ++k) {
    two = reactor_flow(two, s.dt, 2);
    y = s.model->f(y, Vec());
  }
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(y[i], two[i], 1e-14);
}

// With Q = 0.001² I the state stays positive after k = 0 (smallest value over 30 seeds: 0.0048, c_A near
// its equilibrium of about 0.012), so the simulation needs no clipping.
TEST(ReactorSystem, NoisySimulationsStayNonNegative) {
  const ReferenceSystem s = bomhe::reactor_system();
  for (std::uint64_t seed = 1; seed <= 30; ++seed) {
    const bomhe::Record rec = bomhe::simulate(s, seed);
    EXPECT_GE(rec.x.minCoeff(), 0.0) << "seed " << seed;
  }
}

}  // namespace
