#include "bomhe/solvers/window/qp_interior_point.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <string>

#include "bomhe/models/linear_model.hpp"
#include "solvers/window/block_kernels.hpp"

namespace bomhe {

const char* qp_status_name(QpStatus status) {
  switch (status) {
    case QpStatus::solved:
      return "solved";
    case QpStatus::max_iterations:
      return "maximum number of interior-point iterations reached";
    case QpStatus::not_positive_definite:
      return "Newton matrix not positive definite";
    case QpStatus::step_failure:
      return "step length collapsed (infeasible bounds?)";
    case QpStatus::non_finite:
      return "non-finite value in the iteration";
  }
  return "unknown";
}

namespace {

using detail::cholesky;

class CoreBase {
 public:
  virtual ~CoreBase() = default;
  virtual void load(const WindowProblem& p, const LinearModel& m) = 0;
  virtual void load(const WindowQp& qp) = 0;
  virtual QpStatus run(const QpIpmOptions& o, const Bounds& b, const WindowSolution* warm,
                       WindowSolution& out) = 0;
};

// Inequality groups per stage: 0 x ≥ x_lo, 1 x ≤ x_hi (stages 0..L−1), 2 w ≥ w_lo, 3 w ≤ w_hi
// (stages 0..L−2). Group g reads c = σ_g (v − b_g) ≥ 0 with v = x_j or w_j and σ = +1, −1, +1, −1;
// components without a finite bound are masked out (mask 0, s = 1, λ = 0).
constexpr std::array<double, 4> kSign{1.0, -1.0, 1.0, -1.0};

template <int NX, int NY>
class Core final : public CoreBase {
  using MatN = Eigen::Matrix<double, NX, NX>;
  using VecN = Eigen::Matrix<double, NX, 1>;
  using MatYN = Eigen::Matrix<double, NY, NX>;
  using MatY = Eigen::Matrix<double, NY, NY>;
  using VecY = Eigen::Matrix<double, NY, 1>;
  template <class T>
  using Vector = std::vector<T, Eigen::aligned_allocator<T>>;

 public:
  Core(int nx, int ny)
      : nx_(nx),
        ny_(ny),
        Pi_(MatN::Zero(nx, nx)),
        Qi_(MatN::Zero(nx, nx)),
        S_(MatN::Zero(nx, nx)),
        Qj_(MatN::Zero(nx, nx)),
        C0_(MatYN::Zero(ny, nx)),
        CtW_(Eigen::Matrix<double, NX, NY>::Zero(nx, ny)),
        xbar_(VecN::Zero(nx)),
        v_(VecN::Zero(nx)),
        t1_(VecN::Zero(nx)),
        ey_(VecY::Zero(ny)),
        wy_(VecY::Zero(ny)) {
    for (int g = 0; g < 4; ++g) {
      mask_[g] = VecN::Zero(nx);
      bound_[g] = VecN::Zero(nx);
    }
  }

  void load(const WindowProblem& p, const LinearModel& m) override {
    const int L = p.length();
    reserve(L);
    L_ = L;
    A_[0] = m.A();
    for (int j = 1; j + 1 < L; ++j) A_[j] = A_[0];
    const bool has_input = m.nu() > 0;
    for (int j = 0; j + 1 < L; ++j) {
      d_[j] = m.c();
      if (has_input) d_[j].noalias() += m.B() * p.u->col(p.s + j);
    }
    // Products per distinct weight, then copied to the stages.
    const std::size_t nw = p.meas->weights.size();
    if (wCtWC_.size() < nw) {
      wCtWC_.resize(nw, MatN::Zero(nx_, nx_));
      wW_.resize(nw, MatY::Zero(ny_, ny_));
    }
    C0_ = m.C();
    for (std::size_t i = 0; i < nw; ++i) {
      wW_[i] = p.meas->weights[i];
      CtW_.noalias() = C0_.transpose() * wW_[i];  // via scratch: no temporary for dynamic sizes
      wCtWC_[i].noalias() = CtW_ * C0_;
    }
    for (int j = 0; j < L; ++j) {
      const std::size_t wi = static_cast<std::size_t>(p.meas->weight_of[static_cast<std::size_t>(p.s + j)]);
      C_[j] = C0_;
      W_[j] = wW_[wi];
      e_[j] = p.meas->y.col(p.s + j);
      CtWC_[j] = wCtWC_[wi];
      wy_.noalias() = W_[j] * e_[j];
      CtWe_[j].noalias() = C0_.transpose() * wy_;
    }
    Pi_ = p.P_prior_inv;
    Qi_ = *p.Q_inv;
    xbar_ = p.x_prior;
  }

