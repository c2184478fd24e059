// Proves that CholmodWindowSolver::solve (and the Riccati block recursion, the QP interior point
// and the Gauss–Newton SQP) allocates nothing once a window length has been seen.
// Three counters, each able to see what the others cannot:
//   - global operator new/delete replaced (C++ allocations);
//   - malloc/calloc/realloc interposed over glibc's (Eigen's dynamic storage uses malloc directly);
//   - SuiteSparse_config's memory functions replaced (every CHOLMOD allocation goes through them).
// Under AddressSanitizer the malloc interposition is left out (ASan owns malloc).

#include <gtest/gtest.h>
#include <suitesparse/SuiteSparse_config.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <vector>

#include "bomhe/engine/linear_mhe_pass.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "bomhe/models/symbolic_model.hpp"
#include "bomhe/solvers/window/cholmod_window_solver.hpp"
#include "bomhe/solvers/window/full_information.hpp"
#include "bomhe/solvers/window/gauss_newton_sqp.hpp"
#include "bomhe/solvers/window/qp_interior_point.hpp"
#include "bomhe/solvers/window/riccati_window_solver.hpp"
#include "support/symbolic_systems.hpp"
#include "support/window_systems.hpp"

namespace {
std::atomic<long> g_new{0};
std::atomic<long> g_malloc{0};
std::atomic<long> g_suitesparse{0};

void* counted_new(std::size_t n) {
  g_new.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
}  // namespace

void* operator new(std::size_t n) { return counted_new(n); }
void* operator new[](std::size_t n) { return counted_new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  g_new.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  g_new.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n ? n : 1);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }

// GCC defines __SANITIZE_ADDRESS__ under -fsanitize=address, clang answers __has_feature.
#if defined(__SANITIZE_ADDRESS__)
#define BOMHE_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define BOMHE_UNDER_ASAN 1
#endif
#endif
#if !defined(BOMHE_UNDER_ASAN)
#define BOMHE_COUNT_MALLOC 1
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t n) {
  g_malloc.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t size) {
  g_malloc.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) {
  g_malloc.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}
void free(void* p) { __libc_free(p); }
}
#endif

namespace {

using bomhe::CholmodWindowSolver;
using bomhe::Mat;
using bomhe::MeasurementData;
using bomhe::Rng;
using bomhe::Vec;
using bomhe::WindowProblem;
using bomhe::WindowSolution;
namespace ts = bomhe::test_systems;

void* ss_malloc(std::size_t n) {
  g_suitesparse.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n);
}
void* ss_calloc(std::size_t n, std::size_t size) {
  g_suitesparse.fetch_add(1, std::memory_order_relaxed);
  return std::calloc(n, size);
}
void* ss_realloc(void* p, std::size_t n) {
  g_suitesparse.fetch_add(1, std::memory_order_relaxed);
  return std::realloc(p, n);
}
void ss_free(void* p) { std::free(p); }

struct Counts {
  long news, mallocs, suitesparse;
  long total() const { return news + mallocs + suitesparse; }
};
Counts now() { return {g_new.load(), g_malloc.load(), g_suitesparse.load()}; }
Counts since(const Counts& a) {
  const Counts b = now();
  return {b.news - a.news, b.mallocs - a.mallocs, b.suitesparse - a.suitesparse};
}

class NoAllocation : public ::testing::Test {
 protected:
  void SetUp() override {
    saved_ = SuiteSparse_config;
    SuiteSparse_config.malloc_func = ss_malloc;
    SuiteSparse_config.calloc_func = ss_calloc;
    SuiteSparse_config.realloc_func = ss_realloc;
    SuiteSparse_config.free_func = ss_free;
  }
  void TearDown() override { SuiteSparse_config = saved_; }

 private:
  SuiteSparse_config_struct saved_{};
};

TEST_F(NoAllocation, CountersSeeAllocations) {
  Counts c = now();
  {
    auto* p = new int(3);
    delete p;
  }
  EXPECT_EQ(since(c).news, 1);
#ifdef BOMHE_COUNT_MALLOC
  c = now();
  {
    Vec v(100);
    v.setZero();
    EXPECT_EQ(v.size(), 100);
  }
  EXPECT_GE(since(c).mallocs, 1);
#endif
  // The first solve of a length allocates in CHOLMOD: the SuiteSparse counter sees it.
  Rng rng(1);
  const ts::System sys = ts::leak_system();
  const ts::Data d = ts::simulate(sys, rng, 12);
  const MeasurementData meas = MeasurementData::build(d.y, sys.R);
  const Mat Q_inv = sys.Q.inverse();
  WindowProblem p = bomhe::full_information_problem(sys.model, meas, d.u, sys.x0, sys.P0.inverse(), Q_inv);
  CholmodWindowSolver solver;
  WindowSolution out;
  c = now();
  solver.solve(p, nullptr, out);
  EXPECT_GT(since(c).suitesparse, 0);
  EXPECT_TRUE(out.success);
}

