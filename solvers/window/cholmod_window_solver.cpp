#include "bomhe/solvers/window/cholmod_window_solver.hpp"

#include <suitesparse/cholmod.h>

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <new>
#include <string>
#include <vector>

#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/validation.hpp"
#include "bomhe/solvers/window/full_information.hpp"

namespace bomhe {

namespace {

// CHOLMOD's error handler has no user pointer; CHOLMOD runs in the calling thread, so a
// thread-local record is the per-call context. Fixed storage: recording must not allocate.
struct ErrorRecord {
  int status = CHOLMOD_OK;
  std::array<char, 192> message{};
};
thread_local ErrorRecord t_error;

void record_error(int status, const char* file, int line, const char* message) {
  t_error.status = status;
  std::snprintf(t_error.message.data(), t_error.message.size(), "CHOLMOD status %d (%s:%d): %s", status,
                file ? file : "?", line, message ? message : "");
}

// A pivot d_j ≤ kPivotTolerance · H_jj means cond(H) ≥ 1/kPivotTolerance (for SPD H,
// d_j ≥ λ_min and H_jj ≤ λ_max): the window is treated as not positive definite. CHOLMOD's LDLᵀ
// itself only rejects exact zeros, and a singular H (nothing observed, no prior) gives pivots of
// rounding size instead.
constexpr double kPivotTolerance = 1e-12;

// Factors for the lengths last used are kept; beyond this, the least recently used is dropped.
// A whole pass uses lengths 1..N+1, so this must exceed N + 1 for every horizon in use (with 64,
// N = 100 thrashed: 6.8 allocations per window, bench/bench_mhe). Slots are created on demand.
constexpr std::size_t kMaxSlots = 1024;

}  // namespace

// Everything CHOLMOD needs for one window length L: the matrix (fixed pattern, values
// overwritten per window), its symbolic+numeric factor, the right-hand side and the solve
// workspaces reused by cholmod_solve2.
struct Slot {
  int length = 0;
  std::uint64_t last_used = 0;
  cholmod_sparse* H = nullptr;
  cholmod_factor* L = nullptr;
  cholmod_dense* B = nullptr;
  cholmod_dense* X = nullptr;
  cholmod_dense* Y = nullptr;
  cholmod_dense* E = nullptr;
};

struct CholmodWindowSolver::Impl {
  cholmod_common common;
  std::vector<Slot> slots;
  std::uint64_t clock = 0;
  std::size_t analyses = 0;
  std::array<char, 192> error{};

  // Per-model products, valid while A, C and Q⁻¹ equal the copies below (compared by value on
  // every solve: O(nx² + ny·nx), far cheaper than recomputing, and safe when the learner builds a
  // new model at the same address or edits Q⁻¹ in place).
  bool model_valid = false;
  Mat A, C, Q_inv;
  Mat QiA;    // Q⁻¹A
  Mat AtQiA;  // AᵀQ⁻¹A
  // Per distinct measurement weight W_j of the MeasurementData: CᵀW_jC and CᵀW_j, valid while the
  // data object, the number of weights and each weight's values are unchanged.
  const MeasurementData* meas = nullptr;
  std::vector<Mat> W, CtWC, CtW;
  // Scratch, sized when the model's dimensions change. The small matrix-vector products below use
  // lazyProduct: coefficient loops beat the general gemv kernel's dispatch at these sizes.
  Mat D;
  Vec d, r, tmp_x, tmp_y;

  Impl() {
    cholmod_start(&common);
    common.print = 0;  // never print; errors go to the handler
    common.error_handler = record_error;
    // Block tridiagonal: the natural order has no fill outside the band, and keeping it (no
    // postorder) means the factor's permutation is the identity, so cholmod_factorize works on
    // H in place with no permuted copy.
    common.nmethods = 1;
    common.method[0].ordering = CHOLMOD_NATURAL;
    common.postorder = 0;
    common.supernodal = CHOLMOD_SIMPLICIAL;
    common.final_ll = 0;
  }

  ~Impl() {
    for (Slot& s : slots) release(s);
    cholmod_finish(&common);
  }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  void release(Slot& s) {
    cholmod_free_sparse(&s.H, &common);
    cholmod_free_factor(&s.L, &common);
    cholmod_free_dense(&s.B, &common);
    cholmod_free_dense(&s.X, &common);
    cholmod_free_dense(&s.Y, &common);
    cholmod_free_dense(&s.E, &common);
  }

