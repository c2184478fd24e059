// Seeded accuracy studies of the BOMHE learner (issue: the BOMHE learner; docs/conventions.md, "Learning" and
// "Reference systems"). Each prints the paper-faithful BO result and the refined one; docs/results.md quotes
// these lines.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <nlopt.hpp>

#include "bomhe/engine/bomhe_learner.hpp"
#include "bomhe/engine/linear_mhe_pass.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/random.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "support/statistics.hpp"

using namespace bomhe;

namespace {

using bomhe::test::median;

// The lowest J a long multi-start local search finds (BOBYQA from the true model and from seeded
// random points): the reference the learner's best J is held to.
struct SearchResult {
  double value = INFINITY;
  Vec theta;
};

SearchResult long_local_search(const ModelParametrization& p, const Record& rec, const MheOptions& mhe,
                               const Vec& theta_true, int starts, int evals_per_start) {
  LinearMhePass pass(rec, mhe);
  const int d = p.dimension();
  const Vec lo = p.lower(), hi = p.upper();
  SearchResult best;
  Rng rng(12345);
  for (int s = 0; s < starts; ++s) {
    Vec x0 = theta_true;
    if (s > 0)
      for (int i = 0; i < d; ++i) x0[i] = rng.uniform(lo[i], hi[i]);
    nlopt::opt opt(nlopt::LN_BOBYQA, static_cast<unsigned>(d));
    opt.set_lower_bounds(std::vector<double>(lo.data(), lo.data() + d));
    opt.set_upper_bounds(std::vector<double>(hi.data(), hi.data() + d));
    opt.set_maxeval(evals_per_start);
    opt.set_xtol_rel(1e-10);
    struct Ctx {
      LinearMhePass* pass;
      const ModelParametrization* p;
      SearchResult* best;
    } ctx{&pass, &p, &best};
    opt.set_min_objective(
        [](const std::vector<double>& x, std::vector<double>&, void* data) {
          auto* c = static_cast<Ctx*>(data);
          const double v = c->pass
                               ->evaluate(c->p->model(
                                   Eigen::Map<const Vec>(x.data(), static_cast<Eigen::Index>(x.size()))))
                               .total_cost;
          if (std::isfinite(v) && v < c->best->value) {
            c->best->value = v;
            c->best->theta = Eigen::Map<const Vec>(x.data(), static_cast<Eigen::Index>(x.size()));
          }
          return std::isfinite(v) ? v : 1e300;
        },
        &ctx);
    std::vector<double> x(x0.data(), x0.data() + d);
    double f = 0;
    try {
      opt.optimize(x, f);
    } catch (const std::exception&) {
    }
  }
  return best;
}

// Leak (docs/conventions.md, "Reference systems", paper Table 1), 5 seeds (BOMHE_LEAK_SEEDS), 200 BO
// evaluations plus the refinement. The paper's J: the learner must find J's minimum (within 0.5 % of a long
// multi-start local search) and estimate like the true model in the median, with the default BO phase (the
// trust region), whose BO-only median must also be within 1.05 of MHE-TRUE, and with the paper's global GP-EI
// loop. On some records J's minimum itself lies on the box boundary and estimates worse (seed 3: 1.20x); the
// learner is then held to the MAE of that minimum, since a better search cannot fix the criterion. The
// likelihood objective has no such bias. BOMHE_LEAK_SEEDS=20 runs seeds 1..20 (the study; docs/results.md),
// about 3 min.
TEST(AccuracyLearnerLeak, PaperCostFindsItsMinimumAndEstimatesLikeTheTrueModel) {
  const ReferenceSystem sys = leak_system();
  const ModelParametrization p = ModelParametrization::nonzeros_of_A(*sys.linear, sys.theta_lo, sys.theta_hi);
  std::vector<double> ratio_bo, ratio_refined, ratio_bo_g, ratio_refined_g;
  const char* env = std::getenv("BOMHE_LEAK_SEEDS");
  const std::uint64_t seeds = env ? static_cast<std::uint64_t>(std::max(1, std::atoi(env))) : 5;
  for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
    const Record rec = simulate(sys, seed);
    const MheOptions mhe = estimator_options(sys);
    LinearMhePass pass(rec, mhe);
    const double mae_true = mean_absolute_error(rec.x, pass.evaluate(*sys.linear).x_hat, sys.mae_states);
    const double j_true = pass.evaluate(*sys.linear).total_cost;
    LearnerOptions o;
    o.mhe = mhe;
    o.budget = 200;
    o.seed = seed;
    const LearnResult r = BomheLearner(p, o).learn(rec);
    const double mae_bo = mean_absolute_error(rec.x, r.bo_estimates.x_hat, sys.mae_states);
    const double mae = mean_absolute_error(rec.x, r.estimates.x_hat, sys.mae_states);
    // The same record with the paper's global GP-EI loop as the BO phase ("bo_strategy": "global").
    LearnerOptions o_g = o;
    o_g.bo_strategy = "global";
    const LearnResult r_g = BomheLearner(p, o_g).learn(rec);
    SearchResult ref = long_local_search(p, rec, mhe, p.theta(*sys.linear), 8, 1500);
    if (r.value < ref.value) ref = {r.value, r.theta};
    if (r_g.value < ref.value) ref = {r_g.value, r_g.theta};
    const double mae_at_min =
        mean_absolute_error(rec.x, pass.evaluate(p.model(ref.theta)).x_hat, sys.mae_states);
    std::printf(
        "leak seed %llu: MAE(x3,x5) MHE-TRUE %.3f | BO(200) %.3f (x%.3f), J %.1f | refined %.3f (x%.3f), J "
        "%.1f | "
        "J(A_true) %.1f, local-search min J %.1f (MAE x%.3f) | BO %.2f s, refine %.2f s, %d restarts\n",
        static_cast<unsigned long long>(seed), mae_true, mae_bo, mae_bo / mae_true, r.bo_value, mae,
        mae / mae_true, r.value, j_true, ref.value, mae_at_min / mae_true, r.bo_seconds, r.refine_seconds,
        r.trust_region_restarts);
    ratio_bo.push_back(mae_bo / mae_true);
    ratio_refined.push_back(mae / mae_true);
    const double mae_bo_g = mean_absolute_error(rec.x, r_g.bo_estimates.x_hat, sys.mae_states);
    const double mae_g = mean_absolute_error(rec.x, r_g.estimates.x_hat, sys.mae_states);
    std::printf(
        "  global GP-EI (the paper's loop): BO(200) %.3f (x%.3f), J %.1f | refined %.3f (x%.3f), J %.1f | BO "
        "%.2f s, refine %.2f s\n",
        mae_bo_g, mae_bo_g / mae_true, r_g.bo_value, mae_g, mae_g / mae_true, r_g.value, r_g.bo_seconds,
        r_g.refine_seconds);
    ratio_bo_g.push_back(mae_bo_g / mae_true);
    ratio_refined_g.push_back(mae_g / mae_true);
    // within 0.5 % of the long multi-start minimum (the refinement is SLSQP with analytic
    // gradients and the stability constraint; the minimum found by the unconstrained search is stable),
    // from either BO phase (the trust region's refinement starts from the best point of each of its
    // runs, so it covers the basins they found).
    EXPECT_LE(r.value, 1.005 * ref.value) << "seed " << seed;
    // A local minimum, on the stability constraint or not: the projected gradient of the Lagrangian.
    std::printf("  final θ of the first line: projected gradient %.2e, spectral radius %.6f\n",
                r.projected_gradient, r.spectral_radius);
    EXPECT_LT(r.projected_gradient, 1e-5 * std::abs(r.value)) << "seed " << seed;
    EXPECT_TRUE(r.trust_region);
    EXPECT_FALSE(r_g.trust_region);
    EXPECT_LE(r_g.value, 1.005 * ref.value) << "seed " << seed << ", global";
    EXPECT_LT(r_g.spectral_radius, 1.0 - o.stability_margin) << "seed " << seed << ", global";
    EXPECT_LT(r.spectral_radius, 1.0 - o.stability_margin) << "seed " << seed;
    EXPECT_LE(mae / mae_true, std::max(1.15, 1.01 * mae_at_min / mae_true)) << "seed " << seed;
  }
  std::printf("leak, paper's J: median MAE ratio BO only %.3f, refined %.3f; worst refined %.3f\n",
              median(ratio_bo), median(ratio_refined),
              *std::max_element(ratio_refined.begin(), ratio_refined.end()));
  std::printf(
      "leak, paper's J, global GP-EI: median MAE ratio BO only %.3f, refined %.3f; worst refined %.3f\n",
      median(ratio_bo_g), median(ratio_refined_g),
      *std::max_element(ratio_refined_g.begin(), ratio_refined_g.end()));
  EXPECT_LE(median(ratio_refined), 1.05);
  EXPECT_LE(median(ratio_refined_g), 1.05);
  // the BO-only target, met by the default trust region; not by the paper's global loop (seeds
  // 1–5: 1.098; 1–20: 1.099), which the refinement then corrects (docs/results.md).
  EXPECT_LE(median(ratio_bo), 1.05);
}

