// Seeded accuracy studies of MHE on the reference systems (SPEC §6).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "bomhe/solvers/filter/kalman.hpp"

using namespace bomhe;

namespace {

// Raw-measurement "estimate" of the states that are measured directly (C = I for the leak).
double raw_mae(const Record& r, const std::vector<int>& states) {
  return mean_absolute_error(r.x, r.y, states);
}

TEST(AccuracyLeak, MheTrueBeatsRawMeasurementsOnEverySeed) {
  const ReferenceSystem sys = leak_system();
  double sum_mhe = 0, sum_raw = 0;
  const int seeds = 10;
  for (int seed = 1; seed <= seeds; ++seed) {
    const Record rec = simulate(sys, static_cast<std::uint64_t>(seed));
    MovingHorizonEstimator mhe(sys.model, estimator_options(sys));
    const MheResult r = mhe.run(rec);
    const double m = mean_absolute_error(rec.x, r.x_hat, sys.mae_states);
    const double raw = raw_mae(rec, sys.mae_states);
    std::printf("leak seed %2d: MAE(x3,x5) MHE-TRUE %.3f, raw measurements %.3f\n", seed, m, raw);
    EXPECT_LT(m, 0.95 * raw) << "seed " << seed;
    sum_mhe += m;
    sum_raw += raw;
  }
  std::printf("leak mean over %d seeds: MHE-TRUE %.3f, raw %.3f (independent check: 1.49 vs 1.93)\n", seeds,
              sum_mhe / seeds, sum_raw / seeds);
  EXPECT_LT(sum_mhe / seeds, 0.85 * sum_raw / seeds);
}

TEST(AccuracyReactor, ConstrainedMheStaysFeasibleAndBeatsTheEkf) {
  const ReferenceSystem sys = reactor_system();
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const Record rec = simulate(sys, seed);
    const MheOptions o = estimator_options(sys);  // with the reactor's bounds c >= 0
    ASSERT_TRUE(o.bounds.any());
    MovingHorizonEstimator mhe(sys.model, o);
    const MheResult r = mhe.run(rec);
    const KalmanResult ekf =
        kalman_filter(*sys.model, rec.u, rec.y, KalmanOptions{sys.Q, sys.R, sys.P0, sys.x0_prior});
    const int n = rec.samples();
    const int half = n / 2;
    auto tail_mae = [&](const Mat& est) {
      return mean_absolute_error(rec.x.rightCols(half + 1), est.rightCols(half + 1), sys.mae_states);
    };
    const double m = tail_mae(r.x_hat), e = tail_mae(ekf.x_filtered);
    int ekf_negative = 0;
    for (int k = half; k < n; ++k) ekf_negative += ekf.x_filtered.col(k).minCoeff() < 0.0;
    std::printf(
        "reactor seed %llu: MAE last half: constrained MHE %.4f, EKF %.4f; EKF negative at %d of %d steps;"
        " %d SQP, %d Ipopt windows, %d failed\n",
        static_cast<unsigned long long>(seed), m, e, ekf_negative, n - half, r.summary.windows_by("sqp"),
        r.summary.windows_by("ipopt"), r.summary.failed_windows);
    EXPECT_GE(r.x_hat.minCoeff(), -1e-8);
    EXPECT_LE(m, 0.1 * e);
    EXPECT_EQ(r.summary.failed_windows, 0);
  }
}

// Issue 11: constrained MHE on the SQP path against the Ipopt path over seeds (last-60 MAE, never
// negative) and the EKF. BOMHE_REACTOR_SEEDS=40 gives the 40-seed run reported in docs/results.md.
TEST(AccuracyReactor, SqpPathMatchesIpoptOverSeeds) {
  const ReferenceSystem sys = reactor_system();
  const char* env = std::getenv("BOMHE_REACTOR_SEEDS");
  const int seeds = env ? std::max(1, std::atoi(env)) : 10;
  double sum_sqp = 0, sum_ipopt = 0, sum_ekf = 0, max_diff = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    const Record rec = simulate(sys, static_cast<std::uint64_t>(seed));
    MheOptions o = estimator_options(sys);
    o.solver = "sqp";
    const MheResult q = MovingHorizonEstimator(sys.model, o).run(rec);
    o.solver = "ipopt";
    const MheResult i = MovingHorizonEstimator(sys.model, o).run(rec);
    const KalmanResult ekf =
        kalman_filter(*sys.model, rec.u, rec.y, KalmanOptions{sys.Q, sys.R, sys.P0, sys.x0_prior});
    const int last = 60;
    auto tail_mae = [&](const Mat& est) {
      return mean_absolute_error(rec.x.rightCols(last + 1), est.rightCols(last + 1), sys.mae_states);
    };
    const double mq = tail_mae(q.x_hat), mi = tail_mae(i.x_hat), me = tail_mae(ekf.x_filtered);
    sum_sqp += mq;
    sum_ipopt += mi;
    sum_ekf += me;
    max_diff = std::max(max_diff, (q.x_hat - i.x_hat).cwiseAbs().maxCoeff());
    EXPECT_GE(q.x_hat.minCoeff(), 0.0) << "seed " << seed;
    EXPECT_EQ(q.summary.failed_windows, 0) << "seed " << seed;
    EXPECT_NEAR(mq, mi, 1e-6) << "seed " << seed;
  }
  std::printf("reactor %d seeds, last-60 MAE: SQP %.5f, Ipopt %.5f, EKF %.4f; max |x_sqp - x_ipopt| %.2e\n",
              seeds, sum_sqp / seeds, sum_ipopt / seeds, sum_ekf / seeds, max_diff);
  EXPECT_LT(sum_sqp / seeds, 0.01);
  EXPECT_GT(sum_ekf / seeds, 0.1);
}

TEST(AccuracyHeat, LinearisedTrueModelEqualsExactModelMhe) {
  // The heat system is affine, so MHE-TRUE (true model linearised at each estimate) is exact.
  const ReferenceSystem sys = heat_system();
  const Record rec = simulate(sys, 5);
  MheOptions o = estimator_options(sys);
  MovingHorizonEstimator exact(sys.model, o);
  const MheResult a = exact.run(rec);
  o.linearize = true;
  MovingHorizonEstimator linearised(sys.model, o);
  const MheResult b = linearised.run(rec);
  MovingHorizonEstimator affine(sys.linear, estimator_options(sys));
  const MheResult c = affine.run(rec);
  const double scale = a.x_hat.cwiseAbs().maxCoeff();
  EXPECT_LT((a.x_hat - b.x_hat).cwiseAbs().maxCoeff() / scale, 1e-7);
  EXPECT_LT((a.x_hat - c.x_hat).cwiseAbs().maxCoeff() / scale, 1e-7);
  const double mae = mean_absolute_error(rec.x, c.x_hat, sys.mae_states);
  std::printf("heat seed 5: MAE(x1,x3) exact-model MHE %.3f\n", mae);
  EXPECT_LT(mae, 2.0);
}

}  // namespace
