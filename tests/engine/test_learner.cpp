// The BOMHE learner's mechanics: θ ↔ model, checkpoint and resume, the result's independence of
// threads and executors, failing θ, bad input. (Accuracy on the reference systems:
// tests/accuracy/accuracy_learner.cpp.)
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Eigenvalues>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>

#include "bomhe/engine/bomhe_learner.hpp"
#include "bomhe/engine/checkpoint.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "engine/learner_support.hpp"
#include "support/strided_executor.hpp"

using namespace bomhe;

namespace {

LearnerOptions leak_options(const ReferenceSystem& sys, int budget) {
  LearnerOptions o;
  o.mhe = estimator_options(sys);
  o.budget = budget;
  o.refine = false;
  o.seed = 3;
  return o;
}

std::string learner_temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("bomhe_test_" + name + "_" + std::to_string(::getpid())))
      .string();
}

TEST(ModelParametrization, RoundTripsAndPresets) {
  const ReferenceSystem sys = leak_system();
  const ModelParametrization p = ModelParametrization::nonzeros_of_A(*sys.linear, 0.0, 5.0);
  ASSERT_EQ(p.dimension(), 9);
  const Vec th = p.theta(*sys.linear);
  const LinearModel m = p.model(th);
  EXPECT_EQ(m.A(), sys.linear->A());
  EXPECT_EQ(p.describe(0), "A(1,1)");
  const ModelParametrization g = ModelParametrization::general(3, 1, Mat::Identity(2, 3), -2, 2, false, true);
  EXPECT_EQ(g.dimension(), 9 + 3 + 3);
  Vec t = Vec::LinSpaced(15, -1, 1);
  EXPECT_LT((g.theta(g.model(t)) - t).norm(), 1e-15);
  EXPECT_THROW(p.model(Vec::Zero(3)), InvalidInput);
  EXPECT_THROW(ModelParametrization(*sys.linear, {{'A', 7, 0, 0, 1}}), InvalidInput);
  EXPECT_THROW(ModelParametrization(*sys.linear, {{'A', 0, 0, 2, 1}}), InvalidInput);
  EXPECT_THROW(ModelParametrization(*sys.linear, {{'A', 0, 0, 0, 1}, {'A', 0, 0, 0, 1}}), InvalidInput);
}

TEST(BomheLearner, ResumeAfterAKillGivesTheIdenticalResult) {
  const ReferenceSystem sys = leak_system();
  const Record rec = simulate(sys, 4);
  const ModelParametrization p = ModelParametrization::nonzeros_of_A(*sys.linear, 0.0, 5.0);
  const std::string path = learner_temp_path("resume.jsonl");

  LearnerOptions full = leak_options(sys, 24);
  // Most of this box is unstable (infeasible θ are recorded as +inf and must replay as such); the
  // true θ in the initial design keeps the run from ending without any finite value.
  full.initial_theta = {p.theta(*sys.linear)};
  full.initial_points = 10;  // and 9 Latin-hypercube points, almost all unstable
  const LearnResult reference = BomheLearner(p, full).learn(rec);
  int infeasible = 0;  // among the 15 evaluations replayed below
  for (std::size_t i = 0; i < 15; ++i) infeasible += reference.history[i].feasible ? 0 : 1;
  EXPECT_GT(infeasible, 5);

  // A run killed after 15 evaluations: keep the header and the first 15 lines, plus a torn line.
  LearnerOptions o = full;
  o.checkpoint = path;
  BomheLearner(p, o).learn(rec);
  {
    std::ifstream in(path);
    std::vector<std::string> lines;
    for (std::string l; std::getline(in, l);) lines.push_back(l);
    ASSERT_EQ(lines.size(), 25u);
    std::ofstream out(path, std::ios::trunc);
    for (int i = 0; i <= 15; ++i) out << lines[static_cast<std::size_t>(i)] << "\n";
    out << lines[16].substr(0, lines[16].size() / 2);
  }
  o.resume = true;
  int evaluated_after_resume = 0;
  BomheLearner resumed_learner(p, o);
  resumed_learner.on_progress([&](const LearnEvaluation&, double) { ++evaluated_after_resume; });
  const LearnResult resumed = resumed_learner.learn(rec);
  ASSERT_EQ(resumed.history.size(), reference.history.size());
  for (std::size_t i = 0; i < reference.history.size(); ++i) {
    EXPECT_EQ(resumed.history[i].theta, reference.history[i].theta) << "evaluation " << i;
    EXPECT_EQ(resumed.history[i].value, reference.history[i].value) << "evaluation " << i;
  }
  EXPECT_EQ(resumed.theta, reference.theta);
  EXPECT_EQ(resumed.value, reference.value);
  EXPECT_EQ(evaluated_after_resume, 24);  // 15 replayed from the file + 9 new, all reported

  // The torn line was cut before appending, so the file resumes again cleanly (before that fix the
  // next record was glued to the torn line and a second resume failed).
  const LearnResult again = BomheLearner(p, o).learn(rec);
  EXPECT_EQ(again.theta, reference.theta);

  // A checkpoint from a different spec is refused with a clear message: another seed, or the global
  // loop where the checkpoint's run was the trust region (automatic, the default).
  EXPECT_TRUE(reference.trust_region);
  LearnerOptions other = o;
  other.seed = 99;
  LearnerOptions global = o;
  global.bo_strategy = "global";
  for (const LearnerOptions& changed : {other, global}) {
    try {
      BomheLearner(p, changed).learn(rec);
      ADD_FAILURE() << "expected a fingerprint mismatch";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("different run"), std::string::npos) << e.what();
    }
  }
  std::filesystem::remove(path);
  global.checkpoint.clear();
  global.resume = false;
  const LearnResult paper = BomheLearner(p, global).learn(rec);
  EXPECT_FALSE(paper.trust_region);
  EXPECT_EQ(paper.history.size(), reference.history.size());
}

