// The structured QP interior point against independent references: a dense active-set KKT solve
// (small windows with active bounds on x and w), Ipopt on every window of a pass (leak with
// −5 ≤ x ≤ 5, heat, seeded random constrained systems) and the Kalman filter (no bounds).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "bomhe/engine/initial_state.hpp"
#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "bomhe/solvers/filter/kalman.hpp"
#include "bomhe/solvers/window/qp_interior_point.hpp"
#include "support/ipopt_window_fixtures.hpp"
#include "support/random_systems.hpp"

using namespace bomhe;
using bomhe::testing::DenseSolution;
using bomhe::testing::rel_diff;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// The window's inequalities as rows of G X ≥ h over X = (x_s..x_t) (w eliminated).
struct Inequalities {
  Mat G;
  Vec h;
};

Inequalities inequalities(const WindowProblem& p) {
  const LinearModel& lm = *p.model->as_linear();
  const int nx = lm.nx(), L = p.length(), N = nx * L;
  std::vector<Vec> rows;
  std::vector<double> rhs;
  auto add = [&](const Vec& g, double h) {
    rows.push_back(g);
    rhs.push_back(h);
  };
  const Bounds& b = p.bounds;
  for (int j = 0; j < L; ++j)
    for (int i = 0; i < nx; ++i) {
      Vec g = Vec::Zero(N);
      g[j * nx + i] = 1.0;
      if (b.x_lo.size() && std::isfinite(b.x_lo[i])) add(g, b.x_lo[i]);
      if (b.x_hi.size() && std::isfinite(b.x_hi[i])) add(-g, -b.x_hi[i]);
    }
  for (int j = 0; j + 1 < L; ++j) {
    const Vec d = lm.drive(p.u->col(p.s + j));
    for (int i = 0; i < nx; ++i) {  // w_i = x_{j+1,i} − A_i x_j − d_i
      Vec g = Vec::Zero(N);
      g[(j + 1) * nx + i] = 1.0;
      g.segment(j * nx, nx) = -lm.A().row(i).transpose();
      if (b.w_lo.size() && std::isfinite(b.w_lo[i])) add(g, b.w_lo[i] + d[i]);
      if (b.w_hi.size() && std::isfinite(b.w_hi[i])) add(-g, -b.w_hi[i] - d[i]);
    }
  }
  Inequalities q{Mat(rows.size(), N), Vec(rows.size())};
  for (std::size_t r = 0; r < rows.size(); ++r) {
    q.G.row(static_cast<Eigen::Index>(r)) = rows[r].transpose();
    q.h[static_cast<Eigen::Index>(r)] = rhs[r];
  }
  return q;
}

// Bounds that cut into the unconstrained solution: x_hi[i] below the largest x_i, w_lo[i] above
// the smallest w_i, so that some constraints are active.
Bounds cutting_bounds(const DenseSolution& d, bool on_x, bool on_w) {
  const Eigen::Index nx = d.x.rows();
  Bounds b;
  if (on_x) {
    b.x_lo = Vec::Constant(nx, -kInf);
    b.x_hi = Vec::Constant(nx, kInf);
    for (Eigen::Index i = 0; i < nx; i += 2) {
      const double lo = d.x.row(i).minCoeff(), hi = d.x.row(i).maxCoeff();
      b.x_hi[i] = hi - 0.3 * (hi - lo);
    }
    b.x_lo[nx - 1] =
        d.x.row(nx - 1).minCoeff() + 0.2 * (d.x.row(nx - 1).maxCoeff() - d.x.row(nx - 1).minCoeff());
  }
  if (on_w) {
    b.w_lo = Vec::Constant(nx, -kInf);
    b.w_hi = Vec::Constant(nx, kInf);
    const double lo = d.w.row(0).minCoeff(), hi = d.w.row(0).maxCoeff();
    b.w_lo[0] = lo + 0.3 * (hi - lo);
    b.w_hi[nx - 1] =
        d.w.row(nx - 1).maxCoeff() - 0.3 * (d.w.row(nx - 1).maxCoeff() - d.w.row(nx - 1).minCoeff());
  }
  return b;
}

