// The Riccati block recursion for linear windows without bounds against independent computations:
// a dense least-squares solve (column-pivoted QR) of the same window, CHOLMOD, and the Kalman filter
// (unbounded linear MHE equals it to rounding, docs/user-guide.md). Fixed-size blocks (the leak's
// 5×5, (3, 2), (2, 1)) and dynamic ones (nx = 4, ny = 3), missing measurements, long windows, a
// singular window, and a model that changes at the same address.
#include <gtest/gtest.h>

#include <algorithm>
#include <string>

#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/solvers/filter/kalman.hpp"
#include "bomhe/solvers/window/cholmod_window_solver.hpp"
#include "bomhe/solvers/window/full_information.hpp"
#include "bomhe/solvers/window/riccati_window_solver.hpp"
#include "support/random_systems.hpp"
#include "support/window_systems.hpp"

namespace {

using namespace bomhe;
namespace ts = bomhe::test_systems;

struct RiccatiCase {
  ts::System sys;
  ts::Data data;
  MeasurementData meas;
  Mat Q_inv;

  RiccatiCase(ts::System s, Rng& rng, int T, double p_missing, int all_missing)
      : sys(std::move(s)),
        data(ts::simulate(sys, rng, T, p_missing, all_missing)),
        meas(MeasurementData::build(data.y, sys.R)),
        Q_inv(sys.Q.inverse()) {}