  void load(const WindowQp& q) override {
    const int L = q.length;
    reserve(L);
    L_ = L;
    for (int j = 0; j + 1 < L; ++j) {
      A_[j] = q.A[static_cast<std::size_t>(j)];
      d_[j] = q.d[static_cast<std::size_t>(j)];
    }
    for (int j = 0; j < L; ++j) {
      const std::size_t u = static_cast<std::size_t>(j);
      C_[j] = q.C[u];
      W_[j] = *q.W[u];
      e_[j] = q.e[u];
      CtW_.noalias() = C_[j].transpose() * W_[j];
      CtWC_[j].noalias() = CtW_ * C_[j];
      wy_.noalias() = W_[j] * e_[j];
      CtWe_[j].noalias() = C_[j].transpose() * wy_;
      if (q.G) {
        CtWC_[j] += (*q.G)[u];
        CtWe_[j] += (*q.g)[u];
      }
    }
    Pi_ = *q.P_prior_inv;
    Qi_ = *q.Q_inv;
    xbar_ = q.x_prior;
  }

  QpStatus run(const QpIpmOptions& o, const Bounds& b, const WindowSolution* warm,
               WindowSolution& out) override {
    set_bounds(b);
    const double scale_d = gradient_scale();
    int iterations = 0;
    // A warm start that had an active bound goes straight to the interior-point iterations (the
    // unconstrained step would be infeasible again); if they fail, the cold start follows.
    if (warm && o.warm_start && warm_usable(*warm)) {
      for (int j = 0; j < L_; ++j) x_[j] = warm->x.col(j);
      const QpStatus status = interior_point(o, scale_d, warm, iterations);
      if (status == QpStatus::solved) {
        write(out, status, iterations);
        return status;
      }
    }
    // Unconstrained step from X = 0 (no barrier): the exact unconstrained optimum.
    QpStatus status = QpStatus::solved;
    ++iterations;
    if (!factor()) {
      status = QpStatus::not_positive_definite;
    } else {
      for (int j = 0; j < L_; ++j) rhs_[j] = -rd_[j];
      back_solve();
      for (int j = 0; j < L_; ++j) x_[j] = dx_[j];
      if (!x_finite()) status = QpStatus::non_finite;
    }
    if (status == QpStatus::solved && active_groups_ > 0 && !feasible())
      status = interior_point(o, scale_d, nullptr, iterations);
    write(out, status, iterations);
    return status;
  }

 private:
  void reserve(int L) {
    if (static_cast<int>(x_.size()) >= L) return;
    const std::size_t n = static_cast<std::size_t>(L);
    const MatN zN = MatN::Zero(nx_, nx_);
    const VecN zv = VecN::Zero(nx_);
    A_.resize(n, zN);
    CtWC_.resize(n, zN);
    Lf_.resize(n, zN);
    Lv_.resize(n, zN);
    M_.resize(n, zN);
    QA_.resize(n, zN);
    AtQA_.resize(n, zN);
    C_.resize(n, MatYN::Zero(ny_, nx_));
    W_.resize(n, MatY::Zero(ny_, ny_));
    e_.resize(n, VecY::Zero(ny_));
    for (auto* v : {&d_, &CtWe_, &x_, &dx_, &rd_, &rhs_, &z_, &r_, &dr_, &Dx_, &Dw_, &bx_, &bw_, &Li_})
      v->resize(n, zv);
    for (int g = 0; g < 4; ++g)
      for (auto* v : {&s_[g], &l_[g], &ds_[g], &dl_[g], &rp_[g], &rc_[g], &sa_[g], &la_[g]}) v->resize(n, zv);
  }

  void set_bounds(const Bounds& b) {
    products_ready_ = false;
    active_groups_ = 0;
    active_count_ = 0;
    const Vec* lo[2] = {&b.x_lo, &b.w_lo};
    const Vec* hi[2] = {&b.x_hi, &b.w_hi};
    for (int k = 0; k < 2; ++k) {
      for (int side = 0; side < 2; ++side) {
        const int g = 2 * k + side;
        const Vec& v = side == 0 ? *lo[k] : *hi[k];
        mask_[g].setZero();
        bound_[g].setZero();
        on_[g] = false;
        if (v.size() == 0) continue;
        for (int i = 0; i < nx_; ++i)
          if (std::isfinite(v[i])) {
            mask_[g][i] = 1.0;
            bound_[g][i] = v[i];
          }
        const int c = static_cast<int>(mask_[g].sum());
        on_[g] = c > 0;
        if (c > 0) ++active_groups_;
        active_count_ += c * (k == 0 ? L_ : L_ - 1);
      }
    }
    for (int g = 0; g < 4; ++g) {
      if (on_[g]) continue;
      for (int j = 0; j < L_; ++j) {
        s_[g][j].setOnes();
        for (auto* v : {&l_[g][j], &ds_[g][j], &dl_[g][j], &rp_[g][j], &rc_[g][j], &sa_[g][j], &la_[g][j]})
          v->setZero();
      }
    }
  }