// Sliding windows over a record with missing data (every missing pattern appears in the first
// pass): the second pass re-solves windows of lengths already seen and must not allocate.
// `solver`: CHOLMOD (the default) or the Riccati block recursion.
void expect_sliding_windows_allocate_nothing(const ts::System& sys, std::uint64_t seed,
                                             bomhe::WindowSolver* riccati = nullptr) {
  Rng rng(seed);
  const int T = 50, N = 10;
  const ts::Data d = ts::simulate(sys, rng, T, 0.2, 17);
  const MeasurementData meas = MeasurementData::build(d.y, sys.R);
  const Mat Q_inv = sys.Q.inverse();
  WindowProblem p = bomhe::full_information_problem(sys.model, meas, d.u, sys.x0, sys.P0.inverse(), Q_inv, 0);
  CholmodWindowSolver cholmod;
  bomhe::WindowSolver& solver = riccati ? *riccati : cholmod;
  // Eigen storage is exact-size, so a WindowSolution reused across lengths would be reallocated
  // by the caller-visible resize; one per length keeps the caller's side allocation-free too.
  std::vector<WindowSolution> outs(static_cast<std::size_t>(N + 1));
  for (int t = 0; t <= T; ++t) {
    p.s = std::max(0, t - N);
    p.t = t;
    WindowSolution& out = outs[static_cast<std::size_t>(p.length() - 1)];
    solver.solve(p, nullptr, out);
    ASSERT_TRUE(out.success);
  }
  Mat estimates(sys.model.nx(), T + 1);  // allocated before counting
  bool all_ok = true;
  const Counts c = now();
  for (int pass = 0; pass < 3; ++pass) {
    for (int t = 0; t <= T; ++t) {
      p.s = std::max(0, t - N);
      p.t = t;
      p.x_prior = d.x.col(p.s);  // same size: overwritten in place
      p.P_prior_inv *= 1.01;     // in place
      WindowSolution& out = outs[static_cast<std::size_t>(p.length() - 1)];
      solver.solve(p, nullptr, out);
      all_ok = all_ok && out.success;
      estimates.col(t) = out.x.col(out.x.cols() - 1);
    }
  }
  const Counts used = since(c);
  EXPECT_TRUE(all_ok);
  EXPECT_EQ(used.news, 0);
  EXPECT_EQ(used.mallocs, 0);
  EXPECT_EQ(used.suitesparse, 0);
  if (!riccati) {
    EXPECT_EQ(cholmod.symbolic_analyses(), static_cast<std::size_t>(N + 1));
  }
  EXPECT_TRUE(estimates.allFinite());
}

// The steady state of a moving-horizon run: every window has length N+1, one solution object.
TEST_F(NoAllocation, SteadyStateWithOneSolution) {
  Rng rng(6);
  const ts::System sys = ts::leak_system();
  const int T = 60, N = 10;
  const ts::Data d = ts::simulate(sys, rng, T, 0.2, 30);
  const MeasurementData meas = MeasurementData::build(d.y, sys.R);
  const Mat Q_inv = sys.Q.inverse();
  WindowProblem p = bomhe::full_information_problem(sys.model, meas, d.u, sys.x0, sys.P0.inverse(), Q_inv, N);
  CholmodWindowSolver solver;
  WindowSolution out;
  solver.solve(p, nullptr, out);
  ASSERT_TRUE(out.success);
  bool all_ok = true;
  const Counts c = now();
  for (int t = N + 1; t <= T; ++t) {
    p.s = t - N;
    p.t = t;
    p.x_prior = out.x.col(1);
    solver.solve(p, nullptr, out);
    all_ok = all_ok && out.success;
  }
  const Counts used = since(c);
  EXPECT_TRUE(all_ok);
  EXPECT_EQ(used.total(), 0) << "new " << used.news << ", malloc " << used.mallocs << ", SuiteSparse "
                             << used.suitesparse;
}

TEST_F(NoAllocation, LeakWindows) { expect_sliding_windows_allocate_nothing(ts::leak_system(), 2); }

TEST_F(NoAllocation, RandomSystemWithInputWindows) {
  Rng rng(3);
  expect_sliding_windows_allocate_nothing(ts::random_system(rng), 4);
}

