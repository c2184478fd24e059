// Bayesian optimiser: resume equality, batch determinism across thread counts and executors, the
// strategy seam (a strategy registered from here), the thread executor, non-finite objective values,
// user designs, callbacks and input validation.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <memory>
#include <stdexcept>

#include "bomhe/solvers/bo/bayesian_optimizer.hpp"
#include "bomhe/solvers/bo/bo_strategy.hpp"
#include "bomhe/solvers/bo/executor.hpp"
#include "bomhe/solvers/bo/test_functions.hpp"
#include "support/strided_executor.hpp"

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

// The sequence is fixed by the batch size: one thread, two threads and an executor that runs the tasks
// as three processes would (in another order, results through a flat buffer) give the same bits,
// for both strategies; the initial design is evaluated in chunks of the executor's width.
TEST(BayesianOptimizer, BatchSequenceDoesNotDependOnWhereEvaluationsRun) {
  const auto p = branin_problem();
  for (const char* strategy : {"global", "trust-region"}) {
    BayesOptOptions o = small_options(25);
    o.strategy = strategy;
    o.batch_size = 3;
    o.threads = 1;
    const BayesOptResult serial = BayesianOptimizer(o).minimize(p.f, p.lo, p.hi);
    EXPECT_EQ(serial.strategy, strategy);
    o.threads = 2;
    const BayesOptResult threads = BayesianOptimizer(o).minimize(p.f, p.lo, p.hi);
    auto ranks = std::make_shared<test_support::StridedExecutor>(3);
    o.executor = ranks;
    const BayesOptResult strided = BayesianOptimizer(o).minimize(p.f, p.lo, p.hi);
    expect_same_history(serial.history, threads.history);
    expect_same_history(serial.history, strided.history);
    EXPECT_EQ(ranks->tasks(), 25);
    EXPECT_GE(ranks->calls(), 4 + 5);  // the design of 10 in chunks of 3, then batches of 3
  }
}

// A strategy of the test tree through the seam: registered by name, run by the loop, resumed exactly.
// Its proposals: the best recorded point moved by a normal step whose size halves after every batch
// without improvement (state rebuilt from the records in observe()).
class HalvingSteps final : public BoStrategy {
 public:
  void observe(const BoRun& run, int n) override {
    for (; seen_ < n; ++seen_) {
      const BayesOptEvaluation& e = run.history()[static_cast<std::size_t>(seen_)];
      if (e.finite && e.value < best_) {
        best_ = e.value;
        best_x_ = e.x;
        improved_ = true;
      }
      if (seen_ + 1 == n && seen_ >= run.design_size()) {
        if (!improved_) step_ *= 0.5;
        improved_ = false;
      }
    }
  }
  BoBatch propose(BoRun& run, int b, int q) override {
    BoBatch batch{q, {}};
    for (int j = 0; j < q; ++j) {
      if (b + j < run.resumed()) continue;
      Rng rng(iteration_seed(run.options().seed, static_cast<std::uint64_t>(b + j), kAcquisitionStream));
      Vec u = run.to_unit(best_x_);
      for (Eigen::Index i = 0; i < u.size(); ++i)
        u[i] = std::min(1.0, std::max(0.0, u[i] + step_ * rng.normal()));
      BayesOptEvaluation e;
      e.x = run.to_box(u);
      e.iteration = b + j;
      batch.proposals.push_back(e);
    }
    return batch;
  }

 private:
  int seen_ = 0;
  double best_ = INFINITY, step_ = 0.2;
  Vec best_x_;
  bool improved_ = false;
};