TEST(AccuracyLearnerLeak, LikelihoodObjectiveEstimatesLikeTheTrueModelOnEverySeed) {
  const ReferenceSystem sys = leak_system();
  const ModelParametrization p = ModelParametrization::nonzeros_of_A(*sys.linear, sys.theta_lo, sys.theta_hi);
  std::vector<double> ratio_bo, ratio_refined;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const Record rec = simulate(sys, seed);
    const MheOptions mhe = estimator_options(sys);
    const double mae_true =
        mean_absolute_error(rec.x, LinearMhePass(rec, mhe).evaluate(*sys.linear).x_hat, sys.mae_states);
    LearnerOptions o;
    o.mhe = mhe;
    o.objective = LearnObjective::likelihood;
    o.budget = 200;
    o.seed = seed;
    const LearnResult r = BomheLearner(p, o).learn(rec);
    const double mae_bo = mean_absolute_error(rec.x, r.bo_estimates.x_hat, sys.mae_states);
    const double mae = mean_absolute_error(rec.x, r.estimates.x_hat, sys.mae_states);
    std::printf(
        "leak seed %llu, likelihood: MHE-TRUE %.3f | BO(200) %.3f (x%.3f) | refined %.3f (x%.3f) | %.2f s\n",
        static_cast<unsigned long long>(seed), mae_true, mae_bo, mae_bo / mae_true, mae, mae / mae_true,
        r.bo_seconds + r.refine_seconds);
    ratio_bo.push_back(mae_bo / mae_true);
    ratio_refined.push_back(mae / mae_true);
  }
  std::printf("leak, likelihood: median MAE ratio BO only %.3f, refined %.3f; worst refined %.3f\n",
              median(ratio_bo), median(ratio_refined),
              *std::max_element(ratio_refined.begin(), ratio_refined.end()));
  EXPECT_LE(median(ratio_refined), 1.05);
  EXPECT_LE(*std::max_element(ratio_refined.begin(), ratio_refined.end()), 1.15);
}

