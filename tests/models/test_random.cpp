#include <gtest/gtest.h>

#include <cmath>

#include "bomhe/models/random.hpp"

using bomhe::Rng;

TEST(Rng, SameSeedSameStream) {
  Rng a(42), b(42);
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a.normal(), b.normal());
}

TEST(Rng, KnownFirstRawValueOfMt19937_64) {
  // The C++ standard fixes the 10000th output of mt19937_64 with the default seed.
  Rng r(5489u);
  std::uint64_t v = 0;
  for (int i = 0; i < 10000; ++i) v = r.raw();
  EXPECT_EQ(v, 9981545732273789042ull);
}

TEST(Rng, NormalMomentsMatch) {
  Rng r(7);
  const int n = 200000;
  double s = 0, s2 = 0, s4 = 0;
  for (int i = 0; i < n; ++i) {
    const double z = r.normal();
    s += z;
    s2 += z * z;
    s4 += z * z * z * z;
  }
  EXPECT_NEAR(s / n, 0.0, 0.01);
  EXPECT_NEAR(s2 / n, 1.0, 0.01);
  EXPECT_NEAR(s4 / n, 3.0, 0.05);
}

TEST(Rng, UniformInRangeAndGaussianCovariance) {
  Rng r(3);
  for (int i = 0; i < 10000; ++i) {
    const double u = r.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    const int k = r.uniform_int(7);
    ASSERT_GE(k, 0);
    ASSERT_LT(k, 7);
  }
  bomhe::Mat cov(2, 2);
  cov << 4.0, 1.2, 1.2, 1.0;
  bomhe::Mat acc = bomhe::Mat::Zero(2, 2);
  const int n = 100000;
  for (int i = 0; i < n; ++i) {
    bomhe::Vec g = r.gaussian(cov);
    acc += g * g.transpose();
  }
  acc /= n;
  EXPECT_NEAR(acc(0, 0), 4.0, 0.08);
  EXPECT_NEAR(acc(0, 1), 1.2, 0.04);
  EXPECT_NEAR(acc(1, 1), 1.0, 0.02);
}
