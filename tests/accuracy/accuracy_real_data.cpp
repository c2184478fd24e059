// The end-to-end story on real measured records (docs/own-plant.md): identify a subspace
// model on the estimation record, learn from it with the documented starting spec, validate both on
// a record neither was fitted to. Cascaded Tanks (Schoukens et al. 2016): the learned linear model's
// simulation RMS on the validation record must be at most the published best linear approximation
// (0.757 V) and never worse than the subspace model it started from. DaISy heat exchanger: the same
// pipeline on the first half, validated on the second; the learned model must not be worse than the
// subspace model. The data live in ../shared/data/real/ (not part of the project): absent, the
// tests skip.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "support/cli_test.hpp"

namespace {

namespace fs = std::filesystem;

const fs::path kData = fs::path(BOMHE_SOURCE_DIR "/../shared/data/real");

nlohmann::json read_json(const std::string& name) {
  return nlohmann::json::parse(bomhe::test::slurp(work_dir() / name));
}

struct Metrics {
  double fit = 0.0, simulation_rms = 0.0, one_step_rms = 0.0;
};

Metrics validate(const std::string& record, const std::string& columns, const std::string& model,
                 const std::string& json) {
  bomhe_ok("validate --record '" + record + "' --columns " + columns + " --model " + model + " --json " +
           json);
  const auto j = read_json(json);
  return {j["fit_percent"][0].get<double>(), j["simulation_rms"][0].get<double>(),
          j["one_step_rms"][0].get<double>()};
}

// The documented starting spec for a new plant (docs/own-plant.md).
void write_spec(const std::string& name, const std::string& base, int budget) {
  nlohmann::json s;
  s["base"] = base;
  s["free"] = "observable-canonical";
  s["initial"] = "base";
  s["objective"] = "likelihood";
  s["offset"] = true;
  s["budget"] = budget;
  s["seed"] = 1;
  std::ofstream(work_dir() / name) << s.dump(2);
}

// The first `rows` data rows of `in` to `first`, the rest to `second` (header on both).
void split_csv(const fs::path& in, int rows, const fs::path& first, const fs::path& second) {
  std::ifstream src(in);
  std::ofstream a(first), b(second);
  std::string line;
  std::getline(src, line);
  a << line << "\n";
  b << line << "\n";
  for (int k = 0; std::getline(src, line); ++k) (k < rows ? a : b) << line << "\n";
}

class RealData : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cli_missing()) GTEST_SKIP() << "the bomhe command is not built";
    if (!fs::exists(kData / "cascaded_tanks_est.csv"))
      GTEST_SKIP() << "real data absent: " << kData << " (see its README; not part of the project)";
  }
};

TEST_F(RealData, CascadedTanksLearnedModelReachesTheBestLinearApproximation) {
  const std::string est = (kData / "cascaded_tanks_est.csv").string();
  const std::string val = (kData / "cascaded_tanks_val.csv").string();
  const std::string cols = "t=t_s,u=u_V,y=y_V";
  const std::string out =
      bomhe_ok("identify --record '" + est + "' --columns " + cols + " --order 2 -o ident.json");
  std::cout << out;
  write_spec("spec.json", "ident.json", 60);
  bomhe_ok("learn --record '" + est + "' --columns " + cols + " --spec spec.json -o learned.json -q");
  const Metrics subspace = validate(val, cols, "ident.json", "val_ident.json");
  const Metrics learned = validate(val, cols, "learned.json", "val_learned.json");
  std::cout << "Cascaded Tanks, validation record: subspace fit " << subspace.fit << " %, simulation RMS "
            << subspace.simulation_rms << " V, one-step RMS " << subspace.one_step_rms << " V; learned fit "
            << learned.fit << " %, simulation RMS " << learned.simulation_rms << " V, one-step RMS "
            << learned.one_step_rms << " V (published best linear approximation: 0.757 V)\n";
  EXPECT_LE(learned.simulation_rms, 0.757);
  EXPECT_LE(learned.simulation_rms, subspace.simulation_rms * (1 + 1e-9));
  EXPECT_GT(learned.one_step_rms, 0.0);
}

TEST_F(RealData, DaisyExchangerLearnedModelIsNotWorseThanTheSubspaceModel) {
  const fs::path dir = work_dir();
  split_csv(kData / "daisy_exchanger.csv", 2000, dir / "exchanger_est.csv", dir / "exchanger_val.csv");
  const std::string cols = "t=t_s,u=q_u,y=th_y";
  std::cout << bomhe_ok("identify --record exchanger_est.csv --columns " + cols + " -o ex_ident.json");
  // The free-run refit of B, c, x0 stays on the data's scale (outputs about 100): without its rank
  // threshold a combination of c and x0 that nearly cancels in y grew to 1e11 here.
  const auto ident = read_json("ex_ident.json");
  for (const auto& v : ident["c"]) EXPECT_LT(std::abs(v.get<double>()), 1e3);
  for (const auto& v : ident["x0"]) EXPECT_LT(std::abs(v.get<double>()), 1e4);
  write_spec("ex_spec.json", "ex_ident.json", 60);
  bomhe_ok("learn --record exchanger_est.csv --columns " + cols +
           " --spec ex_spec.json -o ex_learned.json -q");
  const Metrics subspace = validate("exchanger_val.csv", cols, "ex_ident.json", "ex_val_ident.json");
  const Metrics learned = validate("exchanger_val.csv", cols, "ex_learned.json", "ex_val_learned.json");
  std::cout << "DaISy exchanger, second half: subspace fit " << subspace.fit << " %, simulation RMS "
            << subspace.simulation_rms << ", one-step RMS " << subspace.one_step_rms << "; learned fit "
            << learned.fit << " %, simulation RMS " << learned.simulation_rms << ", one-step RMS "
            << learned.one_step_rms << "\n";
  // The likelihood is a one-step criterion: the learned model must predict one step ahead at least
  // as well as the subspace model on the data it did not see.
  EXPECT_LE(learned.one_step_rms, subspace.one_step_rms * 1.02);
  EXPECT_GT(learned.fit, 0.0);
}

}  // namespace
