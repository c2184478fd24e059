// Bayesian optimiser: resume equality, batch determinism across thread counts, non-finite objective
// values, user designs, callbacks and input validation.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <stdexcept>

#include "bomhe/solvers/bo/bayesian_optimizer.hpp"
#include "bomhe/solvers/bo/test_functions.hpp"

namespace bomhe {
namespace {

using test_functions::branin_problem;

void expect_same_history(const std::vector<BayesOptEvaluation>& a, const std::vector<BayesOptEvaluation>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].x, b[i].x) << "θ differs at evaluation " << i;  // bitwise
    ASSERT_EQ(a[i].value, b[i].value) << "value differs at evaluation " << i;
    ASSERT_EQ(a[i].iteration, b[i].iteration);
    ASSERT_EQ(a[i].hyperparameters, b[i].hyperparameters) << "hyperparameters differ at evaluation " << i;
  }
}

BayesOptOptions small_options(int budget) {
  BayesOptOptions o;
  o.budget = budget;
  o.seed = 42;
  o.hyper_restarts = 2;
  return o;
}

TEST(BayesianOptimizer, ResumedRunContinuesTheSameSequence) {
  const auto p = branin_problem();
  const BayesOptResult full = BayesianOptimizer(small_options(30)).minimize(p.f, p.lo, p.hi);
  ASSERT_EQ(full.history.size(), 30u);
  const BayesOptResult first = BayesianOptimizer(small_options(12)).minimize(p.f, p.lo, p.hi);
  expect_same_history(first.history, {full.history.begin(), full.history.begin() + 12});
  int calls = 0;
  auto counted = [&](const Vec& x) {
    ++calls;
    return p.f(x);
  };
  const BayesOptResult resumed =
      BayesianOptimizer(small_options(30)).minimize(counted, p.lo, p.hi, {}, first.history);
  EXPECT_EQ(calls, 18);  // resumed evaluations are not repeated
  EXPECT_EQ(resumed.resumed, 12);
  expect_same_history(resumed.history, full.history);
  EXPECT_EQ(resumed.best_value, full.best_value);
  // The run's own improvement: well below the best of the initial design.
  double design_best = INFINITY;
  for (int i = 0; i < 10; ++i) design_best = std::min(design_best, full.history[i].value);
  EXPECT_LT(full.best_value, design_best);
  EXPECT_LT(full.best_value - p.minimum, 0.5);
}

// Cuts between scheduled refits, right after one and at one: the appended factor and the refit
// schedule are replayed from the records, so the continuation is bitwise the uninterrupted run.
TEST(BayesianOptimizer, ResumeBetweenRefitsReplaysTheSchedule) {
  const auto p = test_functions::hartmann6_problem();
  BayesOptOptions o = small_options(40);
  o.refit_every = 6;
  const BayesOptResult full = BayesianOptimizer(o).minimize(p.f, p.lo, p.hi);
  EXPECT_GE(full.fits, 3);
  EXPECT_LT(full.fits, 30);  // some iterations append instead of refitting
  // Each refit is flagged on the record it proposed (the ETA prices those alone as fits).
  int flagged = 0;
  for (const BayesOptEvaluation& e : full.history) flagged += e.refit;
  EXPECT_EQ(flagged, full.fits);
  for (int cut : {11, 16, 17, 22, 31}) {
    const std::vector<BayesOptEvaluation> checkpoint(full.history.begin(), full.history.begin() + cut);
    const BayesOptResult resumed = BayesianOptimizer(o).minimize(p.f, p.lo, p.hi, {}, checkpoint);
    expect_same_history(resumed.history, full.history);
    EXPECT_EQ(resumed.fits, full.fits);
  }
}

