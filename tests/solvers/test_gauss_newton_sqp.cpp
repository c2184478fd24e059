// Gauss–Newton SQP against Ipopt (the reference) on every window of a pass: the reactor (SPEC §6,
// c ≥ 0), a two-tank model with sqrt outflow, the damped pendulum window; the linear window equals
// the QP; NaN/inf from the model is rejected and reported; the real-time iteration mode.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>

#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/autodiff_model.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/rk4.hpp"
#include "bomhe/models/simulate.hpp"
#include "bomhe/solvers/window/gauss_newton_sqp.hpp"
#include "bomhe/solvers/window/ipopt_window_solver.hpp"
#include "support/ipopt_window_fixtures.hpp"

using namespace bomhe;
using bomhe::testing::rel_diff;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Two tanks in series, levels x = (h1, h2), inflow u into tank 1, outflow k·√h (Torricelli):
//   ḣ1 = (u − k1 √h1) / a,   ḣ2 = (k1 √h1 − k2 √h2) / a,   y = h2.
// √ is made safe at and below 0 as √(max(h, 0) + ε), ε = 1e-6 (finite derivative everywhere; the
// estimator also bounds h ≥ 0). RK4 with 4 sub-steps of the unit sample time.
struct TwoTankOde {
  int nx = 2, nu = 1, ny = 1;
  static constexpr double k1 = 0.5, k2 = 0.4, a = 1.0, eps = 1e-6;
  template <class S>
  static S safe_sqrt(const S& h) {
    using std::sqrt;
    return h > 0.0 ? S(sqrt(h + eps)) : S(sqrt(0.0 * h + eps));
  }
  template <class S>
  VecT<S> rhs(const VecT<S>& x, const Vec& u) const {
    const S q1 = k1 * safe_sqrt<S>(x[0]), q2 = k2 * safe_sqrt<S>(x[1]);
    VecT<S> d(2);
    d << (u[0] - q1) / a, (q1 - q2) / a;
    return d;
  }
  template <class S>
  VecT<S> h(const VecT<S>& x) const {
    VecT<S> y(1);
    y[0] = x[1];
    return y;
  }
};

struct Case {
  std::shared_ptr<const Model> model;
  Record record;
  MheOptions options;
};

// Tanks that start almost empty, fill while the inflow is on and drain towards 0 while it is off.
Case two_tank_case(std::uint64_t seed, int T = 200) {
  Case c;
  c.model = make_rk4_model(TwoTankOde{}, 1.0, 4);
  Mat u(1, T + 1);
  for (int k = 0; k <= T; ++k) u(0, k) = std::sin(0.05 * k) > 0.0 ? 0.3 : 0.02;
  const Mat Q = 1e-7 * Mat::Identity(2, 2);
  const Mat R = Mat::Constant(1, 1, 1e-4);
  c.record = simulate(*c.model, u, (Vec(2) << 0.01, 0.01).finished(), Q, R, seed);
  c.options.horizon = 10;
  c.options.Q = Q;
  c.options.R = R;
  c.options.P0 = 0.01 * Mat::Identity(2, 2);
  c.options.x0 = (Vec(2) << 0.1, 0.0).finished();
  c.options.bounds.x_lo = Vec::Zero(2);
  c.options.bounds.x_hi = Vec::Constant(2, kInf);
  // The reference: at Ipopt's default 1e-10 its scaled error stalls above the tolerance on some
  // windows (Search_Direction_Becomes_Too_Small); 1e-9 is still far below the 1e-6 compared.
  c.options.ipopt.tol = 1e-9;
  return c;
}

Case reactor_case(std::uint64_t seed) {
  const ReferenceSystem sys = reactor_system();
  return Case{sys.model, simulate(sys, seed), estimator_options(sys)};
}

MheResult run_with(const Case& c, const std::string& s) {
  MheOptions o = c.options;
  o.solver = s;
  MovingHorizonEstimator mhe(c.model, o);
  return mhe.run(c.record);
}

void expect_sqp_equals_ipopt(const Case& c, const char* what, int max_fallbacks = 0) {
  const MheResult q = run_with(c, "sqp");
  const MheResult i = run_with(c, "ipopt");
  const int n = c.record.samples();
  // Every window is served by SQP, or (at most `max_fallbacks`) by the Ipopt fallback, never failed.
  EXPECT_GE(q.summary.windows_by("sqp"), n - max_fallbacks) << what << "\n" << q.summary.full_report();
  EXPECT_EQ(q.summary.windows_by("sqp") + q.summary.windows_by("ipopt"), n) << what;
  EXPECT_EQ(q.summary.failed_windows, 0) << what;
  EXPECT_EQ(i.summary.windows_by("ipopt"), n) << what << "\n" << i.summary.full_report();
  for (int t = 0; t < n; ++t) {
    const double sx = std::max(1.0, i.x_hat.col(t).cwiseAbs().maxCoeff());
    EXPECT_LT((q.x_hat.col(t) - i.x_hat.col(t)).cwiseAbs().maxCoeff() / sx, 1e-6) << what << " t=" << t;
    EXPECT_NEAR(q.window_cost[t], i.window_cost[t], 1e-6 * std::max(1.0, std::abs(i.window_cost[t])))
        << what << " t=" << t;
  }
  // Every estimate satisfies the bounds exactly (SQP iterates never leave them).
  if (c.options.bounds.x_lo.size()) {
    for (Eigen::Index k = 0; k < q.x_hat.cols(); ++k)
      for (Eigen::Index r = 0; r < q.x_hat.rows(); ++r) EXPECT_GE(q.x_hat(r, k), c.options.bounds.x_lo[r]);
  }
}

