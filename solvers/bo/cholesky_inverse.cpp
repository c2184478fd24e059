#include "bomhe/solvers/bo/cholesky_inverse.hpp"

namespace bomhe {

namespace {

// Blocks at or below this size are done with plain loops; above it the work is in Eigen's
// triangular matrix products.
constexpr Eigen::Index kLeaf = 24;

using Block = Eigen::Ref<Mat>;

// T := T⁻¹ for the lower triangle of T (strict upper part neither read nor written).
void invert_lower(Block T, Block work) {
  const Eigen::Index n = T.rows();
  if (n <= kLeaf) {
    // LAPACK dtrti2 (lower, non-unit): columns from the right, each from the already inverted
    // trailing block: T(j+1:, j) := −T(j, j)⁻¹ · T⁻¹(j+1:, j+1:) · T(j+1:, j).
    double column[kLeaf];
    for (Eigen::Index j = n - 1; j >= 0; --j) {
      T(j, j) = 1.0 / T(j, j);
      const Eigen::Index m = n - 1 - j;
      for (Eigen::Index i = 0; i < m; ++i) column[i] = T(j + 1 + i, j);
      for (Eigen::Index i = 0; i < m; ++i) {
        double s = 0.0;
        for (Eigen::Index k = 0; k <= i; ++k) s += T(j + 1 + i, j + 1 + k) * column[k];
        T(j + 1 + i, j) = -T(j, j) * s;
      }
    }
    return;
  }
  // T = [A 0; B C]:  T⁻¹ = [A⁻¹ 0; −C⁻¹ B A⁻¹  C⁻¹].
  const Eigen::Index h = n / 2, r = n - h;
  invert_lower(T.topLeftCorner(h, h), work);
  invert_lower(T.bottomRightCorner(r, r), work);
  auto W = work.topLeftCorner(r, h);
  W.noalias() = T.bottomLeftCorner(r, h) * T.topLeftCorner(h, h).triangularView<Eigen::Lower>();
  auto B = T.bottomLeftCorner(r, h);
  B.noalias() = T.bottomRightCorner(r, r).triangularView<Eigen::Lower>() * W;
  B *= -1.0;
}

// Lower triangle of K := UᵀU for the lower triangle of U (U's strict upper part is not read).
void lower_gram(const Eigen::Ref<const Mat>& U, Block K) {
  const Eigen::Index n = U.rows();
  if (n <= kLeaf) {
    // (UᵀU)_ij = Σ_{k ≥ i} U_ki U_kj for i ≥ j (U lower).
    for (Eigen::Index j = 0; j < n; ++j)
      for (Eigen::Index i = j; i < n; ++i) {
        double s = 0.0;
        for (Eigen::Index k = i; k < n; ++k) s += U(k, i) * U(k, j);
        K(i, j) = s;
      }
    return;
  }
  // U = [A 0; B C]:  UᵀU = [AᵀA + BᵀB  BᵀC; CᵀB  CᵀC].
  const Eigen::Index h = n / 2, r = n - h;
  lower_gram(U.topLeftCorner(h, h), K.topLeftCorner(h, h));
  K.topLeftCorner(h, h).selfadjointView<Eigen::Lower>().rankUpdate(U.bottomLeftCorner(r, h).transpose());
  K.bottomLeftCorner(r, h).noalias() =
      U.bottomRightCorner(r, r).triangularView<Eigen::Lower>().transpose() * U.bottomLeftCorner(r, h);
  lower_gram(U.bottomRightCorner(r, r), K.bottomRightCorner(r, r));
}

}  // namespace

void inverse_from_cholesky(const Mat& L, Mat& Kinv, Mat& work) {
  const Eigen::Index n = L.rows();
  if (work.rows() < n || work.cols() < n) work.resize(n, n);
  Kinv.resize(n, n);
  // U = L⁻¹ in work's lower triangle, then K⁻¹ = UᵀU.
  work.topLeftCorner(n, n).triangularView<Eigen::Lower>() = L.triangularView<Eigen::Lower>();
  // The inversion needs scratch of its own (≤ n/2 x n/2): Kinv, not yet in use, serves.
  invert_lower(work.topLeftCorner(n, n), Kinv);
  lower_gram(work.topLeftCorner(n, n), Kinv);
}

}  // namespace bomhe