// The refinement's starts from a trust-region history: the best point of every run (a run begins with
// a design block, records without hyperparameters), then the best distinct points. A global history
// (one design block) keeps the plain rule: the best distinct points.
TEST(RefinementStarts, CoverEveryTrustRegionRunThenTheBestPoints) {
  auto record = [](double x, double value, bool model) {
    BayesOptEvaluation e;
    e.x = Vec::Constant(1, x);
    e.value = value;
    e.finite = std::isfinite(value);
    if (model) e.hyperparameters = Vec::Zero(3);
    return e;
  };
  const double inf = std::numeric_limits<double>::infinity();
  // Run 1 (design at 0.0, 0.1; model points near 0.5, all good), run 2 (design 0.9; model near 0.8,
  // worse), run 3 (design only, infeasible).
  const std::vector<BayesOptEvaluation> tr = {
      record(0.0, 9.0, false), record(0.1, 8.0, false), record(0.50, 1.0, true),
      record(0.52, 1.1, true), record(0.6, 1.2, true),  record(0.9, 7.0, false),
      record(0.80, 3.0, true), record(0.82, 3.5, true), record(0.3, inf, false)};
  const Vec width = Vec::Ones(1);
  const std::vector<Vec> starts = learner_support::refinement_starts(tr, width, 3);
  ASSERT_EQ(starts.size(), 3u);
  EXPECT_EQ(starts[0][0], 0.50);  // best of run 1
  EXPECT_EQ(starts[1][0], 0.80);  // best of run 2, although 0.52 and 0.6 are better
  EXPECT_EQ(starts[2][0], 0.6);   // then the best point more than 5 % from both (0.52 is not)
  // One design block: the best distinct points by value.
  const std::vector<BayesOptEvaluation> global(tr.begin(), tr.begin() + 5);
  const std::vector<Vec> g = learner_support::refinement_starts(global, width, 3);
  ASSERT_EQ(g.size(), 3u);
  EXPECT_EQ(g[0][0], 0.50);
  EXPECT_EQ(g[1][0], 0.6);
  EXPECT_EQ(g[2][0], 0.1);
  EXPECT_TRUE(learner_support::refinement_starts({}, width, 3).empty());
}

