#pragma once
// Gauss–Newton SQP for a nonlinear window (SPEC §3, "Structured QP interior point and Gauss–Newton
// SQP"). The window of window_problem.hpp with w eliminated, w_j = x_{j+1} − f(x_j, u_j), is a
// nonlinear least-squares problem in X = (x_s..x_t) with simple bounds on x and nonlinear
// inequalities w_lo ≤ x_{j+1} − f(x_j) ≤ w_hi. Each iteration linearises f and h at the iterate
// (F_j = ∂f/∂x, H_j = ∂h/∂x), which gives exactly the structured window QP of
// qp_interior_point.hpp (Gauss–Newton Hessian: the exact gradient, no second derivatives; after
// `exact_hessian_after` iterations the exact Hessian of the Lagrangian, see SqpOptions), solves
// it with the QP interior point, and globalises the step X_qp − X by a backtracking (Armijo) line
// search on the exact ℓ1 penalty merit  cost(X) + ν Σ_j ‖violation of the w bounds at X‖₁
// (ν above the largest w-bound multiplier). Every iterate satisfies the x bounds (the QP keeps
// them, the line search moves along a segment between feasible points). A trial point at which
// the model returns NaN/inf is rejected (the step is shortened) and counted.
//
// Stopping: a step with ‖ΔX‖∞ ≤ tol·(1 + ‖X‖∞) — at such a point the QP's optimality conditions
// are the NLP's KKT conditions up to Gauss–Newton's Hessian term times ΔX, so the gradient of the
// Lagrangian is zero to that order — or a full step ‖ΔX‖∞ ≤ 1e-6·(1 + ‖X‖∞) that changes the merit
// by less than 1e-13 relative (the QP's rounding limits the step there).
//
// Real-time iteration mode (real_time_iterations = k > 0): exactly k SQP steps per window from the
// warm start (the shifted previous window), no convergence test, reported as success. Online this
// bounds the time per window; the price is accuracy: the estimate is only as close to the window
// optimum as k Gauss–Newton steps from the warm start get it (docs/user-guide.md gives the figure).
//
// One object per thread; no global state.

#include <memory>

#include "bomhe/solvers/window/qp_interior_point.hpp"
#include "bomhe/solvers/window/window_solver.hpp"

namespace bomhe {

struct SqpOptions {
  double tol = 1e-8;             // step tolerance (relative), see above
  int max_iterations = 100;      // SQP iterations
  int real_time_iterations = 0;  // > 0: real-time iteration mode with this many steps per window
  // Gauss–Newton steps before the exact Hessian: from iteration k on (0 = from the start) the QP
  // also carries the Lagrangian's second-order terms −Σ (W r_y)ᵢ ∇²hᵢ − Σ (Q⁻¹w)ᵢ ∇²fᵢ (the
  // model's h_hessian / f_hessian) in its stage blocks, which turns Gauss–Newton's linear rate on
  // windows with large residuals or strong curvature into Newton's quadratic one. An iteration
  // whose exact-Hessian QP is not positive definite (or fails) takes the Gauss–Newton step.
  // −1: Gauss–Newton only. Through the model's f_hessian_into / h_hessian_into these steps allocate
  // nothing either (AutoDiffModel with nx ≤ 8 and a functor with f_into / h_into).
  int exact_hessian_after = 8;
  QpIpmOptions qp;  // the QP subproblem's options
};

enum class SqpStatus {
  solved = 0,
  max_iterations = 1,
  line_search_failed = 2,
  qp_failed = 3,
  non_finite_start = 4,
  real_time = 5,  // real-time iteration mode: the fixed number of steps was taken
};
const char* sqp_status_name(SqpStatus status);

// The registry's "sqp" (window_solver_registry.hpp).
class GaussNewtonSqp final : public WindowSolver {
 public:
  explicit GaussNewtonSqp(SqpOptions options = {});  // throws InvalidInput for bad options
  ~GaussNewtonSqp() override;

  SqpStatus last_status() const;
  int last_qp_iterations() const;        // QP interior-point iterations of the last solve
  int last_rejected_non_finite() const;  // trial points rejected because the model gave NaN/inf
  int last_exact_hessian_steps() const;  // iterations of the last solve that used the exact Hessian
  const SqpOptions& options() const { return options_; }

 protected:
  // `guess` (may be null) gives the start x (nx × length; other sizes are ignored), projected onto
  // the x bounds; without it, x_prior propagated through f. out: x, w, cost (the window cost),
  // success, status (an SqpStatus) and its reason, iterations (SQP steps), rejected_non_finite,
  // z_lo/z_hi (the last QP's bound multipliers, Ipopt's stage order); out.lambda is left empty.
  // Never throws for a numerical failure; throws InvalidInput for an inconsistent problem.
  void solve_window(const WindowProblem& problem, const WindowSolution* guess, WindowSolution& out) override;

 private:
  struct Impl;
  SqpOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bomhe
