#include "bomhe/solvers/bo/kernel.hpp"

#include <cmath>
#include <string>

namespace bomhe {

SquaredExponentialArd::SquaredExponentialArd(int dim) : dim_(dim) {
  if (dim < 1)
    throw InvalidInput("SquaredExponentialArd: dimension must be >= 1, got " + std::to_string(dim));
  Vec p(parameter_count(dim));
  p.setZero();
  p[dim + 1] = std::log(1e-6);
  set_log_parameters(p);
}

void SquaredExponentialArd::set_log_parameters(const Vec& p) {
  if (p.size() != parameter_count(dim_))
    throw InvalidInput("SquaredExponentialArd: log-parameter vector has size " + std::to_string(p.size()) +
                       ", expected d + 2 = " + std::to_string(parameter_count(dim_)));
  if (!p.allFinite()) throw InvalidInput("SquaredExponentialArd: log-parameters must be finite");
  log_parameters_ = p;
  signal_variance_ = std::exp(p[0]);
  length_scales_ = p.segment(1, dim_).array().exp();
  inv_sq_lengths_ = (-2.0 * p.segment(1, dim_).array()).exp();
  noise_variance_ = std::exp(p[dim_ + 1]);
}

double SquaredExponentialArd::operator()(const Vec& a, const Vec& b) const {
  return signal_variance_ * std::exp(-0.5 * ((a - b).array().square() * inv_sq_lengths_.array()).sum());
}

void SquaredExponentialArd::cross_rows(const Vec& x, const Mat& Xt, Vec& k, Mat* dk) const {
  const Eigen::Index n = Xt.rows();
  // Weighted squared distances, one dimension at a time over all n points, then one vectorised exp.
  k.setZero(n);
  for (int i = 0; i < dim_; ++i) k.array() += (x[i] - Xt.col(i).array()).square() * inv_sq_lengths_[i];
  k = signal_variance_ * (-0.5 * k.array()).exp();
  if (dk != nullptr) {
    // ∂k/∂x_i = −k (x_i − x'_i) / ℓ_i²
    dk->resize(dim_, n);
    for (int i = 0; i < dim_; ++i)
      dk->row(i) = ((-k.array()) * (x[i] - Xt.col(i).array()) * inv_sq_lengths_[i]).transpose();
  }
}

}  // namespace bomhe
