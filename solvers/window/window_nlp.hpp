#pragma once
// Internal: one MHE window (docs/conventions.md, "Estimation") as an Ipopt TNLP. Used by IpoptWindowSolver
// and exposed here so the tests can check every derivative against finite differences.
//
// Variable ordering, stage-wise interleaved (L = window length, n = (2L−1)·nx):
//   z = [x_s, w_s, x_{s+1}, w_{s+1}, ..., w_{t−1}, x_t],   x_j at 2·nx·j, w_j at 2·nx·j + nx.
// Constraints, one nx-block per stage j = 0..L−2 (m = (L−1)·nx):
//   g_j = x_{j+1} − f(x_j, u_{s+j}) − w_j = 0.
// The objective is separable per stage and f depends on x_j only, so the Lagrangian Hessian is block
// diagonal ((2L−1) dense nx×nx blocks) and the constraint Jacobian is banded: with this ordering
// the KKT matrix is banded with bandwidth O(nx), which MUMPS orders and factors in linear time.
// The nonzero pattern depends only on (L, nx); WindowStructure holds it.

#include <vector>

#include "bomhe/solvers/window/window_problem.hpp"
#include "coin/IpTNLP.hpp"

namespace bomhe::detail {

// Nonzero pattern of the window NLP for one (length, nx); built once and shared by all windows
// of that length.
struct WindowStructure {
  int length = 0;
  int nx = 0;
  int n = 0;                                     // variables
  int m = 0;                                     // equality constraints
  std::vector<Ipopt::Index> jac_row, jac_col;    // constraint Jacobian, row by row
  std::vector<Ipopt::Index> hess_row, hess_col;  // lower triangle of each diagonal block, row by row

  static WindowStructure build(int length, int nx);
  int x_offset(int j) const { return 2 * nx * j; }
  int w_offset(int j) const { return 2 * nx * j + nx; }
};

// Throws InvalidInput, naming the field, when the problem is inconsistent: null pointers, sizes
// that disagree with the model, window indices outside the data, bad bounds, non-finite prior.
void validate_window(const WindowProblem& problem);

// Packs (x, w) into z in the ordering above and back.
void pack_window(const WindowStructure& s, const Mat& x, const Mat& w, Vec& z);
void unpack_window(const WindowStructure& s, const Vec& z, Mat& x, Mat& w);

// Bound value Ipopt reads as "no bound": beyond nlp_{lower,upper}_bound_inf (±1e19).
constexpr double kIpoptInfinity = 2e19;

class WindowNlp : public Ipopt::TNLP {
 public:
  // Sets the window to solve. `problem` and `structure` must outlive the solve and must match
  // (structure.length == problem.length(), structure.nx == model nx); the problem must have
  // passed validate_window. The starting point and multipliers are then set through start().
  void bind(const WindowProblem& problem, const WindowStructure& structure);

  // Starting point handed to Ipopt: z (size n), and the multipliers Ipopt asks for only when
  // warm_start_init_point = yes (lambda size m; z_lo, z_hi size n, or empty for zeros).
  struct Start {
    Vec z, lambda, z_lo, z_hi;
  };
  Start& start() { return start_; }

  // Result of the last solve (valid when finalized()).
  struct Result {
    Vec z, lambda, z_lo, z_hi;
    double objective = 0.0;
    bool finalized = false;
  };
  const Result& result() const { return result_; }
  void clear_result() { result_.finalized = false; }

  // Objective of the window at z (the WindowProblem formula), usable without Ipopt.
  double objective(const Vec& z);

  // Ipopt::TNLP.
  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g, Ipopt::Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override;
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m,
                       Ipopt::Number* g_l, Ipopt::Number* g_u) override;
  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool init_z, Ipopt::Number* z_L,
                          Ipopt::Number* z_U, Ipopt::Index m, bool init_lambda,
                          Ipopt::Number* lambda) override;
  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Number& obj_value) override;
  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Number* grad_f) override;
  bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Index m, Ipopt::Number* g) override;
  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Index m, Ipopt::Index nele_jac,
                  Ipopt::Index* iRow, Ipopt::Index* jCol, Ipopt::Number* values) override;
  bool eval_h(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Number obj_factor, Ipopt::Index m,
              const Ipopt::Number* lambda, bool new_lambda, Ipopt::Index nele_hess, Ipopt::Index* iRow,
              Ipopt::Index* jCol, Ipopt::Number* values) override;
  void finalize_solution(Ipopt::SolverReturn status, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number* z_L, const Ipopt::Number* z_U, Ipopt::Index m,
                         const Ipopt::Number* g, const Ipopt::Number* lambda, Ipopt::Number obj_value,
                         const Ipopt::IpoptData* ip_data, Ipopt::IpoptCalculatedQuantities* ip_cq) override;

 private:
  bool bound_ok(Ipopt::Index n, Ipopt::Index m) const;
  const Vec& load_x(const Ipopt::Number* z, int j);  // x_j into xj_
  const Vec& load_u(int j);                          // u_{s+j} into uj_ (empty when nu = 0)
  double objective_raw(const Ipopt::Number* z);

  const WindowProblem* p_ = nullptr;
  const WindowStructure* s_ = nullptr;
  bool linear_ = false;
  Start start_;
  Result result_;
  // Workspaces sized in bind(), so evaluations reuse their storage.
  Vec xj_, uj_, r_, wr_, tmp_;
  Mat block_, sym_q_, sym_p_;
};

}  // namespace bomhe::detail