// Dense KKT check: the active set read off the IPM solution, the equality-constrained QP solved
// densely with it; the result must be the IPM's, with non-negative multipliers and every other
// constraint satisfied (which certifies it as the optimum of the convex QP).
void expect_dense_kkt(std::uint64_t seed, bool on_x, bool on_w) {
  auto wc = bomhe::testing::linear_case(seed, 3, 1, 2, 14, 2, 11, seed % 2 ? 0.2 : 0.0);
  WindowProblem& p = wc->problem;
  const DenseSolution free = bomhe::testing::dense_linear_solution(p);
  p.bounds = cutting_bounds(free, on_x, on_w);
  QpInteriorPointSolver qp;
  WindowSolution out;
  qp.solve(p, nullptr, out);
  ASSERT_TRUE(out.success) << qp_status_name(qp.last_status());
  EXPECT_GT(out.iterations, 1);
  const Inequalities in = inequalities(p);
  const Vec X = Eigen::Map<const Vec>(out.x.data(), out.x.size());
  const Vec c = in.G * X - in.h;
  const double scale = std::max(1.0, X.cwiseAbs().maxCoeff());
  EXPECT_GT(c.minCoeff(), -1e-9 * scale);
  std::vector<Eigen::Index> act;
  for (Eigen::Index r = 0; r < c.size(); ++r)
    if (c[r] < 1e-7 * scale) act.push_back(r);
  ASSERT_FALSE(act.empty());
  const Eigen::Index n = X.size(), m = static_cast<Eigen::Index>(act.size());
  // cost = XᵀMX − 2bᵀX + const; stationarity 2MX − 2b − G_aᵀν = 0, G_a X = h_a.
  Mat K = Mat::Zero(n + m, n + m);
  Vec rhs = Vec::Zero(n + m);
  K.topLeftCorner(n, n) = 2.0 * free.M;
  rhs.head(n) = 2.0 * free.b;
  for (Eigen::Index k = 0; k < m; ++k) {
    K.block(0, n + k, n, 1) = -in.G.row(act[static_cast<std::size_t>(k)]).transpose();
    K.block(n + k, 0, 1, n) = in.G.row(act[static_cast<std::size_t>(k)]);
    rhs[n + k] = in.h[act[static_cast<std::size_t>(k)]];
  }
  const Vec sol = K.fullPivLu().solve(rhs);
  const Vec Xd = sol.head(n), nu = sol.tail(m);
  EXPECT_LT((Xd - X).cwiseAbs().maxCoeff() / scale, 1e-8) << "seed " << seed;
  EXPECT_GT(nu.minCoeff(), -1e-6 * std::max(1.0, nu.cwiseAbs().maxCoeff())) << "seed " << seed;
  EXPECT_GT((in.G * Xd - in.h).minCoeff(), -1e-9 * scale);
  // The reported cost and w are the window's.
  const Mat xd = Eigen::Map<const Mat>(Xd.data(), out.x.rows(), out.x.cols());
  const double cost_d = window_cost(p, xd, out.w);
  EXPECT_NEAR(out.cost, cost_d, 1e-8 * std::max(1.0, cost_d));
  EXPECT_NEAR(out.cost, window_cost(p, out.x, out.w), 1e-10 * std::max(1.0, cost_d));
  // The stationarity of the IPM's own multipliers (z = multipliers of the unhalved cost).
  Vec grad = 2.0 * (free.M * X - free.b);
  const int nx = static_cast<int>(out.x.rows()), L = static_cast<int>(out.x.cols());
  for (int j = 0; j < L; ++j) {
    const Vec z = out.z_lo.segment(2 * nx * j, nx) - out.z_hi.segment(2 * nx * j, nx);
    grad.segment(j * nx, nx) -= z;
    if (j + 1 < L) {
      const Vec zw = out.z_lo.segment(2 * nx * j + nx, nx) - out.z_hi.segment(2 * nx * j + nx, nx);
      grad.segment((j + 1) * nx, nx) -= zw;
      grad.segment(j * nx, nx) += p.model->as_linear()->A().transpose() * zw;
    }
  }
  EXPECT_LT(grad.cwiseAbs().maxCoeff(), 1e-6 * std::max(1.0, (2.0 * free.b).cwiseAbs().maxCoeff()));
}

