#pragma once
// Squared-exponential ARD kernel (the paper's eq. 10, docs/conventions.md, "Bayesian optimisation") with its
// hyperparameters kept in log space:
//   k(a, b) = σ² exp(−½ Σ_i (a_i − b_i)² / ℓ_i²),   parameters p = (log σ², log ℓ_1..log ℓ_d, log σ_n²).
// The noise variance σ_n² belongs to the parameter vector (as in Limbo) but is added by the GP on the
// diagonal only; k itself is noise-free.

#include "bomhe/models/types.hpp"

namespace bomhe {

class SquaredExponentialArd {
 public:
  explicit SquaredExponentialArd(int dim);

  static int parameter_count(int dim) { return dim + 2; }
  int dim() const { return dim_; }

  // p = (log σ², log ℓ_1..log ℓ_d, log σ_n²); throws InvalidInput on a wrong size or a non-finite entry.
  void set_log_parameters(const Vec& p);
  const Vec& log_parameters() const { return log_parameters_; }

  double signal_variance() const { return signal_variance_; }
  const Vec& length_scales() const { return length_scales_; }
  const Vec& inverse_squared_length_scales() const { return inv_sq_lengths_; }
  double noise_variance() const { return noise_variance_; }

  // Noise-free k(a, b).
  double operator()(const Vec& a, const Vec& b) const;
  // k_j = k(x, Xt.row(j)) for every row of Xt (n x d: one point per row, so that the work is
  // vectorised over the points); when dk is given (d x n), dk.col(j) = ∂k_j/∂x.
  void cross_rows(const Vec& x, const Mat& Xt, Vec& k, Mat* dk = nullptr) const;

 private:
  int dim_;
  Vec log_parameters_;
  double signal_variance_ = 1.0;
  Vec length_scales_;
  Vec inv_sq_lengths_;
  double noise_variance_ = 1e-6;
};

}  // namespace bomhe
