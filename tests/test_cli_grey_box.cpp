// bomhe learn with a grey-box spec ("system": "reactor", named free constants), end to end: a good
// spec runs and writes the constants with their standard deviations; bad names and boxes exit 2 with
// a message naming the field and leave no output. Skipped while the binary is not built.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "support/cli_run.hpp"

namespace {

namespace fs = std::filesystem;

const char* const kCli = bomhe::test::kCliPath;  // support/cli_run.hpp

fs::path work_dir() { return bomhe::test::process_work_dir(BOMHE_BINARY_DIR, "test_cli_grey_box"); }
bomhe::test::CliOutcome bomhe(const std::string& args) {
  return bomhe::test::run_cli(kCli, work_dir(), args);
}
void write(const std::string& name, const std::string& text) { std::ofstream(work_dir() / name) << text; }

class CliGreyBox : public ::testing::Test {
 protected:
  void SetUp() override {
    if (std::string(kCli).empty() || !fs::exists(kCli)) GTEST_SKIP() << "the bomhe binary is not built";
    if (!fs::exists(work_dir() / "rec.csv")) {
      ASSERT_EQ(bomhe("simulate --system reactor --seed 1 -o rec.csv").status, 0);
    }
  }
};

TEST_F(CliGreyBox, ReactorSpecLearnsNamedConstantsWithStandardDeviations) {
  write("spec.json", R"({"system": "reactor", "free": {"k2": [0.1, 0.4], "k1": [0.25, 1.0]},
    "objective": "likelihood", "budget": 12, "refine_evaluations": 20, "seed": 3, "mae_states": [1, 2, 3]})");
  auto r = bomhe("learn --record rec.csv --spec spec.json -o result.json --checkpoint run.jsonl");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("k1"), std::string::npos) << r.out;
  EXPECT_NE(r.err.find("iteration 12/12"), std::string::npos) << r.err;
  const auto j = nlohmann::json::parse(bomhe::test::slurp(work_dir() / "result.json"));
  EXPECT_EQ(j["format"], "bomhe-grey-box-result");
  EXPECT_EQ(j["system"], "reactor");
  EXPECT_EQ(j["objective"], "likelihood");
  EXPECT_EQ(j["theta_names"], nlohmann::json({"k1", "k2"}));  // the family's order, not the spec's
  for (const char* k : {"k1", "k2"}) {
    const auto& c = j["constants"][k];
    EXPECT_TRUE(c["free"].get<bool>());
    const double v = c["value"].get<double>();
    EXPECT_GE(v, c["lo"].get<double>());
    EXPECT_LE(v, c["hi"].get<double>());
    ASSERT_TRUE(c["std_dev"].is_number()) << k;
    EXPECT_GT(c["std_dev"].get<double>(), 0.0) << k;
  }
  EXPECT_EQ(j["constants"]["km1"]["value"].get<double>(), 0.05);  // fixed at SPEC's value
  EXPECT_FALSE(j["constants"]["km1"]["free"].get<bool>());
  EXPECT_TRUE(std::isfinite(j["J"].get<double>()));
  EXPECT_GT(j["seconds"]["total"].get<double>(), 0.0);
  EXPECT_TRUE(j["metrics"]["mae"].is_number());
  EXPECT_EQ(j["trajectory"]["x_hat"].size(), 3u);

  // The checkpoint machinery is the linear learner's: resume replays the 12 BO evaluations.
  r = bomhe(
      "learn --record rec.csv --spec spec.json -o result2.json --checkpoint run.jsonl --resume --budget 13");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j2 = nlohmann::json::parse(bomhe::test::slurp(work_dir() / "result2.json"));
  for (int i = 0; i < 12; ++i) EXPECT_EQ(j2["history"][i]["theta"], j["history"][i]["theta"]) << i;
}

TEST_F(CliGreyBox, BadSpecsExitTwoNamingTheField) {
  struct Case {
    const char* spec;
    const char* expected;  // in the message
  };
  const Case cases[] = {
      {R"({"system": "reactor", "free": {"k3": [0.1, 1]}})", "'free.k3'"},
      {R"({"system": "reactor", "free": {"k3": [0.1, 1]}})", "k1, km1, k2, km2"},
      {R"({"system": "reactor", "free": {"k1": [1, 0.1]}})", "'free.k1'"},
      {R"({"system": "reactor", "free": {"k1": [0.1]}})", "'free.k1'"},
      {R"({"system": "reactor", "free": {"k1": [0.1, "x"]}})", "'free.k1[1]'"},
      {R"({"system": "reactor", "free": {}})", "'free'"},
      {R"({"system": "reactor", "free": [["k1", 0.1, 1]]})", "'free'"},
      {R"({"system": "reactor"})", "'free'"},
      {R"({"system": "leak", "free": {"k1": [0.1, 1]}})", "'system'"},
      {R"({"system": "reactor", "free": {"k1": [0.1, 1]}, "budgte": 3})", "budgte"},
      {R"({"system": "reactor", "free": {"k1": [0.1, 1]}, "hessian_step": 0})", "'hessian_step'"},
      {R"({"system": "reactor", "free": {"k1": [0.1, 1]}, "objective": "x"})", "'objective'"},
      {R"({"system": "reactor", "free": {"k1": [0.1, 1]}, "initial_theta": [[0.1, 0.2]]})",
       "'initial_theta'"},
  };
  for (const Case& c : cases) {
    write("bad.json", c.spec);
    const auto r = bomhe("learn --quiet --record rec.csv --spec bad.json -o bad_result.json");
    EXPECT_EQ(r.status, 2) << c.spec << "\n" << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << c.spec << "\n" << r.err;
    EXPECT_NE(r.err.find("bad.json"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(work_dir() / "bad_result.json")) << c.spec;
  }
}

}  // namespace
