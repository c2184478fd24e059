// bench_mhe: where the time of moving horizon estimation goes (SPEC §3), on the reference systems.
//
//   window/<path>/<system>/N:<N>       one window solve: the block-tridiagonal reference floor,
//                                      CHOLMOD, Ipopt cold / primal-shifted / fully warm-started
//   pass/<path>/<system>               a whole-record pass (one J(θ) evaluation)
//   throughput/<path>/<system>         independent estimators on 1 and 2 threads
//   scaling_T/..., scaling_N/...       J(θ) cost versus record length T and horizon N
//   pass/<path>/reactor_symbolic       the reactor as a symbolic model file, with its CPU time over the
//                                      built-in reactor's (cpu_ratio_to_builtin, measured in the same run)
//   model/<map>/<reactor|reactor_symbolic>  one evaluation of f, ∂f/∂x or Σλᵢ∇²fᵢ
//
// Allocation counting: this binary replaces malloc/calloc/realloc/memalign (forwarding to glibc's
// own implementation) and the global operator new/delete. Eigen and CHOLMOD allocate through malloc
// and Ipopt through operator new, so every heap allocation of the library is seen. Counting is
// switched on only around the measured warm-up loops (single-threaded), never inside timed loops.
//
// Run: build/bench/bench_mhe --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
//      --benchmark_out=bench_mhe.json --benchmark_out_format=json; python3 bench/tables.py bench_mhe.json

#include <benchmark/benchmark.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <new>
#include <string>
#include <vector>

#include "bench/block_tridiagonal_reference.hpp"
#include "bomhe/engine/linear_mhe_pass.hpp"
#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/random.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "bomhe/solvers/filter/kalman.hpp"
#include "bomhe/solvers/window/cholmod_window_solver.hpp"
#include "bomhe/solvers/window/ipopt_window_solver.hpp"
#include "bomhe/solvers/window/riccati_window_solver.hpp"
#include "io/atomic_file.hpp"
#include "io/symbolic_model_json.hpp"

// ---------------------------------------------------------------------------------------------
// Heap accounting.

