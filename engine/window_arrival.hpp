#pragma once
// The windowing and the arrival cost of an MHE pass (docs/design.md, "Windowing and the arrival
// cost"), one home for MovingHorizonEstimator and LinearMhePass, and the window count KalmanObjective
// weights its innovations by. Internal to engine/.
//
// Window t covers k = s..t, s = window_start(t, N). Its arrival term ‖x_s − x̄_s‖²_{P_s⁻¹} is the
// user's prior (x̂0, P0) while s = 0; after that x̄_s and P_s come from the caller's Riccati
// recursion (docs/user-guide.md, "Why unbounded linear MHE equals the Kalman filter").

#include <Eigen/Cholesky>
#include <algorithm>

#include "bomhe/models/types.hpp"
#include "bomhe/solvers/window/window_problem.hpp"

namespace bomhe {

// First sample of window t: s = max(0, t − N).
inline int window_start(int t, int horizon) { return std::max(0, t - horizon); }

// How many of the windows t = 0..samples−1 hold sample k: min(N + 1, samples − k). It is the weight
// of sample k's innovation term in J(θ) = Σ_t J'_t for the unbounded linear pass.
inline int windows_containing(int k, int horizon, int samples) { return std::min(horizon + 1, samples - k); }

class ArrivalCost {
 public:
  // x0, P0: the user's prior on x_0 (P0 SPD, checked by the caller).
  ArrivalCost(const Vec& x0, const Mat& P0);

  // Writes window [s, t]'s s, t (shifted by `offset`, the first buffered sample's time) and its
  // arrival term into `problem`: for s = 0 the prior (x̂0, P0⁻¹); else x̄_s = x_bar and the weight
  // P_s⁻¹ of P_s = *P (P null: the constant P0⁻¹, the fixed update). P_s⁻¹ is formed through a
  // Cholesky factor in place, so nothing is allocated once the problem's storage has its size.
  // Returns false when x̄_s or P_s⁻¹ is not finite (a pass that diverged).
  template <class V>
  bool set(WindowProblem& problem, int s, int t, int offset, const V& x_bar, const Mat* P) {
    problem.s = s - offset;
    problem.t = t - offset;
    if (s == 0) {
      problem.x_prior = x0_;
      problem.P_prior_inv = P0_inv_;
    } else {
      problem.x_prior = x_bar;
      if (P == nullptr) {
        problem.P_prior_inv = P0_inv_;
      } else {
        llt_.compute(*P);
        problem.P_prior_inv.setIdentity(P->rows(), P->cols());
        llt_.solveInPlace(problem.P_prior_inv);
      }
    }
    return problem.x_prior.allFinite() && problem.P_prior_inv.allFinite();
  }

  const Mat& P0_inv() const { return P0_inv_; }

 private:
  Vec x0_;
  Mat P0_inv_;
  Eigen::LLT<Mat> llt_;
};

}  // namespace bomhe
