#pragma once
// Small dense kernels on the fixed-size blocks of the block-tridiagonal window systems (internal to
// solvers/window: the Riccati window solver and the QP interior point). Plain loops: for
// compile-time sizes the compiler unrolls them, which beats Eigen's general LLT and blocked
// triangular solves at 2×2 to 5×5 (the block floor of bench/block_tridiagonal_reference.cpp does
// the same).

#include <Eigen/Core>
#include <cmath>

namespace bomhe::detail {

// In-place dense Cholesky of a small SPD block: the lower triangle of S read, L written, the strict
// upper triangle of L zeroed. A pivot d_j must exceed floor[j] (the block's own diagonal scaled by
// the caller's tolerance; zeros: d_j > 0); false, with `failed` = j, when one does not (NaN included).
template <class M, class V>
bool cholesky(const M& S, M& L, const V& floor, Eigen::Index& failed, double& pivot) {
  const Eigen::Index n = S.rows();
  for (Eigen::Index j = 0; j < n; ++j) {
    double d = S(j, j);
    for (Eigen::Index k = 0; k < j; ++k) d -= L(j, k) * L(j, k);
    if (!(d > floor[j])) {
      failed = j;
      pivot = d;
      return false;
    }
    const double ljj = std::sqrt(d);
    L(j, j) = ljj;
    for (Eigen::Index i = j + 1; i < n; ++i) {
      double v = S(i, j);
      for (Eigen::Index k = 0; k < j; ++k) v -= L(i, k) * L(j, k);
      L(i, j) = v / ljj;
      L(j, i) = 0.0;
    }
  }
  return true;
}

// The same with every pivot required > 0.
template <class M>
bool cholesky(const M& S, M& L) {
  const Eigen::Index n = S.rows();
  for (Eigen::Index j = 0; j < n; ++j) {
    double d = S(j, j);
    for (Eigen::Index k = 0; k < j; ++k) d -= L(j, k) * L(j, k);
    if (!(d > 0.0)) return false;
    const double ljj = std::sqrt(d);
    L(j, j) = ljj;
    for (Eigen::Index i = j + 1; i < n; ++i) {
      double v = S(i, j);
      for (Eigen::Index k = 0; k < j; ++k) v -= L(i, k) * L(j, k);
      L(i, j) = v / ljj;
      L(j, i) = 0.0;
    }
  }
  return true;
}

// X ← X L⁻ᵀ for lower-triangular L (each row of X solves L xᵀ = rowᵀ).
template <class M>
void solve_right_transposed(const M& L, M& X) {
  const Eigen::Index n = L.rows();
  for (Eigen::Index r = 0; r < X.rows(); ++r)
    for (Eigen::Index c = 0; c < n; ++c) {
      double v = X(r, c);
      for (Eigen::Index k = 0; k < c; ++k) v -= X(r, k) * L(c, k);
      X(r, c) = v / L(c, c);
    }
}

// v ← L⁻¹ v and v ← L⁻ᵀ v.
template <class M, class V>
void solve_lower(const M& L, V& v) {
  for (Eigen::Index i = 0; i < L.rows(); ++i) {
    double s = v[i];
    for (Eigen::Index k = 0; k < i; ++k) s -= L(i, k) * v[k];
    v[i] = s / L(i, i);
  }
}
template <class M, class V>
void solve_lower_transposed(const M& L, V& v) {
  for (Eigen::Index i = L.rows() - 1; i >= 0; --i) {
    double s = v[i];
    for (Eigen::Index k = i + 1; k < L.rows(); ++k) s -= L(k, i) * v[k];
    v[i] = s / L(i, i);
  }
}

}  // namespace bomhe::detail
