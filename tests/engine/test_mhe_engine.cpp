// The moving horizon estimator against independent references: the Kalman filter (exact for a
// linear model without bounds, SPEC §2), Ipopt vs CHOLMOD, bounds, fallbacks and bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <string>

#include "bomhe/engine/linear_mhe_pass.hpp"
#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/random.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "bomhe/solvers/filter/kalman.hpp"
#include "support/random_systems.hpp"

using namespace bomhe;
using bomhe::testing::LinearCase;
using bomhe::testing::random_linear_case;
using bomhe::testing::relative_difference;

namespace {

KalmanResult kalman_of(const LinearCase& lc) {
  return kalman_filter(*lc.model, lc.record.u, lc.record.y,
                       KalmanOptions{lc.options.Q, lc.options.R, lc.options.P0, lc.options.x0});
}

MheResult mhe_of(const LinearCase& lc, const std::string& solver,
                 ArrivalUpdate arrival = ArrivalUpdate::filtering) {
  MheOptions opt = lc.options;
  opt.solver = solver;
  opt.arrival = arrival;
  MovingHorizonEstimator mhe(lc.model, opt);
  return mhe.run(lc.record);
}

class MheEqualsKalman : public ::testing::TestWithParam<int> {};

// The automatic choice (the Riccati recursion) and CHOLMOD by name.
TEST_P(MheEqualsKalman, DirectSolverPathsEqualKalmanFilterToRounding) {
  const LinearCase lc = random_linear_case(100 + GetParam());
  const KalmanResult kf = kalman_of(lc);
  for (const std::string solver : {"automatic", "cholmod"}) {
    const MheResult r = mhe_of(lc, solver);
    EXPECT_LT(relative_difference(r.x_hat, kf.x_filtered), 1e-9) << solver;
    EXPECT_EQ(r.summary.windows_by(solver == "automatic" ? "riccati" : "cholmod"), lc.record.samples());
    EXPECT_NEAR(r.neg_log_likelihood, kf.neg_log_likelihood, 1e-9 * std::abs(kf.neg_log_likelihood));
    EXPECT_TRUE(std::isfinite(r.total_cost));
  }
}

TEST_P(MheEqualsKalman, IpoptPathEqualsKalmanFilter) {
  const LinearCase lc = random_linear_case(200 + GetParam(), 3, 1, 2, 25);
  const KalmanResult kf = kalman_of(lc);
  const MheResult r = mhe_of(lc, "ipopt");
  EXPECT_LT(relative_difference(r.x_hat, kf.x_filtered), 1e-8);
  EXPECT_EQ(r.summary.windows_by("ipopt"), lc.record.samples());
  EXPECT_EQ(r.summary.failed_windows, 0);
  const MheResult c = mhe_of(lc, "cholmod");
  for (int t = 0; t < lc.record.samples(); ++t)
    EXPECT_NEAR(r.window_cost[t], c.window_cost[t], 1e-8 * std::max(1.0, std::abs(c.window_cost[t])));
}

TEST_P(MheEqualsKalman, MissingMeasurementsStillMatchKalman) {
  const LinearCase lc = random_linear_case(300 + GetParam(), 4, 2, 3, 50, 0.2);
  const KalmanResult kf = kalman_of(lc);
  const MheResult r = mhe_of(lc, "automatic");
  EXPECT_LT(relative_difference(r.x_hat, kf.x_filtered), 1e-9);
  EXPECT_NEAR(r.neg_log_likelihood, kf.neg_log_likelihood, 1e-8 * std::abs(kf.neg_log_likelihood));
}

TEST_P(MheEqualsKalman, FastPassEqualsEstimator) {
  const LinearCase lc = random_linear_case(400 + GetParam(), 4, 2, 3, 70, 0.1);
  const MheResult r = mhe_of(lc, "automatic");
  LinearMhePass pass(lc.record, lc.options);
  for (int repeat = 0; repeat < 2; ++repeat) {  // the reused workspace gives the same answer
    const PassOutput& p = pass.evaluate(*lc.model);
    EXPECT_LT(relative_difference(p.x_hat, r.x_hat), 1e-10);
    EXPECT_LT(relative_difference(p.window_cost, r.window_cost), 1e-10);
    EXPECT_NEAR(p.total_cost, r.total_cost, 1e-10 * std::abs(r.total_cost));
    EXPECT_NEAR(p.neg_log_likelihood, r.neg_log_likelihood, 1e-9 * std::abs(r.neg_log_likelihood));
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, MheEqualsKalman, ::testing::Range(0, 4));

TEST(Mhe, OnlineStepEqualsRun) {
  const LinearCase lc = random_linear_case(7, 3, 1, 2, 80);
  const MheResult r = mhe_of(lc, "automatic");
  MheOptions opt = lc.options;
  MovingHorizonEstimator online(lc.model, opt);
  for (int k = 0; k < lc.record.samples(); ++k) {
    const Vec xk = online.step(lc.record.y.col(k), lc.record.u.col(k));
    ASSERT_LT(relative_difference(xk, r.x_hat.col(k)), 1e-12) << "k=" << k;
  }
  EXPECT_EQ(online.time(), lc.record.samples());
  EXPECT_NEAR(online.result().total_cost, r.total_cost, 1e-12 * std::abs(r.total_cost));
}

TEST(Mhe, InactiveBoundsGiveTheUnboundedSolution) {
  const LinearCase lc = random_linear_case(11, 3, 1, 2, 40);
  const MheResult free = mhe_of(lc, "automatic");
  MheOptions opt = lc.options;
  opt.bounds.x_lo = Vec::Constant(3, -1e3);
  opt.bounds.x_hi = Vec::Constant(3, 1e3);
  MovingHorizonEstimator mhe(lc.model, opt);
  const MheResult bounded = mhe.run(lc.record);
  EXPECT_LT(relative_difference(bounded.x_hat, free.x_hat), 1e-12);
  EXPECT_EQ(bounded.summary.windows_by("qp"), lc.record.samples());  // the QP's unconstrained step kept
  for (const WindowStats& w : bounded.windows) EXPECT_EQ(w.iterations, 1);
  // Forced through Ipopt the inactive bounds give the same answer too.
  opt.solver = "ipopt";
  MovingHorizonEstimator ip(lc.model, opt);
  EXPECT_LT(relative_difference(ip.run(lc.record).x_hat, free.x_hat), 1e-7);
}

TEST(Mhe, ActiveBoundsHoldOnTheQpPathAndCountEachWindowOnce) {
  const LinearCase lc = random_linear_case(12, 3, 1, 2, 40);
  const MheResult free = mhe_of(lc, "automatic");
  MheOptions opt = lc.options;
  // Clip the first state just below its largest estimates: active in some windows, not in others.
  Vec row = free.x_hat.row(0).transpose();
  std::sort(row.data(), row.data() + row.size());
  const double cap = row[row.size() * 9 / 10];
  opt.bounds.x_lo = Vec::Constant(3, -std::numeric_limits<double>::infinity());
  opt.bounds.x_hi = Vec::Constant(3, std::numeric_limits<double>::infinity());
  opt.bounds.x_hi[0] = cap;
  MovingHorizonEstimator mhe(lc.model, opt);
  const MheResult r = mhe.run(lc.record);
  EXPECT_EQ(r.summary.windows_by("qp"), lc.record.samples());
  EXPECT_EQ(r.summary.failed_windows, 0);
  EXPECT_EQ(r.summary.fallback_windows, 0);
  int interior = 0;  // windows where the bound was active: more than the unconstrained step
  for (const WindowStats& w : r.windows) interior += w.iterations > 1;
  EXPECT_GT(interior, 0);
  EXPECT_LE(r.x_hat.row(0).maxCoeff(), cap + 1e-8);
}

TEST(Mhe, FailedWindowFallsBackToPredictionAndRunContinues) {
  const LinearCase lc = random_linear_case(13, 3, 1, 2, 20);
  MheOptions opt = lc.options;
  opt.solver = "ipopt";
  opt.ipopt.max_iter = 0;  // Ipopt cannot converge in zero iterations
  MovingHorizonEstimator mhe(lc.model, opt);
  const MheResult r = mhe.run(lc.record);
  EXPECT_EQ(r.x_hat.cols(), lc.record.samples());
  EXPECT_GT(r.summary.failed_windows, 0);
  EXPECT_TRUE(std::isnan(r.total_cost));
  EXPECT_TRUE(r.x_hat.allFinite());
  // The first window falls back to the prior mean itself.
  if (!r.windows[0].success) {
    EXPECT_LT(relative_difference(r.x_hat.col(0), opt.x0), 1e-15);
  }
}

TEST(Mhe, DivergedEstimateFailsWindowsAndTheRunCompletes) {
  // x_{k+1} = 1e200 x_k overflows the prediction within a few samples.
  auto model = std::make_shared<LinearModel>(Mat::Constant(1, 1, 1e200), Mat(), Mat::Identity(1, 1));
  MheOptions opt;
  opt.horizon = 2;
  opt.Q = opt.R = opt.P0 = Mat::Identity(1, 1);
  opt.x0 = Vec::Ones(1);
  Record rec;
  rec.y = Mat::Ones(1, 8);
  MovingHorizonEstimator mhe(model, opt);
  const MheResult r = mhe.run(rec);
  EXPECT_GT(r.summary.failed_windows, 0);
  EXPECT_EQ(r.x_hat.cols(), rec.samples());  // the run completes instead of throwing
  EXPECT_TRUE(std::isnan(r.total_cost));
}

TEST(Mhe, SmoothingAndFixedArrivalRunAndAgreeWhileTheWindowGrows) {
  const LinearCase lc = random_linear_case(14, 3, 1, 2, 40);
  const MheResult f = mhe_of(lc, "automatic");
  const MheResult s = mhe_of(lc, "automatic", ArrivalUpdate::smoothing);
  const MheResult x = mhe_of(lc, "automatic", ArrivalUpdate::fixed);
  const int N = lc.options.horizon;
  EXPECT_LT(relative_difference(s.x_hat.leftCols(N + 1), f.x_hat.leftCols(N + 1)), 1e-12);
  EXPECT_LT(relative_difference(x.x_hat.leftCols(N + 1), f.x_hat.leftCols(N + 1)), 1e-12);
  EXPECT_GT(relative_difference(x.x_hat, f.x_hat), 1e-6);  // the fixed weight is a different estimator
  EXPECT_TRUE(s.x_hat.allFinite());
}

TEST(Mhe, MetricsFollowTheirDefinitions) {
  Mat truth(2, 3), est(2, 3);
  truth << 0, 1, 2, 0, 3, 4;
  est << 9, 2, 0, 9, 3, 5;
  EXPECT_DOUBLE_EQ(mean_absolute_error(truth, est), (1.0 + 2.0 + 0.0 + 1.0) / 4.0);  // t = 0 excluded
  EXPECT_DOUBLE_EQ(mean_absolute_error(truth, est, {1}), 0.5);
  EXPECT_DOUBLE_EQ(root_mean_square_error(truth, est, {0}), std::sqrt((1.0 + 4.0) / 2.0));
  EXPECT_THROW(mean_absolute_error(truth, est, {2}), InvalidInput);
}

// Bad input is rejected with a message naming the problem.
void expect_invalid(const std::function<void()>& f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no exception; expected one mentioning '" << needle << "'";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(MheBadInput, RejectedWithClearMessages) {
  const LinearCase lc = random_linear_case(15, 3, 1, 2, 10);
  auto make = [&](MheOptions o) { MovingHorizonEstimator m(lc.model, std::move(o)); };
  MheOptions o = lc.options;
  o.Q(0, 1) += 1.0;  // not symmetric
  expect_invalid([&] { make(o); }, "Q");
  o = lc.options;
  o.R = -o.R;
  expect_invalid([&] { make(o); }, "positive definite");
  o = lc.options;
  o.P0 = Mat::Identity(2, 2);
  expect_invalid([&] { make(o); }, "P0");
  o = lc.options;
  o.horizon = 0;
  expect_invalid([&] { make(o); }, "horizon");
  o = lc.options;
  o.x0 = Vec::Zero(5);
  expect_invalid([&] { make(o); }, "x0");
  o = lc.options;
  o.bounds.x_lo = Vec::Constant(3, 1.0);
  o.bounds.x_hi = Vec::Constant(3, 0.0);
  expect_invalid([&] { make(o); }, "exceeds");

  MovingHorizonEstimator mhe(lc.model, lc.options);
  Record empty;
  expect_invalid([&] { mhe.run(empty); }, "empty");
  Record nan_u = lc.record;
  nan_u.u(0, 3) = std::numeric_limits<double>::quiet_NaN();
  expect_invalid([&] { mhe.run(nan_u); }, "u1");
  Record wrong = lc.record;
  wrong.y = Mat::Zero(5, wrong.y.cols());
  expect_invalid([&] { mhe.run(wrong); }, "outputs");
  expect_invalid([&] { mhe.step(Vec::Zero(7), Vec::Zero(1)); }, "measurement");
  expect_invalid([&] { mhe.step(Vec::Zero(2), Vec::Zero(3)); }, "input");
  expect_invalid([&] { MovingHorizonEstimator m(nullptr, lc.options); }, "null");
}

}  // namespace

namespace {

// Issue "CHOLMOD batch solver": CHOLMOD and Ipopt give the same window solutions and J'_t to 1e-8
// relative on the leak and heat systems, with and without missing measurements.
void expect_cholmod_equals_ipopt(const ReferenceSystem& sys, double missing, std::uint64_t seed) {
  Record rec = simulate(sys, seed);
  Rng rng(seed + 1000);
  for (Eigen::Index k = 0; k < rec.y.cols(); ++k)
    for (Eigen::Index i = 0; i < rec.y.rows(); ++i)
      if (rng.uniform() < missing) rec.y(i, k) = std::numeric_limits<double>::quiet_NaN();
  MheOptions opt = estimator_options(sys);
  opt.solver = "cholmod";
  const MheResult c = MovingHorizonEstimator(sys.linear, opt).run(rec);
  opt.solver = "ipopt";
  const MheResult i = MovingHorizonEstimator(sys.linear, opt).run(rec);
  ASSERT_EQ(i.summary.failed_windows, 0);
  EXPECT_EQ(c.summary.windows_by("cholmod"), rec.samples());
  EXPECT_EQ(i.summary.windows_by("ipopt"), rec.samples());
  const double scale = std::max(1.0, c.x_hat.cwiseAbs().maxCoeff());
  EXPECT_LT((c.x_hat - i.x_hat).cwiseAbs().maxCoeff() / scale, 1e-8) << sys.name;
  for (int t = 0; t < rec.samples(); ++t)
    EXPECT_NEAR(i.window_cost[t], c.window_cost[t], 1e-8 * std::max(1.0, std::abs(c.window_cost[t])))
        << sys.name << " t=" << t;
}

TEST(CholmodEqualsIpopt, LeakWithAndWithoutMissingMeasurements) {
  expect_cholmod_equals_ipopt(leak_system(), 0.0, 1);
  expect_cholmod_equals_ipopt(leak_system(), 0.15, 2);
}

TEST(CholmodEqualsIpopt, HeatWithAndWithoutMissingMeasurements) {
  expect_cholmod_equals_ipopt(heat_system(), 0.0, 3);
  expect_cholmod_equals_ipopt(heat_system(), 0.15, 4);
}

}  // namespace