  int stages(int g) const { return g < 2 ? L_ : L_ - 1; }

  // A warm start of this window's shape with a multiplier on some bound (else the unconstrained
  // step, which is exact when no bound is active, comes first).
  bool warm_usable(const WindowSolution& w) const {
    const Eigen::Index nz = static_cast<Eigen::Index>(nx_) * (2 * L_ - 1);
    if (active_groups_ == 0 || w.x.rows() != nx_ || w.x.cols() != L_ || w.z_lo.size() != nz ||
        w.z_hi.size() != nz || !w.x.allFinite() || !w.z_lo.allFinite() || !w.z_hi.allFinite())
      return false;
    return w.z_lo.cwiseAbs().maxCoeff() > 0.0 || w.z_hi.cwiseAbs().maxCoeff() > 0.0;
  }

  // The warm start's multiplier of group g at stage j (the window cost's z are twice those of ½ cost).
  double warm_multiplier(const WindowSolution& w, int g, int j, int i) const {
    const Vec& z = (g % 2 == 0) ? w.z_lo : w.z_hi;
    const Eigen::Index at = 2 * static_cast<Eigen::Index>(nx_) * j + (g < 2 ? 0 : nx_) + i;
    return 0.5 * z[at];
  }
  const VecN& value(int g, int j) const { return g < 2 ? x_[j] : r_[j]; }
  const VecN& delta(int g, int j) const { return g < 2 ? dx_[j] : dr_[j]; }

  bool x_finite() const {
    for (int j = 0; j < L_; ++j)
      if (!x_[j].allFinite()) return false;
    return true;
  }

  bool feasible() {
    for (int j = 0; j + 1 < L_; ++j) {
      r_[j] = x_[j + 1] - d_[j];
      r_[j].noalias() -= A_[j] * x_[j];
    }
    for (int g = 0; g < 4; ++g)
      if (on_[g])
        for (int j = 0; j < stages(g); ++j)
          for (int i = 0; i < nx_; ++i)
            if (mask_[g][i] > 0.0 && kSign[g] * (value(g, j)[i] - bound_[g][i]) < 0.0) return false;
    return true;
  }

  // r_j = x_{j+1} − A_j x_j − d_j; rd = ∇(½ cost) − Σ λ ∇c; rp = c − s.
  void residuals() {
    const int L = L_;
    for (int j = 0; j + 1 < L; ++j) {
      r_[j] = x_[j + 1] - d_[j];
      r_[j].noalias() -= A_[j] * x_[j];
    }
    for (int j = 0; j < L; ++j) {
      rd_[j].noalias() = CtWC_[j] * x_[j];
      rd_[j] -= CtWe_[j];
      if (j == 0) {
        v_ = x_[0] - xbar_;
        rd_[0].noalias() += Pi_ * v_;
      }
      // Multiplier of the w bounds in r-space, ν_j = λ_wl − λ_wu (masked).
      if (j + 1 < L) {
        v_.noalias() = Qi_ * r_[j];
        v_ -= l_[2][j] - l_[3][j];
        rd_[j].noalias() -= A_[j].transpose() * v_;
      }
      if (j > 0) {
        v_.noalias() = Qi_ * r_[j - 1];
        v_ -= l_[2][j - 1] - l_[3][j - 1];
        rd_[j] += v_;
      }
      rd_[j] -= (l_[0][j].cwiseProduct(mask_[0]) - l_[1][j].cwiseProduct(mask_[1]));
    }
    for (int g = 0; g < 4; ++g)
      if (on_[g])
        for (int j = 0; j < stages(g); ++j)
          rp_[g][j] = (kSign[g] * (value(g, j) - bound_[g]) - s_[g][j]).cwiseProduct(mask_[g]);
  }