// The Riccati block recursion: fixed-size blocks (leak, 5×5) and dynamic ones (nx = 4, ny = 3).
TEST_F(NoAllocation, RiccatiLeakWindows) {
  bomhe::RiccatiWindowSolver riccati;
  expect_sliding_windows_allocate_nothing(ts::leak_system(), 2, &riccati);
}

TEST_F(NoAllocation, RiccatiRandomSystemWithInputWindows) {
  Rng rng(3);
  bomhe::RiccatiWindowSolver riccati;
  expect_sliding_windows_allocate_nothing(ts::random_system(rng), 4, &riccati);
}

TEST_F(NoAllocation, RepeatedFullInformationSolves) {
  Rng rng(5);
  const ts::System sys = ts::random_system(rng);
  const ts::Data d = ts::simulate(sys, rng, 200, 0.1, 50);
  const MeasurementData meas = MeasurementData::build(d.y, sys.R);
  const Mat Q_inv = sys.Q.inverse();
  WindowProblem p = bomhe::full_information_problem(sys.model, meas, d.u, sys.x0, sys.P0.inverse(), Q_inv);
  CholmodWindowSolver solver;
  WindowSolution out;
  solver.solve(p, nullptr, out);
  ASSERT_TRUE(out.success);
  const Counts c = now();
  for (int i = 0; i < 5; ++i) {
    p.x_prior[0] = 0.1 * i;
    solver.solve(p, nullptr, out);
  }
  const Counts used = since(c);
  EXPECT_EQ(used.total(), 0) << "new " << used.news << ", malloc " << used.mallocs << ", SuiteSparse "
                             << used.suitesparse;
  EXPECT_TRUE(out.success);
}

// The structured QP interior point (issue 11): sliding bounded windows, one solution per length;
// after the first pass every solve, interior-point iterations included, allocates nothing.
void expect_qp_windows_allocate_nothing(const ts::System& sys, std::uint64_t seed) {
  Rng rng(seed);
  const int T = 50, N = 10;
  const ts::Data d = ts::simulate(sys, rng, T, 0.2, 17);
  const MeasurementData meas = MeasurementData::build(d.y, sys.R);
  const Mat Q_inv = sys.Q.inverse();
  WindowProblem p = bomhe::full_information_problem(sys.model, meas, d.u, sys.x0, sys.P0.inverse(), Q_inv, 0);
  // Bounds through the middle of the data: active in most windows.
  const Eigen::Index nx = sys.model.nx();
  const double mid = d.x.cwiseAbs().maxCoeff() * 0.3;
  p.bounds.x_lo = Vec::Constant(nx, -mid);
  p.bounds.x_hi = Vec::Constant(nx, mid);
  bomhe::QpInteriorPointSolver solver;
  std::vector<WindowSolution> outs(static_cast<std::size_t>(N + 1));
  int interior = 0;
  for (int t = 0; t <= T; ++t) {
    p.s = std::max(0, t - N);
    p.t = t;
    WindowSolution& out = outs[static_cast<std::size_t>(p.length() - 1)];
    solver.solve(p, nullptr, out);
    ASSERT_TRUE(out.success) << "t=" << t;
    interior += out.iterations > 1;
  }
  EXPECT_GT(interior, T / 2);
  bool all_ok = true;
  const Counts c = now();
  for (int pass = 0; pass < 2; ++pass) {
    for (int t = 0; t <= T; ++t) {
      p.s = std::max(0, t - N);
      p.t = t;
      p.x_prior = d.x.col(p.s);
      WindowSolution& out = outs[static_cast<std::size_t>(p.length() - 1)];
      // The second pass warm-starts from the last solution of the length (its own output).
      solver.solve(p, pass == 1 ? &out : nullptr, out);
      all_ok = all_ok && out.success;
    }
  }
  const Counts used = since(c);
  EXPECT_TRUE(all_ok);
  EXPECT_EQ(used.total(), 0) << "new " << used.news << ", malloc " << used.mallocs << ", SuiteSparse "
                             << used.suitesparse;
}

TEST_F(NoAllocation, QpInteriorPointLeakWindows) {
  expect_qp_windows_allocate_nothing(ts::leak_system(), 12);
}

TEST_F(NoAllocation, QpInteriorPointRandomSystemWindows) {
  Rng rng(13);
  expect_qp_windows_allocate_nothing(ts::random_system(rng), 14);
}

