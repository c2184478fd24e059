// inverse_from_cholesky against a dense solve: random SPD matrices of sizes below, at and well above
// the recursion's leaf size, an ill-conditioned GP kernel matrix, garbage in the factor's strict upper
// part, and a reused (larger) scratch matrix.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <limits>

#include "bomhe/models/random.hpp"
#include "bomhe/solvers/bo/cholesky_inverse.hpp"

namespace bomhe {
namespace {

Mat random_spd(Eigen::Index n, Rng& rng) {
  Mat G(n, n);
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < n; ++i) G(i, j) = rng.normal();
  return G * G.transpose() + static_cast<double>(n) * Mat::Identity(n, n);
}

// max |lower(A − B)| / max |B|
double lower_error(const Mat& A, const Mat& B) {
  const Mat D = (A - B).triangularView<Eigen::Lower>();
  return D.cwiseAbs().maxCoeff() / B.cwiseAbs().maxCoeff();
}

Mat factor_with_garbage_above(const Mat& K) {
  Mat L = K.llt().matrixL();
  L.triangularView<Eigen::StrictlyUpper>().setConstant(std::numeric_limits<double>::quiet_NaN());
  return L;
}

TEST(CholeskyInverse, EqualsADenseSolveForEverySize) {
  Rng rng(11);
  Mat Kinv, work;
  for (Eigen::Index n : {1, 2, 3, 7, 23, 24, 25, 48, 49, 100, 201, 333}) {
    const Mat K = random_spd(n, rng);
    const Mat L = factor_with_garbage_above(K);
    inverse_from_cholesky(L, Kinv, work);
    const Mat dense = K.llt().solve(Mat::Identity(n, n));
    EXPECT_LT(lower_error(Kinv, dense), 1e-13) << "n = " << n;
  }
}

TEST(CholeskyInverse, IllConditionedKernelMatrixMatchesToItsConditioning) {
  // A squared-exponential kernel on 150 points in [0, 1]² with noise 1e−6: cond ≈ 1e7.
  Rng rng(5);
  const Eigen::Index n = 150;
  Mat X(2, n);
  for (Eigen::Index j = 0; j < n; ++j) X.col(j) << rng.uniform(), rng.uniform();
  Mat K(n, n);
  for (Eigen::Index a = 0; a < n; ++a)
    for (Eigen::Index b = 0; b < n; ++b)
      K(a, b) = std::exp(-0.5 * (X.col(a) - X.col(b)).squaredNorm() / 0.09);
  K.diagonal().array() += 1e-6;
  Mat Kinv, work;
  inverse_from_cholesky(factor_with_garbage_above(K), Kinv, work);
  const Mat dense = K.llt().solve(Mat::Identity(n, n));
  const Mat full = Kinv.selfadjointView<Eigen::Lower>();
  EXPECT_LT(lower_error(Kinv, dense), 1e-6);
  // The residual K·K⁻¹ − I is what the GP gradient relies on.
  EXPECT_LT((K * full - Mat::Identity(n, n)).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(CholeskyInverse, ReusesALargerScratchMatrix) {
  Rng rng(3);
  Mat Kinv, work(400, 400);
  work.setConstant(7.0);
  const Mat K = random_spd(60, rng);
  inverse_from_cholesky(factor_with_garbage_above(K), Kinv, work);
  EXPECT_EQ(work.rows(), 400);
  EXPECT_LT(lower_error(Kinv, K.llt().solve(Mat::Identity(60, 60))), 1e-13);
}

}  // namespace
}  // namespace bomhe