  // K = H + diag(D_x) + Eᵀ diag(D_w) E, D = λ/s per group; block Cholesky.
  bool factor() {
    const int L = L_;
    for (int j = 0; j < L; ++j) {
      Dx_[j] = (l_[0][j].cwiseQuotient(s_[0][j])).cwiseProduct(mask_[0]) +
               (l_[1][j].cwiseQuotient(s_[1][j])).cwiseProduct(mask_[1]);
      if (j + 1 < L)
        Dw_[j] = (l_[2][j].cwiseQuotient(s_[2][j])).cwiseProduct(mask_[2]) +
                 (l_[3][j].cwiseQuotient(s_[3][j])).cwiseProduct(mask_[3]);
    }
    for (int j = 0; j < L; ++j) {
      S_ = CtWC_[j];
      S_.diagonal() += Dx_[j];
      if (j == 0) S_ += Pi_;
      if (j > 0) {
        S_ += Qi_;
        S_.diagonal() += Dw_[j - 1];
      }
      if (j + 1 < L) {
        if (!products_ready_) {
          Qj_ = Qi_;
          Qj_.diagonal() += Dw_[j];
          QA_[j].noalias() = Qj_ * A_[j];
          AtQA_[j].noalias() = A_[j].transpose() * QA_[j];
        }
        S_ += AtQA_[j];
      }
      if (j > 0) {
        // M_j L_{j−1}ᵀ = K_{j,j−1} = −(Q⁻¹ + D_w) A_{j−1}.
        M_[j].noalias() = -QA_[j - 1] * Lv_[j - 1].transpose();
        S_.noalias() -= M_[j] * M_[j].transpose();
      }
      if (!cholesky(S_, Lf_[j], Li_[j])) return false;
      detail::invert_lower(Lf_[j], Li_[j], Lv_[j]);
    }
    products_ready_ = w_free();
    return true;
  }

  // Forward and backward block substitution with the factor's inverse blocks L_j⁻¹ (products only).
  void back_solve() {
    const int L = L_;
    for (int j = 0; j < L; ++j) {
      v_ = rhs_[j];
      if (j > 0) v_.noalias() -= M_[j] * z_[j - 1];
      z_[j].noalias() = Lv_[j] * v_;
    }
    for (int j = L - 1; j >= 0; --j) {
      v_ = z_[j];
      if (j + 1 < L) v_.noalias() -= M_[j + 1].transpose() * dx_[j + 1];
      dx_[j].noalias() = Lv_[j].transpose() * v_;
    }
  }

  // Newton direction for complementarity target rc (per group): rhs = −rd + Σ a (−(rc + λ rp)/s).
  void direction() {
    const int L = L_;
    for (int j = 0; j < L; ++j) {
      bx_[j] =
          -((rc_[0][j] + l_[0][j].cwiseProduct(rp_[0][j])).cwiseQuotient(s_[0][j])).cwiseProduct(mask_[0]) +
          ((rc_[1][j] + l_[1][j].cwiseProduct(rp_[1][j])).cwiseQuotient(s_[1][j])).cwiseProduct(mask_[1]);
      if (j + 1 < L && !w_free())
        bw_[j] =
            -((rc_[2][j] + l_[2][j].cwiseProduct(rp_[2][j])).cwiseQuotient(s_[2][j])).cwiseProduct(mask_[2]) +
            ((rc_[3][j] + l_[3][j].cwiseProduct(rp_[3][j])).cwiseQuotient(s_[3][j])).cwiseProduct(mask_[3]);
    }
    for (int j = 0; j < L; ++j) {
      rhs_[j] = bx_[j] - rd_[j];
      if (w_free()) continue;  // b_w = 0
      if (j + 1 < L) rhs_[j].noalias() -= A_[j].transpose() * bw_[j];
      if (j > 0) rhs_[j] += bw_[j - 1];
    }
    back_solve();
    for (int j = 0; j + 1 < L; ++j) {
      dr_[j] = dx_[j + 1];
      dr_[j].noalias() -= A_[j] * dx_[j];
    }
    for (int g = 0; g < 4; ++g)
      if (on_[g])
        for (int j = 0; j < stages(g); ++j) {
          ds_[g][j] = (kSign[g] * delta(g, j) + rp_[g][j]).cwiseProduct(mask_[g]);
          dl_[g][j] = (-(rc_[g][j] + l_[g][j].cwiseProduct(ds_[g][j])).cwiseQuotient(s_[g][j]))
                          .cwiseProduct(mask_[g]);
        }
  }

  // The largest a <= 1 with s + a·ds >= (1 − fraction)·s and the same for λ. A component blocks the
  // current a exactly when fraction·s + a·ds < 0, so only a new minimum costs a division.
  double max_step(double fraction) const {
    double a = 1.0;
    for (int g = 0; g < 4; ++g)
      if (on_[g])
        for (int j = 0; j < stages(g); ++j)
          for (int i = 0; i < nx_; ++i) {
            if (mask_[g][i] == 0.0) continue;
            const double s = fraction * s_[g][j][i], ds = ds_[g][j][i];
            const double l = fraction * l_[g][j][i], dl = dl_[g][j][i];
            if (s + a * ds < 0.0) a = -s / ds;
            if (l + a * dl < 0.0) a = -l / dl;
          }
    return a;
  }

