// bomhe learn with a grey-box spec naming a symbolic model file ("model"): the reactor file
// (docs/examples/reactor.json) with k1 and k2 free, from the reference record of 120 steps: the result
// gives the standard deviations and correlations, warns that k2 is poorly determined (and not k1), and
// `estimate --model result.json` runs at the learned constants (the learn run's own estimates). Bad
// specs exit 2 naming the field. Skipped while the binary is not built.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "support/cli_test.hpp"

namespace {

namespace fs = std::filesystem;

std::string reactor_file() { return std::string(BOMHE_SOURCE_DIR) + "/docs/examples/reactor.json"; }

class CliGreyBoxSymbolic : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cli_missing()) GTEST_SKIP() << "the bomhe binary is not built";
    if (!fs::exists(work_dir() / "reactor120.csv")) {
      ASSERT_EQ(bomhe("simulate --system reactor --seed 1 -o reactor120.csv").status, 0);
    }
  }
};

TEST_F(CliGreyBoxSymbolic, ReactorFileWarnsThatK2IsPoorlyDeterminedAndEstimateUsesTheLearnedConstants) {
  write("sym_spec.json", R"({"model": ")" + reactor_file() + R"(", "free": {"k2": [0.02, 2], "k1": [0.05, 5]},
    "budget": 12, "refine_starts": 1, "seed": 1})");
  auto r = bomhe("learn --record reactor120.csv --spec sym_spec.json -o sym_result.json --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("warning: k2"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("warning: k1"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find("correlations"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(bomhe::test::slurp(work_dir() / "sym_result.json"));
  EXPECT_EQ(j["format"], "bomhe-grey-box-result");
  EXPECT_EQ(j["system"], "reactor");                          // the file's stem
  EXPECT_EQ(j["theta_names"], nlohmann::json({"k1", "k2"}));  // the file's order
  EXPECT_TRUE(j["constants"]["k2"]["poorly_determined"].get<bool>());
  EXPECT_FALSE(j["constants"]["k1"]["poorly_determined"].get<bool>());
  ASSERT_GE(j["warnings"].size(), 1u);
  EXPECT_EQ(j["warnings"][0]["constant"], "k2");
  EXPECT_EQ(j["warnings"][0]["kind"], "large-std-dev");
  EXPECT_NE(j["warnings"][0]["advice"].get<std::string>().find("longer record"), std::string::npos);
  const double sd2 = j["constants"]["k2"]["std_dev"].get<double>(),
               k2 = j["constants"]["k2"]["value"].get<double>();
  EXPECT_GT(sd2, 0.25 * k2);
  // The correlation is the covariance scaled by the standard deviations.
  const auto& u = j["uncertainty"];
  const double c01 = u["covariance"][0][1].get<double>();
  EXPECT_NEAR(u["correlation"][0][1].get<double>(),
              c01 / (u["std_dev"][0].get<double>() * u["std_dev"][1].get<double>()), 1e-12);
  EXPECT_EQ(u["correlation"][0][0].get<double>(), 1.0);
  // The model at the learned constants travels with the result.
  EXPECT_EQ(j["model"]["format"], "bomhe-symbolic-model");
  EXPECT_EQ(j["model"]["parameters"]["k2"].get<double>(), k2);

  // estimate --model result.json: MHE at the learned constants gives the learn run's final estimates.
  auto e = bomhe("estimate --model sym_result.json --record reactor120.csv -o sym_est.csv");
  ASSERT_EQ(e.status, 0) << e.err;
  EXPECT_NE(e.out.find("k2 = "), std::string::npos) << e.out;
  const std::string est = bomhe::test::slurp(work_dir() / "sym_est.csv");
  const auto& xh = j["trajectory"]["x_hat"];
  // Last row of the estimate CSV: t, xhat1..3 (then outputs); compare with the learn run's x_hat.
  const std::string last = est.substr(est.find_last_of('\n', est.size() - 2) + 1);
  double t = 0, x1 = 0, x2 = 0, x3 = 0;
  ASSERT_EQ(std::sscanf(last.c_str(), "%lf,%lf,%lf,%lf", &t, &x1, &x2, &x3), 4) << last;
  const std::size_t T = xh[0].size() - 1;
  EXPECT_NEAR(x1, xh[0][T].get<double>(), 1e-9);
  EXPECT_NEAR(x2, xh[1][T].get<double>(), 1e-9);
  EXPECT_NEAR(x3, xh[2][T].get<double>(), 1e-9);
}

