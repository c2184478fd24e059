#pragma once
// The floor the CHOLMOD window path is held to (docs/conventions.md, "Window solvers", "Reference limit"): a
// hand-written block-tridiagonal Cholesky of the same linear window's normal equations.
//
// Eliminating w_j = x_{j+1} − A x_j − d_j (d_j = B u_{s+j} + c) from the window objective of
// window_problem.hpp leaves a least-squares problem in x_s..x_t whose (halved) normal equations
// H x = g are block tridiagonal with nx×nx blocks, j = 0..L−1:
//   H_jj     = Cᵀ W_j C + [j = 0] P⁻¹ + [j > 0] Q⁻¹ + [j < L−1] Aᵀ Q⁻¹ A
//   H_j+1,j  = −Q⁻¹ A
//   g_j      = Cᵀ W_j y_j + [j = 0] P⁻¹ x̄ + [j > 0] Q⁻¹ d_{j−1} − [j < L−1] Aᵀ Q⁻¹ d_j
// Block Cholesky (hand-written loops): L_0 L_0ᵀ = H_00; M_j = H_j,j−1 L_{j−1}⁻ᵀ, L_j L_jᵀ = H_jj − M_j M_jᵀ;
// then forward and backward block substitution. Blocks are fixed-size Eigen matrices for (nx, ny) = (5, 5)
// and (3, 2) (the leak and heat systems) and dynamic otherwise; storage grows with the first window of a
// shape only, so solve() allocates nothing for a window shape it has seen.

#include <memory>

#include "bomhe/solvers/window/window_problem.hpp"

namespace bomhe::bench {

class BlockTridiagonalReference {
 public:
  BlockTridiagonalReference();
  ~BlockTridiagonalReference();
  BlockTridiagonalReference(const BlockTridiagonalReference&) = delete;
  BlockTridiagonalReference& operator=(const BlockTridiagonalReference&) = delete;

  // Solves the window (problem.model must be linear; bounds are ignored): x, w and the window
  // cost as in WindowSolution. out.success is false when a pivot block is not positive definite.
  // Storage grows on the first window of a new shape (nx, ny, length, number of weights) only.
  void solve(const WindowProblem& problem, WindowSolution& out);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bomhe::bench
