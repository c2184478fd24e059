#include "bomhe/solvers/bo/test_functions.hpp"

#include <cmath>

namespace bomhe::test_functions {

double branin(const Vec& x) {
  const double a = 1.0, b = 5.1 / (4.0 * M_PI * M_PI), c = 5.0 / M_PI, r = 6.0, s = 10.0,
               t = 1.0 / (8.0 * M_PI);
  const double q = x[1] - b * x[0] * x[0] + c * x[0] - r;
  return a * q * q + s * (1.0 - t) * std::cos(x[0]) + s;
}

double hartmann6(const Vec& x) {
  static const double alpha[4] = {1.0, 1.2, 3.0, 3.2};
  static const double A[4][6] = {{10, 3, 17, 3.5, 1.7, 8},
                                 {0.05, 10, 17, 0.1, 8, 14},
                                 {3, 3.5, 1.7, 10, 17, 8},
                                 {17, 8, 0.05, 10, 0.1, 14}};
  static const double P[4][6] = {{0.1312, 0.1696, 0.5569, 0.0124, 0.8283, 0.5886},
                                 {0.2329, 0.4135, 0.8307, 0.3736, 0.1004, 0.9991},
                                 {0.2348, 0.1451, 0.3522, 0.2883, 0.3047, 0.6650},
                                 {0.4047, 0.8828, 0.8732, 0.5743, 0.1091, 0.0381}};
  double sum = 0.0;
  for (int i = 0; i < 4; ++i) {
    double inner = 0.0;
    for (int j = 0; j < 6; ++j) inner += A[i][j] * (x[j] - P[i][j]) * (x[j] - P[i][j]);
    sum += alpha[i] * std::exp(-inner);
  }
  return -sum;
}

TestProblem branin_problem() {
  TestProblem p;
  p.name = "branin";
  p.f = branin;
  p.lo = Vec(2);
  p.lo << -5.0, 0.0;
  p.hi = Vec(2);
  p.hi << 10.0, 15.0;
  p.minimum = 0.397887357729739;
  p.argmin = Vec(2);
  p.argmin << M_PI, 2.275;
  return p;
}

TestProblem hartmann6_problem() {
  TestProblem p;
  p.name = "hartmann6";
  p.f = hartmann6;
  p.lo = Vec::Zero(6);
  p.hi = Vec::Ones(6);
  p.minimum = -3.32236801141551;
  p.argmin = Vec(6);
  p.argmin << 0.20168951, 0.15001069, 0.47687398, 0.27533243, 0.31165162, 0.65730054;
  return p;
}

}  // namespace bomhe::test_functions
