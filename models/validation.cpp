#include "bomhe/models/validation.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <limits>

namespace bomhe {

namespace {
std::string dims(Eigen::Index r, Eigen::Index c) { return std::to_string(r) + "x" + std::to_string(c); }
}  // namespace

void require_finite(const Mat& M, const std::string& what) {
  if (!M.allFinite()) throw InvalidInput(what + ": contains a NaN or infinite entry");
}

void require_size(const Vec& v, int n, const std::string& what) {
  if (v.size() != n)
    throw InvalidInput(what + ": expected size " + std::to_string(n) + ", got " + std::to_string(v.size()));
}

void require_size(const Mat& M, int rows, int cols, const std::string& what) {
  if (M.rows() != rows || M.cols() != cols)
    throw InvalidInput(what + ": expected " + dims(rows, cols) + ", got " + dims(M.rows(), M.cols()));
}

void require_spd(const Mat& M, const std::string& what, int n) {
  if (M.rows() != M.cols() || M.rows() == 0)
    throw InvalidInput(what + ": must be a non-empty square matrix, got " + dims(M.rows(), M.cols()));
  if (n >= 0 && M.rows() != n)
    throw InvalidInput(what + ": expected " + dims(n, n) + ", got " + dims(M.rows(), M.cols()));
  require_finite(M, what);
  const double scale = std::max(M.cwiseAbs().maxCoeff(), 1e-300);
  if ((M - M.transpose()).cwiseAbs().maxCoeff() > 1e-10 * scale)
    throw InvalidInput(what + ": must be symmetric");
  Eigen::LLT<Mat> llt(M);
  if (llt.info() != Eigen::Success || !(llt.matrixL().toDenseMatrix().diagonal().array() > 0.0).all())
    throw InvalidInput(what + ": must be positive definite");
  // A covariance whose scale leaves double precision's range makes every cost meaningless: its
  // inverse weight under- or overflows, or its products with the others do (docs/conventions.md,
  // "Estimation").
  const Eigen::SelfAdjointEigenSolver<Mat> eig(M, Eigen::EigenvaluesOnly);
  const double lo = eig.eigenvalues().minCoeff(), hi = eig.eigenvalues().maxCoeff();
  if (!(lo >= kMinCovarianceScale && hi <= kMaxCovarianceScale)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.3g", lo < kMinCovarianceScale ? lo : hi);
    throw InvalidInput(what + ": eigenvalue " + buf +
                       " is outside [1e-100, 1e100]: the arithmetic with it is meaningless in double "
                       "precision (rescale the data's units)");
  }
}

void require_bounds(const Vec& lo, const Vec& hi, int n, const std::string& what) {
  if (lo.size() == 0 && hi.size() == 0) return;
  require_size(lo, n, what + " lower bound");
  require_size(hi, n, what + " upper bound");
  for (int i = 0; i < n; ++i) {
    if (std::isnan(lo[i]) || std::isnan(hi[i]))
      throw InvalidInput(what + ": bound " + std::to_string(i + 1) + " is NaN");
    if (lo[i] > hi[i])
      throw InvalidInput(what + ": lower bound " + std::to_string(i + 1) + " exceeds upper bound (" +
                         std::to_string(lo[i]) + " > " + std::to_string(hi[i]) + ")");
    if (lo[i] == std::numeric_limits<double>::infinity() || hi[i] == -std::numeric_limits<double>::infinity())
      throw InvalidInput(what + ": bound " + std::to_string(i + 1) +
                         " leaves no feasible value (lower bound +inf or upper bound -inf)");
  }
}

}  // namespace bomhe
