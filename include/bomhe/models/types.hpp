#pragma once
// Basic types shared by every layer: vectors, matrices, the measured record, the error type.

#include <Eigen/Core>
#include <stdexcept>
#include <string>

namespace bomhe {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;

// Thrown for any input a user can get wrong (dimensions, non-SPD covariances, NaN, N < 1, ...).
// The message names the offending argument or field.
class InvalidInput : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// Thrown when a computation on valid input breaks down numerically (a covariance that is no longer
// positive definite, a factorisation or an iteration that fails). The message gives the reason. The
// command maps it to exit status 1, never 2 (2 is for bad input; docs/design.md, "Error handling").
class NumericalFailure : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A measured (or simulated) record over k = 0..T. Column k of each matrix is sample k.
// Missing measurements are NaN entries of y; u and x must be finite.
struct Record {
  Vec t;  // time stamps, size T+1
  Mat u;  // nu x (T+1); nu may be 0
  Mat y;  // ny x (T+1); NaN = missing
  Mat x;  // nx x (T+1) true state when known (simulation), else 0 x 0

  int samples() const { return static_cast<int>(y.cols()); }  // T+1
  int nu() const { return static_cast<int>(u.rows()); }
  int ny() const { return static_cast<int>(y.rows()); }
  bool has_truth() const { return x.cols() == y.cols() && x.rows() > 0; }
  Vec times() const;  // t, or the sample indices 0, 1, …, T when the record has no time stamps

  // Throws InvalidInput (naming the field) when the record is empty, the column counts differ,
  // or u, t or x hold a non-finite value.
  void validate() const;
};

}  // namespace bomhe