// Trust region: restarts (a small failure tolerance collapses it quickly) and resume replay the same
// sequence; the automatic strategy switches on above the threshold.
TEST(BayesianOptimizer, TrustRegionRestartsAndResumesExactly) {
  const int d = 18;  // above the default threshold (16): the default strategy runs the trust region
  auto f = [](const Vec& x) { return (x.array() - 0.37).square().sum() + 0.1 * std::sin(9.0 * x[0]); };
  for (auto selection : {BayesOptOptions::TrustRegionSelection::thompson,
                         BayesOptOptions::TrustRegionSelection::expected_improvement}) {
    BayesOptOptions o = small_options(60);
    o.tr_selection = selection;
    o.tr_failure_tolerance = 1;
    o.tr_candidates = 300;
    o.refit_every = 5;
    const Vec lo = Vec::Zero(d), hi = Vec::Ones(d);
    const BayesOptResult full = BayesianOptimizer(o).minimize(f, lo, hi);
    ASSERT_TRUE(full.trust_region);
    EXPECT_GE(full.trust_region_restarts, 1);
    ASSERT_EQ(full.history.size(), 60u);
    // A restart's design points carry no hyperparameters, model proposals do.
    int design_after_start = 0;
    for (std::size_t i = 19; i < full.history.size(); ++i)
      design_after_start += full.history[i].hyperparameters.size() == 0;
    EXPECT_GE(design_after_start, 19);
    for (int cut : {20, 33, 47}) {
      const std::vector<BayesOptEvaluation> checkpoint(full.history.begin(), full.history.begin() + cut);
      const BayesOptResult resumed = BayesianOptimizer(o).minimize(f, lo, hi, {}, checkpoint);
      expect_same_history(resumed.history, full.history);
      EXPECT_EQ(resumed.trust_region_restarts, full.trust_region_restarts);
    }
    o.trust_region_threshold = d;  // d is not above it: global
    EXPECT_FALSE(BayesianOptimizer(o).minimize(f, lo, hi).trust_region);
  }
}

TEST(BayesianOptimizer, ResumeInsideTheInitialDesignAndInsideABatch) {
  const auto p = branin_problem();
  BayesOptOptions o = small_options(20);
  o.batch_size = 3;
  const BayesOptResult full = BayesianOptimizer(o).minimize(p.f, p.lo, p.hi);
  // A checkpoint cut inside the design, and one evaluation into the batch proposed at 13.
  for (int cut : {4, 14}) {
    const std::vector<BayesOptEvaluation> checkpoint(full.history.begin(), full.history.begin() + cut);
    const BayesOptResult resumed = BayesianOptimizer(o).minimize(p.f, p.lo, p.hi, {}, checkpoint);
    expect_same_history(resumed.history, full.history);
  }
}

TEST(BayesianOptimizer, BatchResultsIndependentOfThreadCount) {
  const auto p = branin_problem();
  BayesOptOptions o = small_options(24);
  o.batch_size = 2;
  o.threads = 1;
  const BayesOptResult serial = BayesianOptimizer(o).minimize(p.f, p.lo, p.hi);
  o.threads = 2;
  std::atomic<int> concurrent{0}, peak{0};
  auto slow = [&](const Vec& x) {
    const int now = ++concurrent;
    peak = std::max(peak.load(), now);
    double v = 0.0;
    for (int r = 0; r < 20000; ++r) v += p.f(x) * 1e-20;  // enough work for the calls to overlap
    --concurrent;
    return p.f(x) + v * 0.0;
  };
  const BayesOptResult parallel = BayesianOptimizer(o).minimize(slow, p.lo, p.hi);
  expect_same_history(serial.history, parallel.history);
  // Batch members are distinct points proposed by kriging believer.
  for (int i = 10; i + 1 < 24; i += 2)
    EXPECT_GT((serial.history[i].x - serial.history[i + 1].x).norm(), 1e-6);
}

TEST(BayesianOptimizer, NonFiniteValuesAreRecordedAndTheRunContinues) {
  const auto p = branin_problem();
  auto unstable = [&](const Vec& x) {
    return x[0] > 5.0 ? std::numeric_limits<double>::quiet_NaN() : p.f(x);
  };
  int seen = 0;
  const BayesOptResult r =
      BayesianOptimizer(small_options(25)).minimize(unstable, p.lo, p.hi, [&](const BayesOptEvaluation& e) {
        EXPECT_EQ(e.iteration, seen);
        ++seen;
      });
  EXPECT_EQ(seen, 25);
  EXPECT_GT(r.non_finite, 0);
  for (const auto& e : r.history) EXPECT_EQ(e.finite, std::isfinite(e.value));
  ASSERT_EQ(r.best_x.size(), 2);
  EXPECT_LE(r.best_x[0], 5.0);
  EXPECT_TRUE(std::isfinite(r.best_value));
  EXPECT_NE(r.report().find("non-finite values"), std::string::npos);
}

TEST(BayesianOptimizer, AllNonFiniteValuesDoNotStopTheRun) {
  const auto p = branin_problem();
  const BayesOptResult r =
      BayesianOptimizer(small_options(14))
          .minimize([](const Vec&) { return std::numeric_limits<double>::infinity(); }, p.lo, p.hi);
  EXPECT_EQ(r.history.size(), 14u);
  EXPECT_EQ(r.non_finite, 14);
  EXPECT_EQ(r.best_iteration, -1);
  EXPECT_EQ(r.best_x.size(), 0);
}