  WindowProblem problem(int s, int t, const Vec& x_prior, const Mat& P_prior_inv) const {
    WindowProblem p;
    p.model = &sys.model;
    p.meas = &meas;
    p.u = &data.u;
    p.s = s;
    p.t = t;
    p.x_prior = x_prior;
    p.P_prior_inv = P_prior_inv;
    p.Q_inv = &Q_inv;
    return p;
  }
};

// Riccati's solution of window [s, t] against the dense QR solve and CHOLMOD.
// `dense`: also against the dense solve (O((nx·L)³): short windows only).
void expect_riccati_window_matches(const RiccatiCase& c, int s, int t, const Vec& x_prior, const Mat& P_prior,
                                   RiccatiWindowSolver& riccati, const std::string& where,
                                   bool dense = true) {
  const WindowProblem p = c.problem(s, t, x_prior, P_prior.inverse());
  WindowSolution r, ch;
  const WindowReport& report = riccati.solve(p, nullptr, r);
  ASSERT_TRUE(report.success) << where << ": " << report.reason;
  EXPECT_EQ(report.iterations, 1);
  EXPECT_EQ(report.reason, "");
  if (dense) {
    double dense_cost = 0.0;
    const Mat X = ts::dense_window_solution(c.sys.model, c.data.u, c.data.y, c.sys.R, c.sys.Q, P_prior,
                                            x_prior, s, t, &dense_cost);
    EXPECT_LT(ts::rel_error(r.x, X), 1e-9) << where;
    EXPECT_NEAR(r.cost, dense_cost, 1e-9 * std::max(1.0, dense_cost)) << where;
  }
  EXPECT_NEAR(r.cost, window_cost(p, r.x, r.w), 1e-12 * std::max(1.0, r.cost)) << where;
  CholmodWindowSolver cholmod;
  cholmod.solve(p, nullptr, ch);
  ASSERT_TRUE(ch.success) << where;
  // The same elimination order as CHOLMOD's LDLᵀ: equal to rounding.
  EXPECT_LT(ts::rel_error(r.x, ch.x), 1e-12) << where;
  // Scaled by the state: w can be exactly zero at the optimum (nothing observed after a stage).
  EXPECT_LE((r.w - ch.w).norm(), 1e-11 * std::max(1.0, ch.x.norm())) << where;
  EXPECT_NEAR(r.cost, ch.cost, 1e-12 * std::max(1.0, ch.cost)) << where;
}

class RiccatiSeeds : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(RiccatiSeeds, WindowsMatchDenseLeastSquaresAndCholmod) {
  Rng rng(GetParam());
  // (4, 3) takes the dynamic-size blocks, the others compile-time ones.
  const std::vector<std::array<int, 3>> shapes = {{4, 2, 3}, {3, 1, 2}, {2, 1, 1}, {5, 0, 5}};
  for (const auto& [nx, nu, ny] : shapes) {
    for (const double p_missing : {0.0, 0.3}) {
      const RiccatiCase c(ts::random_system(rng, nx, nu, ny), rng, 30, p_missing, 12);
      RiccatiWindowSolver riccati;
      for (const auto& [s, t] : std::vector<std::pair<int, int>>{{0, 0}, {0, 10}, {3, 4}, {9, 19}, {5, 30}}) {
        const Mat P_prior = ts::random_spd(rng, nx, 3.0);
        const Vec x_prior = c.data.x.col(s) + rng.normal(nx);
        expect_riccati_window_matches(c, s, t, x_prior, P_prior, riccati,
                                      "nx=" + std::to_string(nx) + " ny=" + std::to_string(ny) +
                                          " s=" + std::to_string(s) + " t=" + std::to_string(t) +
                                          " missing=" + std::to_string(p_missing));
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, RiccatiSeeds, ::testing::Values(1u, 2u, 3u));

TEST(RiccatiWindow, LongWindowsEqualCholmod) {
  Rng rng(21);
  const RiccatiCase c(ts::leak_system(), rng, 400, 0.1, 100);
  RiccatiWindowSolver riccati;
  // 401 states: the whole record, the full-information batch.
  expect_riccati_window_matches(c, 0, 400, c.sys.x0, c.sys.P0, riccati, "batch", false);
  expect_riccati_window_matches(c, 150, 350, c.data.x.col(150), c.sys.P0, riccati, "length 201", false);
  expect_riccati_window_matches(c, 300, 360, c.data.x.col(300), c.sys.P0, riccati, "length 61");
}

TEST(RiccatiWindow, CacheFollowsModelQAndWeightChanges) {
  Rng rng(31);
  RiccatiCase c(ts::random_system(rng), rng, 14, 0.1, -1);
  RiccatiWindowSolver riccati;
  const Mat P_prior = ts::random_spd(rng, 4, 2.0);
  const Vec x_prior = rng.normal(4);
  expect_riccati_window_matches(c, 2, 12, x_prior, P_prior, riccati, "first");
  const LinearModel& m = c.sys.model;
  c.sys.model = LinearModel(0.8 * m.A() + 0.05 * ts::random_matrix(rng, 4, 4), m.B(),
                            m.C() + 0.1 * ts::random_matrix(rng, 3, 4), m.c());  // same address
  expect_riccati_window_matches(c, 2, 12, x_prior, P_prior, riccati, "new model");
  c.sys.Q *= 2.5;
  c.Q_inv = c.sys.Q.inverse();  // same object, new values
  expect_riccati_window_matches(c, 2, 12, x_prior, P_prior, riccati, "new Q");
  c.sys.R *= 0.5;
  c.meas = MeasurementData::build(c.data.y, c.sys.R);  // same object, new weights
  expect_riccati_window_matches(c, 2, 12, x_prior, P_prior, riccati, "new R");
}

TEST(RiccatiWindow, NotPositiveDefiniteReportsFailureThenRecovers) {
  Rng rng(81);
  RiccatiCase c(ts::random_system(rng), rng, 12, 0.0, -1);
  c.data.y.rightCols(6).setConstant(std::numeric_limits<double>::quiet_NaN());  // samples 7..12 unobserved
  c.meas = MeasurementData::build(c.data.y, c.sys.R);
  RiccatiWindowSolver riccati;
  CholmodWindowSolver cholmod;
  WindowSolution r, ch;
  const Mat zero = Mat::Zero(4, 4);
  for (const auto& [s, t] : std::vector<std::pair<int, int>>{{8, 8}, {7, 12}}) {
    const WindowProblem p = c.problem(s, t, Vec::Zero(4), zero);
    EXPECT_NO_THROW(riccati.solve(p, nullptr, r));
    EXPECT_FALSE(r.success) << s << ".." << t;
    EXPECT_EQ(r.status, RiccatiWindowSolver::kNotPositiveDefinite);
    EXPECT_NE(r.reason.find("not positive definite"), std::string::npos) << r.reason;
    cholmod.solve(p, nullptr, ch);
    EXPECT_FALSE(ch.success);  // the same verdict as CHOLMOD's pivot test
  }
  const Mat P_prior = Mat::Identity(4, 4);
  expect_riccati_window_matches(c, 7, 12, Vec::Zero(4), P_prior, riccati, "recovered");
}

TEST(RiccatiWindow, RejectsNonLinearModelAndBadProblems) {
  Rng rng(91);
  const RiccatiCase c(ts::random_system(rng), rng, 10, 0.0, -1);
  RiccatiWindowSolver riccati;
  WindowSolution out;
  const Mat I = Mat::Identity(4, 4);
  const ts::OpaqueLinear opaque(c.sys.model);
  WindowProblem p = c.problem(0, 5, Vec::Zero(4), I);
  p.model = &opaque;
  try {
    riccati.solve(p, nullptr, out);
    ADD_FAILURE() << "a nonlinear model was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("RiccatiWindowSolver: the model is not linear"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(riccati.solve(c.problem(0, 11, Vec::Zero(4), I), nullptr, out), InvalidInput);  // past the end
  EXPECT_THROW(riccati.solve(c.problem(5, 4, Vec::Zero(4), I), nullptr, out), InvalidInput);   // t < s
  EXPECT_THROW(riccati.solve(c.problem(0, 5, Vec::Zero(3), I), nullptr, out), InvalidInput);
  EXPECT_THROW(riccati.solve(c.problem(0, 5, Vec::Zero(4), Mat::Identity(3, 3)), nullptr, out), InvalidInput);
  p = c.problem(0, 5, Vec::Zero(4), I);
  p.u = nullptr;
  EXPECT_THROW(riccati.solve(p, nullptr, out), InvalidInput);
  p = c.problem(0, 5, Vec::Constant(4, std::numeric_limits<double>::quiet_NaN()), I);
  EXPECT_THROW(riccati.solve(p, nullptr, out), InvalidInput);
}

// Unbounded linear MHE with every window by the Riccati recursion equals the Kalman filter to
// rounding, with and without missing measurements, and the automatic choice picks it.
TEST(RiccatiWindow, MhePassEqualsKalmanFilter) {
  for (const auto& [seed, missing] : std::vector<std::pair<std::uint64_t, double>>{{501, 0.0}, {502, 0.2}}) {
    const bomhe::testing::LinearCase lc = bomhe::testing::random_linear_case(seed, 4, 2, 3, 80, missing);
    const KalmanResult kf =
        kalman_filter(*lc.model, lc.record.u, lc.record.y,
                      KalmanOptions{lc.options.Q, lc.options.R, lc.options.P0, lc.options.x0});
    for (const char* solver : {"riccati", "automatic"}) {
      MheOptions o = lc.options;
      o.solver = solver;
      const MheResult r = MovingHorizonEstimator(lc.model, o).run(lc.record);
      EXPECT_LT(bomhe::testing::relative_difference(r.x_hat, kf.x_filtered), 1e-9) << solver;
      EXPECT_EQ(r.summary.windows_by("riccati"), lc.record.samples()) << solver;
      EXPECT_NEAR(r.neg_log_likelihood, kf.neg_log_likelihood, 1e-9 * std::abs(kf.neg_log_likelihood));
    }
  }
}

}  // namespace