namespace alloc {

std::atomic<bool> tracking{false};
std::atomic<std::uint64_t> heap_calls{0}, heap_bytes{0}, new_calls{0};

inline void note_heap(std::size_t n) {
  if (tracking.load(std::memory_order_relaxed)) {
    heap_calls.fetch_add(1, std::memory_order_relaxed);
    heap_bytes.fetch_add(n, std::memory_order_relaxed);
  }
}

struct Count {
  double calls = 0.0, bytes = 0.0, new_calls = 0.0;
};

// Heap activity of f(), which must run on one thread while no other thread allocates.
template <class F>
Count measure(F&& f) {
  heap_calls = 0;
  heap_bytes = 0;
  new_calls = 0;
  tracking = true;
  f();
  tracking = false;
  return {static_cast<double>(heap_calls.load()), static_cast<double>(heap_bytes.load()),
          static_cast<double>(new_calls.load())};
}

}  // namespace alloc

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t n) noexcept {
  alloc::note_heap(n);
  return __libc_malloc(n);
}
void* calloc(std::size_t count, std::size_t n) noexcept {
  alloc::note_heap(count * n);
  return __libc_calloc(count, n);
}
void* realloc(void* p, std::size_t n) noexcept {
  alloc::note_heap(n);
  return __libc_realloc(p, n);
}
void free(void* p) noexcept { __libc_free(p); }
void* memalign(std::size_t alignment, std::size_t n) noexcept {
  alloc::note_heap(n);
  return __libc_memalign(alignment, n);
}
void* aligned_alloc(std::size_t alignment, std::size_t n) noexcept {
  alloc::note_heap(n);
  return __libc_memalign(alignment, n);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t n) noexcept {
  alloc::note_heap(n);
  void* p = __libc_memalign(alignment, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
}

namespace {
void* counted_new(std::size_t n) {
  if (alloc::tracking.load(std::memory_order_relaxed))
    alloc::new_calls.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* counted_new_aligned(std::size_t n, std::align_val_t a) {
  if (alloc::tracking.load(std::memory_order_relaxed))
    alloc::new_calls.fetch_add(1, std::memory_order_relaxed);
  if (void* p = __libc_memalign(static_cast<std::size_t>(a), n ? n : 1)) {
    alloc::note_heap(n);
    return p;
  }
  throw std::bad_alloc();
}
}  // namespace

void* operator new(std::size_t n) { return counted_new(n); }
void* operator new[](std::size_t n) { return counted_new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return counted_new(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  try {
    return counted_new(n);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t n, std::align_val_t a) { return counted_new_aligned(n, a); }
void* operator new[](std::size_t n, std::align_val_t a) { return counted_new_aligned(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

// ---------------------------------------------------------------------------------------------

namespace {

using namespace bomhe;

constexpr std::uint64_t kSeed = 7;
constexpr int kWindowEnd = 80;  // every window benchmark solves the window ending at t = 80
constexpr int kWarmupSolves = 3;
constexpr int kCountedSolves = 50;
constexpr int kCountedPasses = 5;

double relative_difference(const Mat& a, const Mat& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return std::numeric_limits<double>::infinity();
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}

MheOptions mhe_options(const ReferenceSystem& sys, int horizon, const std::string& solver) {
  MheOptions o = estimator_options(sys);
  o.horizon = horizon;
  o.solver = solver;
  return o;
}

// A seeded random stable system of order nx with nu inputs and ny outputs (spectral radius 0.95,
// dense A, B, C; sinusoidal inputs): the high-order models identification produces, whose windows
// take the Riccati recursion's dynamic-size blocks. Named "order<nx>".
ReferenceSystem synthetic_system(int nx, int nu, int ny, int steps) {
  Rng rng(1234 + static_cast<std::uint64_t>(nx));
  auto random = [&rng](int r, int c) {
    Mat M(r, c);
    for (int j = 0; j < c; ++j)
      for (int i = 0; i < r; ++i) M(i, j) = rng.normal();
    return M;
  };
  Mat A = random(nx, nx);
  A *= 0.95 / Eigen::EigenSolver<Mat>(A).eigenvalues().cwiseAbs().maxCoeff();
  ReferenceSystem sys;
  sys.name = "order" + std::to_string(nx);
  sys.linear = std::make_shared<LinearModel>(A, random(nx, nu), random(ny, nx));
  sys.model = sys.linear;
  sys.steps = steps;
  sys.x0 = Vec::Zero(nx);
  sys.process_noise = 0.1 * Mat::Identity(nx, nx);
  sys.measurement_noise = Mat::Identity(ny, ny);
  sys.input_law = [nu](int k) {
    Vec u(nu);
    for (int i = 0; i < nu; ++i) u[i] = std::sin(0.05 * (i + 1) * k);
    return u;
  };
  sys.inputs.resize(nu, steps + 1);
  for (int k = 0; k <= steps; ++k) sys.inputs.col(k) = sys.input_law(k);
  sys.Q = sys.process_noise;
  sys.R = sys.measurement_noise;
  sys.P0 = 10.0 * Mat::Identity(nx, nx);
  sys.x0_prior = Vec::Zero(nx);
  return sys;
}

ReferenceSystem bench_system(const std::string& name, int steps = 0) {
  if (name == "order13") return synthetic_system(13, 2, 2, steps > 0 ? steps : 100);
  return reference_system(name);
}

// A realistic window: window t = kWindowEnd of a simulated record, with the arrival cost the MHE
// would use (x̄_s = f(x̂_{s−1|s−1}), P_s the Riccati prediction covariance). For the linear
// systems the Kalman filter gives exactly the MHE's x̂_{s−1|s−1} and P_s (SPEC §2); for the
// reactor it is the EKF's, a close stand-in.
struct WindowCase {
  ReferenceSystem sys;
  std::shared_ptr<const Model> model;  // leak, heat: the exact linear (affine) model
  Record record;
  MeasurementData meas;
  Mat Q_inv;
  KalmanResult kf;
  WindowProblem problem;   // window ending at kWindowEnd
  WindowProblem previous;  // window ending at kWindowEnd − 1 (same length)

  WindowProblem window(int t, int N) const {
    WindowProblem p;
    p.model = model.get();
    p.meas = &meas;
    p.u = &record.u;
    p.Q_inv = &Q_inv;
    p.t = t;
    p.s = std::max(0, t - N);
    p.x_prior = p.s == 0 ? sys.x0_prior : Vec(kf.x_predicted.col(p.s));
    const Mat& P = p.s == 0 ? sys.P0 : kf.P_predicted[static_cast<std::size_t>(p.s)];
    p.P_prior_inv = P.llt().solve(Mat::Identity(P.rows(), P.cols()));
    if (sys.x_lo.size() > 0) {
      p.bounds.x_lo = sys.x_lo;
      p.bounds.x_hi = sys.x_hi;
    }
    return p;
  }
};

const WindowCase& window_case(const std::string& system, int N) {
  static std::map<std::pair<std::string, int>, std::unique_ptr<WindowCase>> cache;
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  auto& slot = cache[{system, N}];
  if (!slot) {
    auto c = std::make_unique<WindowCase>();
    c->sys = bench_system(system);
    c->model = c->sys.linear ? std::shared_ptr<const Model>(c->sys.linear) : c->sys.model;
    c->record = simulate(c->sys, kSeed);
    c->meas = MeasurementData::build(c->record.y, c->sys.R);
    c->Q_inv = c->sys.Q.llt().solve(Mat::Identity(c->sys.Q.rows(), c->sys.Q.cols()));
    KalmanOptions ko;
    ko.Q = c->sys.Q;
    ko.R = c->sys.R;
    ko.P0 = c->sys.P0;
    ko.x0 = c->sys.x0_prior;
    c->kf = kalman_filter(*c->model, c->record.u, c->record.y, ko);
    c->problem = c->window(kWindowEnd, N);
    c->previous = c->window(kWindowEnd - 1, N);
    slot = std::move(c);
  }
  return *slot;
}

// The previous window's Ipopt solution shifted one stage onto the next window (SPEC §3 warm start):
// x and w move one column left, the new last state is predicted with w = 0, and the multipliers
// move one stage in the solver's stage-wise ordering (lambda: nx per stage; z_lo, z_hi: 2·nx per
// stage [x_j, w_j]) with zeros for the new stage.
WindowSolution shifted(const WindowSolution& prev, const WindowProblem& next, bool multipliers) {
  const Model& m = *next.model;
  const int nx = m.nx();
  const int L = next.length();
  WindowSolution g;
  g.x.resize(nx, L);
  g.w.setZero(nx, L - 1);
  g.x.leftCols(L - 1) = prev.x.rightCols(L - 1);
  const Vec u = m.nu() > 0 ? Vec(next.u->col(next.t - 1)) : Vec();
  g.x.col(L - 1) = m.f(prev.x.col(L - 1), u);
  if (L > 2) g.w.leftCols(L - 2) = prev.w.rightCols(L - 2);
  if (multipliers) {
    g.lambda.setZero(prev.lambda.size());
    g.z_lo.setZero(prev.z_lo.size());
    g.z_hi.setZero(prev.z_hi.size());
    const Eigen::Index nl = prev.lambda.size() - nx, nz = prev.z_lo.size() - 2 * nx;
    if (nl > 0) g.lambda.head(nl) = prev.lambda.tail(nl);
    if (nz > 0) {
      g.z_lo.head(nz) = prev.z_lo.tail(nz);
      g.z_hi.head(nz) = prev.z_hi.tail(nz);
    }
  }
  return g;
}

void set_alloc_counters(benchmark::State& state, const alloc::Count& c, double windows) {
  state.counters["allocs_per_window"] = c.calls / windows;
  state.counters["bytes_per_window"] = c.bytes / windows;
  state.counters["news_per_window"] = c.new_calls / windows;
}

// ---- per-window solves --------------------------------------------------------------------------

enum class DirectPath { reference, cholmod, riccati };

// Times one direct path on the window after checking that the floor, CHOLMOD and the Riccati
// recursion agree on it (x and cost, relative 1e−8).
void time_checked_window(benchmark::State& state, const std::string& system, int N, DirectPath path) {
  const WindowCase& c = window_case(system, N);
  bench::BlockTridiagonalReference ref;
  CholmodWindowSolver cholmod;
  RiccatiWindowSolver riccati;
  WindowSolution a, b, r;
  ref.solve(c.problem, a);
  cholmod.solve(c.problem, nullptr, b);
  riccati.solve(c.problem, nullptr, r);
  auto differ = [](const WindowSolution& u, const WindowSolution& v) {
    return std::max(relative_difference(u.x, v.x), std::abs(u.cost - v.cost) / std::max(1.0, v.cost));
  };
  const double diff = std::max(differ(b, a), differ(r, a));
  if (!a.success || !b.success || !r.success || !(diff <= 1e-8)) {
    state.SkipWithError(
        ("reference, CHOLMOD and Riccati disagree: relative difference " + std::to_string(diff)).c_str());
    return;
  }
  WindowSolution& out = path == DirectPath::reference ? a : path == DirectPath::cholmod ? b : r;
  auto solve = [&] {
    if (path == DirectPath::reference)
      ref.solve(c.problem, a);
    else if (path == DirectPath::cholmod)
      cholmod.solve(c.problem, nullptr, b);
    else
      riccati.solve(c.problem, nullptr, r);
  };
  for (int i = 0; i < kWarmupSolves; ++i) solve();
  const alloc::Count count = alloc::measure([&] {
    for (int i = 0; i < kCountedSolves; ++i) solve();
  });
  for (auto _ : state) {
    solve();
    benchmark::DoNotOptimize(out.cost);
  }
  set_alloc_counters(state, count, kCountedSolves);
  state.counters["rel_diff_paths"] = diff;
  state.counters["windows_per_s"] = benchmark::Counter(1.0, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_WindowReference(benchmark::State& state, std::string system, int N) {
  time_checked_window(state, system, N, DirectPath::reference);
}

void BM_WindowCholmod(benchmark::State& state, std::string system, int N) {
  time_checked_window(state, system, N, DirectPath::cholmod);
}

void BM_WindowRiccati(benchmark::State& state, std::string system, int N) {
  time_checked_window(state, system, N, DirectPath::riccati);
}

// ---- the automatic choice's crossover: Riccati against CHOLMOD by window length ---------------
// The window of L states ending at the last sample of a record of 2001 samples, with the Kalman
// filter's prior at its start; L = 2001 is the full-information batch over the whole record.

struct LongWindowCase {
  WindowCase base;
  WindowProblem problem;
};

const LongWindowCase& long_window_case(const std::string& system, int L) {
  static std::map<std::pair<std::string, int>, std::unique_ptr<LongWindowCase>> cache;
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  auto& slot = cache[{system, L}];
  if (!slot) {
    auto c = std::make_unique<LongWindowCase>();
    WindowCase& w = c->base;
    const int steps = 2000;
    w.sys = bench_system(system, steps);
    w.model = w.sys.linear;
    w.record = simulate(w.sys, kSeed, steps);
    w.meas = MeasurementData::build(w.record.y, w.sys.R);
    w.Q_inv = w.sys.Q.llt().solve(Mat::Identity(w.sys.Q.rows(), w.sys.Q.cols()));
    w.kf = kalman_filter(*w.model, w.record.u, w.record.y,
                         KalmanOptions{w.sys.Q, w.sys.R, w.sys.P0, w.sys.x0_prior});
    c->problem = w.window(steps, L - 1);
    slot = std::move(c);
  }
  return *slot;
}

void BM_WindowLength(benchmark::State& state, std::string system, int L, DirectPath path) {
  const LongWindowCase& c = long_window_case(system, L);
  CholmodWindowSolver cholmod;
  RiccatiWindowSolver riccati;
  WindowSolution b, r;
  cholmod.solve(c.problem, nullptr, b);
  riccati.solve(c.problem, nullptr, r);
  const double diff =
      std::max(relative_difference(r.x, b.x), std::abs(r.cost - b.cost) / std::max(1.0, b.cost));
  if (!b.success || !r.success || !(diff <= 1e-8)) {
    state.SkipWithError(("CHOLMOD and Riccati disagree: " + std::to_string(diff)).c_str());
    return;
  }
  WindowSolver& solver = path == DirectPath::cholmod ? static_cast<WindowSolver&>(cholmod) : riccati;
  WindowSolution& out = path == DirectPath::cholmod ? b : r;
  for (auto _ : state) {
    solver.solve(c.problem, nullptr, out);
    benchmark::DoNotOptimize(out.cost);
  }
  state.counters["rel_diff_paths"] = diff;
  state.counters["L"] = L;
}

enum class IpoptStart { cold, primal, warm };

void BM_WindowIpopt(benchmark::State& state, std::string system, int N, IpoptStart start) {
  const WindowCase& c = window_case(system, N);
  IpoptOptions opt;
  opt.warm_start = start == IpoptStart::warm;
  IpoptWindowSolver solver(opt);
  WindowSolution prev, out;
  solver.solve(c.previous, nullptr, prev);
  if (!prev.success) {
    state.SkipWithError("Ipopt failed on the previous window");
    return;
  }
  const WindowSolution guess = shifted(prev, c.problem, start == IpoptStart::warm);
  const WindowSolution* g = start == IpoptStart::cold ? nullptr : &guess;
  solver.solve(c.problem, g, out);
  if (!out.success) {
    state.SkipWithError(("Ipopt failed on the window, status " + std::to_string(out.status)).c_str());
    return;
  }
  if (c.model->as_linear() && c.problem.bounds.any() == false) {
    CholmodWindowSolver cholmod;
    WindowSolution exact;
    cholmod.solve(c.problem, nullptr, exact);
    state.counters["rel_diff_cholmod"] = relative_difference(out.x, exact.x);
  }
  const alloc::Count count = alloc::measure([&] {
    for (int i = 0; i < 5; ++i) solver.solve(c.problem, g, out);
  });
  long iterations = 0, solves = 0;
  for (auto _ : state) {
    solver.solve(c.problem, g, out);
    iterations += out.iterations;
    ++solves;
  }
  set_alloc_counters(state, count, 5);
  state.counters["iterations"] = static_cast<double>(iterations) / static_cast<double>(std::max(1L, solves));
  state.counters["windows_per_s"] = benchmark::Counter(1.0, benchmark::Counter::kIsIterationInvariantRate);
}

// ---- bounded leak window (−5 ≤ x ≤ 5 on every state) and the SQP reactor window -------------------

WindowProblem leak_bounded(const WindowProblem& p) {
  WindowProblem b = p;
  b.bounds.x_lo = Vec::Constant(5, -5.0);
  b.bounds.x_hi = Vec::Constant(5, 5.0);
  return b;
}

int active_bounds(const WindowSolution& s, const Bounds& b) {
  int n = 0;
  for (Eigen::Index k = 0; k < s.x.cols(); ++k)
    for (Eigen::Index i = 0; i < s.x.rows(); ++i)
      n += std::abs(s.x(i, k) - b.x_lo[i]) < 1e-7 || std::abs(s.x(i, k) - b.x_hi[i]) < 1e-7;
  return n;
}

// The bounded leak window by the QP interior point, cold or warm-started from the QP solution of
// the window before it shifted one stage (what the estimator passes).
void BM_WindowQpBounded(benchmark::State& state, int N, bool warm) {
  const WindowCase& c = window_case("leak", N);
  const WindowProblem p = leak_bounded(c.problem), prev_p = leak_bounded(c.previous);
  QpInteriorPointSolver qp;
  IpoptWindowSolver ipopt;
  WindowSolution out, ref, prev;
  qp.solve(prev_p, nullptr, prev);
  const WindowSolution guess = shifted(prev, p, true);
  const WindowSolution* g = warm ? &guess : nullptr;
  qp.solve(p, g, out);
  ipopt.solve(p, nullptr, ref);
  if (!prev.success || !out.success || !ref.success) {
    state.SkipWithError("QP-IPM or Ipopt failed on the bounded leak window");
    return;
  }
  state.counters["rel_diff_ipopt"] = relative_difference(out.x, ref.x);
  state.counters["active_bounds"] = active_bounds(out, p.bounds);
  for (int i = 0; i < kWarmupSolves; ++i) qp.solve(p, g, out);
  const alloc::Count count = alloc::measure([&] {
    for (int i = 0; i < kCountedSolves; ++i) qp.solve(p, g, out);
  });
  for (auto _ : state) {
    qp.solve(p, g, out);
    benchmark::DoNotOptimize(out.cost);
  }
  set_alloc_counters(state, count, kCountedSolves);
  state.counters["iterations"] = out.iterations;
  state.counters["windows_per_s"] = benchmark::Counter(1.0, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_WindowIpoptWarmBounded(benchmark::State& state, int N) {
  const WindowCase& c = window_case("leak", N);
  const WindowProblem p = leak_bounded(c.problem), prev_p = leak_bounded(c.previous);
  IpoptWindowSolver solver;
  WindowSolution prev, out;
  solver.solve(prev_p, nullptr, prev);
  if (!prev.success) {
    state.SkipWithError("Ipopt failed on the previous window");
    return;
  }
  const WindowSolution guess = shifted(prev, p, true);
  solver.solve(p, &guess, out);
  if (!out.success) {
    state.SkipWithError("Ipopt failed on the bounded leak window");
    return;
  }
  state.counters["active_bounds"] = active_bounds(out, p.bounds);
  long iterations = 0, solves = 0;
  for (auto _ : state) {
    solver.solve(p, &guess, out);
    iterations += out.iterations;
    ++solves;
  }
  state.counters["iterations"] = static_cast<double>(iterations) / static_cast<double>(std::max(1L, solves));
  state.counters["windows_per_s"] = benchmark::Counter(1.0, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_WindowSqp(benchmark::State& state, std::string system, int N) {
  const WindowCase& c = window_case(system, N);
  GaussNewtonSqp sqp;
  IpoptWindowSolver ipopt;
  WindowSolution prev, out, ref;
  sqp.solve(c.previous, nullptr, prev);
  if (!prev.success) {
    state.SkipWithError("SQP failed on the previous window");
    return;
  }
  const WindowSolution guess = shifted(prev, c.problem, false);  // warm start: shifted previous window
  sqp.solve(c.problem, &guess, out);
  ipopt.solve(c.problem, nullptr, ref);
  if (!out.success || !ref.success) {
    state.SkipWithError("SQP or Ipopt failed on the window");
    return;
  }
  state.counters["rel_diff_ipopt"] = relative_difference(out.x, ref.x);
  const alloc::Count count = alloc::measure([&] {
    for (int i = 0; i < 5; ++i) sqp.solve(c.problem, &guess, out);
  });
  long iterations = 0, solves = 0;
  for (auto _ : state) {
    sqp.solve(c.problem, &guess, out);
    iterations += out.iterations;
    ++solves;
  }
  set_alloc_counters(state, count, 5);
  state.counters["iterations"] = static_cast<double>(iterations) / static_cast<double>(std::max(1L, solves));
  state.counters["windows_per_s"] = benchmark::Counter(1.0, benchmark::Counter::kIsIterationInvariantRate);
}

// ---- whole-record passes -----------------------------------------------------------------------

struct PassCase {
  ReferenceSystem sys;
  Record record;
};

const PassCase& pass_case(const std::string& system, int steps = -1) {
  static std::map<std::pair<std::string, int>, std::unique_ptr<PassCase>> cache;
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  auto& slot = cache[{system, steps}];
  if (!slot) {
    auto c = std::make_unique<PassCase>();
    c->sys = reference_system(system);
    c->record = simulate(c->sys, kSeed, steps);
    slot = std::move(c);
  }
  return *slot;
}

// The J(θ) pass; solver "automatic" is the learner's (the Riccati recursion), "cholmod" the path
// every pass took before it.
void BM_PassLinear(benchmark::State& state, std::string system, int steps, int N,
                   std::string solver = "automatic") {
  const PassCase& c = pass_case(system, steps);
  LinearMhePass pass(c.record, mhe_options(c.sys, N, solver));
  const double windows = c.record.samples();
  if (!pass.evaluate(*c.sys.linear).finite()) {
    state.SkipWithError("LinearMhePass failed");
    return;
  }
  const alloc::Count count = alloc::measure([&] {
    for (int i = 0; i < kCountedPasses; ++i) pass.evaluate(*c.sys.linear);
  });
  for (auto _ : state) benchmark::DoNotOptimize(pass.evaluate(*c.sys.linear).total_cost);
  set_alloc_counters(state, count, kCountedPasses * windows);
  state.counters["windows"] = windows;
  state.counters["windows_per_s"] =
      benchmark::Counter(windows, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["T"] = windows - 1;
  state.counters["N"] = N;
}

void BM_PassMhe(benchmark::State& state, std::string system, const std::string& solver, int steps, int N) {
  const PassCase& c = pass_case(system, steps);
  const std::shared_ptr<const Model> model =
      c.sys.linear ? std::shared_ptr<const Model>(c.sys.linear) : c.sys.model;
  MheOptions o = mhe_options(c.sys, N, solver);
  if (solver == "cholmod" || solver == "automatic") o.bounds = Bounds();
  MovingHorizonEstimator mhe(model, o);
  const MheResult first = mhe.run(c.record);
  const double windows = c.record.samples();
  if (c.sys.linear) {  // both paths must give the same J (docs/design.md: 1e−8 relative)
    LinearMhePass pass(c.record, mhe_options(c.sys, N, "automatic"));
    const double J = pass.evaluate(*c.sys.linear).total_cost;
    state.counters["rel_diff_J_fast_path"] = std::abs(first.total_cost - J) / std::abs(J);
  }
  const int passes = solver == "cholmod" || solver == "automatic" ? kCountedPasses : 1;
  const alloc::Count count = alloc::measure([&] {
    for (int i = 0; i < passes; ++i) mhe.run(c.record);
  });
  double ipopt_iterations = 0.0, failed = 0.0, runs = 0.0;
  for (auto _ : state) {
    const MheResult r = mhe.run(c.record);
    ipopt_iterations += r.summary.iterations_by("ipopt");
    failed += r.summary.failed_windows;
    runs += 1.0;
  }
  set_alloc_counters(state, count, passes * windows);
  state.counters["windows"] = windows;
  state.counters["windows_per_s"] =
      benchmark::Counter(windows, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["ipopt_iterations_per_window"] = ipopt_iterations / std::max(1.0, runs) / windows;
  state.counters["failed_windows"] = failed / std::max(1.0, runs);
  state.counters["T"] = windows - 1;
  state.counters["N"] = N;
}

// ---- the reactor as a symbolic model file (docs/examples/reactor.json) against the built-in ---------
// Its f and h are the built-in's arithmetic; the derivatives come from its compiled tapes instead of
// nested AutoDiff. The timed loop runs the symbolic model; `cpu_ratio_to_builtin` is the CPU time of a
// symbolic pass over that of a built-in pass, the two interleaved (kRatioRounds each) in this run so that
// the load of the machine changes both alike; `max_abs_diff_builtin` compares the estimates.

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

const std::shared_ptr<const SymbolicModel>& symbolic_reactor() {
  static const std::shared_ptr<const SymbolicModel> model = [] {
    const std::string path = std::string(BOMHE_SOURCE_DIR) + "/docs/examples/reactor.json";
    return io::parse_symbolic_model_json(io::read_text_file(path), path).model;
  }();
  return model;
}

void BM_PassMheSymbolicReactor(benchmark::State& state, const std::string& solver) {
  constexpr int kRatioRounds = 3;
  const PassCase& c = pass_case("reactor");
  const MheOptions o = mhe_options(c.sys, c.sys.horizon, solver);
  MovingHorizonEstimator symbolic(symbolic_reactor(), o), builtin(c.sys.model, o);
  const MheResult a = symbolic.run(c.record), b = builtin.run(c.record);
  state.counters["max_abs_diff_builtin"] = (a.x_hat - b.x_hat).cwiseAbs().maxCoeff();
  double t_symbolic = 0.0, t_builtin = 0.0;
  for (int i = 0; i < kRatioRounds; ++i) {
    double t0 = thread_cpu_seconds();
    benchmark::DoNotOptimize(symbolic.run(c.record).total_cost);
    t_symbolic += thread_cpu_seconds() - t0;
    t0 = thread_cpu_seconds();
    benchmark::DoNotOptimize(builtin.run(c.record).total_cost);
    t_builtin += thread_cpu_seconds() - t0;
  }
  state.counters["cpu_ratio_to_builtin"] = t_symbolic / t_builtin;
  double failed = 0.0, runs = 0.0;
  for (auto _ : state) {
    const MheResult r = symbolic.run(c.record);
    failed += r.summary.failed_windows;
    runs += 1.0;
  }
  const double windows = c.record.samples();
  state.counters["windows"] = windows;
  state.counters["windows_per_s"] =
      benchmark::Counter(windows, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["failed_windows"] = failed / std::max(1.0, runs);
}

// Model evaluation alone at the reactor's states: f, ∂f/∂x and Σλᵢ∇²fᵢ per call, built-in (nested
// AutoDiff) or symbolic (tape).
void BM_ModelEvaluation(benchmark::State& state, bool symbolic, int which) {
  const PassCase& c = pass_case("reactor");
  const Model& m = symbolic ? static_cast<const Model&>(*symbolic_reactor()) : *c.sys.model;
  const Vec u(0), lambda = (Vec(3) << 0.3, -1.2, 2.0).finished();
  std::vector<Vec> states;
  for (Eigen::Index k = 0; k < c.record.x.cols(); ++k) states.push_back(c.record.x.col(k));
  Vec v;
  Mat M;
  std::size_t k = 0;
  for (auto _ : state) {
    const Vec& x = states[k];
    if (which == 0) m.f_into(x, u, v);
    if (which == 1) m.f_jacobian_into(x, u, M);
    if (which == 2) m.f_hessian_into(x, u, lambda, M);
    benchmark::ClobberMemory();
    k = (k + 1) % states.size();
  }
}

// A whole bounded pass by the QP interior point (the estimator's automatic choice for a linear model
// with bounds), warm-started from the previous window or cold: leak with −5 ≤ x ≤ 5, and heat with a
// state bound at 80 % of the unbounded estimates' range and noise bounds ±0.5 (the cases of
// tests/test_qp_interior_point.cpp). Counters: QP iterations per window, windows a fallback served,
// and the largest difference from an Ipopt pass.
void BM_PassQp(benchmark::State& state, std::string system, bool warm) {
  const PassCase& c = pass_case(system);
  MheOptions o = mhe_options(c.sys, c.sys.horizon, "automatic");
  const double inf = std::numeric_limits<double>::infinity();
  if (system == "leak") {
    o.bounds.x_lo = Vec::Constant(5, -5.0);
    o.bounds.x_hi = Vec::Constant(5, 5.0);
  } else {
    const Mat free = MovingHorizonEstimator(c.sys.linear, o).run(c.record).x_hat;
    o.bounds.x_lo = Vec::Constant(3, -inf);
    o.bounds.x_hi = Vec::Constant(3, inf);
    o.bounds.x_hi[0] = free.row(0).minCoeff() + 0.8 * (free.row(0).maxCoeff() - free.row(0).minCoeff());
    o.bounds.w_lo = Vec::Constant(3, -0.5);
    o.bounds.w_hi = Vec::Constant(3, 0.5);
  }
  o.qp.warm_start = warm;
  MovingHorizonEstimator mhe(c.sys.linear, o);
  const MheResult r = mhe.run(c.record);
  MheOptions oi = o;
  oi.solver = "ipopt";
  const MheResult ri = MovingHorizonEstimator(c.sys.linear, oi).run(c.record);
  double diff = 0.0;
  for (int t = 0; t < c.record.samples(); ++t)
    diff = std::max(diff, (r.x_hat.col(t) - ri.x_hat.col(t)).cwiseAbs().maxCoeff() /
                              std::max(1.0, ri.x_hat.col(t).cwiseAbs().maxCoeff()));
  for (auto _ : state) benchmark::DoNotOptimize(mhe.run(c.record).total_cost);
  const double windows = c.record.samples();
  state.counters["windows"] = windows;
  state.counters["qp_iterations_per_window"] = r.summary.iterations_by("qp") / windows;
  state.counters["fallback_windows"] = r.summary.fallback_windows;
  state.counters["rel_diff_ipopt"] = diff;
  state.counters["windows_per_s"] =
      benchmark::Counter(windows, benchmark::Counter::kIsIterationInvariantRate);
}

// ---- throughput: independent estimators, one per thread ----------------------------------------
// Every thread builds its own estimator before the timed loop; records are shared read-only.
// items_per_second (windows) is summed over the threads and divided by the wall-clock time.

void BM_ThroughputLinear(benchmark::State& state, std::string system) {
  const PassCase& c = pass_case(system);
  LinearMhePass pass(c.record, mhe_options(c.sys, c.sys.horizon, "automatic"));
  const double windows = c.record.samples();
  for (auto _ : state) benchmark::DoNotOptimize(pass.evaluate(*c.sys.linear).total_cost);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * windows));
}

void BM_ThroughputMhe(benchmark::State& state, std::string system, const std::string& solver) {
  const PassCase& c = pass_case(system);
  const std::shared_ptr<const Model> model =
      c.sys.linear ? std::shared_ptr<const Model>(c.sys.linear) : c.sys.model;
  MovingHorizonEstimator mhe(model, mhe_options(c.sys, c.sys.horizon, solver));
  const double windows = c.record.samples();
  for (auto _ : state) benchmark::DoNotOptimize(mhe.run(c.record).total_cost);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * windows));
}

void register_all() {
  using benchmark::RegisterBenchmark;
  const std::vector<int> horizons = {5, 10, 20, 50};
  for (const std::string sys : {"leak", "heat", "reactor"}) {
    // The shared cases are built here, single-threaded, before any benchmark runs.
    for (int N : horizons) window_case(sys, N);
    pass_case(sys);
  }
  for (const std::string sys : {"leak", "heat"})
    for (int N : horizons) {
      const std::string tail = "/" + sys + "/N:" + std::to_string(N);
      RegisterBenchmark(("window/reference" + tail).c_str(), BM_WindowReference, sys, N);
      RegisterBenchmark(("window/cholmod" + tail).c_str(), BM_WindowCholmod, sys, N);
      RegisterBenchmark(("window/riccati" + tail).c_str(), BM_WindowRiccati, sys, N);
      RegisterBenchmark(("window/ipopt_cold" + tail).c_str(), BM_WindowIpopt, sys, N, IpoptStart::cold);
      RegisterBenchmark(("window/ipopt_primal" + tail).c_str(), BM_WindowIpopt, sys, N, IpoptStart::primal);
      RegisterBenchmark(("window/ipopt_warm" + tail).c_str(), BM_WindowIpopt, sys, N, IpoptStart::warm);
    }
  for (const std::string sys : {"leak", "heat", "order13"})
    for (int L : {11, 51, 201, 2001}) {
      const std::string tail = "/" + sys + "/L:" + std::to_string(L);
      RegisterBenchmark(("crossover/riccati" + tail).c_str(), BM_WindowLength, sys, L, DirectPath::riccati);
      RegisterBenchmark(("crossover/cholmod" + tail).c_str(), BM_WindowLength, sys, L, DirectPath::cholmod);
    }
  for (int N : horizons) {
    const std::string tail = "/reactor/N:" + std::to_string(N);
    RegisterBenchmark(("window/ipopt_cold" + tail).c_str(), BM_WindowIpopt, "reactor", N, IpoptStart::cold);
    RegisterBenchmark(("window/ipopt_primal" + tail).c_str(), BM_WindowIpopt, "reactor", N,
                      IpoptStart::primal);
    RegisterBenchmark(("window/ipopt_warm" + tail).c_str(), BM_WindowIpopt, "reactor", N, IpoptStart::warm);
  }

  for (const std::string sys : {"leak", "heat"}) {
    const int N = reference_system(sys).horizon;
    RegisterBenchmark(("pass/linear_mhe_pass/" + sys).c_str(), BM_PassLinear, sys, -1, N, "automatic");
    RegisterBenchmark(("pass/linear_mhe_pass_cholmod/" + sys).c_str(), BM_PassLinear, sys, -1, N, "cholmod");
    RegisterBenchmark(("pass/mhe_automatic/" + sys).c_str(), BM_PassMhe, sys, "automatic", -1, N);
    RegisterBenchmark(("pass/mhe_cholmod/" + sys).c_str(), BM_PassMhe, sys, "cholmod", -1, N);
    RegisterBenchmark(("pass/mhe_ipopt/" + sys).c_str(), BM_PassMhe, sys, "ipopt", -1, N);
  }
  RegisterBenchmark("pass/mhe_ipopt/reactor", BM_PassMhe, "reactor", "ipopt", -1, 10);
  RegisterBenchmark("pass/mhe_sqp/reactor", BM_PassMhe, "reactor", "sqp", -1, 10);
  RegisterBenchmark("window/qp_ipm/leak_bounded/N:10", BM_WindowQpBounded, 10, false);
  RegisterBenchmark("window/qp_ipm_warm/leak_bounded/N:10", BM_WindowQpBounded, 10, true);
  for (const std::string sys : {"leak", "heat"}) {
    RegisterBenchmark(("pass/mhe_qp_warm/" + sys + "_bounded").c_str(), BM_PassQp, sys, true);
    RegisterBenchmark(("pass/mhe_qp_cold/" + sys + "_bounded").c_str(), BM_PassQp, sys, false);
  }
  RegisterBenchmark("pass/mhe_sqp/reactor_symbolic", BM_PassMheSymbolicReactor, "sqp");
  RegisterBenchmark("pass/mhe_ipopt/reactor_symbolic", BM_PassMheSymbolicReactor, "ipopt");
  for (const bool symbolic : {false, true}) {
    const std::string tail = symbolic ? "/reactor_symbolic" : "/reactor";
    RegisterBenchmark(("model/f" + tail).c_str(), BM_ModelEvaluation, symbolic, 0);
    RegisterBenchmark(("model/f_jacobian" + tail).c_str(), BM_ModelEvaluation, symbolic, 1);
    RegisterBenchmark(("model/f_hessian" + tail).c_str(), BM_ModelEvaluation, symbolic, 2);
  }
  RegisterBenchmark("window/ipopt_warm/leak_bounded/N:10", BM_WindowIpoptWarmBounded, 10);
  RegisterBenchmark("window/sqp/reactor/N:10", BM_WindowSqp, "reactor", 10);
  RegisterBenchmark("throughput/mhe_sqp/reactor", BM_ThroughputMhe, "reactor", "sqp")
      ->Threads(1)
      ->Threads(2)
      ->UseRealTime();

  RegisterBenchmark("throughput/linear_mhe_pass/leak", BM_ThroughputLinear, "leak")
      ->Threads(1)
      ->Threads(2)
      ->UseRealTime();
  RegisterBenchmark("throughput/mhe_automatic/leak", BM_ThroughputMhe, "leak", "automatic")
      ->Threads(1)
      ->Threads(2)
      ->UseRealTime();
  RegisterBenchmark("throughput/mhe_ipopt/leak", BM_ThroughputMhe, "leak", "ipopt")
      ->Threads(1)
      ->Threads(2)
      ->UseRealTime();

  for (int T : {100, 200, 400, 800, 1600}) {
    pass_case("leak", T);
    RegisterBenchmark(("scaling_T/linear_mhe_pass/leak/T:" + std::to_string(T)).c_str(), BM_PassLinear,
                      "leak", T, 10, "automatic");
    RegisterBenchmark(("scaling_T/mhe_cholmod/leak/T:" + std::to_string(T)).c_str(), BM_PassMhe, "leak",
                      "cholmod", T, 10);
  }
  for (int N : {5, 10, 20, 50, 100})
    RegisterBenchmark(("scaling_N/linear_mhe_pass/leak/N:" + std::to_string(N)).c_str(), BM_PassLinear,
                      "leak", 400, N, "automatic");
}

}  // namespace

int main(int argc, char** argv) {
  register_all();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
