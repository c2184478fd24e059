#pragma once
// Structured primal-dual interior-point method (Mehrotra predictor–corrector) for the window QP
// (docs/design.md, "The QP interior point"). The QP is written stage by stage, HPIPM style:
//
//   minimise  Σ_j ‖e_j − C_j x_j‖²_{W_j} + Σ_j ‖w_j‖²_{Q⁻¹} + ‖x_0 − x̄‖²_{P⁻¹}
//   s.t.      w_j = x_{j+1} − A_j x_j − d_j,   x_lo ≤ x_j ≤ x_hi,   w_lo ≤ w_j ≤ w_hi
//
// w is eliminated through the dynamics; its bounds become inequalities on (x_j, x_{j+1}), so the
// barrier terms add to the diagonal blocks and to the stage weight Q⁻¹ + D_w,j only, and every
// Newton system is block tridiagonal with nx×nx blocks. It is solved by a hand-written block
// Cholesky recursion (the sweep of the Riccati window solver) on blocks preallocated once per window
// length (fixed-size blocks for nx, ny = (5,5), (3,2), (3,1), (2,1)); the inverse of each diagonal
// factor is formed once per Newton system, so the two substitutions of every iteration are products.
//
// Cold start: the unconstrained optimum first; when it satisfies every bound it is returned
// (iterations = 1: it is then optimal for the convex bounded problem); else the iterations start
// from it, slacks pushed inside, on the central path. Warm start (the previous window's solution
// shifted one stage, with a multiplier on some bound): the iterations start from it directly, and
// the cold start follows if they fail. Each iteration: the predictor, Mehrotra's corrector (HPIPM's
// conditional one: plain centring when the corrected step would raise μ), and Mehrotra's step-length
// heuristic. Stopping: KKT residuals ≤ tol (relative) and mean complementarity ≤ 1e-3·tol (relative
// to the gradient scale). After the first window of a length, a solve allocates nothing. One solver
// per thread: solvers share no state.

#include <memory>
#include <vector>

#include "bomhe/solvers/window/window_solver.hpp"

namespace bomhe {

struct QpIpmOptions {
  double tol = 1e-10;            // relative tolerance on the KKT residuals and the complementarity
  int max_iterations = 100;      // interior-point iterations after the unconstrained step
  double step_fraction = 0.995;  // the least fraction of the way to the boundary a step takes
  bool warm_start = true;        // start from the warm start a solve is given (false: always cold)
};

// The window QP as stage data (the linearised window of the Gauss–Newton SQP). Sizes: A, d have
// length−1 entries, C, e, W have `length`. G, g are optional (null: none; else ≥ `length` entries):
// xⱼᵀ Gⱼ xⱼ − 2 gⱼᵀ xⱼ is added to the objective (Gⱼ symmetric; the SQP's second-order terms). The
// Newton systems then need H + Σ Gⱼ positive definite, else the solve ends not_positive_definite;
// out.cost leaves these terms out.
struct WindowQp {
  int nx = 0, ny = 0, length = 0;
  std::vector<Mat> A;                   // nx×nx
  std::vector<Vec> d;                   // nx
  std::vector<Mat> C;                   // ny×nx
  std::vector<Vec> e;                   // ny
  std::vector<const Mat*> W;            // ny×ny weights
  const std::vector<Mat>* G = nullptr;  // nx×nx per stage, optional
  const std::vector<Vec>* g = nullptr;  // nx per stage, with G
  Vec x_prior;                          // x̄
  const Mat* P_prior_inv = nullptr;
  const Mat* Q_inv = nullptr;
  Bounds bounds;
};

// Why a QP solve stopped.
enum class QpStatus {
  solved = 0,
  max_iterations = 1,
  not_positive_definite = 2,
  step_failure = 3,
  non_finite = 4
};
const char* qp_status_name(QpStatus status);

// The registry's "qp" (window_solver_registry.hpp).
class QpInteriorPointSolver final : public WindowSolver {
 public:
  explicit QpInteriorPointSolver(QpIpmOptions options = {});
  ~QpInteriorPointSolver() override;

  // The same for stage data; out.cost is the QP objective above.
  void solve_qp(const WindowQp& qp, WindowSolution& out);

  QpStatus last_status() const;
  const QpIpmOptions& options() const { return options_; }

 protected:
  // A linear window (problem.model->as_linear() required, else InvalidInput) with its bounds.
  // out: x, w, cost (the window cost), success, status (a QpStatus) and its reason, iterations
  // (Newton systems factored; 1 = the unconstrained step sufficed); out.z_lo, out.z_hi: bound
  // multipliers of the window cost in Ipopt's stage-wise order [x_s, w_s, x_{s+1}, ..., x_t];
  // out.lambda is left empty. `warm_start` (may be null, may be &out): x of the window's shape and
  // z_lo, z_hi in the same order; another shape, or no multiplier on any bound, means a cold start.
  // Never throws for a numerical failure; throws InvalidInput for inconsistent sizes.
  void solve_window(const WindowProblem& problem, const WindowSolution* warm_start,
                    WindowSolution& out) override;

 private:
  struct Impl;
  QpIpmOptions options_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bomhe
