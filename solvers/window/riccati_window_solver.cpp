#include "bomhe/solvers/window/riccati_window_solver.hpp"

#include <cstdio>
#include <string>
#include <vector>

#include "bomhe/models/linear_model.hpp"
#include "solvers/window/block_kernels.hpp"

namespace bomhe {

namespace {

// The pivot rule of CholmodWindowSolver: d_j ≤ 1e-12 · H_jj means cond(H) ≥ 1e12 (for SPD H,
// d_j ≥ λ_min and H_jj ≤ λ_max), and a singular H (nothing observed, no prior) gives pivots of
// rounding size: the window is not positive definite.
constexpr double kPivotTolerance = 1e-12;

class CoreBase {
 public:
  virtual ~CoreBase() = default;
  virtual void solve(const WindowProblem& p, const LinearModel& m, WindowSolution& out) = 0;
};

// NX, NY: compile-time state and output dimensions, or Eigen::Dynamic. The model, weights and data
// are copied into blocks of these sizes, so every block operation is fixed-size.
template <int NX, int NY>
class Core final : public CoreBase {
  using MatN = Eigen::Matrix<double, NX, NX>;
  using VecN = Eigen::Matrix<double, NX, 1>;
  using MatYN = Eigen::Matrix<double, NY, NX>;
  using MatNY = Eigen::Matrix<double, NX, NY>;
  using MatY = Eigen::Matrix<double, NY, NY>;
  using VecY = Eigen::Matrix<double, NY, 1>;
  template <class T>
  using Vector = std::vector<T, Eigen::aligned_allocator<T>>;

 public:
  Core(int nx, int ny)
      : nx_(nx),
        ny_(ny),
        A_(MatN::Zero(nx, nx)),
        Qi_(MatN::Zero(nx, nx)),
        Pi_(MatN::Zero(nx, nx)),
        QiA_(MatN::Zero(nx, nx)),
        AtQiA_(MatN::Zero(nx, nx)),
        S_(MatN::Zero(nx, nx)),
        C_(MatYN::Zero(ny, nx)),
        xbar_(VecN::Zero(nx)),
        v_(VecN::Zero(nx)),
        r_(VecN::Zero(nx)),
        floor_(VecN::Zero(nx)),
        e_(VecY::Zero(ny)),
        We_(VecY::Zero(ny)) {}

  void solve(const WindowProblem& p, const LinearModel& m, WindowSolution& out) override {
    const int L = p.length();
    reserve(L);
    refresh_model(m, *p.Q_inv);
    refresh_weights(*p.meas);
    Pi_ = p.P_prior_inv;
    xbar_ = p.x_prior;
    drives(p, m);
    if (out.x.rows() != nx_ || out.x.cols() != L) out.x.resize(nx_, L);
    if (out.w.rows() != nx_ || out.w.cols() != L - 1) out.w.resize(nx_, L - 1);
    if (out.lambda.size() != 0) out.lambda.resize(0);
    if (out.z_lo.size() != 0) out.z_lo.resize(0);
    if (out.z_hi.size() != 0) out.z_hi.resize(0);
    out.iterations = 1;
    if (!forward(p, L, out)) {
      out.success = false;
      out.status = RiccatiWindowSolver::kNotPositiveDefinite;
      out.cost = 0.0;
      return;
    }
    backward(L, out);
    out.cost = cost(p, L, out);
    out.success = true;
    out.status = RiccatiWindowSolver::kSolved;
  }

 private:
  void reserve(int L) {
    if (static_cast<int>(Lf_.size()) >= L) return;
    const std::size_t n = static_cast<std::size_t>(L);
    Lf_.resize(n, MatN::Zero(nx_, nx_));
    M_.resize(n, MatN::Zero(nx_, nx_));
    z_.resize(n, VecN::Zero(nx_));
    Li_.resize(n, VecN::Zero(nx_));
    d_.resize(n, VecN::Zero(nx_));
    x_.resize(n, VecN::Zero(nx_));
    y_.resize(n, VecY::Zero(ny_));
  }

