// The window-solver seam (docs/design.md, "Window solvers: one seam"): a solver registered from the
// test tree — a dense normal-equation solve of a linear window, written here and nowhere else —
// serves a whole MHE pass by name, through the estimator, the J(θ) pass and the summary, and gives
// the Kalman filter's estimates; a failing one goes to its fallback; registration and capability
// errors are InvalidInput; the windowing helpers agree with the windows the pass solves.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <string>

#include "bomhe/engine/linear_mhe_pass.hpp"
#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/solvers/filter/kalman.hpp"
#include "bomhe/solvers/window/window_solver_registry.hpp"
#include "engine/window_arrival.hpp"
#include "support/random_systems.hpp"

namespace {

using namespace bomhe;
using bomhe::testing::LinearCase;
using bomhe::testing::random_linear_case;
using bomhe::testing::relative_difference;

// The window's normal equations assembled densely (w eliminated) and solved by Eigen's LDLᵀ.
class DenseWindowSolver final : public WindowSolver {
 public:
  int solves = 0;

 protected:
  void solve_window(const WindowProblem& p, const WindowSolution*, WindowSolution& out) override {
    const LinearModel& m = require_linear_window(p, "DenseWindowSolver");
    const int nx = m.nx(), L = p.length();
    Mat H = Mat::Zero(nx * L, nx * L);
    Vec g = Vec::Zero(nx * L);
    auto drive = [&](int k) { return m.nu() > 0 ? Vec(m.c() + m.B() * p.u->col(k)) : m.c(); };
    H.topLeftCorner(nx, nx) += p.P_prior_inv;
    g.head(nx) += p.P_prior_inv * p.x_prior;
    for (int j = 0; j < L; ++j) {
      const Mat& W = p.meas->weight(p.s + j);
      H.block(j * nx, j * nx, nx, nx) += m.C().transpose() * W * m.C();
      g.segment(j * nx, nx) += m.C().transpose() * W * p.meas->y.col(p.s + j);
    }
    for (int j = 0; j + 1 < L; ++j) {  // ‖x_{j+1} − A x_j − d_j‖²_{Q⁻¹}
      Mat E = Mat::Zero(nx, nx * L);
      E.middleCols(j * nx, nx) = -m.A();
      E.middleCols((j + 1) * nx, nx) = Mat::Identity(nx, nx);
      H += E.transpose() * *p.Q_inv * E;
      g += E.transpose() * *p.Q_inv * drive(p.s + j);
    }
    const Eigen::LDLT<Mat> ldlt(H);
    out.success = ldlt.info() == Eigen::Success && ldlt.isPositive();
    out.status = out.success ? 0 : 7;
    out.iterations = 1;
    if (!out.success) {
      out.reason = "dense normal matrix not positive definite";
      return;
    }
    const Vec X = ldlt.solve(g);
    out.x = Eigen::Map<const Mat>(X.data(), nx, L);
    out.w.resize(nx, L - 1);
    for (int j = 0; j + 1 < L; ++j) out.w.col(j) = out.x.col(j + 1) - m.A() * out.x.col(j) - drive(p.s + j);
    out.cost = window_cost(p, out.x, out.w);
    ++solves;
  }
};

// Fails every window: what the fallbacks are for.
class FailingWindowSolver final : public WindowSolver {
 protected:
  void solve_window(const WindowProblem&, const WindowSolution*, WindowSolution& out) override {
    out.success = false;
    out.status = 42;
    out.iterations = 3;
    out.reason = "refuses on principle";
  }
};

void register_test_solvers() {
  static const bool done = [] {
    WindowSolverInfo dense;
    dense.name = "test-dense";
    dense.label = "dense";
    dense.description = "dense LDL^T of the normal equations (tests only)";
    dense.make = [](const WindowSolverOptions&) { return std::make_unique<DenseWindowSolver>(); };
    register_window_solver(dense);
    WindowSolverInfo failing;
    failing.name = "test-failing";
    failing.description = "fails every window (tests only)";
    failing.fallback = "ipopt";
    failing.make = [](const WindowSolverOptions&) { return std::make_unique<FailingWindowSolver>(); };
    register_window_solver(failing);
    WindowSolverInfo failing_alone = failing;
    failing_alone.name = "test-failing-alone";
    failing_alone.fallback = "";
    register_window_solver(failing_alone);
    return true;
  }();
  (void)done;
}

MheResult run_with_solver(const LinearCase& lc, const std::string& solver) {
  MheOptions o = lc.options;
  o.solver = solver;
  return MovingHorizonEstimator(lc.model, o).run(lc.record);
}

TEST(WindowSolverRegistry, TestSolverServesAWholeMhePassByName) {
  register_test_solvers();
  const LinearCase lc = random_linear_case(601, 4, 2, 3, 60, 0.1);
  const KalmanResult kf =
      kalman_filter(*lc.model, lc.record.u, lc.record.y,
                    KalmanOptions{lc.options.Q, lc.options.R, lc.options.P0, lc.options.x0});
  const MheResult dense = run_with_solver(lc, "test-dense");
  EXPECT_LT(relative_difference(dense.x_hat, kf.x_filtered), 1e-9);
  EXPECT_EQ(dense.summary.windows_by("test-dense"), lc.record.samples());
  EXPECT_EQ(dense.summary.iterations_by("test-dense"), lc.record.samples());
  EXPECT_EQ(dense.summary.failed_windows, 0);
  for (const WindowStats& w : dense.windows) EXPECT_EQ(w.solver, "test-dense");
  EXPECT_NE(dense.summary.brief_report().find(std::to_string(lc.record.samples()) + " dense"),
            std::string::npos)
      << dense.summary.brief_report();
  EXPECT_NE(dense.summary.full_report().find("solved by dense"), std::string::npos);
  // The same windows as the built-in solvers, window by window.
  const MheResult riccati = run_with_solver(lc, "automatic");
  EXPECT_LT(relative_difference(dense.x_hat, riccati.x_hat), 1e-10);
  EXPECT_LT(relative_difference(dense.window_cost, riccati.window_cost), 1e-10);
  // The J(θ) pass reaches it by name too.
  MheOptions o = lc.options;
  o.solver = "test-dense";
  LinearMhePass pass(lc.record, o);
  const PassOutput& p = pass.evaluate(*lc.model);
  EXPECT_LT(relative_difference(p.x_hat, riccati.x_hat), 1e-10);
  EXPECT_NEAR(p.total_cost, riccati.total_cost, 1e-10 * std::abs(riccati.total_cost));
}

TEST(WindowSolverRegistry, RegisteredNamesAreChoicesAndTheAutomaticChoiceKeepsTheBuiltIns) {
  register_test_solvers();
  const std::vector<std::string> names = window_solver_choices();
  for (const char* n : {"automatic", "riccati", "cholmod", "qp", "sqp", "ipopt", "test-dense"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  EXPECT_NE(window_solver_help().find("test-dense (dense LDL^T"), std::string::npos);
  EXPECT_NO_THROW(check_window_solver_choice("test-dense"));
  try {
    check_window_solver_choice("tset-dense", "--solver");
    ADD_FAILURE() << "an unknown name was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("--solver: expected \"automatic\""), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("\"test-dense\""), std::string::npos) << e.what();
  }
  // A solver registered without an automatic rule is used by name only.
  const LinearCase lc = random_linear_case(602, 3, 1, 2, 30);
  const MheResult a = run_with_solver(lc, "automatic");
  EXPECT_EQ(a.summary.windows_by("riccati"), lc.record.samples());
  EXPECT_EQ(a.summary.windows_by("test-dense"), 0);
}

TEST(WindowSolverRegistry, FailedWindowsGoToTheFallbackOrThePrediction) {
  register_test_solvers();
  const LinearCase lc = random_linear_case(603, 3, 1, 2, 20);
  const MheResult viaIpopt = run_with_solver(lc, "test-failing");
  EXPECT_EQ(viaIpopt.summary.windows_by("ipopt"), lc.record.samples());
  EXPECT_EQ(viaIpopt.summary.fallback_windows, lc.record.samples());
  EXPECT_EQ(viaIpopt.summary.failed_windows, 0);
  ASSERT_FALSE(viaIpopt.summary.failures.empty());
  EXPECT_EQ(viaIpopt.summary.failures.front(), "t=0 test-failing: refuses on principle");
  EXPECT_TRUE(viaIpopt.windows[3].fallback);
  EXPECT_EQ(viaIpopt.windows[3].solver, "ipopt");
  EXPECT_EQ(viaIpopt.windows[3].reason, "test-failing: refuses on principle");
  EXPECT_LT(relative_difference(viaIpopt.x_hat, run_with_solver(lc, "automatic").x_hat), 1e-7);

  const MheResult alone = run_with_solver(lc, "test-failing-alone");
  EXPECT_EQ(alone.summary.failed_windows, lc.record.samples());
  EXPECT_EQ(alone.windows[0].solver, "prediction");
  EXPECT_EQ(alone.windows[0].status, 42);
  EXPECT_TRUE(std::isnan(alone.total_cost));
}

TEST(WindowSolverRegistry, BadRegistrationsAndUnsuitableNamedSolversAreRejected) {
  register_test_solvers();
  auto make = [](const WindowSolverOptions&) { return std::make_unique<DenseWindowSolver>(); };
  auto expect_rejected = [&](WindowSolverInfo info, const std::string& needle) {
    try {
      register_window_solver(std::move(info));
      ADD_FAILURE() << "accepted; expected a message with '" << needle << "'";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  WindowSolverInfo i;
  i.make = make;
  i.name = "riccati";
  expect_rejected(i, "already registered");
  i.name = "automatic";
  expect_rejected(i, "reserved");
  i.name = "Dense Solver";
  expect_rejected(i, "lower case");
  i.name = "test-orphan";
  i.fallback = "nowhere";
  expect_rejected(i, "not registered");
  i.fallback = "";
  i.make = nullptr;
  expect_rejected(i, "no make function");

  // A named solver must be able to take the model and the bounds.
  const LinearCase lc = random_linear_case(604, 3, 1, 2, 10);
  MheOptions o = lc.options;
  o.solver = "test-dense";
  o.bounds.x_lo = Vec::Constant(3, -10.0);
  o.bounds.x_hi = Vec::Constant(3, 10.0);
  try {
    MovingHorizonEstimator mhe(lc.model, o);
    ADD_FAILURE() << "bounds accepted by a solver without them";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("MHE solver 'test-dense' cannot enforce bounds"), std::string::npos)
        << e.what();
  }
  const ReferenceSystem reactor = reactor_system();
  MheOptions r;
  r.Q = reactor.Q;
  r.R = reactor.R;
  r.P0 = reactor.P0;
  r.x0 = reactor.x0_prior;
  r.solver = "test-dense";
  try {
    MovingHorizonEstimator mhe(reactor.model, r);
    ADD_FAILURE() << "a nonlinear model accepted by a linear solver";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("needs a linear model"), std::string::npos) << e.what();
  }
  r.solver = "no-such-solver";
  EXPECT_THROW(MovingHorizonEstimator(reactor.model, r), InvalidInput);
}

// window_start and windows_containing (engine/window_arrival.hpp) describe the windows the pass
// solves: sample k lies in exactly windows_containing(k) of them.
TEST(Windowing, WindowsContainingCountsTheWindowsOfEachSample) {
  for (const int N : {1, 3, 10})
    for (const int n : {1, 2, 5, 30}) {
      for (int k = 0; k < n; ++k) {
        int count = 0;
        for (int t = 0; t < n; ++t) count += window_start(t, N) <= k && k <= t;
        EXPECT_EQ(count, windows_containing(k, N, n)) << "N=" << N << " n=" << n << " k=" << k;
      }
    }
}

}  // namespace
