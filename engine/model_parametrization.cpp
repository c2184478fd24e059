#include "bomhe/engine/model_parametrization.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <tuple>

namespace bomhe {

namespace {

Mat& matrix_of(char which, Mat& A, Mat& B, Mat& C) { return which == 'A' ? A : which == 'B' ? B : C; }

}  // namespace

ModelParametrization::ModelParametrization(LinearModel base, std::vector<FreeEntry> free)
    : base_(std::move(base)), free_(std::move(free)) {
  std::set<std::tuple<char, int, int>> seen;
  for (std::size_t i = 0; i < free_.size(); ++i) {
    const FreeEntry& e = free_[i];
    const std::string name = "free entry " + std::to_string(i + 1);
    int rows = 0, cols = 0;
    switch (e.matrix) {
      case 'A':
        rows = base_.nx();
        cols = base_.nx();
        break;
      case 'B':
        rows = base_.nx();
        cols = base_.nu();
        break;
      case 'C':
        rows = base_.ny();
        cols = base_.nx();
        break;
      case 'c':
      case 'Q':
        rows = base_.nx();
        cols = 1;
        break;
      case 'R':
        rows = base_.ny();
        cols = 1;
        break;
      case 'K':
        rows = base_.nx();
        cols = base_.ny();
        break;
      default:
        throw InvalidInput(name + ": matrix must be 'A', 'B', 'C', 'c', 'Q', 'R' or 'K', got '" +
                           std::string(1, e.matrix) + "'");
    }
    if (e.row < 0 || e.row >= rows || e.col < 0 || e.col >= cols)
      throw InvalidInput(name + " (" + describe(static_cast<int>(i)) + "): index out of range for a " +
                         std::to_string(rows) + "x" + std::to_string(cols) + " matrix");
    if (!std::isfinite(e.lo) || !std::isfinite(e.hi) || e.lo >= e.hi)
      throw InvalidInput(name + " (" + describe(static_cast<int>(i)) +
                         "): bounds must be finite with lo < hi");
    if (!seen.insert({e.matrix, e.row, e.col}).second)
      throw InvalidInput(name + " (" + describe(static_cast<int>(i)) + "): listed twice");
  }
  if (free_.empty()) throw InvalidInput("model parametrization: no free entries");
}

ModelParametrization ModelParametrization::nonzeros_of_A(const LinearModel& base, double lo, double hi) {
  std::vector<FreeEntry> free;
  for (int i = 0; i < base.nx(); ++i)
    for (int j = 0; j < base.nx(); ++j)
      if (base.A()(i, j) != 0.0) free.push_back({'A', i, j, lo, hi});
  return ModelParametrization(base, std::move(free));
}

ModelParametrization ModelParametrization::general(int nx, int nu, const Mat& C, double lo, double hi,
                                                   bool free_C, bool with_offset, double offset_lo,
                                                   double offset_hi) {
  if (nx < 1 || nu < 0) throw InvalidInput("model parametrization: nx must be >= 1 and nu >= 0");
  LinearModel base(Mat::Zero(nx, nx), Mat::Zero(nx, nu), C);
  std::vector<FreeEntry> free;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < nx; ++j) free.push_back({'A', i, j, lo, hi});
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < nu; ++j) free.push_back({'B', i, j, lo, hi});
  if (free_C)
    for (int i = 0; i < base.ny(); ++i)
      for (int j = 0; j < nx; ++j) free.push_back({'C', i, j, lo, hi});
  if (with_offset)
    for (int i = 0; i < nx; ++i) free.push_back({'c', i, 0, offset_lo, offset_hi});
  return ModelParametrization(std::move(base), std::move(free));
}

Vec ModelParametrization::lower() const {
  Vec v(dimension());
  for (int i = 0; i < dimension(); ++i) v[i] = free_[static_cast<std::size_t>(i)].lo;
  return v;
}

Vec ModelParametrization::upper() const {
  Vec v(dimension());
  for (int i = 0; i < dimension(); ++i) v[i] = free_[static_cast<std::size_t>(i)].hi;
  return v;
}

LinearModel ModelParametrization::model(const Vec& theta) const {
  if (theta.size() != dimension())
    throw InvalidInput("theta has " + std::to_string(theta.size()) + " entries, the parametrization " +
                       std::to_string(dimension()));
  Mat A = base_.A(), B = base_.B(), C = base_.C();
  Vec c = base_.c();
  for (int i = 0; i < dimension(); ++i) {
    const FreeEntry& e = free_[static_cast<std::size_t>(i)];
    if (e.matrix == 'c')
      c[e.row] = theta[i];
    else if (e.matrix == 'Q' || e.matrix == 'R' || e.matrix == 'K')
      continue;
    else
      matrix_of(e.matrix, A, B, C)(e.row, e.col) = theta[i];
  }
  return LinearModel(std::move(A), std::move(B), std::move(C), std::move(c));
}

