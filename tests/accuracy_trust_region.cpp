// Trust-region BO (TuRBO-style, opt-in) on a 20-dimensional problem, budget 120, 3 seeds: it must
// beat random search clearly and stay within 25 % of global GP-EI's median simple regret (it does not
// beat it yet at this budget: see docs/performance.md), at less CPU.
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

// Hartmann-6 in the first 6 coordinates plus a shifted quadratic in the other 14 (every input
// matters); minimum −3.32237 where the quadratic vanishes.
double embedded(const Vec& x) {
  const double h = test_functions::hartmann6(x.head(6));
  double q = 0.0;
  for (int i = 6; i < kDim; ++i) q += (x[i] - 0.3 - 0.02 * i) * (x[i] - 0.3 - 0.02 * i);
  return h + q;
}
constexpr double kMinimum = -3.32237;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double bo_regret(BayesOptOptions::Strategy strategy, std::uint64_t seed, double& seconds, int& restarts) {
  BayesOptOptions o;
  o.budget = kBudget;
  o.seed = seed;
  o.strategy = strategy;
  const BayesOptResult r = BayesianOptimizer(o).minimize(embedded, Vec::Zero(kDim), Vec::Ones(kDim));
  seconds += r.wall_seconds;
  restarts += r.trust_region_restarts;
  EXPECT_EQ(r.trust_region, strategy != BayesOptOptions::Strategy::global);
  return r.best_value - kMinimum;
}

TEST(TrustRegionAccuracy, BeatsRandomSearchNearGlobalBoIn20Dimensions) {
  std::vector<double> trust, global, random;
  double t_trust = 0, t_global = 0;
  int restarts = 0, unused = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    trust.push_back(bo_regret(BayesOptOptions::Strategy::automatic, seed, t_trust, restarts));  // d > 12
    global.push_back(bo_regret(BayesOptOptions::Strategy::global, seed, t_global, unused));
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
      "d = %d, %d evaluations, 3 seeds: median regret trust region %.3g (%.1f s per run, %d restarts), "
      "global GP-EI %.3g (%.1f s per run), random search %.3g\n",
      kDim, kBudget, median(trust), t_trust / 3, restarts, median(global), t_global / 3, median(random));
  EXPECT_LT(median(trust), 0.7 * median(random));
  EXPECT_LT(median(trust), 1.25 * median(global));
}

}  // namespace
}  // namespace bomhe
