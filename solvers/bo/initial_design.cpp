#include "bomhe/solvers/bo/initial_design.hpp"

#include <numeric>
#include <string>
#include <utility>

namespace bomhe {

Mat latin_hypercube(int n, int d, Rng& rng) {
  if (n < 1 || d < 1)
    throw InvalidInput("latin_hypercube: need n >= 1 points and d >= 1 dimensions, got n = " +
                       std::to_string(n) + ", d = " + std::to_string(d));
  Mat X(d, n);
  std::vector<int> perm(static_cast<std::size_t>(n));
  for (int i = 0; i < d; ++i) {
    std::iota(perm.begin(), perm.end(), 0);
    for (int k = n - 1; k > 0; --k) std::swap(perm[k], perm[rng.uniform_int(k + 1)]);
    for (int j = 0; j < n; ++j) X(i, j) = (perm[j] + rng.uniform()) / n;
  }
  return X;
}

Mat scale_to_unit_cube(const std::vector<Vec>& points, const Vec& lo, const Vec& hi) {
  const Eigen::Index d = lo.size();
  Mat X(d, static_cast<Eigen::Index>(points.size()));
  for (std::size_t j = 0; j < points.size(); ++j) {
    const Vec& p = points[j];
    const std::string name = "initial design point " + std::to_string(j);
    if (p.size() != d)
      throw InvalidInput(name + " has size " + std::to_string(p.size()) + ", expected " + std::to_string(d));
    if (!p.allFinite()) throw InvalidInput(name + " is not finite");
    if ((p.array() < lo.array()).any() || (p.array() > hi.array()).any())
      throw InvalidInput(name + " lies outside the box [lo, hi]");
    X.col(static_cast<Eigen::Index>(j)) = (p - lo).cwiseQuotient(hi - lo);
  }
  return X;
}

}  // namespace bomhe
