#pragma once
// Ipopt solve of one MHE window (SPEC §3): a TNLP over z = (x_s..x_t, w_s..w_{t−1}) with the
// dynamics as equality constraints, exact sparse Jacobian and exact Lagrangian Hessian. The sparsity
// structure is built once per window length and reused; MUMPS is the linear solver.
//
// Thread safety: distinct solver objects may be used from different threads. Ipopt 3.11 with
// MUMPS is not safe for concurrent solves (MUMPS keeps process-wide state; Ipopt >= 3.14 serialises
// its MUMPS calls for that reason), so the Ipopt part of every solve, including the model
// evaluations it calls back, runs under one process-wide mutex. One object is not thread-safe.

#include <cstddef>
#include <memory>
#include <string>

#include "bomhe/solvers/window/window_solver.hpp"

namespace bomhe {

struct IpoptOptions {
  double tol = 1e-10;                    // Ipopt "tol"
  double acceptable_tol = 1e-7;          // Ipopt "acceptable_tol"
  int max_iter = 200;                    // Ipopt "max_iter"
  std::string mu_strategy = "adaptive";  // "adaptive" or "monotone"
  int print_level = 0;                   // Ipopt "print_level" (0 = silent, banner included)
  bool warm_start = true;                // use the guess's multipliers (warm_start_init_point yes)
  double warm_start_mu_init = 1e-6;      // Ipopt "mu_init" for warm starts (cold starts: Ipopt's 0.1)
};

// Ipopt's ApplicationReturnStatus by name ("Solve_Succeeded", "Infeasible_Problem_Detected", ...).
const char* ipopt_status_name(int status);

// The registry's "ipopt" (window_solver_registry.hpp): the reference, and the fallback.
class IpoptWindowSolver final : public WindowSolver {
 public:
  // Throws InvalidInput for an option Ipopt rejects (or a non-positive tolerance).
  explicit IpoptWindowSolver(IpoptOptions options = {});
  ~IpoptWindowSolver() override;

  // solve(problem, guess, out) solves the window. `guess` (may be null) gives the initial point: x and w of
  // the right sizes, and, when options.warm_start and its multipliers have the right sizes, the multipliers
  // too. Without a usable guess the start is x_prior propagated through f with w = 0. Never throws for a
  // failed solve: out.success = false, out.status = Ipopt's return status and out.reason its name. Throws
  // InvalidInput for an inconsistent problem (sizes, missing pointers). On return out.lambda has
  // (length−1)·nx entries (dynamics multipliers, stage by stage) and out.z_lo, out.z_hi have (2·length−1)·nx
  // entries in the stage-wise order [x_s, w_s, x_{s+1}, ..., x_t] (zero where a variable has no bound).

  const IpoptOptions& options() const { return options_; }

  struct Counters {
    std::size_t solves = 0;
    std::size_t structures_built = 0;  // sparsity patterns built (one per window length and nx)
    std::size_t optimize_calls = 0;    // Ipopt OptimizeTNLP: structure or bound pattern changed
    std::size_t reoptimize_calls = 0;  // Ipopt ReOptimizeTNLP with warm_start_same_structure
  };
  const Counters& counters() const;

 protected:
  void solve_window(const WindowProblem& problem, const WindowSolution* guess, WindowSolution& out) override;

 private:
  struct Impl;
  IpoptOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bomhe
