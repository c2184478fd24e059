#include "bomhe/models/linear_model.hpp"

#include <Eigen/Eigenvalues>
#include <limits>

#include "bomhe/models/validation.hpp"

namespace bomhe {

LinearModel::LinearModel(Mat A, Mat B, Mat C, Vec c)
    : A_(std::move(A)), B_(std::move(B)), C_(std::move(C)), c_(std::move(c)) {
  const int n = static_cast<int>(A_.rows());
  if (n < 1 || A_.cols() != n) throw InvalidInput("LinearModel: A must be square and non-empty");
  if (B_.size() == 0) B_.resize(n, 0);
  if (B_.rows() != n)
    throw InvalidInput("LinearModel: B must have as many rows as A (" + std::to_string(n) + ")");
  if (C_.cols() != n || C_.rows() < 1)
    throw InvalidInput("LinearModel: C must have " + std::to_string(n) + " columns and at least one row");
  if (c_.size() == 0) c_ = Vec::Zero(n);
  require_size(c_, n, "LinearModel: offset c");
  require_finite(A_, "LinearModel: A");
  require_finite(B_, "LinearModel: B");
  require_finite(C_, "LinearModel: C");
  require_finite(c_, "LinearModel: c");
}

Vec LinearModel::f(const Vec& x, const Vec& u) const {
  Vec next = A_ * x + c_;
  if (nu() > 0) next.noalias() += B_ * u;
  return next;
}

void LinearModel::f_into(const Vec& x, const Vec& u, Vec& out) const {
  out.noalias() = A_ * x;
  out += c_;
  if (nu() > 0) out.noalias() += B_ * u;
}

double spectral_radius(const Mat& A) {
  if (A.size() == 0) return 0.0;
  Eigen::EigenSolver<Mat> es(A, false);
  if (es.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  return es.eigenvalues().cwiseAbs().maxCoeff();
}

}  // namespace bomhe