TEST_F(CliGreyBoxSymbolic, BadSpecsExit2NamingTheField) {
  const std::string m = reactor_file();
  struct Case {
    std::string spec, needle;
  };
  for (const Case& c : std::vector<Case>{
           {R"({"model": ")" + m + R"(", "free": {"k3": [0, 1]}})", "free.k3"},
           {R"({"model": ")" + m + R"(", "free": {"k3": [0, 1]}})", "valid names: k1, km1, k2, km2, RT"},
           {R"({"model": ")" + m + R"(", "system": "reactor", "free": {"k1": [0, 1]}})", "not both"},
           {R"({"model": "no_such_file.json", "free": {"k1": [0, 1]}})", "model"},
           {R"({"model": {"format": "bomhe-symbolic-model", "states": ["x"], "outputs": ["y"],
                "parameters": {"a": 0.5}, "step": ["a*x +"], "output": ["x"]}, "free": {"a": [0, 1]}})",
            "column"},
           {R"({"model": {"format": "bomhe-symbolic-model", "states": ["x"], "outputs": ["y"],
                "parameters": {"a": 0.5}, "step": ["a*x"], "output": ["x"]}, "free": {"a": [0, 1]}})",
            "'Q': missing"},
           {R"({"model": {"format": "bomhe-symbolic-model", "states": ["x"], "outputs": ["y"],
                "step": ["0.5*x"], "output": ["x"]}, "Q": 1, "R": 1, "P0": 1, "free": {"a": [0, 1]}})",
            "no \"parameters\""},
           {R"({"model": ")" + m + R"(", "free": {"k1": [0.1, 1]}, "initial_theta": [[2]]})",
            "initial_theta[0][0]"},
       }) {
    write("bad_spec.json", c.spec);
    auto r = bomhe("learn --record reactor120.csv --spec bad_spec.json -o bad_result.json --quiet");
    EXPECT_EQ(r.status, 2) << c.spec << "\n" << r.err;
    EXPECT_NE(r.err.find(c.needle), std::string::npos) << c.spec << "\n" << r.err;
    EXPECT_FALSE(fs::exists(work_dir() / "bad_result.json"));
  }
}

TEST_F(CliGreyBoxSymbolic, AnInlineModelLearnsADiscreteTimeConstant) {
  // x+ = a x + u, y = x with a = 0.8, simulated with the command itself; a learned within 10 %.
  write("ar_model.json", R"({"format": "bomhe-symbolic-model", "states": ["x"], "inputs": ["u"],
    "outputs": ["y"], "parameters": {"a": 0.8}, "step": ["a*x + u"], "output": ["x"],
    "Q": 0.01, "R": 0.04, "P0": 1, "x0": [0], "horizon": 5})");
  std::string inputs = "t,u1\n";
  for (int k = 0; k <= 200; ++k) inputs += std::to_string(k) + "," + ((k / 10) % 2 ? "1" : "-1") + "\n";
  write("ar_inputs.csv", inputs);
  ASSERT_EQ(bomhe("simulate --model ar_model.json --record ar_inputs.csv --noise --seed 4 -o ar.csv").status,
            0);
  write("ar_spec.json",
        R"({"model": "ar_model.json", "free": {"a": [0.1, 0.99]}, "budget": 10, "refine_starts": 1})");
  auto r = bomhe("learn --record ar.csv --spec ar_spec.json -o ar_result.json --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(bomhe::test::slurp(work_dir() / "ar_result.json"));
  EXPECT_EQ(j["system"], "ar_model");
  EXPECT_NEAR(j["constants"]["a"]["value"].get<double>(), 0.8, 0.08);
  EXPECT_TRUE(j["warnings"].empty()) << j["warnings"].dump();
}

}  // namespace