void expect_same_result(const LearnResult& a, const LearnResult& b, const std::string& what) {
  ASSERT_EQ(a.history.size(), b.history.size()) << what;
  for (std::size_t i = 0; i < a.history.size(); ++i) {
    ASSERT_EQ(a.history[i].theta, b.history[i].theta) << what << ": evaluation " << i;  // bitwise
    ASSERT_EQ(a.history[i].value, b.history[i].value) << what << ": evaluation " << i;
    ASSERT_EQ(a.history[i].refinement, b.history[i].refinement) << what << ": evaluation " << i;
  }
  EXPECT_EQ(a.bo_theta, b.bo_theta) << what;
  EXPECT_EQ(a.theta, b.theta) << what;
  EXPECT_EQ(a.value, b.value) << what;
  EXPECT_EQ(a.estimates.x_hat, b.estimates.x_hat) << what;
  EXPECT_EQ(a.projected_gradient, b.projected_gradient) << what;
}

// The result depends on the spec (the batch), not on where the evaluations run: one thread, two
// threads and an executor that runs the tasks as three processes would (another order, results
// through a flat buffer) give the same bits, the refinement included (its per-start searches are
// tasks merged in start order). With batch 1, two threads give the one-thread result.
TEST(BomheLearner, TheBatchFixesTheResultTheThreadsDoNot) {
  const ReferenceSystem sys = leak_system();
  const Record rec = simulate(sys, 5);
  const ModelParametrization p = ModelParametrization::nonzeros_of_A(*sys.linear, 0.0, 1.2);
  for (const RefineMethod method : {RefineMethod::lbfgs, RefineMethod::bobyqa}) {
    for (const int batch : {1, 2}) {
      if (method == RefineMethod::bobyqa && batch == 1) continue;
      LearnerOptions o = leak_options(sys, 16);
      o.refine = true;
      o.refine_evaluations = 120;
      o.refine_starts = 3;
      o.refine_method = method;
      o.batch = batch;
      const LearnResult one = BomheLearner(p, o).learn(rec);
      int refined = 0;
      for (const LearnEvaluation& e : one.history) refined += e.refinement;
      EXPECT_GT(refined, 40);
      o.threads = 2;
      expect_same_result(one, BomheLearner(p, o).learn(rec), "two threads, batch " + std::to_string(batch));
      o.threads = 1;
      o.executor = std::make_shared<test_support::StridedExecutor>(3);
      expect_same_result(one, BomheLearner(p, o).learn(rec), "three 'ranks', batch " + std::to_string(batch));
    }
  }
}

TEST(BomheLearner, NonFiniteJDoesNotStopTheRun) {
  const ReferenceSystem sys = leak_system();
  const Record rec = simulate(sys, 6);
  // A(5,1)... in a huge range: most θ overflow the pass to inf/NaN.
  ModelParametrization p(*sys.linear, {{'A', 0, 0, 0.0, 1e200}});
  LearnerOptions o = leak_options(sys, 15);
  o.allow_unstable = true;  // evaluate them: this test is about a pass that overflows, not stability
  o.initial_theta = {p.theta(*sys.linear)};  // one finite value, so the run has a result
  o.refine = true;
  o.refine_evaluations = 40;
  const LearnResult r = BomheLearner(p, o).learn(rec);
  int non_finite = 0;
  for (const auto& e : r.history) non_finite += !e.finite;
  EXPECT_GT(non_finite, 0);
  EXPECT_TRUE(std::isfinite(r.value));
  EXPECT_TRUE(r.estimates.x_hat.allFinite());
}

TEST(BomheLearner, LikelihoodObjectiveAndRefinementImproveOnBo) {
  const ReferenceSystem sys = leak_system();
  const Record rec = simulate(sys, 7);
  // A box where stable A are common ([0, 5] is 99.995 % unstable: see StabilityConstraint below).
  const ModelParametrization p = ModelParametrization::nonzeros_of_A(*sys.linear, 0.0, 1.2);
  LearnerOptions o = leak_options(sys, 20);
  o.objective = LearnObjective::likelihood;
  o.refine = true;
  o.refine_evaluations = 300;
  const LearnResult r = BomheLearner(p, o).learn(rec);
  EXPECT_LE(r.value, r.bo_value);
  EXPECT_NEAR(r.estimates.neg_log_likelihood, r.value, 1e-9 * std::abs(r.value));
  EXPECT_NEAR(r.bo_estimates.neg_log_likelihood, r.bo_value, 1e-9 * std::abs(r.bo_value));
  EXPECT_NE(r.full_report().find("likelihood"), std::string::npos);
}