  // In place (no temporary): keeps a model change between passes allocation-free.
  static void symmetrize(Mat& M) {
    for (Eigen::Index i = 0; i < M.rows(); ++i)
      for (Eigen::Index j = 0; j < i; ++j) M(i, j) = M(j, i) = 0.5 * (M(i, j) + M(j, i));
  }

  void refresh_model(const LinearModel& m, const Mat& Qi) {
    if (model_valid && A.rows() == m.A().rows() && C.rows() == m.C().rows() && A == m.A() && C == m.C() &&
        Q_inv == Qi)
      return;
    A = m.A();
    C = m.C();
    Q_inv = Qi;
    QiA.noalias() = Q_inv * A;
    AtQiA.noalias() = A.transpose() * QiA;
    symmetrize(AtQiA);
    const auto nx = A.rows(), ny = C.rows();
    D.resize(nx, nx);
    d.resize(nx);
    tmp_x.resize(nx);
    r.resize(ny);
    tmp_y.resize(ny);
    model_valid = true;
    meas = nullptr;  // the weight products depend on C
  }

  void refresh_weights(const MeasurementData& md) {
    bool same = meas == &md && W.size() == md.weights.size();
    for (std::size_t j = 0; same && j < W.size(); ++j)
      same = W[j].rows() == md.weights[j].rows() && W[j] == md.weights[j];
    if (same) return;
    meas = &md;
    W = md.weights;
    CtWC.resize(W.size());
    CtW.resize(W.size());
    for (std::size_t j = 0; j < W.size(); ++j) {
      CtW[j].noalias() = C.transpose() * W[j];
      CtWC[j].noalias() = CtW[j] * C;
      symmetrize(CtWC[j]);
    }
  }

  // The slot of length L: the matrix pattern, an analysed factor and dense buffers.
  Slot& slot_for(int length, int nx) {
    ++clock;
    for (Slot& s : slots) {
      if (s.length == length && static_cast<int>(s.H->nrow) == length * nx) {
        s.last_used = clock;
        return s;
      }
    }
    if (slots.size() == kMaxSlots) {
      std::size_t oldest = 0;
      for (std::size_t j = 1; j < slots.size(); ++j)
        if (slots[j].last_used < slots[oldest].last_used) oldest = j;
      release(slots[oldest]);
      slots.erase(slots.begin() + static_cast<std::ptrdiff_t>(oldest));
    }
    Slot s;
    s.length = length;
    s.last_used = clock;
    const auto n = static_cast<std::size_t>(length) * static_cast<std::size_t>(nx);
    const auto snx = static_cast<std::size_t>(nx);
    const std::size_t nnz = static_cast<std::size_t>(length) * snx * (snx + 1) / 2 +
                            static_cast<std::size_t>(length - 1) * snx * snx;
    // Upper triangle, column by column: the off-diagonal block H_{b-1,b} (all nx rows of block
    // b-1), then the upper part of the diagonal block H_{b,b}. Every entry is stored even when
    // numerically zero, so the pattern depends only on (L, nx).
    s.H = cholmod_allocate_sparse(n, n, nnz, 1, 1, 1, CHOLMOD_REAL, &common);
    if (s.H == nullptr) throw std::bad_alloc();
    auto* Hp = static_cast<int*>(s.H->p);
    auto* Hi = static_cast<int*>(s.H->i);
    int p = 0;
    for (int b = 0; b < length; ++b) {
      for (int c = 0; c < nx; ++c) {
        Hp[b * nx + c] = p;
        if (b > 0)
          for (int r = 0; r < nx; ++r) Hi[p++] = (b - 1) * nx + r;
        for (int r = 0; r <= c; ++r) Hi[p++] = b * nx + r;
      }
    }
    Hp[n] = p;
    std::fill_n(static_cast<double*>(s.H->x), nnz, 0.0);
    s.L = cholmod_analyze(s.H, &common);
    s.B = cholmod_zeros(n, 1, CHOLMOD_REAL, &common);
    if (s.L == nullptr || s.B == nullptr) {
      release(s);
      throw std::bad_alloc();
    }
    ++analyses;
    slots.push_back(s);
    return slots.back();
  }

