#pragma once
// A linear window without bounds by a block recursion on fixed-size blocks (docs/design.md,
// "The Riccati window solver"): eliminating w_j = x_{j+1} − A x_j − d_j (d_j = B u_{s+j} + c)
// leaves a least-squares problem in x_s..x_t whose normal equations H x = g are block tridiagonal
// with nx×nx blocks, j = 0..L−1:
//   H_jj    = Cᵀ W_j C + [j = 0] P⁻¹ + [j > 0] Q⁻¹ + [j < L−1] Aᵀ Q⁻¹ A,   H_j+1,j = −Q⁻¹ A,
//   g_j     = Cᵀ W_j y_j + [j = 0] P⁻¹ x̄ + [j > 0] Q⁻¹ d_{j−1} − [j < L−1] Aᵀ Q⁻¹ d_j.
// One forward sweep assembles each block, forms its Schur complement S_j = H_jj − M_j M_jᵀ with
// M_j = H_j,j−1 L_{j−1}⁻ᵀ (the information-form Riccati recursion of a Kalman filter run over the
// window), factors S_j = L_j L_jᵀ and substitutes forward; one backward sweep gives x. Blocks have
// compile-time sizes for (nx, ny) = (5, 5), (3, 2), (3, 1), (2, 1) and are dynamic otherwise.
//
// The same answer as CholmodWindowSolver (the same elimination order, LLᵀ instead of LDLᵀ) with the
// same failure rule: a pivot at or below 1e-12 of its diagonal entry of H means not positive
// definite (status 1, never a throw). AᵀQ⁻¹A, Q⁻¹A and, per distinct measurement weight, CᵀWC and
// CᵀW are kept between solves and recomputed only when A, C, Q⁻¹ or a weight changes value, so a
// learner may pass a new model at the same address. After the first window of a length a solve
// allocates nothing. One solver per thread. The registry's "riccati" (window_solver_registry.hpp).

#include <memory>

#include "bomhe/solvers/window/window_solver.hpp"

namespace bomhe {

class RiccatiWindowSolver final : public WindowSolver {
 public:
  RiccatiWindowSolver();
  ~RiccatiWindowSolver() override;

  // status values of a solve
  static constexpr int kSolved = 0;
  static constexpr int kNotPositiveDefinite = 1;

 protected:
  // Requires problem.model->as_linear() (InvalidInput otherwise, and for inconsistent sizes or a
  // non-finite prior); bounds are ignored (the caller checks them); the warm start is not used.
  // out: x, w, cost (the window cost), success, status, iterations = 1; no multipliers.
  void solve_window(const WindowProblem& problem, const WindowSolution* warm_start,
                    WindowSolution& out) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bomhe
