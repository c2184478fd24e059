#pragma once
// Small dense kernels on the fixed-size blocks of the block-tridiagonal window systems (internal to
// solvers/window: the Riccati window solver and the QP interior point). Plain loops: for
// compile-time sizes the compiler unrolls them, which beats Eigen's general LLT and blocked
// triangular solves at 2×2 to 5×5 (the block floor of bench/block_tridiagonal_reference.cpp does
// the same). A factor keeps the reciprocals of its diagonal, so that the triangular solves multiply
// instead of divide: a division's latency, on the critical path of every substitution, was what the
// substitutions spent their time on.

#include <Eigen/Core>
#include <cmath>

namespace bomhe::detail {

// In-place dense Cholesky of a small SPD block: the lower triangle of S read, L written (the strict
// upper triangle zeroed) and inv[j] = 1 / L(j, j). A pivot d_j must exceed floor[j] (the caller's
// tolerance times the block's diagonal; zeros: d_j > 0); false, with `failed` = j and `pivot` = d_j,
// when one does not (NaN included).
template <class M, class V, class F>
bool cholesky(const M& S, M& L, V& inv, const F& floor, Eigen::Index& failed, double& pivot) {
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
    const double r = 1.0 / ljj;
    L(j, j) = ljj;
    inv[j] = r;
    for (Eigen::Index i = j + 1; i < n; ++i) {
      double v = S(i, j);
      for (Eigen::Index k = 0; k < j; ++k) v -= L(i, k) * L(j, k);
      L(i, j) = v * r;
      L(j, i) = 0.0;
    }
  }
  return true;
}

// The same with every pivot required > 0.
template <class M, class V>
bool cholesky(const M& S, M& L, V& inv) {
  const Eigen::Index n = S.rows();
  for (Eigen::Index j = 0; j < n; ++j) {
    double d = S(j, j);
    for (Eigen::Index k = 0; k < j; ++k) d -= L(j, k) * L(j, k);
    if (!(d > 0.0)) return false;
    const double ljj = std::sqrt(d);
    const double r = 1.0 / ljj;
    L(j, j) = ljj;
    inv[j] = r;
    for (Eigen::Index i = j + 1; i < n; ++i) {
      double v = S(i, j);
      for (Eigen::Index k = 0; k < j; ++k) v -= L(i, k) * L(j, k);
      L(i, j) = v * r;
      L(j, i) = 0.0;
    }
  }
  return true;
}

// X ← X L⁻ᵀ for lower-triangular L with inv = 1 / diag(L) (each row of X solves L xᵀ = rowᵀ).
template <class M, class V>
void solve_right_transposed(const M& L, const V& inv, M& X) {
  const Eigen::Index n = L.rows();
  for (Eigen::Index c = 0; c < n; ++c)
    for (Eigen::Index r = 0; r < X.rows(); ++r) {
      double v = X(r, c);
      for (Eigen::Index k = 0; k < c; ++k) v -= X(r, k) * L(c, k);
      X(r, c) = v * inv[c];
    }
}

// v ← L⁻¹ v and v ← L⁻ᵀ v.
template <class M, class V, class W>
void solve_lower(const M& L, const W& inv, V& v) {
  for (Eigen::Index i = 0; i < L.rows(); ++i) {
    double s = v[i];
    for (Eigen::Index k = 0; k < i; ++k) s -= L(i, k) * v[k];
    v[i] = s * inv[i];
  }
}
template <class M, class V, class W>
void solve_lower_transposed(const M& L, const W& inv, V& v) {
  for (Eigen::Index i = L.rows() - 1; i >= 0; --i) {
    double s = v[i];
    for (Eigen::Index k = i + 1; k < L.rows(); ++k) s -= L(k, i) * v[k];
    v[i] = s * inv[i];
  }
}

// X ← L⁻¹ for lower-triangular L with inv = 1 / diag(L); the strict upper triangle of X is left as
// it is (zero once set). The columns are independent chains, so the products with X that replace
// the substitutions (z = X v) run at the multiplier's throughput, not at a division's latency.
template <class M, class V>
void invert_lower(const M& L, const V& inv, M& X) {
  const Eigen::Index n = L.rows();
  for (Eigen::Index c = 0; c < n; ++c) {
    X(c, c) = inv[c];
    for (Eigen::Index i = c + 1; i < n; ++i) {
      double s = 0.0;
      for (Eigen::Index k = c; k < i; ++k) s -= L(i, k) * X(k, c);
      X(i, c) = s * inv[i];
    }
  }
}

}  // namespace bomhe::detail