  // Q⁻¹A and AᵀQ⁻¹A, recomputed only when A, C or Q⁻¹ changed value (compared on every solve).
  void refresh_model(const LinearModel& m, const Mat& Qi) {
    if (model_valid_ && A_ == m.A() && C_ == m.C() && Qi_ == Qi) return;
    A_ = m.A();
    C_ = m.C();
    Qi_ = Qi;
    QiA_.noalias() = Qi_ * A_;
    AtQiA_.noalias() = A_.transpose() * QiA_;
    model_valid_ = true;
    weights_valid_ = false;  // CᵀW depends on C
  }

  // CᵀW and CᵀWC per distinct weight, recomputed only when a weight changed value.
  void refresh_weights(const MeasurementData& md) {
    const std::size_t nw = md.weights.size();
    bool same = weights_valid_ && W_.size() == nw;
    for (std::size_t i = 0; same && i < nw; ++i) same = W_[i] == md.weights[i];
    if (same) return;
    if (W_.size() != nw) {
      W_.resize(nw, MatY::Zero(ny_, ny_));
      CtW_.resize(nw, MatNY::Zero(nx_, ny_));
      CtWC_.resize(nw, MatN::Zero(nx_, nx_));
    }
    for (std::size_t i = 0; i < nw; ++i) {
      W_[i] = md.weights[i];
      CtW_[i].noalias() = C_.transpose() * W_[i];
      CtWC_[i].noalias() = CtW_[i] * C_;
    }
    weights_valid_ = true;
  }

  // d_j = B u_{s+j} + c and y_j; without input and offset the drive terms are exact zeros, skipped.
  void drives(const WindowProblem& p, const LinearModel& m) {
    const int L = p.length();
    driven_ = m.nu() > 0 || !(m.c().array() == 0.0).all();
    for (int j = 0; j < L; ++j) y_[j] = p.meas->y.col(p.s + j);
    if (!driven_) return;
    for (int j = 0; j + 1 < L; ++j) {
      d_[j] = m.c();
      if (m.nu() > 0) d_[j].noalias() += m.B().lazyProduct(p.u->col(p.s + j));
    }
  }

  std::size_t weight_index(const WindowProblem& p, int j) const {
    return static_cast<std::size_t>(p.meas->weight_of[static_cast<std::size_t>(p.s + j)]);
  }

  // Assembly, block Cholesky and forward substitution in one sweep; false at a pivot that fails.
  bool forward(const WindowProblem& p, int L, WindowSolution& out) {
    for (int j = 0; j < L; ++j) {
      const std::size_t wi = weight_index(p, j);
      S_ = CtWC_[wi];
      v_.noalias() = CtW_[wi] * y_[j];
      if (j == 0) {
        S_ += Pi_;
        v_.noalias() += Pi_ * xbar_;
      } else {
        S_ += Qi_;
        if (driven_) v_.noalias() += Qi_ * d_[j - 1];
      }
      if (j + 1 < L) {
        S_ += AtQiA_;
        if (driven_) v_.noalias() -= QiA_.transpose() * d_[j];
      }
      floor_ = kPivotTolerance * S_.diagonal();
      if (j > 0) {
        // M_j L_{j−1}ᵀ = H_j,j−1 = −Q⁻¹A.
        M_[j] = -QiA_;
        detail::solve_right_transposed(Lf_[j - 1], Li_[j - 1], M_[j]);
        S_.noalias() -= M_[j] * M_[j].transpose();
        v_.noalias() -= M_[j] * z_[j - 1];
      }
      Eigen::Index i = 0;
      double pivot = 0.0;
      if (!detail::cholesky(S_, Lf_[j], Li_[j], floor_, i, pivot)) {
        char text[200];
        std::snprintf(text, sizeof text,
                      "window normal matrix not positive definite: pivot %d is %.3g (diagonal %.3g); is "
                      "the state observable over the window, or the arrival weight positive?",
                      static_cast<int>(j * nx_ + i), pivot, floor_[i] / kPivotTolerance);
        out.reason = text;
        return false;
      }
      z_[j] = v_;
      detail::solve_lower(Lf_[j], Li_[j], z_[j]);
    }
    return true;
  }

