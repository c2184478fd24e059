// the heat study learned from data alone. For records of the heat system (docs/conventions.md, "Reference
// systems", seeds 1–3, 101 samples) `bomhe learn` with {"base": <the heat model, for its size>, "free":
// "observable-canonical", "initial": "subspace", "box": "around-initial", "objective": "likelihood",
// "offset": true, budget 200} starts from a model identified from the record. The estimates are
// judged by the output MAE (C x̂_{t|t} against the true x1, x3, which the sensors measure; the
// canonical states themselves are not the physical ones) against MHE with the exact model: the BO
// phase alone must be within 1.3×, the refined model within 1.05× (docs/results.md).
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "support/cli_test.hpp"

namespace {

namespace fs = std::filesystem;

// "output MAE <number>" from a report line.
double output_mae(const std::string& text) {
  const std::size_t at = text.find("output MAE ");
  EXPECT_NE(at, std::string::npos) << text;
  return at == std::string::npos ? NAN : std::stod(text.substr(at + 11));
}

TEST(AccuracyHeatSubspace, BoPhaseFromTheIdentifiedModelIsWithin1p3OfTheExactModel) {
  if (cli_missing()) GTEST_SKIP() << "the bomhe command is not built";
  int within_bo = 0, within_refined = 0;
  for (int seed = 1; seed <= 3; ++seed) {
    const std::string s = std::to_string(seed), rec = "heat" + s + ".csv", model = "heat" + s + ".json";
    bomhe_ok("simulate --system heat --seed " + s + " -o " + rec + " --model-out " + model);
    const double exact = output_mae(
        bomhe_ok("estimate --record " + rec + " --model " + model + " --mae-states 1,3 -o est" + s + ".csv"));
    double mae[2];
    for (int refine = 0; refine <= 1; ++refine) {
      nlohmann::json spec;
      spec["base"] = model;
      spec["free"] = "observable-canonical";
      spec["initial"] = "subspace";
      spec["box"] = "around-initial";
      spec["objective"] = "likelihood";
      spec["offset"] = true;
      spec["budget"] = 200;
      spec["refine"] = refine == 1;
      spec["seed"] = seed;
      spec["mae_states"] = {1, 3};
      const std::string name = "spec" + s + "_" + std::to_string(refine) + ".json";
      std::ofstream(work_dir() / name) << spec.dump(2);
      mae[refine] = output_mae(bomhe_ok("learn --record " + rec + " --spec " + name + " -o out" + s + "_" +
                                        std::to_string(refine) + ".json -q"));
    }
    std::printf(
        "heat seed %d from the subspace model, likelihood: exact-model MHE %.3f | BO(200) %.3f (x%.2f) | "
        "refined %.3f (x%.2f)\n",
        seed, exact, mae[0], mae[0] / exact, mae[1], mae[1] / exact);
    EXPECT_LE(mae[0], 1.3 * exact) << "seed " << seed;
    EXPECT_LE(mae[1], 1.05 * exact) << "seed " << seed;
    within_bo += mae[0] <= 1.3 * exact;
    within_refined += mae[1] <= 1.05 * exact;
  }
  std::printf(
      "heat from the subspace model: BO phase within 1.3x on %d of 3 seeds, refined within 1.05x on %d\n",
      within_bo, within_refined);
}

}  // namespace
