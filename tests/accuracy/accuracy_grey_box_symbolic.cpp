// Grey-box learning of a symbolic model's constants: the quadruple tank (docs/examples/quadruple_tank.json,
// four levels, two measured) in normal operation, the outflow areas a1 and a3 free in [0.03, 0.15]
// (true 0.071 both), on ten record seeds: both within 10 % on every seed, none poorly determined.
#include <gtest/gtest.h>

#include <cstdio>

#include "bomhe/engine/grey_box_learner.hpp"
#include "support/quadruple_tank.hpp"

namespace grey_box_symbolic_accuracy {
namespace {

using namespace bomhe;

TEST(AccuracyGreyBoxSymbolic, QuadrupleTankOutflowAreasWithinTenPercentOnTenSeeds) {
  const io::SymbolicModelFile file = test::quadruple_tank_file();
  const ModelFamily family = symbolic_model_family(file.model, "quadruple_tank");
  GreyBoxOptions o;
  o.mhe = file.mhe;
  o.budget = 20;
  o.refine_starts = 1;
  o.seed = 1;
  o.threads = 2;
  const GreyBoxParametrization param(family, {{"a1", 0.03, 0.15}, {"a3", 0.03, 0.15}});
  int within = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const Record rec = test::quadruple_tank_record(seed);
    const GreyBoxResult r = GreyBoxLearner(param, o).learn(rec);
    const double e1 = r.theta[0] / 0.071 - 1.0, e3 = r.theta[1] / 0.071 - 1.0;
    std::printf(
        "quadruple tank seed %d: a1 = %.5f ± %.2g (%+.2f %%), a3 = %.5f ± %.2g (%+.2f %%), %zu warnings\n",
        static_cast<int>(seed), r.theta[0], r.std_dev[0], 100 * e1, r.theta[1], r.std_dev[1], 100 * e3,
        r.warnings.size());
    EXPECT_LT(std::abs(e1), 0.10) << "seed " << seed;
    EXPECT_LT(std::abs(e3), 0.10) << "seed " << seed;
    EXPECT_TRUE(r.warnings.empty()) << "seed " << seed << ": "
                                    << (r.warnings.empty() ? "" : r.warnings[0].message);
    within += std::abs(e1) < 0.10 && std::abs(e3) < 0.10;
  }
  std::printf("quadruple tank: both constants within 10 %% on %d of 10 seeds\n", within);
}

}  // namespace
}  // namespace grey_box_symbolic_accuracy
