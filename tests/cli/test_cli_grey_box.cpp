// bomhe learn with a grey-box spec ("system": "reactor", named free constants), end to end: a good
// spec runs and writes the constants with their standard deviations, which `report` and `estimate`
// read; bad names and boxes exit 2 with a message naming the field and leave no output. Skipped while
// the binary is not built.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "support/cli_test.hpp"

namespace {

namespace fs = std::filesystem;

class CliGreyBox : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cli_missing()) GTEST_SKIP() << "the bomhe binary is not built";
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

// The result goes on as the linear learner's does: `report` prints the constants with their
// standard deviations and draws the figures; `estimate --model` runs MHE (or the EKF, and the smoothers)
// with the learned constants and the learn run's estimator settings on another record; what needs a
// linear model (the Kalman filter proper) exits 2.
TEST_F(CliGreyBox, ReportAndEstimateReadTheResult) {
  write("spec_re.json", R"({"system": "reactor", "free": {"k1": [0.25, 1.0], "k2": [0.1, 0.4]},
    "budget": 10, "refine_evaluations": 20, "seed": 2})");
  auto r = bomhe("learn --quiet --record rec.csv --spec spec_re.json -o re.json");
  ASSERT_EQ(r.status, 0) << r.err;
  const auto j = nlohmann::json::parse(bomhe::test::slurp(work_dir() / "re.json"));
  ASSERT_TRUE(j.contains("estimator_settings"));
  EXPECT_EQ(j["estimator_settings"]["horizon"], 10);

  r = bomhe("report re.json --out re_figures");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("grey box, system reactor"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(fixed)"), std::string::npos) << r.out;
  char k1_line[64];
  std::snprintf(k1_line, sizeof k1_line, "%.6g", j["constants"]["k1"]["std_dev"].get<double>());
  EXPECT_NE(r.out.find(k1_line), std::string::npos) << r.out;  // the standard deviation is reported
  EXPECT_TRUE(fs::exists(work_dir() / "re_figures" / "estimates.svg"));

  // On the learn record with its prior: the same estimates as the learn run's final pass.
  r = bomhe("estimate --record rec.csv --model re.json -o re_est.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("k1 = "), std::string::npos) << r.out;
  const std::string csv = bomhe::test::slurp(work_dir() / "re_est.csv");
  EXPECT_EQ(csv.rfind("t,xhat1,xhat2,xhat3,yhat1,ypred1,var_x1,var_x2,var_x3,window_cost", 0), 0u)
      << csv.substr(0, 80);
  const double learned_first = j["trajectory"]["x_hat"][2][5].get<double>();
  std::istringstream rows(csv);
  std::string line;
  for (int i = 0; i <= 6; ++i) std::getline(rows, line);  // header + samples 0..5
  std::vector<double> v;
  std::istringstream cells(line);
  for (std::string c; std::getline(cells, c, ',');) v.push_back(std::stod(c));
  ASSERT_GE(v.size(), 4u);
  EXPECT_NEAR(v[3], learned_first, 1e-9 * std::max(1.0, std::abs(learned_first)));  // x̂3 at sample 5
  // Another record, another x0.
  ASSERT_EQ(bomhe("simulate --system reactor --seed 4 -o rec4.csv").status, 0);
  r = bomhe("estimate --record rec4.csv --model re.json --x0 0.5,0.05,0 --solver ipopt -o re_est4.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("MAE"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Ipopt"), std::string::npos) << r.out;

  // The EKF and both smoothers run on the learned nonlinear model as on any other.
  for (const char* method : {"ekf", "mhe"}) {
    r = bomhe(std::string("estimate --record rec.csv --model re.json --smooth -o re_smooth.csv --method ") +
              method);
    ASSERT_EQ(r.status, 0) << method << "\n" << r.err;
    EXPECT_NE(bomhe::test::slurp(work_dir() / "re_smooth.csv").find("xsmooth3"), std::string::npos) << method;
  }
  for (const char* bad : {"--method kf", "--x0 1,2"}) {
    r = bomhe(std::string("estimate --record rec.csv --model re.json -o re_bad.csv ") + bad);
    EXPECT_EQ(r.status, 2) << bad << "\n" << r.err;
    EXPECT_FALSE(fs::exists(work_dir() / "re_bad.csv")) << bad;
  }
  // A result without its estimator settings (an older or edited file) is refused by name.
  nlohmann::json edited = j;
  edited.erase("estimator_settings");
  write("re_edited.json", edited.dump());
  r = bomhe("estimate --record rec.csv --model re_edited.json -o re_bad.csv");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("estimator_settings"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(work_dir() / "re_bad.csv"));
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
