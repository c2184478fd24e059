// identify_model (the model `bomhe identify` writes): the offset reproduces the output mean at the
// mean input, P0 solves the Riccati equation of the written Q, R, the identification runs on the
// detrended data, and definite_covariance against its eigen-decomposition.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <cmath>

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

// Σ_k ‖y_k − C x_k‖² of the free run x_{k+1} = A x_k + B u_k + c from x0.
double free_run_sse(const Mat& A, const Mat& B, const Mat& C, const Vec& c, const Vec& x0, const Data& d) {
  Vec x = x0;
  double sse = 0.0;
  for (Eigen::Index k = 0; k < d.y.cols(); ++k) {
    sse += (d.y.col(k) - C * x).squaredNorm();
    x = A * x + B * d.u.col(k) + c;
  }
  return sse;
}

TEST(IdentifiedModel, FreeRunRefitMinimisesTheSimulationErrorAndP0SolvesTheRiccatiEquation) {
  const Data d = simulate(1500, 11);
  const bomhe::IdentifiedModel m = bomhe::identify_model(d.u, d.y, {}, true);
  const bomhe::SubspaceResult& r = m.subspace;
  ASSERT_EQ(r.order, 2);
  EXPECT_TRUE((m.u_mean - d.u.rowwise().mean()).isZero(1e-14));
  EXPECT_TRUE((m.y_mean - d.y.rowwise().mean()).isZero(1e-14));
  // A and C are the identification of the detrended data, bit for bit.
  const bomhe::SubspaceResult direct =
      bomhe::identify_subspace(d.u.colwise() - m.u_mean, d.y.colwise() - m.y_mean);
  EXPECT_EQ(direct.A, r.A);
  EXPECT_EQ(direct.C, r.C);
  // B, c, x0 minimise the free-run error (a quadratic): every central difference of the SSE
  // vanishes to rounding relative to the curvature, and the mean-based offset is not better.
  const auto sse = [&](const Mat& B, const Vec& c, const Vec& x0) {
    return free_run_sse(r.A, B, r.C, c, x0, d);
  };
  const double f0 = sse(m.B, m.c, m.x0);
  for (int which = 0; which < 3; ++which)
    for (int i = 0; i < 2; ++i) {
      const double h = 1e-3;
      Mat Bp = m.B, Bm = m.B;
      Vec cp = m.c, cm = m.c, xp = m.x0, xm = m.x0;
      if (which == 0) Bp(i, 0) += h, Bm(i, 0) -= h;
      if (which == 1) cp[i] += h, cm[i] -= h;
      if (which == 2) xp[i] += h, xm[i] -= h;
      const double fp = sse(Bp, cp, xp), fm = sse(Bm, cm, xm);
      const double slope = (fp - fm) / (2 * h), curvature = (fp - 2 * f0 + fm) / (h * h);
      EXPECT_LT(std::abs(slope), 1e-6 * curvature + 1e-9 * f0) << which << " " << i;
      EXPECT_GT(curvature, 0.0);
    }
  const Vec xs = r.C.completeOrthogonalDecomposition().solve(m.y_mean);
  const Vec c_mean = xs - r.A * xs - direct.B * m.u_mean;
  EXPECT_LE(f0, sse(direct.B, c_mean, direct.x0 + xs));
  // On this stationary record the steady state at the mean input is still near the output mean.
  const Vec x_ss = (Mat::Identity(2, 2) - r.A).lu().solve(m.B * m.u_mean + m.c);
  EXPECT_LT((r.C * x_ss - m.y_mean).norm(), 0.05 * m.y_mean.norm());
  // P0 = A P A' + Q - A P C' (C P C' + R)^-1 C P A'.
  const Mat& P = m.P0;
  const Mat G = r.A * P * r.C.transpose() * (r.C * P * r.C.transpose() + m.R).inverse();
  const Mat residual = r.A * P * r.A.transpose() + m.Q - G * r.C * P * r.A.transpose() - P;
  EXPECT_LT(residual.norm(), 1e-8 * P.norm());
  EXPECT_TRUE(std::isfinite(m.gain_difference));
  EXPECT_TRUE(m.model().c().isApprox(m.c));
  EXPECT_EQ(m.model().B(), m.B);
}

// A record that starts far from equilibrium (x0 = (40, −30)): the mean is not the steady state, so
// an offset that puts the steady state at the mean simulates the record worse than the free-run
// refit, which follows the transient.
TEST(IdentifiedModel, ARecordStartingInATransientIsSimulatedWell) {
  bomhe::Rng rng(5);
  Mat A(2, 2), B(2, 1), C(2, 2);
  A << 0.9, 0.05, -0.05, 0.8;
  B << 0.5, 1.0;
  C << 1.0, 0.0, 0.3, 1.0;
  Vec c(2);
  c << 1.0, 0.5;
  const int T = 1000;
  Data d{Mat(1, T), Mat(2, T)};
  Vec x(2);
  x << 40.0, -30.0;
  for (int k = 0; k < T; ++k) {
    const Vec u = Vec::Constant(1, 3.0 * (std::sin(0.2 * k) + 0.5 * rng.normal()));
    d.u.col(k) = u;
    d.y.col(k) = C * x + 0.05 * rng.normal(2);
    x = A * x + B * u + c + 0.05 * rng.normal(2);
  }
  bomhe::SubspaceOptions o;
  o.order = 2;
  const bomhe::IdentifiedModel m = bomhe::identify_model(d.u, d.y, o, true);
  const bomhe::SubspaceResult& r = m.subspace;
  const double sse = free_run_sse(r.A, m.B, r.C, m.c, m.x0, d);
  const double spread = (d.y.colwise() - d.y.rowwise().mean()).squaredNorm();
  const Vec xs = r.C.completeOrthogonalDecomposition().solve(m.y_mean);
  const double sse_mean = free_run_sse(r.A, r.B, r.C, xs - r.A * xs - r.B * m.u_mean, r.x0 + xs, d);
  EXPECT_GT(1.0 - std::sqrt(sse / spread), 0.9);  // free-run fit (both outputs together) above 90 %
  EXPECT_LT(sse, 0.5 * sse_mean);                 // 70 against 193 when written
}

// Missing outputs are left out of the least squares; too few observed outputs for the unknowns,
// or sizes that do not agree, are an error naming the problem.
TEST(FreeRunFit, SkipsMissingOutputsAndRejectsTooFewOrMismatchedData) {
  const Data d = simulate(400, 13);
  Mat A(2, 2), C(2, 2);
  A << 0.9, 0.2, -0.1, 0.7;
  C << 1.0, 0.0, 0.3, 1.0;
  const bomhe::FreeRunFit full = bomhe::fit_free_run(A, C, d.u, d.y, true);
  Data holes = d;
  for (int k = 0; k < 400; k += 7) holes.y(k % 2, k) = NAN;
  const bomhe::FreeRunFit some = bomhe::fit_free_run(A, C, holes.u, holes.y, true);
  EXPECT_TRUE(some.B.allFinite() && some.c.allFinite() && some.x0.allFinite());
  EXPECT_LT((some.B - full.B).norm(), 0.05 * full.B.norm());  // the same data, 7 % fewer entries
  EXPECT_THROW(bomhe::fit_free_run(A, C, d.u.leftCols(2), d.y.leftCols(2), true), bomhe::InvalidInput);
  EXPECT_THROW(bomhe::fit_free_run(A, C, d.u, d.y.leftCols(10), true), bomhe::InvalidInput);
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
