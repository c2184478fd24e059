// Grey-box learning on the reactor: from a seeded reactor record (reactor_system(),
// simulated with its own noise), learn two rate constants with the other two fixed at the reference values
//.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "bomhe/engine/grey_box_learner.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"

namespace {

using namespace bomhe;

// Last-60 MAE over all states, as tests/accuracy/accuracy_mhe_reference.cpp measures the reactor's
// constrained MHE, and docs/conventions.md, "Estimation"'s MAE over the whole record (t = 1..T).
double last60_mae(const Record& rec, const Mat& x_hat) {
  const int last = 60;
  return mean_absolute_error(rec.x.rightCols(last + 1), x_hat.rightCols(last + 1),
                             reactor_system().mae_states);
}
double record_mae(const Record& rec, const Mat& x_hat) {
  return mean_absolute_error(rec.x, x_hat, reactor_system().mae_states);
}

struct StudyRun {
  GreyBoxResult result;
  MheResult true_pass;
  Vec truth;
};

// k1 and k2 free in [k/2, 2k], k−1 and k−2 fixed; the likelihood objective (−log L of the pass's
// innovations: the MHE cost J is biased toward slow dynamics here, see docs/learning-from-data.md).
StudyRun learn_two_constants(std::uint64_t record_seed,
                             LearnObjective objective = LearnObjective::likelihood) {
  const ReferenceSystem sys = reactor_system();
  const Record rec = simulate(sys, record_seed);
  const GreyBoxParametrization param(reactor_family(), {{"k1", 0.25, 1.0}, {"k2", 0.1, 0.4}});
  GreyBoxOptions o;
  o.mhe = estimator_options(sys);
  o.objective = objective;
  o.budget = 30;
  o.seed = 1;
  o.refine_evaluations = 100;
  StudyRun run;
  run.result = GreyBoxLearner(param, o).learn(rec);
  run.true_pass = MovingHorizonEstimator(sys.model, o.mhe).run(rec);
  run.truth = param.nominal_theta();
  return run;
}

TEST(AccuracyGreyBox, ReactorRateConstantsAreRecoveredWithTheirUncertainty) {
  const Record rec = simulate(reactor_system(), 1);
  const StudyRun run = learn_two_constants(1);
  const GreyBoxResult& r = run.result;
  const MheResult& true_pass = run.true_pass;
  const Vec& truth = run.truth;
  const double mae_learned = record_mae(rec, r.estimates.x_hat), mae_true = record_mae(rec, true_pass.x_hat);
  const double tail_learned = last60_mae(rec, r.estimates.x_hat),
               tail_true = last60_mae(rec, true_pass.x_hat);
  std::printf(
      "grey-box reactor (record seed 1): k1 = %.4f ± %.4f (true 0.5), k2 = %.4f ± %.4f (true 0.2); −log L "
      "%.4f (at the truth %.4f); MAE learned %.5f, true model %.5f (ratio %.3f); last-60 MAE learned %.5f, "
      "true %.5f (ratio %.3f); %zu evaluations, %.2f s (BO %.2f s, BOBYQA %.2f s, Hessian %.2f s)\n",
      r.theta[0], r.std_dev[0], r.theta[1], r.std_dev[1], r.value, true_pass.neg_log_likelihood, mae_learned,
      mae_true, mae_learned / mae_true, tail_learned, tail_true, tail_learned / tail_true, r.history.size(),
      r.total_seconds, r.bo_seconds, r.refine_seconds, r.hessian_seconds);
  for (int i = 0; i < 2; ++i) {
    EXPECT_LT(std::abs(r.theta[i] - truth[i]), 0.1 * truth[i]) << r.names[static_cast<std::size_t>(i)];
    EXPECT_TRUE(std::isfinite(r.std_dev[i]));
    EXPECT_GT(r.std_dev[i], 0.0);
  }
  EXPECT_TRUE(r.hessian_spd);
  EXPECT_LE(r.value, true_pass.neg_log_likelihood);  // the optimiser found at least the truth's value
  EXPECT_LE(mae_learned, 1.1 * mae_true);
  EXPECT_EQ(r.estimates.summary.failed_windows, 0);
  EXPECT_GE(r.estimates.x_hat.minCoeff(), 0.0);  // the reactor's bounds c >= 0 hold on the new path
}

// The same over record seeds (BOMHE_GREY_BOX_SEEDS, default 0: skipped; BOMHE_GREY_BOX_OBJECTIVE=
// mhe-cost for the paper's J instead of the likelihood): how often the constants
// come within 10 %, how often the truth lies within ±2 reported standard deviations, and the
// spread of the estimates beside the mean reported standard deviation (docs/results.md).
TEST(AccuracyGreyBox, StudyOverRecordSeeds) {
  const char* env = std::getenv("BOMHE_GREY_BOX_SEEDS");
  const int seeds = env ? std::atoi(env) : 0;
  if (seeds <= 0) GTEST_SKIP() << "set BOMHE_GREY_BOX_SEEDS=n for the study";
  const char* objective_env = std::getenv("BOMHE_GREY_BOX_OBJECTIVE");
  const LearnObjective objective = objective_env && std::string(objective_env) == "mhe-cost"
                                       ? LearnObjective::mhe_cost
                                       : LearnObjective::likelihood;
  int within = 0, covered[2] = {0, 0}, with_sd = 0, on_bound[2] = {0, 0};
  double sum[2] = {0, 0}, sum2[2] = {0, 0}, sd[2] = {0, 0}, ratio = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    const Record rec = simulate(reactor_system(), static_cast<std::uint64_t>(seed));
    const StudyRun run = learn_two_constants(static_cast<std::uint64_t>(seed), objective);
    const GreyBoxResult& r = run.result;
    bool ok = true;
    for (int i = 0; i < 2; ++i) {
      ok &= std::abs(r.theta[i] - run.truth[i]) < 0.1 * run.truth[i];
      sum[i] += r.theta[i];
      sum2[i] += r.theta[i] * r.theta[i];
      on_bound[i] += r.theta[i] <= 0.5 * run.truth[i] + 1e-9 || r.theta[i] >= 2.0 * run.truth[i] - 1e-9;
      if (r.hessian_spd) {
        sd[i] += r.std_dev[i];
        covered[i] += std::abs(r.theta[i] - run.truth[i]) <= 2.0 * r.std_dev[i];
      }
    }
    with_sd += r.hessian_spd;
    within += ok;
    ratio += record_mae(rec, r.estimates.x_hat) / record_mae(rec, run.true_pass.x_hat);
    std::printf("seed %2d: k1 %.4f ± %.4f, k2 %.4f ± %.4f%s\n", seed, r.theta[0], r.std_dev[0], r.theta[1],
                r.std_dev[1], ok ? "  (both within 10 %)" : "");
  }
  for (int i = 0; i < 2; ++i) {
    const double mean = sum[i] / seeds;
    std::printf(
        "%s: mean %.4f, spread (std over seeds) %.4f, mean reported std dev %.4f, truth within ±2 sd "
        "in %d of %d; on a bound of its box in %d\n",
        i == 0 ? "k1" : "k2", mean, std::sqrt(std::max(0.0, sum2[i] / seeds - mean * mean)),
        with_sd ? sd[i] / with_sd : NAN, covered[i], with_sd, on_bound[i]);
  }
  std::printf("both within 10 %%: %d of %d seeds; mean MAE ratio learned / true %.3f\n", within, seeds,
              ratio / seeds);
  // The likelihood objective is unbiased here: the mean of the estimates is within 5 % of the truth
  // (20 seeds: +1.6 % and −0.9 %; the MHE cost J gives +13 % and −38 %).
  if (objective == LearnObjective::likelihood && seeds >= 10) {
    const Vec truth =
        GreyBoxParametrization(reactor_family(), {{"k1", 0.25, 1.0}, {"k2", 0.1, 0.4}}).nominal_theta();
    for (int i = 0; i < 2; ++i) EXPECT_LT(std::abs(sum[i] / seeds - truth[i]), 0.05 * truth[i]) << i;
  }
}

}  // namespace
