// bomhe select: orders × objectives on the estimation record, the table, the choice and its model.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "bomhe/models/random.hpp"
#include "io/model_json.hpp"
#include "support/cli_test.hpp"

namespace {

using namespace bomhe::test;
namespace fs = std::filesystem;

// A second-order system with output noise, 400 samples: y_k = C x_k + e_k.
std::string second_order_record(std::uint64_t seed) {
  bomhe::Rng rng(seed);
  std::ostringstream os;
  os << "t,u1,y1\n";
  double x1 = 0.0, x2 = 0.0;
  for (int k = 0; k < 400; ++k) {
    const double u = rng.normal(), y = x1 + 0.05 * rng.normal();
    os << k << "," << u << "," << y << "\n";
    const double n1 = 1.5 * x1 - 0.7 * x2 + u, n2 = x1;
    x1 = n1;
    x2 = n2;
  }
  return os.str();
}

class CliSelect : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cli_missing()) GTEST_SKIP() << "the bomhe binary is not built";
  }
};

TEST_F(CliSelect, TableChoiceAndModel) {
  std::ofstream(work_dir() / "rec.csv") << second_order_record(3);
  const CliOutcome r = bomhe(
      "select --record rec.csv --orders 1-3 --objectives prediction-error,simulation -o chosen.json --table "
      "t.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* h : {"order", "objective", "params", "-log L", "AIC", "BIC", "1-step", "simulation",
                        "fit %", "white", "<- chosen", "chosen: order "})
    EXPECT_NE(r.out.find(h), std::string::npos) << h << "\n" << r.out;
  // The true order wins by BIC (the first order cannot follow a resonant second-order response).
  EXPECT_EQ(r.out.find("chosen: order 1"), std::string::npos) << r.out;
  const bomhe::io::ModelFile m = bomhe::io::read_model_json((work_dir() / "chosen.json").string());
  EXPECT_GE(m.model->nx(), 2);
  std::ifstream t(work_dir() / "t.csv");
  int lines = 0;
  for (std::string line; std::getline(t, line);) ++lines;
  EXPECT_EQ(lines, 1 + 3 * 2);
  const CliOutcome v = bomhe("validate --record rec.csv --model chosen.json");
  EXPECT_EQ(v.status, 0) << v.err;

  const CliOutcome h = bomhe(
      "select --record rec.csv --orders 2 --objectives simulation --criterion holdout-simulation -o h.json");
  ASSERT_EQ(h.status, 0) << h.err;
  EXPECT_NE(h.out.find("held out 100"), std::string::npos) << h.out;
}

TEST_F(CliSelect, BadArgumentsExitTwoWithoutOutput) {
  std::ofstream(work_dir() / "rec.csv") << second_order_record(4);
  for (const char* args :
       {"--orders 0", "--orders 3-1", "--orders x", "--objectives pem", "--criterion aic"}) {
    const CliOutcome r = bomhe(std::string("select --record rec.csv -o bad.json ") + args);
    EXPECT_EQ(r.status, 2) << args << ": " << r.err;
    EXPECT_FALSE(fs::exists(work_dir() / "bad.json")) << args;
  }
}

}  // namespace