TEST(QpIpmDenseKkt, StateBounds) {
  for (std::uint64_t seed = 1; seed <= 4; ++seed) expect_dense_kkt(seed, true, false);
}
TEST(QpIpmDenseKkt, NoiseBounds) {
  for (std::uint64_t seed = 5; seed <= 8; ++seed) expect_dense_kkt(seed, false, true);
}
TEST(QpIpmDenseKkt, StateAndNoiseBounds) {
  for (std::uint64_t seed = 9; seed <= 12; ++seed) expect_dense_kkt(seed, true, true);
}

// Warm starts (the estimator passes the previous window's solution shifted one stage): from a
// perturbed copy of the window's own solution and from a poor guess the solve ends at the cold
// solution, which expect_dense_kkt certifies for the same cases; a guess of another shape is ignored.
TEST(QpIpm, WarmStartsReachTheColdSolution) {
  for (std::uint64_t seed = 9; seed <= 12; ++seed) {
    auto wc = bomhe::testing::linear_case(seed, 3, 1, 2, 14, 2, 11, seed % 2 ? 0.2 : 0.0);
    WindowProblem& p = wc->problem;
    p.bounds = cutting_bounds(bomhe::testing::dense_linear_solution(p), true, true);
    QpInteriorPointSolver qp;
    WindowSolution cold, warm;
    qp.solve(p, nullptr, cold);
    ASSERT_TRUE(cold.success);
    const double scale = std::max(1.0, cold.x.cwiseAbs().maxCoeff());
    Rng rng(seed);
    WindowSolution guess = cold;
    for (Eigen::Index k = 0; k < guess.x.size(); ++k) guess.x.data()[k] += 0.05 * scale * rng.normal();
    guess.z_lo *= 1.5;
    guess.z_hi *= 0.5;
    qp.solve(p, &guess, warm);
    ASSERT_TRUE(warm.success) << "seed " << seed << ": " << warm.reason;
    EXPECT_LT(rel_diff(warm.x, cold.x), 1e-8) << "seed " << seed;
    EXPECT_NEAR(warm.cost, cold.cost, 1e-9 * std::max(1.0, cold.cost));
    guess.x.setZero();
    guess.z_lo.setConstant(1e3);
    guess.z_hi.setConstant(1e3);
    qp.solve(p, &guess, warm);
    ASSERT_TRUE(warm.success) << "seed " << seed << ": " << warm.reason;
    EXPECT_LT(rel_diff(warm.x, cold.x), 1e-8) << "seed " << seed;
    guess.x.resize(guess.x.rows(), guess.x.cols() - 1);
    qp.solve(p, &guess, warm);
    EXPECT_EQ(warm.iterations, cold.iterations);
    EXPECT_EQ(rel_diff(warm.x, cold.x), 0.0);
  }
}

TEST(QpIpm, UnconstrainedIsTheDenseSolutionInOneStep) {
  for (std::uint64_t seed = 20; seed < 24; ++seed) {
    auto wc = bomhe::testing::linear_case(seed, 4, 2, 3, 16, 3, 14, 0.1);
    const DenseSolution d = bomhe::testing::dense_linear_solution(wc->problem);
    QpInteriorPointSolver qp;
    WindowSolution out;
    qp.solve(wc->problem, nullptr, out);
    ASSERT_TRUE(out.success);
    EXPECT_EQ(out.iterations, 1);
    EXPECT_LT(rel_diff(out.x, d.x), 1e-10);
    EXPECT_LT(rel_diff(out.w, d.w), 1e-10);
    EXPECT_NEAR(out.cost, d.cost, 1e-10 * std::max(1.0, d.cost));
  }
}