  // x_{L−1} = L⁻ᵀ z_{L−1}, x_j = L_j⁻ᵀ (z_j − M_{j+1}ᵀ x_{j+1}).
  void backward(int L, WindowSolution& out) {
    for (int j = L - 1; j >= 0; --j) {
      v_ = z_[j];
      if (j + 1 < L) v_.noalias() -= M_[j + 1].transpose() * x_[j + 1];
      detail::solve_lower_transposed(Lf_[j], Li_[j], v_);
      x_[j] = v_;
      out.x.col(j) = v_;
    }
  }

  // w and the window cost (the objective of window_problem.hpp).
  double cost(const WindowProblem& p, int L, WindowSolution& out) {
    double J = 0.0;
    for (int j = 0; j < L; ++j) {
      e_ = y_[j];
      e_.noalias() -= C_ * x_[j];
      We_.noalias() = W_[weight_index(p, j)] * e_;
      J += e_.dot(We_);
      if (j + 1 < L) {
        v_ = x_[j + 1];
        if (driven_) v_ -= d_[j];
        v_.noalias() -= A_ * x_[j];
        out.w.col(j) = v_;
        r_.noalias() = Qi_ * v_;
        J += v_.dot(r_);
      }
    }
    v_ = x_[0] - xbar_;
    r_.noalias() = Pi_ * v_;
    return J + v_.dot(r_);
  }

  int nx_, ny_;
  MatN A_, Qi_, Pi_, QiA_, AtQiA_, S_;
  MatYN C_;
  VecN xbar_, v_, r_, floor_;
  VecY e_, We_;
  bool model_valid_ = false, weights_valid_ = false, driven_ = false;
  Vector<MatN> Lf_, M_;
  Vector<VecN> z_, d_, x_, Li_;  // Li_: 1 / diag(Lf_)
  Vector<VecY> y_;
  Vector<MatY> W_;
  Vector<MatNY> CtW_;
  Vector<MatN> CtWC_;
};

std::unique_ptr<CoreBase> make_core(int nx, int ny) {
  if (nx == 5 && ny == 5) return std::make_unique<Core<5, 5>>(nx, ny);  // leak
  if (nx == 3 && ny == 2) return std::make_unique<Core<3, 2>>(nx, ny);  // heat
  if (nx == 3 && ny == 1) return std::make_unique<Core<3, 1>>(nx, ny);  // reactor
  if (nx == 2 && ny == 1) return std::make_unique<Core<2, 1>>(nx, ny);  // two tanks
  if (nx == 4 && ny == 2) return std::make_unique<Core<4, 2>>(nx, ny);  // 2-input 2-output plant
  return std::make_unique<Core<Eigen::Dynamic, Eigen::Dynamic>>(nx, ny);
}

}  // namespace

struct RiccatiWindowSolver::Impl {
  int nx = -1, ny = -1;
  std::unique_ptr<CoreBase> core;
};

RiccatiWindowSolver::RiccatiWindowSolver() : impl_(std::make_unique<Impl>()) {}
RiccatiWindowSolver::~RiccatiWindowSolver() = default;

void RiccatiWindowSolver::solve_window(const WindowProblem& problem, const WindowSolution*,
                                       WindowSolution& out) {
  const LinearModel& m = require_linear_window(problem, "RiccatiWindowSolver");
  Impl& im = *impl_;
  if (!im.core || im.nx != m.nx() || im.ny != m.ny()) {
    im.nx = m.nx();
    im.ny = m.ny();
    im.core = make_core(im.nx, im.ny);
  }
  im.core->solve(problem, m, out);
}

}  // namespace bomhe
