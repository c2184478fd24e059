#pragma once
// (L Lᵀ)⁻¹ from a Cholesky factor L, in about n³/3 + n³/3 flops (LAPACK's dtrtri + dlauum, written on
// Eigen's triangular products): the triangular inverse U = L⁻¹ by recursive 2 x 2 blocking, then the
// lower triangle of UᵀU by the same blocking. Forming K⁻¹ by solving L X = I and a rank-n update costs
// about 2n³ instead, because neither step knows that its right-hand side is triangular. The GP's
// likelihood gradient needs K⁻¹ (Rasmussen & Williams eq. 5.9) at every evaluation of a fit.

#include "bomhe/models/types.hpp"

namespace bomhe {

// L: n x n, only its lower triangle is read (the strict upper part may hold anything). On return the
// lower triangle of Kinv holds that of (L Lᵀ)⁻¹; its strict upper part is unspecified. work is scratch
// (resized to n x n when smaller; no allocation when it already is). Kinv must not alias L or work.
void inverse_from_cholesky(const Mat& L, Mat& Kinv, Mat& work);

}  // namespace bomhe