TEST(QpIpm, InconsistentInputIsRejected) {
  auto wc = bomhe::testing::linear_case(30, 3, 1, 2, 10, 0, 5);
  QpInteriorPointSolver qp;
  WindowSolution out;
  wc->problem.bounds.x_lo = Vec::Zero(2);
  wc->problem.bounds.x_hi = Vec::Ones(2);
  EXPECT_THROW(qp.solve(wc->problem, nullptr, out), InvalidInput);
  EXPECT_THROW(QpInteriorPointSolver(QpIpmOptions{0.0, 10, 0.99}), InvalidInput);
  auto nl = bomhe::testing::pendulum_case(31, 10, 0, 5);
  EXPECT_THROW(qp.solve(nl->problem, nullptr, out), InvalidInput);
}

TEST(QpIpm, InfeasibleBoundsFailWithAReasonAndNeverThrow) {
  // x_{k+1} = x_k + w_k with 0 ≤ w ≤ 0 and x_0 ≤ −1 ≤ ... but x ≥ 0: no feasible point.
  auto wc = bomhe::testing::linear_case(32, 2, 1, 2, 10, 0, 6);
  WindowProblem& p = wc->problem;
  p.bounds.x_lo = Vec::Constant(2, 1.0);
  p.bounds.x_hi = Vec::Constant(2, 1.0 + 1e-3);
  p.bounds.w_lo = Vec::Constant(2, 5.0);
  p.bounds.w_hi = Vec::Constant(2, 6.0);
  QpInteriorPointSolver qp;
  WindowSolution out;
  EXPECT_NO_THROW(qp.solve(p, nullptr, out));
  EXPECT_FALSE(out.success);
  EXPECT_NE(qp.last_status(), QpStatus::solved);
  EXPECT_STRNE(qp_status_name(qp.last_status()), "solved");
}

// ---- Whole passes: QP-IPM against Ipopt on every window, and against the Kalman filter. ----

MheResult run_with(const std::shared_ptr<const Model>& model, MheOptions opt, const std::string& s,
                   const Record& rec) {
  opt.solver = s;
  MovingHorizonEstimator mhe(model, opt);
  return mhe.run(rec);
}

// Returns the number of windows where a bound was active (the QP needed interior-point steps).
int expect_qp_equals_ipopt(const std::shared_ptr<const Model>& model, const MheOptions& opt,
                           const Record& rec, const char* what) {
  const MheResult q = run_with(model, opt, "qp", rec);
  const MheResult i = run_with(model, opt, "ipopt", rec);
  EXPECT_EQ(q.summary.windows_by("qp"), rec.samples()) << what << "\n" << q.summary.full_report();
  EXPECT_EQ(i.summary.windows_by("ipopt"), rec.samples()) << what;
  int active = 0;
  for (int t = 0; t < rec.samples(); ++t) {
    const double sx = std::max(1.0, i.x_hat.col(t).cwiseAbs().maxCoeff());
    EXPECT_LT((q.x_hat.col(t) - i.x_hat.col(t)).cwiseAbs().maxCoeff() / sx, 1e-6) << what << " t=" << t;
    EXPECT_NEAR(q.window_cost[t], i.window_cost[t], 1e-6 * std::max(1.0, std::abs(i.window_cost[t])))
        << what << " t=" << t;
    active += q.windows[static_cast<std::size_t>(t)].iterations > 1;
  }
  if (opt.bounds.x_lo.size()) {
    for (Eigen::Index k = 0; k < q.x_hat.cols(); ++k)
      for (Eigen::Index r = 0; r < q.x_hat.rows(); ++r) {
        EXPECT_GE(q.x_hat(r, k), opt.bounds.x_lo[r] - 1e-9);
        EXPECT_LE(q.x_hat(r, k), opt.bounds.x_hi[r] + 1e-9);
      }
  }
  return active;
}

