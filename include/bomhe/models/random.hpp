#pragma once
// Seeded randomness (docs/conventions.md, "Estimation"): every draw comes from std::mt19937_64; uniform and
// normal variates are made here from its raw output, so results are bitwise identical across standard
// libraries.

#include <cstdint>
#include <random>

#include "bomhe/models/types.hpp"

namespace bomhe {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}

  std::uint64_t raw() { return engine_(); }
  double uniform();                      // [0, 1), 53 random bits
  double uniform(double lo, double hi);  // [lo, hi)
  double normal();                       // N(0, 1), Marsaglia polar method
  Vec normal(int n);                     // n independent N(0, 1)
  // A draw from N(0, cov) for a symmetric positive semi-definite cov (zero variances allowed).
  Vec gaussian(const Mat& cov);
  int uniform_int(int n);  // {0, ..., n-1}, unbiased

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace bomhe
