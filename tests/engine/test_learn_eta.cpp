// LearnEta with an injected clock: the estimate follows the measured iteration times (t = a + b n²,
// recovered exactly from exact data), covers the refinement, and is checked against the true
// remaining time of a simulated run.
#include <gtest/gtest.h>

#include <cmath>

#include "bomhe/engine/learn_eta.hpp"

namespace bomhe {
namespace {

struct FakeClock {
  double now = 100.0;
  LearnEta::Clock fn() {
    return [this] { return now; };
  }
};

TEST(LearnEta, RecoversQuadraticIterationTimesAndPredictsTheRemainder) {
  FakeClock clock;
  const int budget = 60, n0 = 10, refine = 40;
  LearnEta eta(budget, refine, clock.fn());
  EXPECT_TRUE(std::isnan(eta.remaining()));
  auto cost = [](int n) { return n < 10 ? 0.05 : 0.2 + 1e-3 * n * n; };
  double total_bo = 0.0;
  for (int n = 0; n < budget; ++n) total_bo += cost(n);
  double spent = 0.0;
  for (int n = 0; n < 40; ++n) {
    clock.now += cost(n);
    spent += cost(n);
    eta.observe(n, false, n >= n0, 0.04);
    // The design's durations say nothing about the model-based iterations: unknown until one is timed.
    if (n == n0 - 1) {
      EXPECT_TRUE(std::isnan(eta.remaining_bo()));
    }
  }
  EXPECT_NEAR(eta.iteration_seconds(50), cost(50), 1e-9);
  EXPECT_NEAR(eta.remaining_bo(), total_bo - spent, 1e-9);
  // Before the refinement started: the measured objective time (0.04 s) per refinement evaluation.
  EXPECT_NEAR(eta.remaining_refinement(), 0.04 * refine, 1e-12);
  EXPECT_NEAR(eta.elapsed(), spent, 1e-9);
  // A constant-rate guess (elapsed / done × left) would be far off: the remainder costs more per step.
  EXPECT_GT(eta.remaining_bo(), 1.5 * spent / 40 * 20);
  for (int n = 40; n < budget; ++n) {
    clock.now += cost(n);
    eta.observe(n, false, true, 0.04);
  }
  EXPECT_EQ(eta.remaining_bo(), 0.0);
  // Refinement evaluations measured at 0.03 s: the estimate switches to them.
  for (int k = 0; k < 10; ++k) {
    clock.now += 0.03;
    eta.observe(budget + k, true, false, 0.03);
  }
  EXPECT_NEAR(eta.remaining_refinement(), 0.03 * (refine - 10), 1e-9);
  EXPECT_NEAR(eta.remaining(), 0.03 * 30, 1e-9);
}

TEST(LearnEta, NoisyTimesGiveAnEstimateCloseToTheTruth) {
  FakeClock clock;
  const int budget = 200;
  LearnEta eta(budget, 0, clock.fn());
  // Bursty: a hyperparameter fit every 8th iteration costs 5× an ordinary one.
  auto cost = [](int n) { return (n % 8 == 0 ? 5.0 : 1.0) * (0.01 + 2e-6 * n * n); };
  double truth = 0.0;
  for (int n = 100; n < budget; ++n) truth += cost(n);
  for (int n = 0; n < 100; ++n) {
    clock.now += cost(n);
    eta.observe(n, false, n >= 10, 0.001);
  }
  EXPECT_NEAR(eta.remaining(), truth, 0.15 * truth);
}

// The schedule of a real run: a hyperparameter fit every 10th point whose cost grows as n^2.8 (and a
// random-restart fit, 4x dearer, every third one), the rest of an iteration as 0.004 + 1e−7 n². At
// iteration 40, with only three fits measured, the fit-aware estimate is within 25 % of the truth;
// folding the bursts into one t = a + b n² fit (the fit times not given) is off by more than 2x there.
TEST(LearnEta, HyperparameterFitsArePricedByTheirOwnGrowth) {
  auto fit_cost = [](int n) {
    if (n < 10 || n % 10 != 0) return 0.0;
    return (n % 30 == 0 ? 4.0 : 1.0) * 2e-7 * std::pow(n, 2.8);
  };
  auto other = [](int n) { return 0.004 + 1e-7 * n * n; };
  const int budget = 200, at = 40;
  double truth = 0.0;
  for (int n = at; n < budget; ++n) truth += other(n) + fit_cost(n);
  for (bool given : {true, false}) {
    FakeClock clock;
    LearnEta eta(budget, 0, clock.fn());
    for (int n = 0; n < at; ++n) {
      clock.now += other(n) + fit_cost(n);
      eta.observe(n, false, n >= 10, 0.003, given ? fit_cost(n) : 0.0);
    }
    if (given)
      EXPECT_NEAR(eta.remaining_bo(), truth, 0.25 * truth);
    else
      EXPECT_LT(eta.remaining_bo(), 0.5 * truth);
  }
}

// A young GP refits at almost every iteration (surprising points), then the schedule takes over: at
// iteration 20 of the leak study 9 of its 11 model-based iterations had refitted. Priced at the
// schedule's rate (one per 10 points, as BayesOptOptions::refit_every) the estimate at iteration 20
// is within a factor 1.5 of the truth; priced at the rate measured so far it is 5x too high.
TEST(LearnEta, EarlySurpriseRefitsDoNotSetTheRateOfTheRest) {
  auto fit_cost = [](int n) {
    const bool fit = (n >= 10 && n <= 20 && n % 5 != 2) || (n > 20 && n % 10 == 0);
    return fit ? 2e-7 * std::pow(n, 2.8) : 0.0;
  };
  auto other = [](int n) { return 0.004 + 1e-7 * n * n; };
  const int budget = 200, at = 21;
  double truth = 0.0;
  for (int n = at; n < budget; ++n) truth += other(n) + fit_cost(n);
  for (int every : {10, 0}) {
    FakeClock clock;
    LearnEta eta(budget, 0, clock.fn(), every);
    for (int n = 0; n < at; ++n) {
      clock.now += other(n) + fit_cost(n);
      eta.observe(n, false, n >= 10, 0.003, fit_cost(n));
    }
    if (every > 0) {
      EXPECT_DOUBLE_EQ(eta.fits_per_iteration(), 0.1);
      EXPECT_LT(eta.remaining_bo(), 1.5 * truth);
      EXPECT_GT(eta.remaining_bo(), truth / 1.5);
    } else {
      EXPECT_GT(eta.fits_per_iteration(), 0.7);  // 9 of 11
      EXPECT_GT(eta.remaining_bo(), 5.0 * truth);
    }
  }
}

TEST(LearnEta, ResumedRunCountsOnlyItsOwnTimes) {
  FakeClock clock;
  LearnEta eta(20, 0, clock.fn());
  // Replayed records arrive at once after a 30 s start-up, then live iterations of 1 s each.
  clock.now += 30.0;
  for (int n = 0; n < 12; ++n) eta.replayed(n, false);
  for (int n = 12; n < 15; ++n) {
    clock.now += 1.0;
    eta.observe(n, false, true, 0.5);
  }
  // Only the live iterations are timed: 5 left at 1 s.
  EXPECT_NEAR(eta.remaining_bo(), 5.0, 1e-9);
}

}  // namespace
}  // namespace bomhe