  void assemble(const WindowProblem& pb, const LinearModel& m, Slot& slot) {
    const int nx = m.nx(), len = pb.length();
    const MeasurementData& md = *pb.meas;
    auto* Hx = static_cast<double*>(slot.H->x);
    auto* Bx = static_cast<double*>(slot.B->x);
    int p = 0;
    for (int b = 0; b < len; ++b) {
      const int k = pb.s + b;
      const auto wi = static_cast<std::size_t>(md.weight_of[static_cast<std::size_t>(k)]);
      // Diagonal block: CᵀW_kC + Q⁻¹ (k > s) + AᵀQ⁻¹A (k < t) + P⁻¹ (k = s).
      D = CtWC[wi];
      if (b > 0) D += Q_inv;
      if (b + 1 < len) D += AtQiA;
      if (b == 0) D += pb.P_prior_inv;
      for (int c = 0; c < nx; ++c) {
        if (b > 0)  // H_{b-1,b} = (−Q⁻¹A)ᵀ
          for (int r = 0; r < nx; ++r) Hx[p++] = -QiA(c, r);
        for (int r = 0; r <= c; ++r) Hx[p++] = D(r, c);
      }
      Eigen::Map<Vec> g(Bx + static_cast<std::ptrdiff_t>(b) * nx, nx);
      g.noalias() = CtW[wi].lazyProduct(md.y.col(k));
      if (b == 0) g.noalias() += pb.P_prior_inv.lazyProduct(pb.x_prior);
    }
    // Dynamics residual x_{k+1} − A x_k − d_k contributes −AᵀQ⁻¹d_k to block k, Q⁻¹d_k to block k+1.
    for (int b = 0; b + 1 < len; ++b) {
      drive(pb, m, pb.s + b);
      Eigen::Map<Vec> g0(Bx + static_cast<std::ptrdiff_t>(b) * nx, nx);
      Eigen::Map<Vec> g1(Bx + static_cast<std::ptrdiff_t>(b + 1) * nx, nx);
      g0.noalias() -= QiA.transpose().lazyProduct(d);
      g1.noalias() += Q_inv.lazyProduct(d);
    }
  }

  // d = B u_k + c into the scratch vector.
  void drive(const WindowProblem& pb, const LinearModel& m, int k) {
    d = m.c();
    if (m.nu() > 0) d.noalias() += m.B().lazyProduct(pb.u->col(k));
  }

  // False (with the reason recorded) when H is not numerically positive definite.
  bool pivots_ok(const Slot& slot) {
    const auto* Lp = static_cast<const int*>(slot.L->p);
    const auto* Lx = static_cast<const double*>(slot.L->x);
    const auto* Hp = static_cast<const int*>(slot.H->p);
    const auto* Hx = static_cast<const double*>(slot.H->x);
    const auto n = static_cast<int>(slot.H->ncol);
    for (int j = 0; j < n; ++j) {
      const double dj = Lx[Lp[j]];           // simplicial LDLᵀ: D(j,j) leads column j
      const double hjj = Hx[Hp[j + 1] - 1];  // the diagonal entry closes column j of H
      if (!(std::isfinite(dj) && dj > kPivotTolerance * hjj)) {
        std::snprintf(error.data(), error.size(),
                      "window normal matrix not positive definite: pivot %d is %.3g (diagonal %.3g); is "
                      "the state observable over the window, or the arrival weight positive?",
                      j, dj, hjj);
        return false;
      }
    }
    return true;
  }

