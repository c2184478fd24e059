// Acquisition maximiser (DIRECT-L + LBFGS polish) against dense random search, duplicate replacement,
// and the Latin hypercube design.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "bomhe/solvers/bo/acquisition_optimizer.hpp"
#include "bomhe/solvers/bo/initial_design.hpp"

namespace bomhe {
namespace {

GaussianProcess branin_like_gp(int n, std::uint64_t seed) {
  Rng rng(seed);
  Mat X = latin_hypercube(n, 2, rng);
  Vec y(n);
  for (int j = 0; j < n; ++j) {
    const double a = 15 * X(0, j) - 5, b = 15 * X(1, j);
    y[j] = std::pow(b - 5.1 / (4 * M_PI * M_PI) * a * a + 5 / M_PI * a - 6, 2) +
           10 * (1 - 1 / (8 * M_PI)) * std::cos(a);
  }
  GaussianProcess gp(2);
  Rng fit_rng(1);
  gp.set_data(X, y);
  gp.fit(GpFitOptions{}, Vec(), fit_rng);
  return gp;
}

TEST(AcquisitionOptimizer, BeatsDenseRandomSearch) {
  const GaussianProcess gp = branin_like_gp(12, 3);
  const ExpectedImprovement acq(gp, 0.01);
  Rng rng(1);
  const AcquisitionProposal p = maximize_acquisition(acq, gp.inputs(), gp.inputs().leftCols(1), rng);
  ASSERT_EQ(p.x.size(), 2);
  EXPECT_TRUE((p.x.array() >= 0.0).all() && (p.x.array() <= 1.0).all());
  EXPECT_NEAR(p.log_ei, acq.log_value(p.x), 1e-12);
  double best_random = -INFINITY;
  Rng sample(99);
  for (int i = 0; i < 20000; ++i) {
    Vec x(2);
    x << sample.uniform(), sample.uniform();
    best_random = std::max(best_random, acq.log_value(x));
  }
  EXPECT_GE(p.log_ei, best_random - 1e-6);
  EXPECT_FALSE(p.replaced_duplicate);
}

TEST(AcquisitionOptimizer, ReplacesNearDuplicateProposal) {
  const GaussianProcess gp = branin_like_gp(12, 3);
  const ExpectedImprovement acq(gp, 0.01);
  AcquisitionOptimizerOptions opt;
  Rng r1(1);
  const AcquisitionProposal first = maximize_acquisition(acq, gp.inputs(), Mat(2, 0), r1, opt);
  // Pretend the maximiser is already an observation: the same search must now avoid it.
  Mat existing(2, gp.size() + 1);
  existing << gp.inputs(), first.x;
  Rng r2(1);
  const AcquisitionProposal second = maximize_acquisition(acq, existing, Mat(2, 0), r2, opt);
  EXPECT_TRUE(second.replaced_duplicate);
  EXPECT_GE((second.x - first.x).norm(), opt.duplicate_tolerance);
  EXPECT_FALSE(is_near_duplicate(second.x, existing, opt.duplicate_tolerance));
  EXPECT_LE(second.log_ei, first.log_ei + 1e-12);
}

// Thompson sampling with a known constraint: the proposal is feasible when some candidate is, and
// otherwise the candidate of least violation (every candidate's violation is then computed: the
// proposal's must be the smallest of them).
TEST(ThompsonInBox, TakesAFeasibleCandidateElseTheLeastViolating) {
  const GaussianProcess gp = branin_like_gp(12, 3);
  const Vec lo = Vec::Constant(2, 0.2), hi = Vec::Constant(2, 0.8), centre = Vec::Constant(2, 0.5);
  const auto propose = [&](double limit, double& least_seen) {
    least_seen = INFINITY;
    Rng rng(4);
    return thompson_in_box(gp, lo, hi, centre, gp.inputs(), rng, 500, 64, 1e-6, [&](const Vec& u) {
      const double v = std::max(0.0, u[0] - limit);
      least_seen = std::min(least_seen, v);
      return v;
    });
  };
  double least = 0.0;
  const AcquisitionProposal some = propose(0.3, least);  // feasible: u0 <= 0.3, a sixth of the box
  EXPECT_LE(some.x[0], 0.3);
  EXPECT_TRUE((some.x.array() >= lo.array()).all() && (some.x.array() <= hi.array()).all());
  const AcquisitionProposal none = propose(0.1, least);  // u0 >= 0.2 > 0.1 everywhere in the box
  EXPECT_EQ(none.x[0] - 0.1, least);
  EXPECT_LT(none.x[0], 0.21);  // the smallest u0 of 500 uniform draws in [0.2, 0.8]
  // Without a constraint the sample's minimiser, which here is not the least-violating point.
  Rng rng(4);
  const AcquisitionProposal free = thompson_in_box(gp, lo, hi, centre, gp.inputs(), rng, 500, 64);
  EXPECT_NE(free.x, none.x);
}

TEST(AcquisitionOptimizer, IsNearDuplicate) {
  Mat P(2, 2);
  P << 0.1, 0.5, 0.2, 0.5;
  Vec x(2);
  x << 0.5 + 5e-7, 0.5;
  EXPECT_TRUE(is_near_duplicate(x, P, 1e-6));
  x[0] = 0.5 + 2e-6;
  EXPECT_FALSE(is_near_duplicate(x, P, 1e-6));
  EXPECT_FALSE(is_near_duplicate(x, Mat(2, 0), 1e-6));
}

TEST(InitialDesign, LatinHypercubeStratifiesEveryDimension) {
  Rng rng(5);
  const int n = 17, d = 4;
  const Mat X = latin_hypercube(n, d, rng);
  ASSERT_EQ(X.rows(), d);
  ASSERT_EQ(X.cols(), n);
  for (int i = 0; i < d; ++i) {
    std::vector<int> count(n, 0);
    for (int j = 0; j < n; ++j) {
      ASSERT_GE(X(i, j), 0.0);
      ASSERT_LT(X(i, j), 1.0);
      ++count[static_cast<int>(std::floor(X(i, j) * n))];
    }
    EXPECT_TRUE(std::all_of(count.begin(), count.end(), [](int c) { return c == 1; })) << "dimension " << i;
  }
  Rng same(5), other(6);
  EXPECT_EQ(latin_hypercube(n, d, same), X);
  EXPECT_NE(latin_hypercube(n, d, other), X);
  EXPECT_THROW(latin_hypercube(0, 2, rng), InvalidInput);
}

TEST(InitialDesign, ScalesUserPointsAndRejectsOutsideBox) {
  Vec lo(2), hi(2);
  lo << -1.0, 10.0;
  hi << 1.0, 20.0;
  Vec p(2);
  p << 0.0, 12.5;
  const Mat U = scale_to_unit_cube({p}, lo, hi);
  EXPECT_DOUBLE_EQ(U(0, 0), 0.5);
  EXPECT_DOUBLE_EQ(U(1, 0), 0.25);
  Vec out(2);
  out << 2.0, 12.0;
  EXPECT_THROW(scale_to_unit_cube({out}, lo, hi), InvalidInput);
  EXPECT_THROW(scale_to_unit_cube({Vec::Zero(3)}, lo, hi), InvalidInput);
}

}  // namespace
}  // namespace bomhe
