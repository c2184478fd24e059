#pragma once
// Initial design for Bayesian optimisation (docs/conventions.md, "Bayesian optimisation"): a seeded Latin
// hypercube on the unit cube, or user-given points scaled into it.

#include <vector>

#include "bomhe/models/random.hpp"
#include "bomhe/models/types.hpp"

namespace bomhe {

// n points in [0, 1)^d as the columns of a d x n matrix: in every dimension each of the n strata
// [k/n, (k+1)/n) holds exactly one point, at a uniform position inside it; strata are paired across
// dimensions by independent random permutations (Fisher–Yates with rng).
Mat latin_hypercube(int n, int d, Rng& rng);

// User points θ (original units, inside [lo, hi]) mapped to the unit cube, as columns.
// Throws InvalidInput naming the point when a size is wrong or a point is non-finite or outside the box.
Mat scale_to_unit_cube(const std::vector<Vec>& points, const Vec& lo, const Vec& hi);

}  // namespace bomhe
