// The grey-box learner's pieces: θ ↔ the family's parameters, its option checks, the
// central-difference Hessian, and a short run (BO, BOBYQA, checkpoint and resume).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "bomhe/engine/grey_box_learner.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "support/strided_executor.hpp"

namespace {

using namespace bomhe;

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

TEST(GreyBoxParametrization, MapsFreeConstantsAndKeepsTheOthersAtNominal) {
  const GreyBoxParametrization p(reactor_family(), {{"k2", 0.1, 0.4}, {"k1", 0.2, 1.0}});
  EXPECT_EQ(p.dimension(), 2);
  EXPECT_EQ(p.lower(), (Vec(2) << 0.1, 0.2).finished());
  EXPECT_EQ(p.upper(), (Vec(2) << 0.4, 1.0).finished());
  EXPECT_EQ(p.nominal_theta(), (Vec(2) << 0.2, 0.5).finished());
  const Vec full = p.parameters((Vec(2) << 0.3, 0.7).finished());
  EXPECT_EQ(full, (Vec(4) << 0.7, 0.05, 0.3, 0.01).finished());
  // The model at θ is the family's model at the full p.
  const Vec x = (Vec(3) << 0.4, 0.2, 0.3).finished();
  EXPECT_EQ(p.model((Vec(2) << 0.3, 0.7).finished())->f(x, Vec()), reactor_family().model(full)->f(x, Vec()));
  EXPECT_THROW(p.parameters(Vec::Ones(3)), InvalidInput);
}

TEST(GreyBoxParametrization, BadNamesAndBoxesAreNamed) {
  const std::string unknown = message_of([] {
    GreyBoxParametrization(reactor_family(), {{"k3", 0.1, 1.0}});
  });
  EXPECT_NE(unknown.find("'k3'"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("k1, km1, k2, km2"), std::string::npos) << unknown;
  EXPECT_NE(message_of([] {
              GreyBoxParametrization(reactor_family(), {{"k1", 0.1, 1}, {"k1", 0.1, 1}});
            }).find("twice"),
            std::string::npos);
  EXPECT_NE(message_of([] {
              GreyBoxParametrization(reactor_family(), {{"k1", 1.0, 0.1}});
            }).find("'k1'"),
            std::string::npos);
  EXPECT_THROW(GreyBoxParametrization(reactor_family(), {{"k1", 0.0, INFINITY}}), InvalidInput);
  EXPECT_THROW(GreyBoxParametrization(reactor_family(), {}), InvalidInput);
}

TEST(GreyBoxLearner, RejectsBadOptions) {
  const GreyBoxParametrization p(reactor_family(), {{"k1", 0.2, 1.0}});
  auto with = [&](const std::function<void(GreyBoxOptions&)>& change) {
    GreyBoxOptions o;
    o.mhe = estimator_options(reactor_system());
    change(o);
    return message_of([&] { GreyBoxLearner(p, o); });
  };
  EXPECT_EQ(with([](GreyBoxOptions&) {}), "");
  EXPECT_NE(with([](GreyBoxOptions& o) { o.budget = 0; }).find("budget"), std::string::npos);
  EXPECT_NE(with([](GreyBoxOptions& o) { o.hessian_step = 0; }).find("hessian_step"), std::string::npos);
  EXPECT_NE(with([](GreyBoxOptions& o) { o.hessian_step = 0.5; }).find("hessian_step"), std::string::npos);
  EXPECT_NE(with([](GreyBoxOptions& o) { o.resume = true; }).find("checkpoint"), std::string::npos);
  EXPECT_NE(with([](GreyBoxOptions& o) { o.initial_theta = {Vec::Ones(2)}; }).find("initial_theta"),
            std::string::npos);
  EXPECT_NE(with([](GreyBoxOptions& o) { o.threads = 0; }).find("threads"), std::string::npos);
}

// The grey-box learner through the same skeleton: with a batch of 2, two threads and the strided
// executor (three "ranks") give the one-thread bits, BO phase, refinement and covariance.
TEST(GreyBoxLearner, TheBatchFixesTheResultTheThreadsDoNot) {
  const ReferenceSystem sys = reactor_system();
  const Record rec = simulate(sys, 4, 40);
  const GreyBoxParametrization p(reactor_family(), {{"k1", 0.25, 1.0}, {"k2", 0.1, 0.4}});
  GreyBoxOptions o;
  o.mhe = estimator_options(sys);
  o.budget = 12;
  o.initial_points = 6;
  o.batch = 2;
  o.refine_evaluations = 24;
  o.refine_starts = 2;
  const GreyBoxResult one = GreyBoxLearner(p, o).learn(rec);
  o.threads = 2;
  const GreyBoxResult two = GreyBoxLearner(p, o).learn(rec);
  o.threads = 1;
  o.executor = std::make_shared<test_support::StridedExecutor>(3);
  const GreyBoxResult ranks = GreyBoxLearner(p, o).learn(rec);
  for (const GreyBoxResult* r : {&two, &ranks}) {
    ASSERT_EQ(r->history.size(), one.history.size());
    for (std::size_t i = 0; i < one.history.size(); ++i) {
      EXPECT_EQ(r->history[i].theta, one.history[i].theta) << "evaluation " << i;
      EXPECT_EQ(r->history[i].value, one.history[i].value) << "evaluation " << i;
    }
    EXPECT_EQ(r->theta, one.theta);
    EXPECT_EQ(r->hessian, one.hessian);
  }
  EXPECT_GT(one.history.size(), 12u);  // the refinement ran
}

// The central-difference Hessian against closed forms: exact (to rounding) for a quadratic, second
// order in h for a smooth non-polynomial function.
TEST(CentralDifferenceHessian, MatchesClosedForms) {
  const Mat A = (Mat(3, 3) << 4, 1, -2, 1, 3, 0.5, -2, 0.5, 6).finished();
  const Vec b = (Vec(3) << 1, -2, 0.5).finished();
  auto quadratic = [&](const Vec& x) { return 0.5 * x.dot(A * x) + b.dot(x) + 7.0; };
  const Vec x0 = (Vec(3) << 0.3, -1.2, 2.0).finished();
  const Mat Hq = central_difference_hessian(quadratic, x0, Vec::Constant(3, 1e-3));
  EXPECT_LT((Hq - A).cwiseAbs().maxCoeff(), 1e-6);

  auto smooth = [](const Vec& x) { return std::exp(x[0]) * std::sin(x[1]) + x[0] * x[0] * x[1]; };
  const Vec y = (Vec(2) << 0.4, 0.9).finished();
  Mat H(2, 2);
  H << std::exp(y[0]) * std::sin(y[1]) + 2 * y[1], std::exp(y[0]) * std::cos(y[1]) + 2 * y[0],
      std::exp(y[0]) * std::cos(y[1]) + 2 * y[0], -std::exp(y[0]) * std::sin(y[1]);
  const Mat Hs = central_difference_hessian(smooth, y, (Vec(2) << 1e-4, 2e-4).finished());
  EXPECT_LT((Hs - H).cwiseAbs().maxCoeff(), 1e-5);

  EXPECT_THROW(central_difference_hessian(smooth, y, Vec::Zero(2)), InvalidInput);
  auto nan_far = [](const Vec& x) { return x[0] > 1.0 ? std::nan("") : x[0] * x[0]; };
  EXPECT_FALSE(central_difference_hessian(nan_far, Vec::Constant(1, 1.0), Vec::Constant(1, 0.1)).allFinite());
}

// A short run on a short record: one free constant, a small BO budget and refinement; the
// checkpoint replays the BO phase exactly.
TEST(GreyBoxLearner, ShortRunRefinesAndResumesFromItsCheckpoint) {
  const ReferenceSystem sys = reactor_system();
  const Record rec = simulate(sys, 4, 60);
  const GreyBoxParametrization p(reactor_family(), {{"k1", 0.25, 1.0}});
  GreyBoxOptions o;
  o.mhe = estimator_options(sys);
  o.objective = LearnObjective::likelihood;
  o.budget = 8;
  o.initial_points = 5;
  o.refine_evaluations = 20;
  const std::string cp =
      (std::filesystem::temp_directory_path() / ("grey_box_cp." + std::to_string(::getpid()) + ".jsonl"))
          .string();
  std::filesystem::remove(cp);
  o.checkpoint = cp;
  int reported = 0;
  GreyBoxLearner learner(p, o);
  learner.on_progress([&](const LearnEvaluation&, double) { ++reported; });
  const GreyBoxResult r = learner.learn(rec);
  ASSERT_EQ(r.history.size(), static_cast<std::size_t>(reported));
  EXPECT_GT(r.history.size(), 8u);
  EXPECT_LE(r.value, r.bo_value);
  EXPECT_GE(r.theta[0], 0.25);
  EXPECT_LE(r.theta[0], 1.0);
  EXPECT_EQ(r.parameters.size(), 4);
  EXPECT_EQ(r.parameters[1], 0.05);  // fixed constants stay at SPEC's values
  EXPECT_EQ(r.estimates.summary.failed_windows, 0);
  EXPECT_EQ(r.covariance_scale, 1.0);  // likelihood: cov = H⁻¹
  // The value at θ is the pass's −log L (an independent pass).
  MheOptions m = o.mhe;
  const MheResult pass = MovingHorizonEstimator(p.model(r.theta), m).run(rec);
  EXPECT_DOUBLE_EQ(pass.neg_log_likelihood, r.value);

  // Resume with a larger budget: the first 8 BO evaluations are replayed, not re-evaluated.
  o.resume = true;
  o.budget = 10;
  o.refine = false;
  GreyBoxLearner again(p, o);
  int replayed = 0;
  again.on_progress([&](const LearnEvaluation& e, double) { replayed += e.resumed; });
  const GreyBoxResult r2 = again.learn(rec);
  EXPECT_EQ(replayed, 8);
  ASSERT_EQ(r2.history.size(), 10u);
  for (int i = 0; i < 8; ++i) {
    EXPECT_EQ(r2.history[static_cast<std::size_t>(i)].theta, r.history[static_cast<std::size_t>(i)].theta);
    EXPECT_EQ(r2.history[static_cast<std::size_t>(i)].value, r.history[static_cast<std::size_t>(i)].value);
  }
  // A different box is a different run: the checkpoint is refused.
  GreyBoxLearner other(GreyBoxParametrization(reactor_family(), {{"k1", 0.3, 1.0}}), o);
  EXPECT_THROW(other.learn(rec), InvalidInput);
  std::filesystem::remove(cp);
}

}  // namespace