TEST(BayesianOptimizer, UserDesignIsEvaluatedFirstAndLogTransformRuns) {
  const auto p = branin_problem();
  BayesOptOptions o = small_options(16);
  o.initial_design = {p.argmin, p.lo};
  o.initial_points = 6;
  o.transform = BayesOptOptions::Transform::log;
  const BayesOptResult r = BayesianOptimizer(o).minimize(p.f, p.lo, p.hi);
  ASSERT_EQ(r.history.size(), 16u);
  EXPECT_EQ(r.history[0].x, p.argmin);
  EXPECT_EQ(r.history[1].x, p.lo);
  EXPECT_EQ(r.history[5].hyperparameters.size(), 0);  // design
  EXPECT_EQ(r.history[6].hyperparameters.size(), 4);  // first BO proposal
  EXPECT_NEAR(r.best_value, p.minimum, 1e-6);
  for (const auto& e : r.history)
    EXPECT_TRUE((e.x.array() >= p.lo.array()).all() && (e.x.array() <= p.hi.array()).all());
}

TEST(BayesianOptimizer, ObjectiveExceptionPropagatesAfterRecordingEarlierEvaluations) {
  const auto p = branin_problem();
  int reported = 0;
  auto failing = [&](const Vec& x) {
    static thread_local int calls = 0;
    if (++calls > 12) throw std::runtime_error("window solve failed");
    return p.f(x);
  };
  EXPECT_THROW(BayesianOptimizer(small_options(20))
                   .minimize(failing, p.lo, p.hi, [&](const BayesOptEvaluation&) { ++reported; }),
               std::runtime_error);
  EXPECT_EQ(reported, 12);
}

TEST(BayesianOptimizer, RejectsBadInput) {
  const auto p = branin_problem();
  auto run = [&](const BayesOptOptions& o, const Vec& lo, const Vec& hi,
                 const std::vector<BayesOptEvaluation>& resume = {}) {
    return BayesianOptimizer(o).minimize(p.f, lo, hi, {}, resume);
  };
  const BayesOptOptions ok = small_options(12);
  Vec bad_hi = p.hi;
  bad_hi[1] = p.lo[1];
  EXPECT_THROW(run(ok, p.lo, bad_hi), InvalidInput);
  bad_hi[1] = INFINITY;
  EXPECT_THROW(run(ok, p.lo, bad_hi), InvalidInput);
  EXPECT_THROW(run(ok, p.lo, Vec::Ones(3)), InvalidInput);
  EXPECT_THROW(run(ok, Vec(), Vec()), InvalidInput);
  BayesOptOptions o = ok;
  o.budget = 0;
  EXPECT_THROW(run(o, p.lo, p.hi), InvalidInput);
  o = ok;
  o.batch_size = 0;
  EXPECT_THROW(run(o, p.lo, p.hi), InvalidInput);
  o = ok;
  o.threads = 0;
  EXPECT_THROW(run(o, p.lo, p.hi), InvalidInput);
  o = ok;
  o.xi = -1.0;
  EXPECT_THROW(run(o, p.lo, p.hi), InvalidInput);
  o = ok;
  o.initial_design = {Vec::Constant(2, 100.0)};
  EXPECT_THROW(run(o, p.lo, p.hi), InvalidInput);
  o = ok;
  o.initial_design = {Vec::Zero(3)};
  EXPECT_THROW(run(o, p.lo, p.hi), InvalidInput);
  BayesOptEvaluation e;
  e.x = Vec::Zero(3);
  EXPECT_THROW(run(ok, p.lo, p.hi, {e}), InvalidInput);
  e.x = Vec::Constant(2, 1000.0);
  EXPECT_THROW(run(ok, p.lo, p.hi, {e}), InvalidInput);
  e.x = p.argmin;
  EXPECT_THROW(run(ok, p.lo, p.hi, std::vector<BayesOptEvaluation>(13, e)),
               InvalidInput);  // more than budget
  EXPECT_THROW(BayesianOptimizer(ok).minimize({}, p.lo, p.hi), InvalidInput);
}

TEST(TestFunctions, KnownMinima) {
  const auto b = branin_problem();
  EXPECT_NEAR(b.f(b.argmin), 0.397887, 1e-6);
  Vec x(2);
  x << 9.42478, 2.475;
  EXPECT_NEAR(b.f(x), 0.397887, 1e-5);
  const auto h = test_functions::hartmann6_problem();
  EXPECT_NEAR(h.f(h.argmin), -3.32237, 1e-5);
  EXPECT_NEAR(h.f(h.argmin), h.minimum, 1e-8);
}

}  // namespace
}  // namespace bomhe
