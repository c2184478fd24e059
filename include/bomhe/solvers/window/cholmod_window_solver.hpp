#pragma once
// Exact sparse least-squares solve of a linear window (docs/design.md). Eliminating w_k = x_{k+1} − A x_k
// − B u_k − c leaves a least-squares problem in x whose normal matrix is block tridiagonal. It is
// assembled directly in CHOLMOD's compressed-column form, analysed once per window length and
// factorised (simplicial LDLᵀ) per window. After the first window of a length, a solve allocates
// no memory. The same solver solves the whole record (full information: s = 0, t = T; see
// full_information.hpp).
//
// Caching: the products AᵀQ⁻¹A, Q⁻¹A and, per distinct measurement weight, CᵀWC and CᵀW are kept
// between solves and recomputed only when A, C, Q⁻¹ or the weights change value (compared on each
// solve, which is cheap), so a learner may pass a new model at the same address. Factors are kept
// for the 64 most recently used lengths. One solver per thread: solvers share no state.

#include <cstddef>
#include <memory>

#include "bomhe/solvers/window/window_solver.hpp"

namespace bomhe {

// The registry's "cholmod" (window_solver_registry.hpp).
class CholmodWindowSolver final : public WindowSolver {
 public:
  CholmodWindowSolver();
  ~CholmodWindowSolver() override;

  std::size_t symbolic_analyses() const;  // how many analyses were done (one per length)

 protected:
  // Requires problem.model->as_linear() (throws InvalidInput otherwise); bounds are ignored (the
  // caller checks them); the warm start is not used. `out` is resized only when its shape differs
  // (keep one per length to avoid even that). A factorisation failure (not positive definite,
  // including numerically: a pivot below 1e-12 of its diagonal entry) gives out.success = false, a
  // CHOLMOD status (CHOLMOD_NOT_POSDEF = 1) and the reason (CHOLMOD's message or the pivot test),
  // never a throw. Q⁻¹ and P_s⁻¹ are not checked for definiteness here (P_s⁻¹ may be singular);
  // sizes and finiteness are, throwing InvalidInput.
  void solve_window(const WindowProblem& problem, const WindowSolution* warm_start,
                    WindowSolution& out) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bomhe
