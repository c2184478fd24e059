#pragma once
// Small summaries the seeded studies report.
#include <algorithm>
#include <vector>

namespace bomhe::test {

// The median (the mean of the two middle values for an even count).
inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace bomhe::test
