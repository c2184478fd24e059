// Accuracy of the Bayesian optimiser on published test functions (seeded, median over seeds), against
// pure random search at the same budget, plus a throwaway timing of one BO iteration in d = 9.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "bomhe/solvers/bo/bayesian_optimizer.hpp"
#include "bomhe/solvers/bo/initial_design.hpp"
#include "bomhe/solvers/bo/test_functions.hpp"
#include "support/statistics.hpp"

namespace bomhe {
namespace {

using bomhe::test::median;

double random_search_regret(const test_functions::TestProblem& p, int budget, std::uint64_t seed) {
  Rng rng(seed);
  double best = INFINITY;
  for (int i = 0; i < budget; ++i) {
    Vec x(p.lo.size());
    for (Eigen::Index j = 0; j < x.size(); ++j) x[j] = rng.uniform(p.lo[j], p.hi[j]);
    best = std::min(best, p.f(x));
  }
  return best - p.minimum;
}

void study(const test_functions::TestProblem& p, int budget, double max_median_regret) {
  std::vector<double> bo, rs;
  double seconds = 0.0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    BayesOptOptions o;
    o.budget = budget;
    o.seed = seed;
    const BayesOptResult r = BayesianOptimizer(o).minimize(p.f, p.lo, p.hi);
    bo.push_back(r.best_value - p.minimum);
    seconds += r.wall_seconds;
    rs.push_back(random_search_regret(p, budget, 1000 + seed));
  }
  std::printf(
      "%s, %d evaluations, 5 seeds: BO median regret %.3g (worst %.3g), random search median %.3g; "
      "%.1f ms per BO evaluation\n",
      p.name.c_str(), budget, median(bo), *std::max_element(bo.begin(), bo.end()), median(rs),
      1e3 * seconds / (5.0 * budget));
  EXPECT_LT(median(bo), max_median_regret);
  EXPECT_LT(median(bo), median(rs));
}

TEST(BayesOptAccuracy, BraninSmallRegretIn40Evaluations) {
  study(test_functions::branin_problem(), 40, 0.05);
}

TEST(BayesOptAccuracy, Hartmann6SmallRegretIn90Evaluations) {
  study(test_functions::hartmann6_problem(), 90, 0.3);
}

// Throwaway timing (not asserted): one hyperparameter fit + one acquisition maximisation in d = 9.
TEST(BayesOptAccuracy, TimePerIterationInNineDimensions) {
  const int d = 9;
  for (int n : {50, 100, 200}) {
    Rng rng(7);
    const Mat X = latin_hypercube(n, d, rng);
    Vec y(n);
    for (int j = 0; j < n; ++j)
      y[j] = (X.col(j).array() - 0.3).square().sum() + 0.3 * std::sin(7.0 * X(0, j));
    GaussianProcess gp(d);
    gp.set_data(X, y);
    GpFitOptions fit;
    fit.random_starts = 3;
    const auto t0 = std::chrono::steady_clock::now();
    Rng fit_rng(1);
    const GpFitResult r = gp.fit(fit, Vec(), fit_rng);
    const auto t1 = std::chrono::steady_clock::now();
    Rng warm_rng(2);
    GpFitOptions warm = fit;
    warm.random_starts = 0;
    const GpFitResult rw = gp.fit(warm, r.log_parameters, warm_rng);
    const auto t2 = std::chrono::steady_clock::now();
    const ExpectedImprovement acq(gp, 0.01);
    Rng acq_rng(3);
    const AcquisitionProposal p = maximize_acquisition(acq, X, X.leftCols(2), acq_rng);
    const auto t3 = std::chrono::steady_clock::now();
    auto ms = [](auto a, auto b) { return 1e3 * std::chrono::duration<double>(b - a).count(); };
    std::printf(
        "d = 9, n = %3d: fit (4 starts, %d lml evaluations) %.1f ms, warm refit (%d) %.1f ms, "
        "acquisition (%d evaluations) %.1f ms\n",
        n, r.evaluations, ms(t0, t1), rw.evaluations, ms(t1, t2), p.evaluations, ms(t2, t3));
    EXPECT_TRUE(std::isfinite(p.log_ei));
  }
}

}  // namespace
}  // namespace bomhe