TEST(BoStrategy, ANewStrategyPlugsInThroughTheRegistry) {
  static const bool registered = [] {
    register_bo_strategy({"halving-steps", [](const BoRun&) { return std::make_unique<HalvingSteps>(); }});
    return true;
  }();
  ASSERT_TRUE(registered);
  EXPECT_THROW(
      register_bo_strategy({"halving-steps", [](const BoRun&) { return std::make_unique<HalvingSteps>(); }}),
      InvalidInput);
  const std::vector<std::string> names = bo_strategy_names();
  EXPECT_NE(std::find(names.begin(), names.end(), "halving-steps"), names.end());
  const auto p = branin_problem();
  BayesOptOptions o = small_options(40);
  o.strategy = "halving-steps";
  o.batch_size = 2;
  const BayesOptResult full = BayesianOptimizer(o).minimize(p.f, p.lo, p.hi);
  ASSERT_EQ(full.history.size(), 40u);
  EXPECT_EQ(full.strategy, "halving-steps");
  EXPECT_FALSE(full.trust_region);
  double design_best = INFINITY;
  for (int i = 0; i < 10; ++i) design_best = std::min(design_best, full.history[i].value);
  EXPECT_LT(full.best_value, design_best);  // it searches
  for (int cut : {10, 17, 23}) {            // at the design's end, inside a batch, between batches
    const std::vector<BayesOptEvaluation> checkpoint(full.history.begin(), full.history.begin() + cut);
    expect_same_history(BayesianOptimizer(o).minimize(p.f, p.lo, p.hi, {}, checkpoint).history, full.history);
  }
  o.strategy = "no-such-strategy";
  try {
    BayesianOptimizer(o).minimize(p.f, p.lo, p.hi);
    ADD_FAILURE() << "an unknown strategy must be refused";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("\"halving-steps\""), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("\"no-such-strategy\""), std::string::npos) << e.what();
  }
}

TEST(ThreadExecutor, ResultsInTaskOrderAndFailuresPropagate) {
  for (int threads : {1, 2, 3}) {
    ThreadExecutor executor(threads);
    EXPECT_EQ(executor.width(), threads);
    const auto out =
        executor.map(7, [](int i) { return std::vector<double>(static_cast<std::size_t>(i), i); });
    ASSERT_EQ(out.size(), 7u);
    for (int i = 0; i < 7; ++i)
      EXPECT_EQ(out[static_cast<std::size_t>(i)], std::vector<double>(static_cast<std::size_t>(i), i));
    std::atomic<int> ran{0};
    try {
      executor.map(6, [&](int i) -> std::vector<double> {
        ++ran;
        if (i == 4 || i == 2) throw std::runtime_error("task " + std::to_string(i));
        return {};
      });
      ADD_FAILURE() << "expected the tasks' exception";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "task 2");
    }
    EXPECT_EQ(ran.load(), 6);
    EXPECT_TRUE(executor.map(0, [](int) { return std::vector<double>{}; }).empty());
    // map_ordered: the results in task order on the calling thread; after a failure (of a task or of
    // ready()) the ones before it were delivered and no task is left running.
    std::vector<int> order;
    executor.map_ordered(
        9, [](int i) { return std::vector<double>{2.0 * i}; },
        [&](int i, std::vector<double>&& r) {
          EXPECT_EQ(r, std::vector<double>{2.0 * i});
          order.push_back(i);
        });
    EXPECT_EQ(order, (std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 8}));
    order.clear();
    ran = 0;
    EXPECT_THROW(executor.map_ordered(
                     8,
                     [&](int i) -> std::vector<double> {
                       ++ran;
                       if (i == 3) throw std::runtime_error("task 3");
                       return {};
                     },
                     [&](int i, std::vector<double>&&) { order.push_back(i); }),
                 std::runtime_error);
    EXPECT_EQ(order, (std::vector<int>{0, 1, 2}));
    if (threads == 1) {
      EXPECT_EQ(ran.load(), 4);  // in the calling thread: nothing after the failure
    }
    order.clear();
    EXPECT_THROW(executor.map_ordered(
                     8, [](int) { return std::vector<double>{}; },
                     [&](int i, std::vector<double>&&) {
                       order.push_back(i);
                       if (i == 1) throw std::logic_error("stop");
                     }),
                 std::logic_error);
    EXPECT_EQ(order, (std::vector<int>{0, 1}));
  }
  EXPECT_THROW(ThreadExecutor(0), InvalidInput);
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