Vec ModelParametrization::theta(const LinearModel& m, const Mat* Q, const Mat* R, const Mat* K) const {
  if (m.nx() != base_.nx() || m.nu() != base_.nu() || m.ny() != base_.ny())
    throw InvalidInput("model parametrization: the model's shape differs from the base model's");
  Vec th(dimension());
  for (int i = 0; i < dimension(); ++i) {
    const FreeEntry& e = free_[static_cast<std::size_t>(i)];
    if (e.matrix == 'Q' || e.matrix == 'R') {
      const Mat* M = e.matrix == 'Q' ? Q : R;
      const int n = e.matrix == 'Q' ? base_.nx() : base_.ny();
      if (!M || M->rows() != n || M->cols() != n || !((*M)(e.row, e.row) > 0.0))
        throw InvalidInput("model parametrization: " + describe(i) + " needs a " + std::to_string(n) + "x" +
                           std::to_string(n) + " covariance with a positive diagonal");
      th[i] = std::log((*M)(e.row, e.row));
      continue;
    }
    if (e.matrix == 'K') {
      if (!K || K->rows() != base_.nx() || K->cols() != base_.ny())
        throw InvalidInput("model parametrization: " + describe(i) + " needs an " +
                           std::to_string(base_.nx()) + "x" + std::to_string(base_.ny()) +
                           " predictor gain K");
      th[i] = (*K)(e.row, e.col);
      continue;
    }
    th[i] = e.matrix == 'A'   ? m.A()(e.row, e.col)
            : e.matrix == 'B' ? m.B()(e.row, e.col)
            : e.matrix == 'C' ? m.C()(e.row, e.col)
                              : m.c()[e.row];
  }
  return th;
}

bool ModelParametrization::has_similarity_freedom() const {
  int a = 0, c = 0;
  for (const FreeEntry& e : free_) {
    a += e.matrix == 'A';
    c += e.matrix == 'C';
  }
  return a == base_.nx() * base_.nx() && base_.nx() > 1 && (c > 0 || base_.nx() > base_.ny());
}

bool ModelParametrization::has_noise() const {
  for (const FreeEntry& e : free_)
    if (e.matrix == 'Q' || e.matrix == 'R') return true;
  return false;
}

bool ModelParametrization::has_gain() const {
  for (const FreeEntry& e : free_)
    if (e.matrix == 'K') return true;
  return false;
}

Mat ModelParametrization::gain(const Vec& theta, const Mat& K) const {
  if (theta.size() != dimension() || K.rows() != base_.nx() || K.cols() != base_.ny())
    throw InvalidInput(
        "model parametrization: gain needs a θ of the parametrization's size and an nx x ny K");
  Mat out = K;
  for (std::size_t i = 0; i < free_.size(); ++i)
    if (free_[i].matrix == 'K') out(free_[i].row, free_[i].col) = theta[static_cast<Eigen::Index>(i)];
  return out;
}

namespace {

// Any noise entry of a covariance makes it diagonal (off-diagonal entries dropped: a diagonal with
// free variances stays positive definite everywhere in the box).
Mat with_log_diagonal(const std::vector<FreeEntry>& free, const Vec& theta, Mat M, char which) {
  bool any = false;
  for (const FreeEntry& e : free) any |= e.matrix == which;
  if (any) M = Mat(M.diagonal().asDiagonal());
  for (std::size_t i = 0; i < free.size(); ++i)
    if (free[i].matrix == which) M(free[i].row, free[i].row) = std::exp(theta[static_cast<Eigen::Index>(i)]);
  return M;
}

}  // namespace

Mat ModelParametrization::noise_Q(const Vec& theta, const Mat& Q) const {
  if (theta.size() != dimension() || Q.rows() != base_.nx() || Q.cols() != base_.nx())
    throw InvalidInput(
        "model parametrization: noise_Q needs a θ of the parametrization's size and an nx x nx Q");
  return with_log_diagonal(free_, theta, Q, 'Q');
}

Mat ModelParametrization::noise_R(const Vec& theta, const Mat& R) const {
  if (theta.size() != dimension() || R.rows() != base_.ny() || R.cols() != base_.ny())
    throw InvalidInput(
        "model parametrization: noise_R needs a θ of the parametrization's size and an ny x ny R");
  return with_log_diagonal(free_, theta, R, 'R');
}

std::string ModelParametrization::describe(int i) const {
  const FreeEntry& e = free_[static_cast<std::size_t>(i)];
  if (e.matrix == 'Q' || e.matrix == 'R')
    return "log" + std::string(1, e.matrix) + "(" + std::to_string(e.row + 1) + ")";
  if (e.matrix == 'c') return "c(" + std::to_string(e.row + 1) + ")";
  if (e.matrix == 'K') return "K(" + std::to_string(e.row + 1) + "," + std::to_string(e.col + 1) + ")";
  return std::string(1, e.matrix) + "(" + std::to_string(e.row + 1) + "," + std::to_string(e.col + 1) + ")";
}

ModelParametrization ModelParametrization::around_base(double width, const Mat* Q, const Mat* R,
                                                       const Mat* K) const {
  const Vec theta0 = theta(base_, Q, R, K);
  std::vector<FreeEntry> free = free_;
  for (std::size_t i = 0; i < free.size(); ++i) {
    FreeEntry& e = free[i];
    if (e.matrix == 'Q' || e.matrix == 'R' || e.matrix == 'K') continue;  // they keep their own bounds
    double mean = 0.0;
    int count = 0;
    for (std::size_t j = 0; j < free.size(); ++j)
      if (free[j].matrix == e.matrix) {
        mean += std::abs(theta0[static_cast<Eigen::Index>(j)]);
        ++count;
      }
    const double t = theta0[static_cast<Eigen::Index>(i)];
    const double half = width * std::max({std::abs(t), 0.1 * mean / count, 1e-2});
    e.lo = t - half;
    e.hi = t + half;
  }
  return ModelParametrization(base_, std::move(free));
}

}  // namespace bomhe
