// The 24-parameter case of an earlier review (tests/support/plant24.hpp: 2 inputs, 2 outputs, 4 states,
// every entry of A and B free): the learner with the likelihood objective — BO, then the L-BFGS
// refinement with the analytic gradient — must reach the true model's likelihood within 1 %.
// BO alone does not come near it (docs/performance.md); the refinement is what closes the gap.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "bomhe/engine/bomhe_learner.hpp"
#include "bomhe/engine/linear_mhe_pass.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "support/plant24.hpp"

namespace bomhe {
namespace {

TEST(AccuracyPlant24, LikelihoodLearningReachesTheTrueModelWithinOnePercent) {
  const test::Plant24 p;
  const MheOptions mhe = estimator_options(p.sys);
  const double nll_true = LinearMhePass(p.record, mhe).evaluate(*p.sys.linear).neg_log_likelihood;
  LearnerOptions o;
  o.mhe = mhe;
  o.objective = LearnObjective::likelihood;
  o.budget = 200;
  o.seed = 1;
  const LearnResult r = BomheLearner(p.param, o).learn(p.record);
  std::printf(
      "plant24 (d = %d): true -log L %.2f | BO(200) %.2f | refined (%s) %.2f | BO %.1f s, refinement %.1f s, "
      "spectral radius %.4f\n",
      p.param.dimension(), nll_true, r.bo_value, r.refine_method.c_str(), r.value, r.bo_seconds,
      r.refine_seconds, r.spectral_radius);
  ASSERT_TRUE(std::isfinite(r.value));
  EXPECT_LE(r.value, nll_true + 0.01 * std::abs(nll_true));
  EXPECT_LT(r.spectral_radius, 1.0);
}

}  // namespace
}  // namespace bomhe