  double complementarity() const {
    double sum = 0.0;
    for (int g = 0; g < 4; ++g)
      if (on_[g])
        for (int j = 0; j < stages(g); ++j) sum += s_[g][j].cwiseProduct(l_[g][j]).dot(mask_[g]);
    return sum / active_count_;
  }

  // The residuals at X = 0 with no barrier (rd_ then holds −g, the right-hand side of the
  // unconstrained step) and their size: the dual scale of the tolerances.
  double gradient_scale() {
    for (int j = 0; j < L_; ++j) {
      x_[j].setZero();
      for (int g = 0; g < 4; ++g) {
        s_[g][j].setOnes();
        l_[g][j].setZero();
      }
    }
    residuals();
    double scale_d = 1.0;
    for (int j = 0; j < L_; ++j) scale_d = std::max(scale_d, rd_[j].cwiseAbs().maxCoeff());
    return scale_d;
  }

  // The interior start at x_: slacks at least δ inside. Cold (warm null): multipliers λ = μ0/s, on
  // the central path at μ0 = 0.03·scale_d. Warm: the previous window's multipliers, and slacks and
  // multipliers kept 3 % of their cold scales away from zero, so that an active set that moved can
  // still be corrected by long steps.
  void start_point(double scale_d, double scale_p, const WindowSolution* warm) {
    for (int j = 0; j + 1 < L_; ++j) {  // the w slacks read r_ = x_{j+1} − A x_j − d at this x
      r_[j] = x_[j + 1] - d_[j];
      r_[j].noalias() -= A_[j] * x_[j];
    }
    const double delta = (warm ? 0.03 : 0.01) * scale_p;
    const double mu0 = 0.03 * scale_d;
    const double l_floor = 0.03 * std::max(1.0, 0.01 * scale_d / scale_p);
    for (int g = 0; g < 4; ++g)
      if (on_[g])
        for (int j = 0; j < stages(g); ++j)
          for (int i = 0; i < nx_; ++i) {
            if (mask_[g][i] == 0.0) {
              s_[g][j][i] = 1.0;
              l_[g][j][i] = 0.0;
              continue;
            }
            s_[g][j][i] = std::max(kSign[g] * (value(g, j)[i] - bound_[g][i]), delta);
            l_[g][j][i] = warm ? std::max(warm_multiplier(*warm, g, j, i), l_floor) : mu0 / s_[g][j][i];
          }
  }

  // Mehrotra's predictor–corrector from the start point (see the header for the stopping rule).
  QpStatus interior_point(const QpIpmOptions& o, double scale_d, const WindowSolution* warm,
                          int& iterations) {
    double scale_p = 1.0;
    for (int j = 0; j < L_; ++j) scale_p = std::max(scale_p, x_[j].cwiseAbs().maxCoeff());
    for (int g = 0; g < 4; ++g) scale_p = std::max(scale_p, bound_[g].cwiseAbs().maxCoeff());
    start_point(scale_d, scale_p, warm);
    const double mu_stop = 1e-3 * o.tol * scale_d;
    for (int it = 0; it < o.max_iterations; ++it) {
      residuals();
      const double mu = complementarity();
      double res_d = 0.0, res_p = 0.0;
      for (int j = 0; j < L_; ++j) res_d = std::max(res_d, rd_[j].cwiseAbs().maxCoeff());
      for (int g = 0; g < 4; ++g)
        if (on_[g])
          for (int j = 0; j < stages(g); ++j) res_p = std::max(res_p, rp_[g][j].cwiseAbs().maxCoeff());
      if (!std::isfinite(mu) || !std::isfinite(res_d) || !std::isfinite(res_p)) return QpStatus::non_finite;
      if (res_d <= o.tol * scale_d && res_p <= o.tol * scale_p && mu <= mu_stop) return QpStatus::solved;
      ++iterations;
      if (!factor()) return QpStatus::not_positive_definite;
      // A backstop far beyond the usual 5–10 iterations: plain path-following (σ = 0.1, no
      // second-order term), which cannot cycle.
      const double a = step(mu, 0.1 * mu_stop, it < 30, o.step_fraction);
      if (!(a > 1e-14)) return QpStatus::step_failure;
      move(a);
    }
    return QpStatus::max_iterations;
  }