struct HeatRun {
  double mae, mae_bo, value, projected_gradient;
};

HeatRun learn_heat(const ReferenceSystem& sys, const Record& rec, LearnObjective objective, bool offset,
                   std::uint64_t seed) {
  const ModelParametrization p = ModelParametrization::general(3, 1, sys.linear->C(), sys.theta_lo,
                                                               sys.theta_hi, false, offset, -10.0, 10.0);
  LearnerOptions o;
  o.mhe = estimator_options(sys);
  o.objective = objective;
  o.budget = 200;
  o.seed = seed;
  o.refine_starts = 4;
  const LearnResult r = BomheLearner(p, o).learn(rec);
  return {mean_absolute_error(rec.x, r.estimates.x_hat, sys.mae_states),
          mean_absolute_error(rec.x, r.bo_estimates.x_hat, sys.mae_states), r.value, r.projected_gradient};
}

struct HeatCase {
  Record rec;
  double mae_exact, mae_raw;
};

HeatCase heat_case(const ReferenceSystem& sys, std::uint64_t seed) {
  HeatCase c;
  c.rec = simulate(sys, seed);
  c.mae_exact = mean_absolute_error(
      c.rec.x, MovingHorizonEstimator(sys.model, estimator_options(sys)).run(c.rec).x_hat, sys.mae_states);
  c.mae_raw = 0.5 * (mean_absolute_error(c.rec.x.topRows(1), c.rec.y.topRows(1)) +
                     mean_absolute_error(c.rec.x.bottomRows(1), c.rec.y.bottomRows(1)));
  return c;
}

