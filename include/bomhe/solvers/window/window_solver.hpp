#pragma once
// The one interface of every window solver (docs/design.md, "Window solvers: one seam"), in the
// spirit of acados' table of QP solvers: a solver takes one window (window_problem.hpp) and an
// optional warm start and answers with the window's solution, whose WindowReport says what happened
// — the same fields for every solver, whatever its method. The estimator, the J(θ) pass, the
// command's `--solver` and Python's `solver=` reach every solver through this interface and the
// registry (window_solver_registry.hpp); no caller names a concrete solver class.

#include "bomhe/solvers/window/window_problem.hpp"

namespace bomhe {

class WindowSolver {
 public:
  virtual ~WindowSolver() = default;
  WindowSolver() = default;
  WindowSolver(const WindowSolver&) = delete;
  WindowSolver& operator=(const WindowSolver&) = delete;

  // Solves `window` into `out` (x, w, cost, multipliers where the solver has them) and returns out's
  // report. `warm_start` (may be null) is a guess in the window's shape — the previous window's
  // solution shifted one stage (docs/design.md) — which a solver without a use for it ignores.
  // Never throws for a numerical failure (report.success = false, report.reason says why); throws
  // InvalidInput for an inconsistent problem (sizes, missing pointers, a model it cannot take).
  // Times the call (report.seconds) and clears the reason around the solver's own work.
  const WindowReport& solve(const WindowProblem& window, const WindowSolution* warm_start,
                            WindowSolution& out);

 protected:
  // The solver's work: fills out's trajectory and report (success, status, iterations; reason and
  // rejected_non_finite when they apply). `out.reason` is empty and `out.rejected_non_finite` 0 on entry.
  virtual void solve_window(const WindowProblem& window, const WindowSolution* warm_start,
                            WindowSolution& out) = 0;
};

}  // namespace bomhe