  // One predictor–corrector direction (in ds_, dl_, dx_) and its step length. Predictor: the affine
  // scaling direction, target s∘λ = 0. Corrector (Mehrotra): target σμ with σ = (μ_aff/μ)³, plus the
  // second-order term Δs_aff∘Δλ_aff; the target never falls below `mu_floor` (a tenth of the stopping
  // μ: far below it the Newton systems only lose accuracy). As in HPIPM, when the corrected step
  // would end at more than twice the predictor's μ, the centring direction without the second-order
  // term is taken instead (Mehrotra's correction can cycle: test
  // QpIpmEqualsIpopt.LeakWithBoundsFarInsideTheTrueRange).
  double step(double mu, double mu_floor, bool mehrotra, double fraction) {
    set_targets(1.0, 0.0, 0.0);
    direction();
    const double a_aff = max_step(1.0);
    const double mu_aff = complementarity_after(a_aff, a_aff);
    for (int g = 0; g < 4; ++g)
      if (on_[g])
        for (int j = 0; j < stages(g); ++j) {
          sa_[g][j] = ds_[g][j];
          la_[g][j] = dl_[g][j];
        }
    const double ratio = mu_aff / mu;
    const double sigma = mehrotra ? std::min(1.0, ratio * ratio * ratio) : 0.1;
    const double target = std::max(sigma * mu, mu_floor);
    set_targets(1.0, mehrotra ? 1.0 : 0.0, target);
    direction();
    if (mehrotra) {
      const double a_max = max_step(1.0);
      if (complementarity_after(a_max, a_max) > 2.0 * mu_aff) {
        set_targets(1.0, 0.0, target);
        direction();
      }
    }
    return step_length(fraction, 0.1);
  }

  // rc = c·s∘λ + d·Δs_aff∘Δλ_aff − target (masked).
  void set_targets(double c, double d, double target) {
    for (int g = 0; g < 4; ++g)
      if (on_[g])
        for (int j = 0; j < stages(g); ++j)
          rc_[g][j] = (c * s_[g][j].cwiseProduct(l_[g][j]) + d * sa_[g][j].cwiseProduct(la_[g][j]) -
                       VecN::Constant(nx_, target))
                          .cwiseProduct(mask_[g]);
  }

  double complementarity_after(double ap, double ad) const {
    double sum = 0.0;
    for (int g = 0; g < 4; ++g)
      if (on_[g])
        for (int j = 0; j < stages(g); ++j)
          sum += (s_[g][j] + ap * ds_[g][j]).cwiseProduct(l_[g][j] + ad * dl_[g][j]).dot(mask_[g]);
    return sum / active_count_;
  }

  // Mehrotra's step-length heuristic: with α_p, α_d the steps to the boundary and μ₊ the
  // complementarity there, the step that leaves the blocking product at gamma_f·μ₊ — at least
  // `fraction` of the way to the boundary, and one step for primal and dual variables. Near the
  // solution μ₊ is tiny and the step nearly full, where a fixed fraction would keep cutting it by
  // 0.5 % (one extra iteration per window).
  double step_length(double fraction, double gamma_f) const {
    double ap = 1.0, ad = 1.0;
    int pg = -1, pj = 0, pi = 0, dg = -1, dj = 0, di = 0;
    for (int g = 0; g < 4; ++g)
      if (on_[g])
        for (int j = 0; j < stages(g); ++j)
          for (int i = 0; i < nx_; ++i) {
            if (mask_[g][i] == 0.0) continue;
            if (s_[g][j][i] + ap * ds_[g][j][i] < 0.0) {  // blocks the current ap (see max_step)
              ap = -s_[g][j][i] / ds_[g][j][i];
              pg = g, pj = j, pi = i;
            }
            if (l_[g][j][i] + ad * dl_[g][j][i] < 0.0) {
              ad = -l_[g][j][i] / dl_[g][j][i];
              dg = g, dj = j, di = i;
            }
          }
    const double mu_full = complementarity_after(ap, ad);
    double fp = ap, fd = ad;
    if (pg >= 0) {
      const double l = l_[pg][pj][pi] + ad * dl_[pg][pj][pi];
      fp = std::min(ap, std::max(fraction * ap, (gamma_f * mu_full / l - s_[pg][pj][pi]) / ds_[pg][pj][pi]));
    }
    if (dg >= 0) {
      const double sl = s_[dg][dj][di] + ap * ds_[dg][dj][di];
      fd = std::min(ad, std::max(fraction * ad, (gamma_f * mu_full / sl - l_[dg][dj][di]) / dl_[dg][dj][di]));
    }
    return std::min(fp, fd);
  }