// Heat (the Table 2 analogue), A, B and the offset c free (15 entries): the likelihood objective
// estimates within 1.05x of exact-model MHE, and the refined point is a local minimum: the projected
// gradient on the box, ‖θ − Π(θ − ∇NLL)‖∞, is below kLocalMinimumTolerance · max(1, |NLL|).
constexpr double kLocalMinimumTolerance = 1e-5;
TEST(AccuracyLearnerHeat, LikelihoodWithOffsetEstimatesLikeTheExactModel) {
  const ReferenceSystem sys = heat_system();
  int ok = 0;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const HeatCase c = heat_case(sys, seed);
    const HeatRun r = learn_heat(sys, c.rec, LearnObjective::likelihood, true, seed);
    std::printf(
        "heat seed %llu, offset+likelihood: exact-model MHE %.3f, raw %.3f | BO %.3f (x%.2f), refined %.3f "
        "(x%.2f), NLL %.4f, projected gradient %.2e\n",
        static_cast<unsigned long long>(seed), c.mae_exact, c.mae_raw, r.mae_bo, r.mae_bo / c.mae_exact,
        r.mae, r.mae / c.mae_exact, r.value, r.projected_gradient);
    ok += r.mae <= 1.05 * c.mae_exact;
    EXPECT_LE(r.projected_gradient, kLocalMinimumTolerance * std::max(1.0, std::abs(r.value)))
        << "seed " << seed;
  }
  EXPECT_GE(ok, 3);
}

// With the paper's J the estimate beats the raw measurements; the ratio to exact-model MHE is
// reported (J's minimum is biased when many entries are free, docs/conventions.md, "Learning").
TEST(AccuracyLearnerHeat, PaperCostWithOffsetBeatsRawMeasurements) {
  const ReferenceSystem sys = heat_system();
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const HeatCase c = heat_case(sys, seed);
    const HeatRun r = learn_heat(sys, c.rec, LearnObjective::mhe_cost, true, seed);
    std::printf(
        "heat seed %llu, offset+J: exact-model MHE %.3f, raw %.3f | BO %.3f (x%.2f), refined %.3f (x%.2f), J "
        "%.2f\n",
        static_cast<unsigned long long>(seed), c.mae_exact, c.mae_raw, r.mae_bo, r.mae_bo / c.mae_exact,
        r.mae, r.mae / c.mae_exact, r.value);
    EXPECT_LT(r.mae, c.mae_raw) << "seed " << seed;
  }
}

// Without the offset the affine plant is modelled by A, B alone (12 entries): both objectives are
// reported against exact-model MHE and must still beat the raw measurements.
TEST(AccuracyLearnerHeat, WithoutOffsetBothObjectivesBeatRawMeasurements) {
  const ReferenceSystem sys = heat_system();
  const HeatCase c = heat_case(sys, 1);
  const HeatRun lik = learn_heat(sys, c.rec, LearnObjective::likelihood, false, 1);
  const HeatRun cost = learn_heat(sys, c.rec, LearnObjective::mhe_cost, false, 1);
  std::printf(
      "heat seed 1 without offset: exact-model MHE %.3f, raw %.3f | likelihood %.3f (x%.2f) | J %.3f "
      "(x%.2f)\n",
      c.mae_exact, c.mae_raw, lik.mae, lik.mae / c.mae_exact, cost.mae, cost.mae / c.mae_exact);
  EXPECT_LT(lik.mae, c.mae_raw);
  EXPECT_LT(cost.mae, c.mae_raw);
}

}  // namespace