MheOptions reference_options(const ReferenceSystem& sys) { return estimator_options(sys); }

TEST(QpIpmEqualsIpopt, LeakWithActiveStateBoundsOnEveryWindow) {
  const ReferenceSystem sys = leak_system();
  const Record rec = simulate(sys, 7);
  MheOptions o = reference_options(sys);
  o.bounds.x_lo = Vec::Constant(5, -5.0);
  o.bounds.x_hi = Vec::Constant(5, 5.0);
  const int active = expect_qp_equals_ipopt(sys.linear, o, rec, "leak");
  EXPECT_GT(active, rec.samples() / 2);
}

// Bounds far inside the true range with the prior mean estimated for the record: window t = 1 made
// the plain Mehrotra predictor-corrector cycle (μ 0.018 → 0.052 → 0.032 → 0.059 → 0.018 …, 100
// iterations, then Ipopt as the fallback); the safeguard finishes it on the QP.
TEST(QpIpmEqualsIpopt, LeakWithBoundsFarInsideTheTrueRange) {
  const ReferenceSystem sys = leak_system();
  const Record rec = simulate(sys, 3);
  MheOptions o = reference_options(sys);
  o.x0 = smoothed_initial_state(*sys.linear, rec.u, rec.y, o.Q, o.R);
  o.bounds.x_lo = Vec::Constant(5, 0.0);
  o.bounds.x_hi = Vec::Constant(5, 1.5);
  const int active = expect_qp_equals_ipopt(sys.linear, o, rec, "leak [0, 1.5]");
  EXPECT_GT(active, rec.samples() / 2);
}

TEST(QpIpmEqualsIpopt, HeatWithActiveStateAndNoiseBounds) {
  const ReferenceSystem sys = heat_system();
  const Record rec = simulate(sys, 8);
  MheOptions o = reference_options(sys);
  const MheResult free = run_with(sys.linear, o, "cholmod", rec);
  o.bounds.x_lo = Vec::Constant(3, -kInf);
  o.bounds.x_hi = Vec::Constant(3, kInf);
  o.bounds.x_hi[0] =
      free.x_hat.row(0).minCoeff() + 0.8 * (free.x_hat.row(0).maxCoeff() - free.x_hat.row(0).minCoeff());
  o.bounds.w_lo = Vec::Constant(3, -0.5);
  o.bounds.w_hi = Vec::Constant(3, 0.5);
  EXPECT_GT(expect_qp_equals_ipopt(sys.linear, o, rec, "heat"), 0);
}

TEST(QpIpmEqualsIpopt, SeededRandomConstrainedLinearSystems) {
  for (std::uint64_t seed = 40; seed < 44; ++seed) {
    const bomhe::testing::LinearCase lc = bomhe::testing::random_linear_case(seed, 3, 1, 2, 30, 0.1);
    const MheResult free = run_with(lc.model, lc.options, "cholmod", lc.record);
    MheOptions o = lc.options;
    o.bounds.x_lo = Vec(3);
    o.bounds.x_hi = Vec(3);
    for (int i = 0; i < 3; ++i) {
      const double lo = free.x_hat.row(i).minCoeff(), hi = free.x_hat.row(i).maxCoeff();
      o.bounds.x_lo[i] = lo + 0.1 * (hi - lo);
      o.bounds.x_hi[i] = hi - 0.1 * (hi - lo);
    }
    if (seed % 2) {  // and noise bounds on half of the cases
      o.bounds.w_lo = Vec::Constant(3, -0.05);
      o.bounds.w_hi = Vec::Constant(3, 0.05);
    }
    const std::string what = "random seed " + std::to_string(seed);
    EXPECT_GT(expect_qp_equals_ipopt(lc.model, o, lc.record, what.c_str()), 0);
  }
}

