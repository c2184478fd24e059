// identify_model (the model `bomhe identify` writes): the offset reproduces the output mean at the
// mean input, P0 solves the Riccati equation of the written Q, R, the identification runs on the
// detrended data, and definite_covariance against its eigen-decomposition.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "bomhe/models/random.hpp"
#include "bomhe/solvers/identification/identified_model.hpp"

namespace {

using bomhe::Mat;
using bomhe::Vec;

struct Data {
  Mat u, y;
};

// x+ = A x + B u + w, y = C x + v + offset; u = 2 + N(0, 1).
Data simulate(int T, std::uint64_t seed) {
  bomhe::Rng rng(seed);
  Mat A(2, 2), B(2, 1), C(2, 2);
  A << 0.9, 0.2, -0.1, 0.7;
  B << 0.5, 1.0;
  C << 1.0, 0.0, 0.3, 1.0;
  Vec offset(2);
  offset << 3.0, -1.0;
  Data d{Mat(1, T), Mat(2, T)};
  Vec x = Vec::Zero(2);
  for (int k = 0; k < T; ++k) {
    const Vec u = Vec::Constant(1, 2.0) + rng.normal(1);
    d.u.col(k) = u;
    d.y.col(k) = C * x + offset + 0.03 * rng.normal(2);
    x = A * x + B * u + 0.03 * rng.normal(2);
  }
  return d;
}

TEST(IdentifiedModel, OffsetReproducesTheMeansAndP0SolvesTheRiccatiEquation) {
  const Data d = simulate(1500, 11);
  const bomhe::IdentifiedModel m = bomhe::identify_model(d.u, d.y, {}, true);
  const bomhe::SubspaceResult& r = m.subspace;
  ASSERT_EQ(r.order, 2);
  EXPECT_TRUE((m.u_mean - d.u.rowwise().mean()).isZero(1e-14));
  EXPECT_TRUE((m.y_mean - d.y.rowwise().mean()).isZero(1e-14));
  // Steady state at the mean input: y = C (I - A)^-1 (B ubar + c) = ybar.
  const Vec xs = (Mat::Identity(2, 2) - r.A).lu().solve(r.B * m.u_mean + m.c);
  EXPECT_LT((r.C * xs - m.y_mean).norm(), 1e-9);
  // The identification is the one of the detrended data, bit for bit.
  const bomhe::SubspaceResult direct =
      bomhe::identify_subspace(d.u.colwise() - m.u_mean, d.y.colwise() - m.y_mean);
  EXPECT_EQ(direct.A, r.A);
  EXPECT_EQ(direct.B, r.B);
  EXPECT_TRUE((direct.x0 + xs).isApprox(m.x0, 1e-10));  // x_s by another route: rounding
  // P0 = A P A' + Q - A P C' (C P C' + R)^-1 C P A'.
  const Mat& P = m.P0;
  const Mat G = r.A * P * r.C.transpose() * (r.C * P * r.C.transpose() + m.R).inverse();
  const Mat residual = r.A * P * r.A.transpose() + m.Q - G * r.C * P * r.A.transpose() - P;
  EXPECT_LT(residual.norm(), 1e-8 * P.norm());
  EXPECT_TRUE(std::isfinite(m.gain_difference));
  EXPECT_TRUE(m.model().c().isApprox(m.c));
}

TEST(IdentifiedModel, WithoutDetrendingNoOffset) {
  const Data d = simulate(800, 12);
  const bomhe::IdentifiedModel m = bomhe::identify_model(d.u, d.y, {}, false);
  EXPECT_TRUE(m.c.isZero(0.0));
  EXPECT_TRUE(m.u_mean.isZero(0.0) && m.y_mean.isZero(0.0));
  const bomhe::SubspaceResult direct = bomhe::identify_subspace(d.u, d.y);
  EXPECT_EQ(direct.A, m.subspace.A);
  EXPECT_EQ(direct.x0, m.x0);
}

TEST(IdentifiedModel, DefiniteCovarianceRaisesSmallEigenvalues) {
  Vec v(3);
  v << 1.0, 2.0, -1.0;
  const Mat rank1 = v * v.transpose();  // eigenvalues 6, 0, 0
  const Mat D = bomhe::definite_covariance(rank1);
  Eigen::SelfAdjointEigenSolver<Mat> eig(D);
  EXPECT_NEAR(eig.eigenvalues()(0), 6e-6, 1e-12);
  EXPECT_NEAR(eig.eigenvalues()(1), 6e-6, 1e-12);
  EXPECT_NEAR(eig.eigenvalues()(2), 6.0, 1e-12);
  EXPECT_LT((D * v - 6.0 * v).norm(), 1e-12);  // the same eigenvector
  // A well-conditioned SPD matrix is unchanged (up to rounding); a non-symmetric one symmetrised.
  Mat S(2, 2);
  S << 2.0, 0.5, 0.5, 1.0;
  EXPECT_TRUE(bomhe::definite_covariance(S).isApprox(S, 1e-14));
  Mat N(2, 2);
  N << 2.0, 1.0, 0.0, 1.0;
  EXPECT_TRUE(bomhe::definite_covariance(N).isApprox(S, 1e-14));
  EXPECT_NEAR(bomhe::definite_covariance(Mat::Zero(2, 2)).trace(), 2e-12, 1e-20);
}

}  // namespace