double spectral_radius_of(const Mat& A) {
  return Eigen::EigenSolver<Mat>(A, false).eigenvalues().cwiseAbs().maxCoeff();
}

// The leak box [0, 5]^9 is 99.995 % unstable (Monte Carlo, 20000 draws): the learner must still
// return a stable model, count the infeasible proposals, never evaluate them, and keep them as +inf
// in the checkpoint.
TEST(BomheLearner, StabilityConstraintOnAMostlyUnstableBox) {
  const ReferenceSystem sys = leak_system();
  const Record rec = simulate(sys, 2);
  const ModelParametrization p = ModelParametrization::nonzeros_of_A(*sys.linear, 0.0, 5.0);
  const std::string path = learner_temp_path("stability.jsonl");
  LearnerOptions o = leak_options(sys, 40);
  o.refine = true;
  o.refine_evaluations = 200;
  o.checkpoint = path;
  const LearnResult r = BomheLearner(p, o).learn(rec);
  EXPECT_LT(spectral_radius_of(r.model->A()), 1.0 - o.stability_margin);
  EXPECT_LT(spectral_radius_of(p.model(r.bo_theta).A()), 1.0 - o.stability_margin);
  EXPECT_NEAR(r.spectral_radius, spectral_radius_of(r.model->A()), 1e-12);
  EXPECT_GT(r.bo_infeasible, 5);  // most of the design; the trust region then proposes stable θ
  int counted = 0, in_checkpoint = 0;
  for (const LearnEvaluation& e : r.history) {
    const bool stable = spectral_radius_of(p.model(e.theta).A()) < 1.0 - o.stability_margin;
    EXPECT_EQ(e.feasible, stable);
    if (!e.feasible) {
      EXPECT_EQ(e.value, std::numeric_limits<double>::infinity());
    }
    counted += !e.feasible && !e.refinement;
  }
  EXPECT_EQ(counted, r.bo_infeasible);
  EXPECT_NE(r.full_report().find(std::to_string(r.bo_infeasible) + " BO proposals"), std::string::npos);
  {
    std::ifstream in(path);
    for (std::string l; std::getline(in, l);) in_checkpoint += l.find("\"inf\"") != std::string::npos;
  }
  EXPECT_EQ(in_checkpoint, r.bo_infeasible);
  std::remove(path.c_str());
  // Allowed: the same run may return any θ, and infeasibility is not counted.
  o.allow_unstable = true;
  o.checkpoint.clear();
  o.refine = false;
  EXPECT_EQ(BomheLearner(p, o).learn(rec).bo_infeasible, 0);
  o.stability_margin = 1.0;
  EXPECT_THROW(BomheLearner(p, o), InvalidInput);
}

TEST(BomheLearner, BadInputIsRejected) {
  const ReferenceSystem sys = leak_system();
  const ModelParametrization p = ModelParametrization::nonzeros_of_A(*sys.linear, 0.0, 5.0);
  LearnerOptions o = leak_options(sys, 0);
  EXPECT_THROW(BomheLearner(p, o), InvalidInput);
  o = leak_options(sys, 10);
  o.resume = true;
  EXPECT_THROW(BomheLearner(p, o), InvalidInput);  // resume without a checkpoint
  o = leak_options(sys, 10);
  Record wrong = simulate(sys, 1);
  wrong.y.conservativeResize(3, Eigen::NoChange);
  EXPECT_THROW(BomheLearner(p, o).learn(wrong), InvalidInput);
  o.checkpoint = "/nonexistent-dir/x.jsonl";
  o.resume = true;
  EXPECT_THROW(BomheLearner(p, o).learn(simulate(sys, 1)), InvalidInput);
}

}  // namespace
