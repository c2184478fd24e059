#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cstring>
#include <thread>

#include "bomhe/solvers/filter/kalman.hpp"
#include "bomhe/solvers/window/cholmod_window_solver.hpp"
#include "bomhe/solvers/window/full_information.hpp"
#include "support/window_systems.hpp"

namespace {

using bomhe::CholmodWindowSolver;
using bomhe::InvalidInput;
using bomhe::LinearModel;
using bomhe::Mat;
using bomhe::MeasurementData;
using bomhe::Model;
using bomhe::Rng;
using bomhe::Vec;
using bomhe::WindowProblem;
using bomhe::WindowSolution;
using bomhe::test_systems::OpaqueLinear;
namespace ts = bomhe::test_systems;

// A record with everything a window needs, owned in one place.
struct WindowCase {
  ts::System sys;
  ts::Data data;
  MeasurementData meas;
  Mat Q_inv;

  WindowCase(ts::System s, Rng& rng, int T, double p_missing, int all_missing)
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

// Checks one CHOLMOD window solution against the dense QR reference and the generic window_cost.
void expect_matches_dense(const WindowCase& S, const WindowProblem& p, const Mat& P_prior,
                          const WindowSolution& out, const std::string& where) {
  ASSERT_TRUE(out.success) << where;
  EXPECT_EQ(out.iterations, 1);
  double dense_cost = 0.0;
  const Mat X = ts::dense_window_solution(S.sys.model, S.data.u, S.data.y, S.sys.R, S.sys.Q, P_prior,
                                          p.x_prior, p.s, p.t, &dense_cost);
  ASSERT_EQ(out.x.cols(), p.length());
  ASSERT_EQ(out.w.cols(), p.length() - 1);
  EXPECT_LT(ts::rel_error(out.x, X), 1e-9) << where;
  const LinearModel& m = S.sys.model;
  for (int j = 0; j + 1 < p.length(); ++j) {
    const Vec w = out.x.col(j + 1) - m.f(out.x.col(j), S.data.u.col(p.s + j));
    // Scaled by the state: w can be exactly zero at the optimum (nothing observed after j).
    EXPECT_LE((out.w.col(j) - w).norm(), 1e-12 * std::max(1.0, out.x.norm())) << where << " w_" << j;
  }
  EXPECT_NEAR(out.cost, dense_cost, 1e-9 * std::max(1.0, dense_cost)) << where;
  const double generic = bomhe::window_cost(p, out.x, out.w);
  EXPECT_NEAR(out.cost, generic, 1e-12 * std::max(1.0, generic)) << where;
}

class CholmodSeeds : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(CholmodSeeds, WindowsMatchDenseLeastSquares) {
  Rng sys_rng(GetParam());
  const std::vector<ts::System> systems{ts::random_system(sys_rng), ts::leak_system()};
  for (const ts::System& sys : systems) {
    for (const double p_missing : {0.0, 0.25}) {
      Rng rng(GetParam() * 7 + 1);
      const int T = 25;
      const WindowCase S(sys, rng, T, p_missing, p_missing > 0 ? 7 : -1);
      CholmodWindowSolver solver;
      WindowSolution out;
      for (const auto& [s, t] :
           std::vector<std::pair<int, int>>{{0, 0}, {0, 5}, {3, 13}, {7, 7}, {6, 8}, {15, 25}, {4, 14}}) {
        const Mat P_prior = ts::random_spd(rng, sys.model.nx(), 3.0);
        const Vec x_prior = S.data.x.col(s) + rng.normal(sys.model.nx());
        const WindowProblem p = S.problem(s, t, x_prior, P_prior.inverse());
        solver.solve(p, nullptr, out);
        expect_matches_dense(
            S, p, P_prior, out,
            "s=" + std::to_string(s) + " t=" + std::to_string(t) + " p_missing=" + std::to_string(p_missing));
      }
      // Lengths 1, 6, 11, 1, 3, 11, 11: four distinct lengths, four analyses.
      EXPECT_EQ(solver.symbolic_analyses(), 4u);
    }
  }
}

TEST_P(CholmodSeeds, SlidingWindowsAnalyseOncePerLength) {
  Rng rng(GetParam() + 50);
  const WindowCase S(ts::leak_system(), rng, 40, 0.15, 20);
  const int N = 10;
  CholmodWindowSolver solver;
  WindowSolution out;
  for (int pass = 0; pass < 2; ++pass) {
    for (int t = 0; t <= 40; ++t) {
      const int s = std::max(0, t - N);
      const Mat P_prior = 10.0 * Mat::Identity(5, 5);
      const WindowProblem p = S.problem(s, t, S.data.x.col(s), P_prior.inverse());
      solver.solve(p, nullptr, out);
      expect_matches_dense(S, p, P_prior, out, "t=" + std::to_string(t));
    }
  }
  EXPECT_EQ(solver.symbolic_analyses(), static_cast<std::size_t>(N + 1));
}

INSTANTIATE_TEST_SUITE_P(Seeds, CholmodSeeds, ::testing::Values(1u, 2u, 3u));

// The per-model cache must follow value changes: a new model, Q⁻¹ edited in place, new weights.
TEST(CholmodWindow, CacheFollowsModelQAndWeightChanges) {
  Rng rng(61);
  WindowCase S(ts::random_system(rng), rng, 20, 0.2, 4);
  CholmodWindowSolver solver;
  WindowSolution out;
  const Mat P_prior = ts::random_spd(rng, 4, 2.0);
  const Vec x_prior = rng.normal(4);
  solver.solve(S.problem(2, 12, x_prior, P_prior.inverse()), nullptr, out);
  expect_matches_dense(S, S.problem(2, 12, x_prior, P_prior.inverse()), P_prior, out, "first");

  const LinearModel& m = S.sys.model;
  S.sys.model = LinearModel(0.8 * m.A() + 0.05 * ts::random_matrix(rng, 4, 4), m.B(),
                            m.C() + 0.1 * ts::random_matrix(rng, 3, 4), m.c());
  solver.solve(S.problem(2, 12, x_prior, P_prior.inverse()), nullptr, out);
  expect_matches_dense(S, S.problem(2, 12, x_prior, P_prior.inverse()), P_prior, out, "new model");

  S.sys.Q *= 2.5;
  S.Q_inv = S.sys.Q.inverse();  // same object, new values
  solver.solve(S.problem(2, 12, x_prior, P_prior.inverse()), nullptr, out);
  expect_matches_dense(S, S.problem(2, 12, x_prior, P_prior.inverse()), P_prior, out, "new Q");

  S.sys.R = ts::random_spd(rng, 3, 0.7);
  S.meas = MeasurementData::build(S.data.y, S.sys.R);  // same object, new weights
  solver.solve(S.problem(2, 12, x_prior, P_prior.inverse()), nullptr, out);
  expect_matches_dense(S, S.problem(2, 12, x_prior, P_prior.inverse()), P_prior, out, "new R");
  EXPECT_EQ(solver.symbolic_analyses(), 1u);
}

// Full information over 0..T is the RTS smoother; its last state the filter's x̂_{T|T}; and the
// filter's x̂_{t|t} is the last state of the batch problem over 0..t, for every t.
TEST(CholmodWindow, BatchEqualsRtsSmootherAndFilter) {
  for (std::uint64_t seed : {71u, 72u, 73u}) {
    Rng rng(seed);
    const std::vector<ts::System> systems{ts::random_system(rng), ts::leak_system()};
    for (const ts::System& sys : systems) {
      const int T = 30;
      const WindowCase S(sys, rng, T, 0.2, 9);
      const bomhe::KalmanOptions opt{sys.Q, sys.R, sys.P0, sys.x0};
      const bomhe::SmootherResult rts = bomhe::rts_smoother(sys.model, S.data.u, S.data.y, opt);
      const bomhe::KalmanResult kf = bomhe::kalman_filter(sys.model, S.data.u, S.data.y, opt);

      const WindowSolution batch =
          bomhe::solve_full_information(sys.model, S.meas, S.data.u, sys.x0, sys.P0, sys.Q);
      ASSERT_TRUE(batch.success);
      ASSERT_EQ(batch.x.cols(), T + 1);
      EXPECT_LT(ts::rel_error(batch.x, rts.x_smoothed), 1e-9) << "seed " << seed;
      EXPECT_LT(ts::rel_error(batch.x.col(T), kf.x_filtered.col(T)), 1e-9);

      CholmodWindowSolver solver;
      WindowSolution out;
      const Mat P0_inv = sys.P0.inverse();
      for (int t = 0; t <= T; ++t) {
        solver.solve(bomhe::full_information_problem(sys.model, S.meas, S.data.u, sys.x0, P0_inv, S.Q_inv, t),
                     nullptr, out);
        ASSERT_TRUE(out.success);
        EXPECT_LT(ts::rel_error(out.x.col(t), kf.x_filtered.col(t)), 1e-9) << "t = " << t;
      }
    }
  }
}

TEST(CholmodWindow, FullInformationRejectsBadInput) {
  Rng rng(75);
  const WindowCase S(ts::random_system(rng), rng, 10, 0.0, -1);
  const Mat I = Mat::Identity(4, 4);
  EXPECT_THROW(bomhe::full_information_problem(S.sys.model, S.meas, S.data.u, S.sys.x0, I, S.Q_inv, 11),
               InvalidInput);
  EXPECT_THROW(bomhe::full_information_problem(S.sys.model, S.meas, S.data.u, Vec::Zero(3), I, S.Q_inv),
               InvalidInput);
  EXPECT_THROW(bomhe::solve_full_information(S.sys.model, S.meas, S.data.u, S.sys.x0, -I, S.sys.Q),
               InvalidInput);
}

TEST(CholmodWindow, NotPositiveDefiniteReportsFailure) {
  Rng rng(81);
  ts::System sys = ts::random_system(rng);
  WindowCase S(sys, rng, 12, 0.0, -1);
  S.data.y.rightCols(6).setConstant(std::numeric_limits<double>::quiet_NaN());  // samples 7..12 unobserved
  S.meas = MeasurementData::build(S.data.y, sys.R);
  CholmodWindowSolver solver;
  WindowSolution out;
  const Mat zero = Mat::Zero(4, 4);
  for (const auto& [s, t] : std::vector<std::pair<int, int>>{{8, 8}, {7, 12}}) {
    EXPECT_NO_THROW(solver.solve(S.problem(s, t, Vec::Zero(4), zero), nullptr, out));
    EXPECT_FALSE(out.success) << s << ".." << t;
    EXPECT_NE(out.status, 0);
    EXPECT_GT(out.reason.size(), 0u);
  }
  // The same lengths still solve once the problem is well posed.
  const Mat P_prior = Mat::Identity(4, 4);
  solver.solve(S.problem(7, 12, Vec::Zero(4), P_prior), nullptr, out);
  EXPECT_TRUE(out.success);
  EXPECT_EQ(out.status, 0);
  EXPECT_EQ(out.reason, "");
  expect_matches_dense(S, S.problem(7, 12, Vec::Zero(4), P_prior), P_prior, out, "recovered");
}

TEST(CholmodWindow, RejectsNonLinearModelAndBadProblems) {
  Rng rng(91);
  const WindowCase S(ts::random_system(rng), rng, 10, 0.0, -1);
  CholmodWindowSolver solver;
  WindowSolution out;
  const Mat I = Mat::Identity(4, 4);
  const OpaqueLinear opaque(S.sys.model);
  WindowProblem p = S.problem(0, 5, Vec::Zero(4), I);
  p.model = &opaque;
  EXPECT_THROW(solver.solve(p, nullptr, out), InvalidInput);
  try {
    solver.solve(p, nullptr, out);
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("not linear"), std::string::npos) << e.what();
  }
  p = S.problem(0, 11, Vec::Zero(4), I);
  EXPECT_THROW(solver.solve(p, nullptr, out), InvalidInput);  // past the record
  p = S.problem(5, 4, Vec::Zero(4), I);
  EXPECT_THROW(solver.solve(p, nullptr, out), InvalidInput);  // t < s
  p = S.problem(0, 5, Vec::Zero(3), I);
  EXPECT_THROW(solver.solve(p, nullptr, out), InvalidInput);
  p = S.problem(0, 5, Vec::Zero(4), Mat::Identity(3, 3));
  EXPECT_THROW(solver.solve(p, nullptr, out), InvalidInput);
  p = S.problem(0, 5, Vec::Zero(4), I);
  p.meas = nullptr;
  EXPECT_THROW(solver.solve(p, nullptr, out), InvalidInput);
  p = S.problem(0, 5, Vec::Zero(4), I);
  p.u = nullptr;
  EXPECT_THROW(solver.solve(p, nullptr, out), InvalidInput);
  p = S.problem(0, 5, Vec::Constant(4, std::numeric_limits<double>::quiet_NaN()), I);
  EXPECT_THROW(solver.solve(p, nullptr, out), InvalidInput);
}

// One solver per thread, both threads solving at the same time, must give the single-threaded
// results bit for bit.
TEST(CholmodWindow, TwoSolversInTwoThreads) {
  Rng rng(101);
  const WindowCase A(ts::leak_system(), rng, 60, 0.1, 30);
  const WindowCase B(ts::random_system(rng), rng, 60, 0.1, 12);
  const auto run = [](const WindowCase& S, int passes) {
    CholmodWindowSolver solver;
    WindowSolution out;
    Mat estimates(S.sys.model.nx(), 61);
    const Mat P_prior_inv = S.sys.P0.inverse();
    for (int pass = 0; pass < passes; ++pass)
      for (int t = 0; t <= 60; ++t) {
        const int s = std::max(0, t - 10);
        solver.solve(S.problem(s, t, S.data.x.col(s), P_prior_inv), nullptr, out);
        if (out.success)
          estimates.col(t) = out.x.col(out.x.cols() - 1);
        else
          estimates.col(t).setConstant(std::numeric_limits<double>::quiet_NaN());
      }
    return estimates;
  };
  const Mat refA = run(A, 1), refB = run(B, 1);
  Mat gotA, gotB;
  std::thread ta([&] { gotA = run(A, 40); });
  std::thread tb([&] { gotB = run(B, 40); });
  ta.join();
  tb.join();
  EXPECT_EQ(gotA, refA);
  EXPECT_EQ(gotB, refB);
}

}  // namespace