TEST(QpIpm, UnconstrainedPassEqualsKalmanFilter) {
  for (std::uint64_t seed = 50; seed < 53; ++seed) {
    const bomhe::testing::LinearCase lc = bomhe::testing::random_linear_case(seed, 4, 2, 3, 60, 0.1);
    const KalmanResult kf =
        kalman_filter(*lc.model, lc.record.u, lc.record.y,
                      KalmanOptions{lc.options.Q, lc.options.R, lc.options.P0, lc.options.x0});
    const MheResult q = run_with(lc.model, lc.options, "qp", lc.record);
    EXPECT_EQ(q.summary.windows_by("qp"), lc.record.samples());
    EXPECT_LT(bomhe::testing::relative_difference(q.x_hat, kf.x_filtered), 1e-9);
  }
}

TEST(QpIpm, AutomaticChoiceSendsBoundedLinearWindowsToTheQp) {
  const ReferenceSystem sys = leak_system();
  const Record rec = simulate(sys, 9);
  MheOptions o = reference_options(sys);
  o.bounds.x_lo = Vec::Constant(5, -5.0);
  o.bounds.x_hi = Vec::Constant(5, 5.0);
  const MheResult r = run_with(sys.linear, o, "automatic", rec);
  EXPECT_EQ(r.summary.windows_by("qp"), rec.samples());
  EXPECT_EQ(r.summary.windows, r.summary.windows_by("cholmod") + r.summary.windows_by("qp") +
                                   r.summary.windows_by("ipopt") + r.summary.failed_windows);
  EXPECT_NE(r.summary.brief_report().find("QP-IPM"), std::string::npos);
}

TEST(QpIpm, FailedQpFallsBackToIpoptWithItsReason) {
  const ReferenceSystem sys = leak_system();
  const Record rec = simulate(sys, 10);
  MheOptions o = reference_options(sys);
  o.bounds.x_lo = Vec::Constant(5, -5.0);
  o.bounds.x_hi = Vec::Constant(5, 5.0);
  o.qp.max_iterations = 1;  // too few for an active bound
  const MheResult r = run_with(sys.linear, o, "qp", rec);
  EXPECT_GT(r.summary.fallback_windows, 0);
  EXPECT_EQ(r.summary.failed_windows, 0);
  EXPECT_EQ(r.summary.windows_by("qp") + r.summary.windows_by("ipopt"), rec.samples());
  EXPECT_EQ(r.summary.windows_by("ipopt"), r.summary.fallback_windows);
  ASSERT_FALSE(r.summary.failures.empty());
  EXPECT_NE(r.summary.failures.front().find("QP-IPM: maximum number"), std::string::npos)
      << r.summary.failures.front();
  EXPECT_NE(r.summary.full_report().find("failed attempts"), std::string::npos);
}

TEST(QpIpm, FallbackEstimateIsProjectedOntoTheBounds) {
  const ReferenceSystem sys = leak_system();
  const Record rec = simulate(sys, 11);
  MheOptions o = reference_options(sys);
  o.bounds.x_lo = Vec::Constant(5, -5.0);
  o.bounds.x_hi = Vec::Constant(5, 5.0);
  o.qp.max_iterations = 1;
  o.ipopt.max_iter = 0;  // both fail where a bound is active: the prediction serves, projected
  const MheResult r = run_with(sys.linear, o, "qp", rec);
  EXPECT_GT(r.summary.failed_windows, 0);
  EXPECT_LE(r.x_hat.maxCoeff(), 5.0);
  EXPECT_GE(r.x_hat.minCoeff(), -5.0);
  bool named = false;
  for (const std::string& f : r.summary.failures)
    named = named || f.find("Ipopt: Maximum_Iterations_Exceeded") != std::string::npos;
  EXPECT_TRUE(named);
}

}  // namespace