  // The window objective at out.x, out.w (window_cost without its temporaries).
  double cost(const WindowProblem& pb, const WindowSolution& out) {
    const MeasurementData& md = *pb.meas;
    tmp_x = out.x.col(0) - pb.x_prior;
    d.noalias() = pb.P_prior_inv.lazyProduct(tmp_x);
    double J = tmp_x.dot(d);
    for (int j = 0; j < pb.length(); ++j) {
      const int k = pb.s + j;
      r.noalias() = -C.lazyProduct(out.x.col(j));
      r += md.y.col(k);
      tmp_y.noalias() = md.weight(k).lazyProduct(r);
      J += r.dot(tmp_y);
    }
    for (int j = 0; j + 1 < pb.length(); ++j) {
      tmp_x.noalias() = Q_inv.lazyProduct(out.w.col(j));
      J += out.w.col(j).dot(tmp_x);
    }
    return J;
  }
};

namespace {}  // namespace

CholmodWindowSolver::CholmodWindowSolver() : impl_(std::make_unique<Impl>()) {}
CholmodWindowSolver::~CholmodWindowSolver() = default;

std::size_t CholmodWindowSolver::symbolic_analyses() const { return impl_->analyses; }

void CholmodWindowSolver::solve_window(const WindowProblem& problem, const WindowSolution*,
                                       WindowSolution& out) {
  const LinearModel& m = require_linear_window(problem, "CholmodWindowSolver");
  Impl& im = *impl_;
  im.refresh_model(m, *problem.Q_inv);
  im.refresh_weights(*problem.meas);

  const int nx = m.nx(), len = problem.length();
  out.x.resize(nx, len);
  out.w.resize(nx, len - 1);
  out.lambda.resize(0);
  out.z_lo.resize(0);
  out.z_hi.resize(0);
  out.iterations = 1;
  out.success = false;
  out.cost = 0.0;

  Slot& slot = im.slot_for(len, nx);
  im.assemble(problem, m, slot);

  cholmod_common& cm = im.common;
  t_error.status = CHOLMOD_OK;
  const int factor_ok = cholmod_factorize(slot.H, slot.L, &cm);
  if (!factor_ok || cm.status != CHOLMOD_OK) {
    out.status = cm.status != CHOLMOD_OK ? cm.status : CHOLMOD_INVALID;
    out.reason = t_error.status != CHOLMOD_OK ? t_error.message.data() : "cholmod_factorize failed";
    return;
  }
  if (!im.pivots_ok(slot)) {
    out.status = CHOLMOD_NOT_POSDEF;
    out.reason = im.error.data();
    return;
  }
  if (!cholmod_solve2(CHOLMOD_A, slot.L, slot.B, nullptr, &slot.X, nullptr, &slot.Y, &slot.E, &cm) ||
      cm.status != CHOLMOD_OK) {
    out.status = cm.status != CHOLMOD_OK ? cm.status : CHOLMOD_INVALID;
    out.reason = t_error.status != CHOLMOD_OK ? t_error.message.data() : "cholmod_solve2 failed";
    return;
  }
  // CHOLMOD 3.0 leaves the simplicial workspace Y shaped to the columns it used (1 x n), so the
  // next call's size check fails and Y is reallocated every time. Restoring the allocated shape
  // (its memory is unchanged) keeps the reuse cholmod_solve2 promises.
  if (slot.Y != nullptr && slot.Y->ncol > 0) slot.Y->nrow = slot.Y->d = slot.Y->nzmax / slot.Y->ncol;

  out.x = Eigen::Map<const Mat>(static_cast<const double*>(slot.X->x), nx, len);
  for (int j = 0; j + 1 < len; ++j) {
    im.drive(problem, m, problem.s + j);
    out.w.col(j) = out.x.col(j + 1) - im.d;
    out.w.col(j).noalias() -= m.A().lazyProduct(out.x.col(j));
  }
  out.cost = im.cost(problem, out);
  out.status = CHOLMOD_OK;
  out.success = true;
}

WindowProblem full_information_problem(const Model& model, const MeasurementData& meas, const Mat& u,
                                       const Vec& x0, const Mat& P0_inv, const Mat& Q_inv, int t) {
  const int samples = static_cast<int>(meas.y.cols());
  if (samples < 1) throw InvalidInput("full_information_problem: empty record");
  if (t >= samples)
    throw InvalidInput("full_information_problem: t = " + std::to_string(t) + " is past the record (" +
                       std::to_string(samples) + " samples)");
  require_size(x0, model.nx(), "full_information_problem: prior mean x0");
  require_size(P0_inv, model.nx(), model.nx(), "full_information_problem: P0_inv");
  require_size(Q_inv, model.nx(), model.nx(), "full_information_problem: Q_inv");
  WindowProblem pb;
  pb.model = &model;
  pb.meas = &meas;
  pb.u = &u;
  pb.s = 0;
  pb.t = t < 0 ? samples - 1 : t;
  pb.x_prior = x0;
  pb.P_prior_inv = P0_inv;
  pb.Q_inv = &Q_inv;
  return pb;
}

WindowSolution solve_full_information(const Model& model, const MeasurementData& meas, const Mat& u,
                                      const Vec& x0, const Mat& P0, const Mat& Q, int t) {
  const int nx = model.nx();
  require_spd(P0, "solve_full_information: prior covariance P0", nx);
  require_spd(Q, "solve_full_information: process covariance Q", nx);
  const Mat I = Mat::Identity(nx, nx);
  const Mat P0_inv = P0.llt().solve(I);
  const Mat Q_inv = Q.llt().solve(I);
  const WindowProblem pb = full_information_problem(model, meas, u, x0, P0_inv, Q_inv, t);
  CholmodWindowSolver solver;
  WindowSolution out;
  solver.solve(pb, nullptr, out);
  return out;
}

}  // namespace bomhe
