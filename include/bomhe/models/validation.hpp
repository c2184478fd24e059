#pragma once
// Input checks shared by every layer; each throws InvalidInput with a message naming `what`.

#include <string>

#include "bomhe/models/types.hpp"

namespace bomhe {

// The eigenvalues a covariance may have: beyond, its inverse weight or its products with the data
// and the other covariances leave double precision's range (P0 = 1e308, Q = 5e-324).
inline constexpr double kMinCovarianceScale = 1e-100, kMaxCovarianceScale = 1e100;

// Symmetric (to 1e-10 relative) and positive definite, of size n x n (n < 0: any size), with every
// eigenvalue in [kMinCovarianceScale, kMaxCovarianceScale]: every caller passes a covariance.
void require_spd(const Mat& M, const std::string& what, int n = -1);
void require_size(const Vec& v, int n, const std::string& what);
void require_size(const Mat& M, int rows, int cols, const std::string& what);
void require_finite(const Mat& M, const std::string& what);
// lo <= hi elementwise (infinities allowed, NaN not); both of size n or both empty.
void require_bounds(const Vec& lo, const Vec& hi, int n, const std::string& what);

}  // namespace bomhe
