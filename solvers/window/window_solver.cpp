#include "bomhe/solvers/window/window_solver.hpp"

#include <chrono>

namespace bomhe {

const WindowReport& WindowSolver::solve(const WindowProblem& window, const WindowSolution* warm_start,
                                        WindowSolution& out) {
  const auto start = std::chrono::steady_clock::now();
  out.reason.clear();
  out.rejected_non_finite = 0;
  solve_window(window, warm_start, out);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace bomhe
