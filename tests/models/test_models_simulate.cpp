#include <gtest/gtest.h>

#include <cmath>

#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/random.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"

namespace {

using bomhe::InvalidInput;
using bomhe::Mat;
using bomhe::Record;
using bomhe::ReferenceSystem;
using bomhe::Rng;
using bomhe::Vec;

bool identical(const Record& a, const Record& b) {
  return a.t == b.t && a.u == b.u && a.y == b.y && a.x == b.x;
}

TEST(Simulate, SameSeedIsBitwiseIdenticalDifferentSeedDiffers) {
  for (const auto& name : bomhe::reference_system_names()) {
    const ReferenceSystem s = bomhe::reference_system(name);
    const Record a = bomhe::simulate(s, 17), b = bomhe::simulate(s, 17), c = bomhe::simulate(s, 18);
    EXPECT_TRUE(identical(a, b)) << name;
    EXPECT_NE(a.y, c.y) << name;
    EXPECT_NE(a.x, c.x) << name;
    EXPECT_NO_THROW(a.validate());
    EXPECT_TRUE(a.has_truth());
    EXPECT_EQ(a.samples(), s.steps + 1);
    EXPECT_EQ(a.x.col(0), s.x0);
    EXPECT_EQ(a.u, s.inputs);
    for (int k = 0; k < a.samples(); ++k) ASSERT_EQ(a.t[k], k * s.dt);
  }
}

TEST(Simulate, FollowsTheDocumentedDrawOrder) {
  // Per k: v_k (ny normals), then w_k (nx normals) for k < T, all from one Rng(seed) stream.
  const ReferenceSystem s = bomhe::heat_system();
  const std::uint64_t seed = 99;
  const Record rec = bomhe::simulate(s, seed);
  Rng rng(seed);
  Vec x = s.x0;
  for (int k = 0; k <= s.steps; ++k) {
    ASSERT_EQ(rec.x.col(k), x) << "k = " << k;
    ASSERT_EQ(rec.y.col(k), s.model->h(x) + rng.gaussian(s.measurement_noise)) << "k = " << k;
    if (k < s.steps) x = s.model->f(x, s.inputs.col(k)) + rng.gaussian(s.process_noise);
  }
}

TEST(Simulate, ZeroNoiseIteratesTheModel) {
  const ReferenceSystem s = bomhe::heat_system();
  const Record rec = bomhe::simulate(*s.model, s.inputs, s.x0, Mat::Zero(3, 3), Mat::Zero(2, 2), 1, s.dt);
  Vec x = s.x0;
  for (int k = 0; k <= s.steps; ++k) {
    ASSERT_EQ(rec.x.col(k), x);
    ASSERT_EQ(rec.y.col(k), s.model->h(x));
    x = s.model->f(x, s.inputs.col(k));
  }
}

TEST(Simulate, NoiseStatisticsMatchTheCovariances) {
  // Long leak run: residuals y - h(x) and x_{k+1} - f(x_k) have the applied covariances.
  const ReferenceSystem s = bomhe::leak_system();
  const int T = 40000;
  const Record rec = bomhe::simulate(s, 5, T);
  Mat Sv = Mat::Zero(5, 5), Sw = Mat::Zero(5, 5);
  Vec mv = Vec::Zero(5);
  for (int k = 0; k <= T; ++k) {
    const Vec v = rec.y.col(k) - s.model->h(rec.x.col(k));
    Sv += v * v.transpose();
    mv += v;
    if (k < T) {
      const Vec w = rec.x.col(k + 1) - s.model->f(rec.x.col(k), Vec());
      Sw += w * w.transpose();
    }
  }
  Sv /= T + 1;
  Sw /= T;
  mv /= T + 1;
  // Standard error of a variance estimate is sqrt(2/n) σ² ≈ 0.7% here; allow 4%.
  for (int i = 0; i < 5; ++i) {
    EXPECT_NEAR(Sv(i, i), s.measurement_noise(i, i), 0.04 * s.measurement_noise(i, i)) << i;
    EXPECT_NEAR(Sw(i, i), s.process_noise(i, i), 0.04 * s.process_noise(i, i) + 1e-20) << i;
    EXPECT_NEAR(mv[i], 0.0, 0.05) << i;
    for (int j = 0; j < i; ++j) {
      EXPECT_NEAR(Sv(i, j), 0.0, 0.15) << i << "," << j;
      EXPECT_NEAR(Sw(i, j), 0.0, 0.3) << i << "," << j;
    }
  }
  // Zero variances mean exactly no noise on those tanks.
  EXPECT_EQ(Sw(0, 0), 0.0);
  EXPECT_EQ(Sw(3, 3), 0.0);
}

TEST(Simulate, CorrelatedNoiseCovariance) {
  const bomhe::LinearModel m(Mat::Identity(2, 2) * 0.5, Mat(), Mat::Identity(2, 2));
  const Mat W = (Mat(2, 2) << 2.0, 0.8, 0.8, 1.0).finished();
  const Mat V = (Mat(2, 2) << 1.0, -0.5, -0.5, 3.0).finished();
  const int T = 40000;
  const Record rec = bomhe::simulate(m, Mat(0, T + 1), Vec::Zero(2), W, V, 8);
  Mat Sv = Mat::Zero(2, 2), Sw = Mat::Zero(2, 2);
  for (int k = 0; k <= T; ++k) {
    const Vec v = rec.y.col(k) - rec.x.col(k);
    Sv += v * v.transpose();
    if (k < T) {
      const Vec w = rec.x.col(k + 1) - 0.5 * rec.x.col(k);
      Sw += w * w.transpose();
    }
  }
  EXPECT_LT((Sv / (T + 1) - V).cwiseAbs().maxCoeff(), 0.08);
  EXPECT_LT((Sw / T - W).cwiseAbs().maxCoeff(), 0.06);
}

TEST(Simulate, LongerRecordContinuesTheInputLaw) {
  const ReferenceSystem s = bomhe::heat_system();
  const Record rec = bomhe::simulate(s, 3, 150);
  ASSERT_EQ(rec.samples(), 151);
  EXPECT_EQ(rec.u.leftCols(s.steps + 1), s.inputs);
  for (int k = 0; k <= 150; ++k) ASSERT_EQ(rec.u(0, k), 1.0 + std::sin(0.1 * k));
  // The same seed gives the same first samples: a longer record extends a shorter one.
  const Record shorter = bomhe::simulate(s, 3, 40);
  EXPECT_EQ(shorter.y, rec.y.leftCols(41));
  EXPECT_EQ(shorter.x, rec.x.leftCols(41));
  EXPECT_EQ(bomhe::simulate(bomhe::leak_system(), 3, 0).samples(), 1);
}

TEST(Simulate, RejectsBadInput) {
  const ReferenceSystem s = bomhe::heat_system();
  const Mat W = s.process_noise, V = s.measurement_noise;
  const auto& m = *s.model;
  EXPECT_THROW(bomhe::simulate(m, Mat(2, 10), s.x0, W, V, 1), InvalidInput);  // nu = 1
  EXPECT_THROW(bomhe::simulate(m, Mat(1, 0), s.x0, W, V, 1), InvalidInput);
  EXPECT_THROW(bomhe::simulate(m, s.inputs, Vec::Zero(2), W, V, 1), InvalidInput);
  EXPECT_THROW(bomhe::simulate(m, s.inputs, s.x0, Mat::Identity(2, 2), V, 1), InvalidInput);
  EXPECT_THROW(bomhe::simulate(m, s.inputs, s.x0, W, -V, 1), InvalidInput);
  const Mat indefinite = (Mat(2, 2) << 1, 2, 2, 1).finished();
  EXPECT_THROW(bomhe::simulate(m, s.inputs, s.x0, W, indefinite, 1), InvalidInput);
  const Mat asymmetric = (Mat(2, 2) << 1, 0.5, 0, 1).finished();
  EXPECT_THROW(bomhe::simulate(m, s.inputs, s.x0, W, asymmetric, 1), InvalidInput);
  EXPECT_THROW(bomhe::simulate(m, s.inputs, s.x0, W, V, 1, 0.0), InvalidInput);
  Mat bad_u = s.inputs;
  bad_u(0, 3) = NAN;
  EXPECT_THROW(bomhe::simulate(m, bad_u, s.x0, W, V, 1), InvalidInput);
  try {
    bomhe::simulate(m, s.inputs, s.x0, W, indefinite, 1);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("measurement noise"), std::string::npos) << e.what();
  }
  // A diverging system is reported rather than recorded as inf/NaN.
  const bomhe::LinearModel blowup(Mat::Constant(1, 1, 1e200), Mat(), Mat::Identity(1, 1));
  EXPECT_THROW(bomhe::simulate(blowup, Mat(0, 5), Vec::Ones(1), Mat::Zero(1, 1), Mat::Zero(1, 1), 1),
               InvalidInput);
}

}  // namespace