TEST(SqpEqualsIpopt, ReactorEveryWindow) {
  const Case c = reactor_case(3);
  expect_sqp_equals_ipopt(c, "reactor");
  const MheResult q = run_with(c, "sqp");
  EXPECT_GE(q.x_hat.minCoeff(), 0.0);
}

TEST(SqpEqualsIpopt, TwoTankSqrtOutflowEveryWindowNoFailure) {
  for (std::uint64_t seed : {1u, 2u}) {
    const Case c = two_tank_case(seed);
    const std::string what = "two tanks seed " + std::to_string(seed);
    // Every window by SQP: on t = 11 (the first with the EKF arrival cost) Gauss–Newton alone
    // converges only linearly (see ExactHessianTurnsTheTwoTankWindowQuadratic); the exact-Hessian
    // steps after the eighth iteration finish it.
    expect_sqp_equals_ipopt(c, what.c_str(), 0);
    const MheResult a = run_with(c, "automatic");
    EXPECT_EQ(a.summary.fallback_windows, 0);
    EXPECT_EQ(a.summary.failed_windows, 0);
    for (const std::string& f : a.summary.failures) EXPECT_NE(f.find("SQP: "), std::string::npos) << f;
    EXPECT_GE(a.x_hat.minCoeff(), 0.0);
  }
}

// Gauss–Newton alone converges only linearly on the two-tank window t = 11 (large Q⁻¹-weighted
// residuals through the curved √h outflow): 100 iterations are not enough and Ipopt serves it. With
// the exact Hessian after the eighth step every window converges (in at most 21 iterations).
TEST(Sqp, ExactHessianTurnsTheTwoTankWindowQuadratic) {
  const Case c = two_tank_case(1);
  MheOptions gn = c.options, exact = c.options;
  gn.solver = exact.solver = "sqp";
  gn.sqp.exact_hessian_after = -1;
  const MheResult a = MovingHorizonEstimator(c.model, gn).run(c.record);
  const MheResult b = MovingHorizonEstimator(c.model, exact).run(c.record);
  EXPECT_GE(a.summary.fallback_windows, 1) << a.summary.full_report();
  EXPECT_EQ(b.summary.fallback_windows, 0) << b.summary.full_report();
  EXPECT_EQ(b.summary.windows_by("sqp"), c.record.samples());
  // From the first iteration on (exact_hessian_after = 0) the pendulum windows converge as well,
  // to Ipopt's solution, in no more iterations than Gauss–Newton.
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    auto wc = bomhe::testing::pendulum_case(seed, 20, 4, 15, seed % 2 ? 0.1 : 0.0);
    SqpOptions o;
    o.exact_hessian_after = 0;
    GaussNewtonSqp newton(o), gauss_newton;
    IpoptWindowSolver ipopt;
    WindowSolution x, y, z;
    newton.solve(wc->problem, nullptr, x);
    gauss_newton.solve(wc->problem, nullptr, y);
    ipopt.solve(wc->problem, nullptr, z);
    ASSERT_TRUE(x.success) << sqp_status_name(newton.last_status());
    EXPECT_GT(newton.last_exact_hessian_steps(), 0);
    EXPECT_LE(x.iterations, y.iterations) << "seed " << seed;
    EXPECT_LT(rel_diff(x.x, z.x), 1e-6);
    EXPECT_NEAR(x.cost, z.cost, 1e-6 * std::max(1.0, z.cost));
  }
}

TEST(Sqp, PendulumWindowEqualsIpopt) {
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    auto wc = bomhe::testing::pendulum_case(seed, 20, 4, 15, seed % 2 ? 0.1 : 0.0);
    GaussNewtonSqp sqp;
    IpoptWindowSolver ipopt;
    WindowSolution a, b;
    sqp.solve(wc->problem, nullptr, a);
    ipopt.solve(wc->problem, nullptr, b);
    ASSERT_TRUE(a.success) << sqp_status_name(sqp.last_status());
    ASSERT_TRUE(b.success);
    EXPECT_LT(rel_diff(a.x, b.x), 1e-6);
    EXPECT_NEAR(a.cost, b.cost, 1e-6 * std::max(1.0, b.cost));
    EXPECT_NEAR(a.cost, window_cost(wc->problem, a.x, a.w), 1e-10 * std::max(1.0, b.cost));
  }
}

