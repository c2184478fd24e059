// Trust-region BO (TuRBO-1: Thompson sampling in a box around the incumbent; the default strategy)
// on a 20-dimensional problem, budget 120, 5 seeds: its median simple regret must be below global
// GP-EI's and below half of random search's (CPU time reported, not asserted; docs/performance.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "bomhe/models/random.hpp"
#include "bomhe/solvers/bo/bayesian_optimizer.hpp"
#include "bomhe/solvers/bo/test_functions.hpp"

namespace bomhe {
namespace {

constexpr int kDim = 20;
constexpr int kBudget = 120;
constexpr int kSeeds = 5;  // medians over 5 seeds: with 3, one unlucky run decides

// Hartmann-6 in the first 6 coordinates plus a shifted quadratic in the other 14 (every input
// matters); minimum −3.32237 where the quadratic vanishes.
double embedded(const Vec& x) {
  const double h = test_functions::hartmann6(x.head(6));
  double q = 0.0;
  for (int i = 6; i < kDim; ++i) q += (x[i] - 0.3 - 0.02 * i) * (x[i] - 0.3 - 0.02 * i);
  return h + q;
}
constexpr double kMinimum = -3.32237;

// The upper median (the larger middle value for an even count), what this study has always reported.
double upper_median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double bo_regret(const std::string& strategy, std::uint64_t seed, double& seconds, int& restarts) {
  BayesOptOptions o;
  o.budget = kBudget;
  o.seed = seed;
  o.strategy = strategy;
  const BayesOptResult r = BayesianOptimizer(o).minimize(embedded, Vec::Zero(kDim), Vec::Ones(kDim));
  seconds += r.wall_seconds;
  restarts += r.trust_region_restarts;
  EXPECT_EQ(r.trust_region, strategy != "global");
  return r.best_value - kMinimum;
}

TEST(TrustRegionAccuracy, ThompsonTrustRegionBeatsGlobalBoIn20Dimensions) {
  std::vector<double> trust, global, random;
  double t_trust = 0, t_global = 0;
  int restarts = 0, unused = 0;
  for (std::uint64_t seed = 1; seed <= kSeeds; ++seed) {
    trust.push_back(bo_regret("automatic", seed, t_trust, restarts));  // the default
    global.push_back(bo_regret("global", seed, t_global, unused));
    Rng rng(100 + seed);
    double best = INFINITY;
    for (int i = 0; i < kBudget; ++i) {
      Vec x(kDim);
      for (int j = 0; j < kDim; ++j) x[j] = rng.uniform();
      best = std::min(best, embedded(x));
    }
    random.push_back(best - kMinimum);
  }
  std::printf(
      "d = %d, %d evaluations, %d seeds: median regret trust region %.3g (%.1f s per run, %d restarts), "
      "global GP-EI %.3g (%.1f s per run), random search %.3g\n",
      kDim, kBudget, kSeeds, upper_median(trust), t_trust / kSeeds, restarts, upper_median(global),
      t_global / kSeeds, upper_median(random));
  for (int i = 0; i < kSeeds; ++i)
    std::printf("  seed %d: trust region %.3g, global %.3g, random %.3g\n", i + 1,
                trust[static_cast<std::size_t>(i)], global[static_cast<std::size_t>(i)],
                random[static_cast<std::size_t>(i)]);
  // At 120 evaluations in d = 20 the regrets are large and move with the rounding of the GP fits. With
  // the EI maximiser in the box the trust region did not beat global GP-EI here (5 seeds: 1.71 against
  // 1.25); with Thompson sampling it does on seeds 1–5, 6–10 and 11–15 alike (medians 0.80 / 1.25,
  // 1.02 / 1.19, 0.75 / 1.26; random search 2.39, 2.53, 2.18).
  EXPECT_LT(upper_median(trust), upper_median(global));
  EXPECT_LT(upper_median(trust), 0.5 * upper_median(random));
}

}  // namespace
}  // namespace bomhe