// The Gauss–Newton SQP on the nonlinear reactor (issue 11): sliding windows with the bound x ≥ 0,
// each warm-started from the previous solution of its length; after the first pass (which sizes the
// solver's buffers and the model's per-thread AutoDiff/RK4 stages) full-length windows allocate
// nothing, model evaluations and Jacobians included.
void expect_sqp_reactor_windows_allocate_nothing(const bomhe::Model& model) {
  const bomhe::ReferenceSystem sys = bomhe::reactor_system();
  const bomhe::Record rec = bomhe::simulate(sys, 3);
  const MeasurementData meas = MeasurementData::build(rec.y, sys.R);
  const Mat Q_inv = sys.Q.inverse();
  WindowProblem p =
      bomhe::full_information_problem(model, meas, rec.u, sys.x0_prior, sys.P0.inverse(), Q_inv, 0);
  p.bounds.x_lo = sys.x_lo;
  p.bounds.x_hi = sys.x_hi;
  const int T = static_cast<int>(rec.y.cols()) - 1, N = sys.horizon;
  bomhe::GaussNewtonSqp solver;
  std::vector<WindowSolution> outs(static_cast<std::size_t>(N + 1));
  int exact_steps = 0;
  auto pass = [&](int first, bool& all_ok) {
    for (int t = first; t <= T; ++t) {
      p.s = std::max(0, t - N);
      p.t = t;
      p.x_prior = rec.x.col(p.s);
      WindowSolution& out = outs[static_cast<std::size_t>(p.length() - 1)];
      solver.solve(p, out.x.cols() == p.length() ? &out : nullptr, out);
      all_ok = all_ok && out.success;
      exact_steps += solver.last_exact_hessian_steps();
    }
  };
  bool first_ok = true;
  pass(0, first_ok);
  ASSERT_TRUE(first_ok);
  // Some of these windows (the guess is not shifted) take more than eight steps: their last steps
  // use the exact Hessian (f_hessian_into / h_hessian_into), which must not allocate either.
  ASSERT_GT(exact_steps, 0);
  // Again, as a running estimator sees them: full-length windows (the length of every window after
  // the first N); the shorter ones of a new start would resize the window matrices.
  bool all_ok = true;
  const Counts c = now();
  pass(N, all_ok);
  pass(N, all_ok);
  const Counts used = since(c);
  EXPECT_TRUE(all_ok);
  EXPECT_EQ(used.total(), 0) << "new " << used.news << ", malloc " << used.mallocs << ", SuiteSparse "
                             << used.suitesparse;
}

TEST_F(NoAllocation, SqpReactorWindows) {
  expect_sqp_reactor_windows_allocate_nothing(*bomhe::reactor_system().model);
}

// The same reactor as a symbolic model (models/symbolic_model.hpp): its tapes run on a per-thread
// frame that only grows, so windows allocate nothing after the first pass either.
TEST_F(NoAllocation, SqpSymbolicReactorWindows) {
  expect_sqp_reactor_windows_allocate_nothing(bomhe::SymbolicModel(bomhe::testing::symbolic_reactor_text()));
}

}  // namespace

// The learner's J(θ) pass: after the first evaluation, whole passes with other models of the
// same shape allocate nothing (issue: CHOLMOD batch solver, J(θ) evaluation).
TEST_F(NoAllocation, RepeatedLinearMhePassesAllocateNothing) {
  Rng rng(8);
  const ts::System sys = ts::leak_system();
  const ts::Data d = ts::simulate(sys, rng, 90, 0.1, 5);
  bomhe::Record rec;
  rec.y = d.y;
  rec.u = d.u;
  bomhe::MheOptions opt;
  opt.horizon = 10;
  opt.Q = sys.Q;
  opt.R = sys.R;
  opt.P0 = sys.P0;
  opt.x0 = sys.x0;
  bomhe::LinearMhePass pass(rec, opt);
  std::vector<bomhe::LinearModel> models;
  for (int i = 0; i < 4; ++i) {
    Mat A = sys.model.A();
    A(0, 0) += 0.01 * i;
    models.emplace_back(A, sys.model.B(), sys.model.C(), sys.model.c());
  }
  const double first = pass.evaluate(models[0]).total_cost;
  double sum = 0.0;
  const Counts c = now();
  for (int repeat = 0; repeat < 3; ++repeat)
    for (const auto& m : models) sum += pass.evaluate(m).total_cost;
  const Counts used = since(c);
  EXPECT_TRUE(std::isfinite(sum));
  EXPECT_EQ(used.news, 0);
  EXPECT_EQ(used.mallocs, 0);
  EXPECT_EQ(used.suitesparse, 0);
  EXPECT_EQ(pass.evaluate(models[0]).total_cost, first);  // the reused workspace changes nothing
}
