// IpoptWindowSolver (docs/conventions.md, "Window solvers") against independent computations: the dense
// least-squares solution of linear windows, KKT conditions of the reduced dense problem with bounds, the
// stationarity of the reduced nonlinear objective by finite differences; plus warm starts, structure reuse,
// failures, bad input and concurrent use.

#include <gtest/gtest.h>

#include <thread>

#include "bomhe/solvers/window/ipopt_window_solver.hpp"
#include "support/finite_difference.hpp"
#include "support/ipopt_window_fixtures.hpp"

namespace bomhe {
namespace {

using testing::dense_linear_solution;
using testing::rel_diff;

constexpr int kSuccess = 0;  // Ipopt Solve_Succeeded

void expect_matches_dense(const WindowProblem& p, const WindowSolution& s, double tol = 1e-8) {
  const testing::DenseSolution d = dense_linear_solution(p);
  ASSERT_TRUE(s.success) << "status " << s.status;
  EXPECT_LT(rel_diff(s.x, d.x), tol);
  EXPECT_LT(rel_diff(s.w, d.w), tol);
  EXPECT_NEAR(s.cost, window_cost(p, s.x, s.w), 1e-10 * std::max(1.0, s.cost));
  EXPECT_NEAR(s.cost, d.cost, tol * std::max(1.0, d.cost));
}

TEST(IpoptWindowSolver, LinearWindowEqualsDenseLeastSquares) {
  IpoptWindowSolver solver;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    SCOPED_TRACE(seed);
    auto wc = testing::linear_case(seed, 4, 2, 2, 15, 3, 13);
    WindowSolution s;
    solver.solve(wc->problem, nullptr, s);
    expect_matches_dense(wc->problem, s);
    EXPECT_EQ(s.x.cols(), 11);
    EXPECT_EQ(s.w.cols(), 10);
    EXPECT_EQ(s.lambda.size(), 40);
    EXPECT_EQ(s.z_lo.size(), 84);
    EXPECT_GT(s.seconds, 0.0);
  }
}

TEST(IpoptWindowSolver, LinearWindowWithMissingMeasurementsAndNoInput) {
  IpoptWindowSolver solver;
  for (std::uint64_t seed = 11; seed <= 14; ++seed) {
    SCOPED_TRACE(seed);
    auto with_input = testing::linear_case(seed, 3, 1, 2, 12, 0, 9, 0.3);
    auto no_input = testing::linear_case(seed + 100, 3, 0, 2, 12, 2, 11, 0.3);
    for (const testing::WindowCase* wc : {with_input.get(), no_input.get()}) {
      WindowSolution s;
      solver.solve(wc->problem, nullptr, s);
      expect_matches_dense(wc->problem, s);
    }
  }
}

TEST(IpoptWindowSolver, FullyUnobservedWindowIsThePriorPropagated) {
  // Every measurement missing: the optimum is the prior pushed through the model, cost 0.
  auto wc = testing::linear_case(21, 2, 1, 1, 6, 0, 5, 1.0);
  IpoptWindowSolver solver;
  WindowSolution s;
  solver.solve(wc->problem, nullptr, s);
  ASSERT_TRUE(s.success);
  const LinearModel& lm = *wc->model->as_linear();
  Vec x = wc->problem.x_prior;
  for (int j = 0; j < 6; ++j) {
    EXPECT_LT(rel_diff(s.x.col(j), x), 1e-9);
    x = lm.A() * x + lm.drive(wc->u.col(j));
  }
  EXPECT_NEAR(s.cost, 0.0, 1e-14);
}

TEST(IpoptWindowSolver, ActiveStateBoundsHoldAndSatisfyKkt) {
  IpoptWindowSolver solver;
  for (std::uint64_t seed = 31; seed <= 34; ++seed) {
    SCOPED_TRACE(seed);
    auto wc = testing::linear_case(seed, 3, 1, 2, 12, 0, 10);
    WindowProblem& p = wc->problem;
    const testing::DenseSolution free = dense_linear_solution(p);
    // Cut the unconstrained trajectory: upper bound on component 0, lower bound on component 2.
    const double inf = std::numeric_limits<double>::infinity();
    p.bounds.x_lo = (Vec(3) << -inf, -inf, free.x.row(2).mean()).finished();
    p.bounds.x_hi = (Vec(3) << free.x.row(0).mean(), inf, inf).finished();
    WindowSolution s;
    solver.solve(p, nullptr, s);
    ASSERT_TRUE(s.success) << s.status;
    EXPECT_LE((s.x.row(0).array() - p.bounds.x_hi[0]).maxCoeff(), 1e-8);
    EXPECT_GE((s.x.row(2).array() - p.bounds.x_lo[2]).minCoeff(), -1e-8);
    EXPECT_GT(s.cost, free.cost);
    // KKT of the reduced problem min XᵀMX − 2bᵀX on the box, with the dense M, b: the reduced
    // gradient vanishes on free components and points outward on active ones.
    const Vec X = Eigen::Map<const Vec>(s.x.data(), s.x.size());
    const Vec grad = free.M * X - free.b;
    const double scale = free.b.cwiseAbs().maxCoeff();
    int active = 0;
    for (int j = 0; j < s.x.cols(); ++j) {
      for (int i = 0; i < 3; ++i) {
        const double gi = grad[j * 3 + i] / scale;
        const bool at_hi = i == 0 && s.x(i, j) > p.bounds.x_hi[0] - 1e-7;
        const bool at_lo = i == 2 && s.x(i, j) < p.bounds.x_lo[2] + 1e-7;
        if (at_hi) {
          EXPECT_LE(gi, 1e-7);
        } else if (at_lo) {
          EXPECT_GE(gi, -1e-7);
        } else {
          EXPECT_NEAR(gi, 0.0, 1e-7);
        }
        active += at_hi || at_lo;
      }
    }
    EXPECT_GT(active, 0);
    // The dynamics hold exactly.
    const LinearModel& lm = *wc->model->as_linear();
    for (int j = 0; j + 1 < s.x.cols(); ++j)
      EXPECT_LT(rel_diff(s.x.col(j + 1), lm.A() * s.x.col(j) + lm.drive(wc->u.col(j)) + s.w.col(j)), 1e-9);
  }
}

TEST(IpoptWindowSolver, NoiseBoundsHold) {
  IpoptWindowSolver solver;
  auto wc = testing::linear_case(41, 3, 1, 2, 12, 0, 10);
  WindowProblem& p = wc->problem;
  const double inf = std::numeric_limits<double>::infinity();
  p.bounds.w_lo = Vec::Zero(3);  // non-negative "leaks"
  p.bounds.w_hi = Vec::Constant(3, inf);
  WindowSolution s;
  solver.solve(p, nullptr, s);
  ASSERT_TRUE(s.success) << s.status;
  EXPECT_GE(s.w.minCoeff(), -1e-8);
  EXPECT_GT(s.cost, dense_linear_solution(p).cost);
  EXPECT_GT(s.z_lo.maxCoeff(), 0.0);  // some bound is active
}

TEST(IpoptWindowSolver, InactiveBoundsGiveTheUnboundedSolution) {
  IpoptWindowSolver solver;
  for (std::uint64_t seed = 51; seed <= 53; ++seed) {
    SCOPED_TRACE(seed);
    auto wc = testing::linear_case(seed, 3, 2, 2, 12, 1, 11, 0.2);
    WindowProblem& p = wc->problem;
    const double inf = std::numeric_limits<double>::infinity();
    p.bounds.x_lo = (Vec(3) << -1e3, -inf, -50.0).finished();
    p.bounds.x_hi = Vec::Constant(3, 1e3);
    p.bounds.w_lo = Vec::Constant(3, -1e2);
    p.bounds.w_hi = (Vec(3) << inf, 1e2, 1e2).finished();
    WindowSolution s;
    solver.solve(p, nullptr, s);
    expect_matches_dense(p, s);
  }
}

TEST(IpoptWindowSolver, InfiniteBoundsEverywhereEqualNoBounds) {
  auto wc = testing::linear_case(55, 2, 1, 1, 8, 0, 7);
  const double inf = std::numeric_limits<double>::infinity();
  wc->problem.bounds.x_lo = Vec::Constant(2, -inf);
  wc->problem.bounds.x_hi = Vec::Constant(2, inf);
  IpoptWindowSolver solver;
  WindowSolution s;
  solver.solve(wc->problem, nullptr, s);
  expect_matches_dense(wc->problem, s);
  EXPECT_EQ(s.z_lo, Vec::Zero(s.z_lo.size()));
}

TEST(IpoptWindowSolver, FixedComponentIsHonoured) {
  // lo == hi makes Ipopt treat the variable as a parameter; the fixed value must come through.
  auto wc = testing::linear_case(57, 2, 1, 2, 8, 0, 6);
  const double inf = std::numeric_limits<double>::infinity();
  wc->problem.bounds.w_lo = (Vec(2) << 0.0, -inf).finished();
  wc->problem.bounds.w_hi = (Vec(2) << 0.0, inf).finished();
  IpoptWindowSolver solver;
  WindowSolution s;
  solver.solve(wc->problem, nullptr, s);
  ASSERT_TRUE(s.success);
  EXPECT_EQ(s.w.row(0).cwiseAbs().maxCoeff(), 0.0);
  // Re-solve with another fixed value: the structure key must see the change.
  wc->problem.bounds.w_lo[0] = wc->problem.bounds.w_hi[0] = 0.05;
  solver.solve(wc->problem, nullptr, s);
  ASSERT_TRUE(s.success);
  EXPECT_NEAR(s.w.row(0).minCoeff(), 0.05, 1e-12);
  EXPECT_NEAR(s.w.row(0).maxCoeff(), 0.05, 1e-12);
}

TEST(IpoptWindowSolver, WarmStartFromSolutionTakesFewerIterations) {
  for (bool bounded : {false, true}) {
    SCOPED_TRACE(bounded);
    auto wc = testing::linear_case(61, 3, 1, 2, 12, 0, 10);
    WindowProblem& p = wc->problem;
    if (bounded) {
      const testing::DenseSolution free = dense_linear_solution(p);
      p.bounds.x_lo = Vec::Constant(3, -1e20);
      p.bounds.x_hi = (Vec(3) << free.x.row(0).mean(), 1e20, 1e20).finished();
    }
    IpoptWindowSolver solver;
    WindowSolution cold, warm;
    solver.solve(p, nullptr, cold);
    ASSERT_TRUE(cold.success);
    solver.solve(p, &cold, warm);
    ASSERT_TRUE(warm.success);
    EXPECT_LT(warm.iterations, cold.iterations);
    EXPECT_LT(rel_diff(warm.x, cold.x), 1e-7);
    // Without warm_start the multipliers are ignored: a fresh solver from the same primal guess.
    IpoptOptions no_warm;
    no_warm.warm_start = false;
    IpoptWindowSolver plain(no_warm);
    WindowSolution primal_only;
    plain.solve(p, &cold, primal_only);
    ASSERT_TRUE(primal_only.success);
    if (bounded) {
      EXPECT_LT(warm.iterations, primal_only.iterations);
    }
  }
}

TEST(IpoptWindowSolver, StructureIsReusedAcrossWindowsAndChangesAreSeen) {
  // Consecutive windows of one length go through ReOptimizeTNLP with warm_start_same_structure;
  // each carries a different prior weight, measurement pattern and even model, so stale cached
  // Jacobians or Hessians (jac_c_constant / hessian_constant) would show against the dense solve.
  IpoptWindowSolver solver;
  WindowSolution s, prev;
  int solved = 0;
  for (std::uint64_t seed = 70; seed < 82; ++seed) {
    SCOPED_TRACE(seed);
    auto wc = testing::linear_case(seed, 3, 1, 2, 14, 2, 12, seed % 2 ? 0.3 : 0.0);
    solver.solve(wc->problem, solved > 0 ? &prev : nullptr, s);
    expect_matches_dense(wc->problem, s);
    prev = s;
    ++solved;
  }
  EXPECT_EQ(solver.counters().structures_built, 1u);
  EXPECT_EQ(solver.counters().optimize_calls, 1u);
  EXPECT_EQ(solver.counters().reoptimize_calls, 11u);

  // Growing windows (as at the start of a record), then a bound pattern change, then back.
  for (int t = 0; t < 6; ++t) {
    auto wc = testing::linear_case(90 + t, 3, 1, 2, 14, 0, t);
    solver.solve(wc->problem, nullptr, s);
    expect_matches_dense(wc->problem, s);
  }
  EXPECT_EQ(solver.counters().structures_built, 7u);
  auto wc = testing::linear_case(99, 3, 1, 2, 14, 0, 5);
  wc->problem.bounds.x_lo = Vec::Constant(3, -1e4);
  wc->problem.bounds.x_hi = Vec::Constant(3, 1e4);
  const std::size_t before = solver.counters().optimize_calls;
  solver.solve(wc->problem, nullptr, s);
  expect_matches_dense(wc->problem, s);
  EXPECT_EQ(solver.counters().optimize_calls, before + 1);
  solver.solve(wc->problem, nullptr, s);
  expect_matches_dense(wc->problem, s);
  EXPECT_EQ(solver.counters().optimize_calls, before + 1);
  EXPECT_EQ(solver.counters().structures_built, 7u);
}

TEST(IpoptWindowSolver, PendulumWindowIsAStationaryPointOfTheReducedObjective) {
  IpoptWindowSolver solver;
  for (std::uint64_t seed = 101; seed <= 104; ++seed) {
    SCOPED_TRACE(seed);
    auto wc = testing::pendulum_case(seed, 15, 2, 12, 0.2);
    const WindowProblem& p = wc->problem;
    WindowSolution s;
    solver.solve(p, nullptr, s);
    ASSERT_TRUE(s.success) << s.status;
    EXPECT_NEAR(s.cost, window_cost(p, s.x, s.w), 1e-10 * std::max(1.0, s.cost));
    // Eliminating w_j = x_{j+1} − f(x_j, u_j) leaves an unconstrained function of the states;
    // its finite-difference gradient must vanish at the solution.
    auto reduced = [&](const Vec& X) {
      const Mat x = Eigen::Map<const Mat>(X.data(), 2, p.length());
      Mat w(2, p.length() - 1);
      for (int j = 0; j + 1 < p.length(); ++j)
        w.col(j) = x.col(j + 1) - p.model->f(x.col(j), wc->u.col(p.s + j));
      return window_cost(p, x, w);
    };
    const Vec X = Eigen::Map<const Vec>(s.x.data(), s.x.size());
    const Vec g = testing::fd_gradient(reduced, X);
    EXPECT_LT(g.cwiseAbs().maxCoeff(), 1e-5 * std::max(1.0, s.cost)) << g.transpose();
    // And it is no worse than the true-model start (the prior propagated).
    EXPECT_LE(s.cost, reduced(X) + 1e-12);
    for (int j = 0; j + 1 < p.length(); ++j)
      EXPECT_LT(rel_diff(s.x.col(j + 1), p.model->f(s.x.col(j), wc->u.col(p.s + j)) + s.w.col(j)), 1e-9);
  }
}

// A model whose dynamics are NaN: Ipopt reports a failure, the solver does not throw, and the
// same solver then solves a good window.
class NanModel final : public Model {
 public:
  int nx() const override { return 2; }
  int nu() const override { return 0; }
  int ny() const override { return 1; }
  Vec f(const Vec&, const Vec&) const override { return Vec::Constant(2, std::nan("")); }
  Vec h(const Vec& x) const override { return x.head(1); }
  Mat f_jacobian(const Vec&, const Vec&) const override { return Mat::Constant(2, 2, std::nan("")); }
  Mat h_jacobian(const Vec&) const override { return Mat::Identity(1, 2); }
  Mat f_hessian(const Vec&, const Vec&, const Vec&) const override { return Mat::Zero(2, 2); }
  Mat h_hessian(const Vec&, const Vec&) const override { return Mat::Zero(2, 2); }
};

TEST(IpoptWindowSolver, FailedSolvesReportStatusWithoutThrowing) {
  IpoptWindowSolver solver;
  NanModel model;
  const MeasurementData meas = MeasurementData::build(Mat::Zero(1, 4), Mat::Identity(1, 1));
  const Mat Q = Mat::Identity(2, 2);
  WindowProblem p;
  p.model = &model;
  p.meas = &meas;
  p.s = 0;
  p.t = 3;
  p.x_prior = Vec::Zero(2);
  p.P_prior_inv = Mat::Identity(2, 2);
  p.Q_inv = &Q;
  WindowSolution s;
  ASSERT_NO_THROW(solver.solve(p, nullptr, s));
  EXPECT_FALSE(s.success);
  EXPECT_LT(s.status, 0);
  EXPECT_EQ(s.x.cols(), 4);
  EXPECT_EQ(s.lambda.size(), 6);

  // Iteration limit on a bounded window.
  IpoptOptions few;
  few.max_iter = 1;
  IpoptWindowSolver limited(few);
  auto wc = testing::linear_case(111, 3, 1, 2, 12, 0, 10);
  const testing::DenseSolution free = dense_linear_solution(wc->problem);
  wc->problem.bounds.x_lo = Vec::Constant(3, -1e20);
  wc->problem.bounds.x_hi = Vec::Constant(3, free.x.mean());
  ASSERT_NO_THROW(limited.solve(wc->problem, nullptr, s));
  EXPECT_FALSE(s.success);
  EXPECT_EQ(s.status, -1);  // Maximum_Iterations_Exceeded
  EXPECT_EQ(s.iterations, 1);

  auto good = testing::linear_case(112, 2, 1, 1, 8, 0, 3);
  solver.solve(good->problem, nullptr, s);
  expect_matches_dense(good->problem, s);
  EXPECT_EQ(s.status, kSuccess);
}

TEST(IpoptWindowSolver, BadInputThrowsInvalidInput) {
  IpoptWindowSolver solver;
  auto wc = testing::linear_case(121, 3, 2, 2, 10, 1, 6);
  WindowSolution s;
  auto expect_bad = [&](auto mutate, const char* what) {
    WindowProblem p = wc->problem;
    mutate(p);
    EXPECT_THROW(solver.solve(p, nullptr, s), InvalidInput) << what;
  };
  const Mat short_u = wc->u.leftCols(4);
  const Mat wrong_u = Mat::Zero(1, 10);
  const Mat wrong_Q = Mat::Identity(2, 2);
  const MeasurementData wrong_y = MeasurementData::build(Mat::Zero(3, 10), Mat::Identity(3, 3));
  expect_bad([](WindowProblem& p) { p.model = nullptr; }, "null model");
  expect_bad([](WindowProblem& p) { p.meas = nullptr; }, "null meas");
  expect_bad([](WindowProblem& p) { p.Q_inv = nullptr; }, "null Q_inv");
  expect_bad([](WindowProblem& p) { p.u = nullptr; }, "null u with nu > 0");
  expect_bad([&](WindowProblem& p) { p.u = &short_u; }, "u too short");
  expect_bad([&](WindowProblem& p) { p.u = &wrong_u; }, "u rows");
  expect_bad([&](WindowProblem& p) { p.Q_inv = &wrong_Q; }, "Q size");
  expect_bad([&](WindowProblem& p) { p.meas = &wrong_y; }, "ny mismatch");
  expect_bad([](WindowProblem& p) { p.s = -1; }, "s < 0");
  expect_bad([](WindowProblem& p) { p.t = p.s - 1; }, "t < s");
  expect_bad([](WindowProblem& p) { p.t = 10; }, "t past the data");
  expect_bad([](WindowProblem& p) { p.x_prior = Vec::Zero(2); }, "prior size");
  expect_bad([](WindowProblem& p) { p.x_prior[0] = std::nan(""); }, "prior NaN");
  expect_bad([](WindowProblem& p) { p.P_prior_inv = Mat::Identity(2, 2); }, "P size");
  expect_bad([](WindowProblem& p) { p.bounds.x_lo = Vec::Zero(3); }, "only one bound side");
  expect_bad(
      [](WindowProblem& p) {
        p.bounds.w_lo = Vec::Ones(3);
        p.bounds.w_hi = Vec::Zero(3);
      },
      "lo > hi");
  expect_bad(
      [](WindowProblem& p) {
        p.bounds.x_lo = Vec::Zero(2);
        p.bounds.x_hi = Vec::Ones(2);
      },
      "bound size");
  // The solver stays usable after rejected input.
  solver.solve(wc->problem, nullptr, s);
  expect_matches_dense(wc->problem, s);

  // A guess of the wrong size is ignored, not an error.
  WindowSolution bad_guess;
  bad_guess.x = Mat::Zero(3, 2);
  solver.solve(wc->problem, &bad_guess, s);
  expect_matches_dense(wc->problem, s);

  IpoptOptions o;
  o.mu_strategy = "probing-ish";
  EXPECT_THROW(IpoptWindowSolver{o}, InvalidInput);
  o = IpoptOptions();
  o.tol = 0.0;
  EXPECT_THROW(IpoptWindowSolver{o}, InvalidInput);
  o = IpoptOptions();
  o.print_level = 13;
  EXPECT_THROW(IpoptWindowSolver{o}, InvalidInput);
}

TEST(IpoptWindowSolver, SilentAtPrintLevelZero) {
  auto wc = testing::linear_case(131, 2, 1, 1, 6, 0, 5);
  IpoptWindowSolver solver;
  WindowSolution s;
  ::testing::internal::CaptureStdout();
  solver.solve(wc->problem, nullptr, s);
  const std::string printed = ::testing::internal::GetCapturedStdout();
  EXPECT_TRUE(s.success);
  EXPECT_EQ(printed, "");
}

// A sequence of windows (linear and pendulum, with and without bounds) solved by one solver.
std::vector<WindowSolution> run_sequence(std::uint64_t seed0) {
  IpoptWindowSolver solver;
  std::vector<WindowSolution> out;
  for (std::uint64_t k = 0; k < 20; ++k) {
    auto wc = k % 3 == 2 ? testing::pendulum_case(seed0 + k, 12, 0, 9)
                         : testing::linear_case(seed0 + k, 3, 1, 2, 12, 0, 9);
    if (k % 5 == 4) {
      wc->problem.bounds.w_lo = Vec::Constant(wc->model->nx(), -0.05);
      wc->problem.bounds.w_hi = Vec::Constant(wc->model->nx(), 0.05);
    }
    WindowSolution s;
    solver.solve(wc->problem, out.empty() ? nullptr : &out.back(), s);
    out.push_back(s);
  }
  return out;
}

TEST(IpoptWindowSolver, TwoSolversInTwoThreadsMatchSequentialRuns) {
  const std::vector<WindowSolution> ref_a = run_sequence(1000), ref_b = run_sequence(2000);
  for (int round = 0; round < 2; ++round) {
    std::vector<WindowSolution> a, b;
    std::thread ta([&] { a = run_sequence(1000); });
    std::thread tb([&] { b = run_sequence(2000); });
    ta.join();
    tb.join();
    ASSERT_EQ(a.size(), ref_a.size());
    ASSERT_EQ(b.size(), ref_b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_TRUE(a[i].success && b[i].success);
      EXPECT_EQ(a[i].x, ref_a[i].x);
      EXPECT_EQ(b[i].x, ref_b[i].x);
      EXPECT_EQ(a[i].cost, ref_a[i].cost);
      EXPECT_EQ(b[i].iterations, ref_b[i].iterations);
    }
  }
}

}  // namespace
}  // namespace bomhe