TEST(Sqp, LinearWindowIsTheQpSolution) {
  auto wc = bomhe::testing::linear_case(5, 3, 1, 2, 14, 2, 11);
  const bomhe::testing::DenseSolution d = bomhe::testing::dense_linear_solution(wc->problem);
  GaussNewtonSqp sqp;
  WindowSolution out;
  sqp.solve(wc->problem, nullptr, out);
  ASSERT_TRUE(out.success);
  EXPECT_LE(out.iterations, 2);  // one step to the optimum, one to confirm it
  EXPECT_LT(rel_diff(out.x, d.x), 1e-9);
}

// x⁺ = x, y = x, but h is undefined (NaN) above 0.5; the data (y = 1) pull the estimate there.
class UndefinedAboveHalf final : public Model {
 public:
  int nx() const override { return 1; }
  int nu() const override { return 0; }
  int ny() const override { return 1; }
  Vec f(const Vec& x, const Vec&) const override { return x; }
  Vec h(const Vec& x) const override {
    return x[0] > 0.5 ? Vec::Constant(1, std::numeric_limits<double>::quiet_NaN()) : x;
  }
  Mat f_jacobian(const Vec&, const Vec&) const override { return Mat::Identity(1, 1); }
  Mat h_jacobian(const Vec&) const override { return Mat::Identity(1, 1); }
  Mat f_hessian(const Vec&, const Vec&, const Vec&) const override { return Mat::Zero(1, 1); }
  Mat h_hessian(const Vec&, const Vec&) const override { return Mat::Zero(1, 1); }
};

TEST(Sqp, NonFiniteModelValuesAreRejectedAndReported) {
  UndefinedAboveHalf model;
  const MeasurementData meas = MeasurementData::build(Mat::Ones(1, 6), Mat::Constant(1, 1, 0.01));
  const Mat u(0, 6), Q_inv = Mat::Constant(1, 1, 100.0);
  WindowProblem p;
  p.model = &model;
  p.meas = &meas;
  p.u = &u;
  p.s = 0;
  p.t = 5;
  p.x_prior = Vec::Zero(1);
  p.P_prior_inv = Mat::Identity(1, 1);
  p.Q_inv = &Q_inv;
  GaussNewtonSqp sqp;
  WindowSolution out;
  EXPECT_NO_THROW(sqp.solve(p, nullptr, out));
  EXPECT_GT(sqp.last_rejected_non_finite(), 0);  // the full steps towards y = 1 were rejected
  EXPECT_LE(out.x.maxCoeff(), 0.5);              // never accepted an undefined point
  // A start inside the undefined region: a named failure, no throw.
  WindowSolution start;
  start.x = Mat::Constant(1, 6, 0.9);
  EXPECT_NO_THROW(sqp.solve(p, &start, out));
  EXPECT_FALSE(out.success);
  EXPECT_EQ(sqp.last_status(), SqpStatus::non_finite_start);
}

TEST(Sqp, EngineNamesTheSqpFailureAndFallsBackToIpopt) {
  Case c = reactor_case(4);
  c.options.sqp.max_iterations = 1;  // too few for most reactor windows
  const MheResult r = run_with(c, "sqp");
  EXPECT_GT(r.summary.fallback_windows, 0);
  EXPECT_EQ(r.summary.windows,
            r.summary.windows_by("sqp") + r.summary.windows_by("ipopt") + r.summary.failed_windows);
  ASSERT_FALSE(r.summary.failures.empty());
  EXPECT_NE(r.summary.failures.front().find("SQP: maximum number of SQP iterations"), std::string::npos)
      << r.summary.failures.front();
  EXPECT_GE(r.x_hat.minCoeff(), 0.0);
}

TEST(Sqp, RealTimeIterationModeRunsAFixedNumberOfSteps) {
  const Case c = reactor_case(5);
  MheOptions o = c.options;
  o.solver = "sqp";
  const MheResult exact = MovingHorizonEstimator(c.model, o).run(c.record);
  o.sqp.real_time_iterations = 2;
  const MheResult rti = MovingHorizonEstimator(c.model, o).run(c.record);
  EXPECT_EQ(rti.summary.windows_by("sqp"), c.record.samples());
  for (const WindowStats& w : rti.windows) EXPECT_LE(w.iterations, 2);
  EXPECT_GE(rti.x_hat.minCoeff(), 0.0);
  const double mae_exact = mean_absolute_error(c.record.x, exact.x_hat);
  const double mae_rti = mean_absolute_error(c.record.x, rti.x_hat);
  std::printf("reactor seed 5: MAE exact SQP %.5f, real-time (2 steps) %.5f, max |difference| %.2e\n",
              mae_exact, mae_rti, (exact.x_hat - rti.x_hat).cwiseAbs().maxCoeff());
  EXPECT_LT(mae_rti, 2.0 * mae_exact + 0.01);
}

TEST(Sqp, BadOptionsAreRejected) {
  SqpOptions o;
  o.tol = 0.0;
  EXPECT_THROW(GaussNewtonSqp{o}, InvalidInput);
  o = SqpOptions();
  o.real_time_iterations = -1;
  EXPECT_THROW(GaussNewtonSqp{o}, InvalidInput);
  o = SqpOptions();
  o.exact_hessian_after = -2;
  EXPECT_THROW(GaussNewtonSqp{o}, InvalidInput);
}

}  // namespace