  void move(double a) {
    for (int j = 0; j < L_; ++j) x_[j] += a * dx_[j];
    for (int g = 0; g < 4; ++g)
      if (on_[g])
        for (int j = 0; j < stages(g); ++j) {
          s_[g][j] += a * ds_[g][j];
          l_[g][j] += a * dl_[g][j];
          for (int i = 0; i < nx_; ++i)
            if (mask_[g][i] == 0.0) {
              s_[g][j][i] = 1.0;
              l_[g][j][i] = 0.0;
            }
        }
  }

  void write(WindowSolution& out, QpStatus status, int iterations) {
    const int L = L_;
    if (out.x.rows() != nx_ || out.x.cols() != L) out.x.resize(nx_, L);
    if (out.w.rows() != nx_ || out.w.cols() != L - 1) out.w.resize(nx_, L - 1);
    const Eigen::Index nz = static_cast<Eigen::Index>(nx_) * (2 * L - 1);
    if (out.z_lo.size() != nz) out.z_lo.resize(nz);
    if (out.z_hi.size() != nz) out.z_hi.resize(nz);
    if (out.lambda.size() != 0) out.lambda.resize(0);
    out.success = status == QpStatus::solved;
    out.status = static_cast<int>(status);
    out.iterations = iterations;
    // The interior iterate meets the x bounds to the tolerance; clip the last rounding so that an
    // estimate never lies outside them.
    for (int j = 0; j < L; ++j) {
      for (int i = 0; i < nx_; ++i) {
        if (mask_[0][i] > 0.0) x_[j][i] = std::max(x_[j][i], bound_[0][i]);
        if (mask_[1][i] > 0.0) x_[j][i] = std::min(x_[j][i], bound_[1][i]);
      }
    }
    double cost = 0.0;
    for (int j = 0; j < L; ++j) {
      out.x.col(j) = x_[j];
      ey_ = e_[j];
      ey_.noalias() -= C_[j] * x_[j];
      wy_.noalias() = W_[j] * ey_;
      cost += ey_.dot(wy_);
      // Multipliers of the (unhalved) window cost: twice those of ½ cost.
      out.z_lo.segment(2 * nx_ * j, nx_) = 2.0 * l_[0][j].cwiseProduct(mask_[0]);
      out.z_hi.segment(2 * nx_ * j, nx_) = 2.0 * l_[1][j].cwiseProduct(mask_[1]);
      if (j + 1 < L) {
        r_[j] = x_[j + 1] - d_[j];
        r_[j].noalias() -= A_[j] * x_[j];
        out.w.col(j) = r_[j];
        t1_.noalias() = Qi_ * r_[j];
        cost += r_[j].dot(t1_);
        out.z_lo.segment(2 * nx_ * j + nx_, nx_) = 2.0 * l_[2][j].cwiseProduct(mask_[2]);
        out.z_hi.segment(2 * nx_ * j + nx_, nx_) = 2.0 * l_[3][j].cwiseProduct(mask_[3]);
      }
    }
    v_ = x_[0] - xbar_;
    t1_.noalias() = Pi_ * v_;
    cost += v_.dot(t1_);
    out.cost = cost;
    if (!std::isfinite(cost) && out.success) {
      out.success = false;
      out.status = static_cast<int>(QpStatus::non_finite);
    }
  }

