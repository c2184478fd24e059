#pragma once
// Standard global-optimisation test functions for the Bayesian optimiser (tests and benchmarks).

#include <functional>
#include <string>

#include "bomhe/models/types.hpp"

namespace bomhe::test_functions {

// Branin–Hoo on [−5, 10] x [0, 15]; global minimum 0.397887 at (−π, 12.275), (π, 2.275), (9.42478, 2.475).
double branin(const Vec& x);
// Hartmann-6 on [0, 1]^6; global minimum −3.32237 at (0.20169, 0.150011, 0.476874, 0.275332, 0.311652,
// 0.6573).
double hartmann6(const Vec& x);

struct TestProblem {
  std::string name;
  std::function<double(const Vec&)> f;
  Vec lo, hi;
  double minimum;
  Vec argmin;  // one global minimiser
};

TestProblem branin_problem();
TestProblem hartmann6_problem();

}  // namespace bomhe::test_functions