  int nx_, ny_, L_ = 0;
  int active_groups_ = 0, active_count_ = 0;
  MatN Pi_, Qi_, S_, Qj_;
  MatYN C0_;
  Eigen::Matrix<double, NX, NY> CtW_;
  VecN xbar_, v_, t1_;
  VecY ey_, wy_;
  std::array<VecN, 4> mask_, bound_;
  Vector<MatN> A_, CtWC_, Lf_, Lv_, M_, QA_, AtQA_, wCtWC_;  // Lv_: Lf_⁻¹
  // Without w bounds D_w = 0, so (Q⁻¹ + D_w) A_j and its Aᵀ· product are the same in every Newton
  // system of a solve: computed by the first factor() of run(), reused by the others.
  bool products_ready_ = false;
  // Groups (x_lo, x_hi, w_lo, w_hi) with at least one finite bound; the others hold s = 1, λ = 0 and
  // zero residuals and steps, and the iteration skips them (their terms are exact zeros).
  std::array<bool, 4> on_{};
  bool w_free() const { return !on_[2] && !on_[3]; }
  Vector<MatYN> C_;
  Vector<MatY> W_, wW_;
  Vector<VecY> e_;
  Vector<VecN> d_, CtWe_, x_, dx_, rd_, rhs_, z_, r_, dr_, Dx_, Dw_, bx_, bw_, Li_;  // Li_: 1 / diag(Lf_)
  std::array<Vector<VecN>, 4> s_, l_, ds_, dl_, rp_, rc_, sa_, la_;
};

std::unique_ptr<CoreBase> make_core(int nx, int ny) {
  if (nx == 5 && ny == 5) return std::make_unique<Core<5, 5>>(nx, ny);  // leak
  if (nx == 3 && ny == 2) return std::make_unique<Core<3, 2>>(nx, ny);  // heat
  if (nx == 3 && ny == 1) return std::make_unique<Core<3, 1>>(nx, ny);  // reactor
  if (nx == 2 && ny == 1) return std::make_unique<Core<2, 1>>(nx, ny);  // two tanks
  return std::make_unique<Core<Eigen::Dynamic, Eigen::Dynamic>>(nx, ny);
}

void check_bounds(const Bounds& b, int nx) {
  if ((b.x_lo.size() != 0 && (b.x_lo.size() != nx || b.x_hi.size() != nx)) ||
      (b.w_lo.size() != 0 && (b.w_lo.size() != nx || b.w_hi.size() != nx)))
    throw InvalidInput("QpInteriorPointSolver: bounds must have nx entries or be empty");
}

}  // namespace

struct QpInteriorPointSolver::Impl {
  int nx = -1, ny = -1;
  std::unique_ptr<CoreBase> core;
  QpStatus last = QpStatus::solved;
  CoreBase& core_for(int nx_, int ny_) {
    if (nx != nx_ || ny != ny_ || !core) {
      nx = nx_;
      ny = ny_;
      core = make_core(nx, ny);
    }
    return *core;
  }
};

QpInteriorPointSolver::QpInteriorPointSolver(QpIpmOptions options)
    : options_(options), impl_(std::make_unique<Impl>()) {
  if (!(options_.tol > 0.0) || options_.max_iterations < 1 || !(options_.step_fraction > 0.0) ||
      !(options_.step_fraction < 1.0))
    throw InvalidInput("QpIpmOptions: tol > 0, max_iterations >= 1 and 0 < step_fraction < 1 required");
}
QpInteriorPointSolver::~QpInteriorPointSolver() = default;

QpStatus QpInteriorPointSolver::last_status() const { return impl_->last; }

void QpInteriorPointSolver::solve_window(const WindowProblem& p, const WindowSolution* warm,
                                         WindowSolution& out) {
  const LinearModel* m = p.model ? p.model->as_linear() : nullptr;
  if (!m || !p.meas || !p.Q_inv || !p.u)
    throw InvalidInput("QpInteriorPointSolver: needs a linear model, measurements, inputs and Q⁻¹");
  if (p.s < 0 || p.t < p.s || p.t >= p.meas->y.cols())
    throw InvalidInput("QpInteriorPointSolver: window indices outside the record");
  const int nx = m->nx();
  if (p.x_prior.size() != nx || p.P_prior_inv.rows() != nx || p.P_prior_inv.cols() != nx ||
      p.Q_inv->rows() != nx || p.Q_inv->cols() != nx)
    throw InvalidInput("QpInteriorPointSolver: prior or weights of the wrong size");
  check_bounds(p.bounds, nx);
  CoreBase& core = impl_->core_for(nx, m->ny());
  core.load(p, *m);
  impl_->last = core.run(options_, p.bounds, warm, out);
  if (!out.success) out.reason = qp_status_name(static_cast<QpStatus>(out.status));
}

void QpInteriorPointSolver::solve_qp(const WindowQp& q, WindowSolution& out) {
  const std::size_t L = static_cast<std::size_t>(q.length);
  if (q.length < 1 || q.A.size() + 1 < L || q.d.size() + 1 < L || q.C.size() < L || q.e.size() < L ||
      q.W.size() < L || !q.P_prior_inv || !q.Q_inv || q.x_prior.size() != q.nx || !q.G != !q.g ||
      (q.G && (q.G->size() < L || q.g->size() < L)))
    throw InvalidInput("QpInteriorPointSolver: inconsistent WindowQp");
  check_bounds(q.bounds, q.nx);
  CoreBase& core = impl_->core_for(q.nx, q.ny);
  const auto start = std::chrono::steady_clock::now();
  core.load(q);
  impl_->last = core.run(options_, q.bounds, nullptr, out);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  out.reason.clear();
  if (!out.success) out.reason = qp_status_name(static_cast<QpStatus>(out.status));
}

}  // namespace bomhe
