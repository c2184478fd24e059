// --columns on `validate` and `simulate --model --record`, and a record of inputs only (t and u, no
// y) for `simulate --model --record`: the mapped run gives the same numbers as the run on the
// canonical record, the inputs-only run the same simulated outputs as the full record's, and every
// bad map or record is an exit 2 naming the column, with no output file.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/simulate.hpp"
#include "io/record_csv.hpp"
#include "support/cli_test.hpp"

namespace {

namespace fs = std::filesystem;
using namespace bomhe;

// A stable second-order SISO plant with an offset, its model file, and a noisy record of it written
// twice: with the canonical names (t,u1,y1) and with a benchmark's own names and an extra column
// (k,t_s,u_V,y_V, columns in another order).
struct Fixture {
  LinearModel model;
  Record record;
  Fixture()
      : model((Mat(2, 2) << 1.5, 1.0, -0.7, 0.0).finished(), (Mat(2, 1) << 0.5, 0.3).finished(),
              (Mat(1, 2) << 1.0, 0.0).finished(), (Vec(2) << 0.2, 0.1).finished()) {
    Mat u(1, 300);
    for (int k = 0; k < u.cols(); ++k) u(0, k) = (k / 10) % 2 ? 1.0 : -1.0;
    record = simulate(model, u, Vec::Zero(2), 1e-4 * Mat::Identity(2, 2), 1e-2 * Mat::Identity(1, 1), 3);
    record.t = Vec::LinSpaced(record.samples(), 0.0, 4.0 * (record.samples() - 1));
    write("canonical.csv", io::format_record_csv(record));
    std::ostringstream own, inputs, inputs_own;
    own.precision(17);
    inputs.precision(17);
    inputs_own.precision(17);
    own << "y_V,k,u_V,t_s\n";
    inputs << "t,u1\n";
    inputs_own << "t_s,u_V,note\n";
    for (int k = 0; k < record.samples(); ++k) {
      own << record.y(0, k) << "," << k << "," << record.u(0, k) << "," << record.t[k] << "\n";
      inputs << record.t[k] << "," << record.u(0, k) << "\n";
      inputs_own << record.t[k] << "," << record.u(0, k) << ",x\n";
    }
    write("own.csv", own.str());
    write("inputs.csv", inputs.str());
    write("inputs_own.csv", inputs_own.str());
    nlohmann::json m;
    m["A"] = {{1.5, 1.0}, {-0.7, 0.0}};
    m["B"] = {{0.5}, {0.3}};
    m["C"] = {{1.0, 0.0}};
    m["c"] = {0.2, 0.1};
    m["Q"] = {{1e-4, 0.0}, {0.0, 1e-4}};
    m["R"] = {{1e-2}};
    m["P0"] = {{1.0, 0.0}, {0.0, 1.0}};
    m["x0"] = {0.0, 0.0};
    m["horizon"] = 10;
    write("model.json", m.dump(2));
  }
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

class CliColumns : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cli_missing()) GTEST_SKIP() << "the bomhe command is not built";
    fixture();
  }
};

TEST_F(CliColumns, ValidateWithColumnsEqualsTheCanonicalRecord) {
  const Outcome a = bomhe("validate --record canonical.csv --model model.json --json a.json");
  ASSERT_EQ(a.status, 0) << a.err;
  const Outcome b =
      bomhe("validate --record own.csv --columns t=t_s,u=u_V,y=y_V --model model.json --json b.json");
  ASSERT_EQ(b.status, 0) << b.err;
  const auto ja = nlohmann::json::parse(slurp(work_dir() / "a.json"));
  const auto jb = nlohmann::json::parse(slurp(work_dir() / "b.json"));
  for (const char* key : {"fit_percent", "one_step_rms", "simulation_rms", "whiteness_fraction_inside"}) {
    ASSERT_EQ(jb[key].size(), 1u) << key;
    EXPECT_NEAR(jb[key][0].get<double>(), ja[key][0].get<double>(), 1e-12) << key;
  }
  // The true model on its own record: the one-step RMS is about the measurement noise (0.1).
  EXPECT_NEAR(ja["one_step_rms"][0].get<double>(), 0.1, 0.03);
  EXPECT_GT(ja["fit_percent"][0].get<double>(), 80.0);
}

TEST_F(CliColumns, ValidateWithoutColumnsRefusesTheBenchmarkNames) {
  const Outcome r = bomhe("validate --record own.csv --model model.json --json bad.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("own.csv"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(work_dir() / "bad.json"));
}

TEST_F(CliColumns, ValidateColumnsNamingAnAbsentColumnIsExit2) {
  const Outcome r =
      bomhe("validate --record own.csv --columns t=t_s,u=u_V,y=level --model model.json --json bad.json");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("level"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--columns"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(work_dir() / "bad.json"));
}

// The simulated outputs from the full record, the inputs-only record and the mapped records agree,
// and equal the library's noise-free simulation from the model file's x0.
TEST_F(CliColumns, SimulateOnInputsOnlyAndMappedRecords) {
  const Fixture& f = fixture();
  ASSERT_EQ(bomhe("simulate --model model.json --record canonical.csv -o s_full.csv").status, 0);
  const Outcome only = bomhe("simulate --model model.json --record inputs.csv -o s_inputs.csv");
  ASSERT_EQ(only.status, 0) << only.err;
  const Outcome mapped =
      bomhe("simulate --model model.json --record own.csv --columns t=t_s,u=u_V,y=y_V -o s_own.csv");
  ASSERT_EQ(mapped.status, 0) << mapped.err;
  const Outcome mapped_inputs =
      bomhe("simulate --model model.json --record inputs_own.csv --columns t=t_s,u=u_V -o s_inputs_own.csv");
  ASSERT_EQ(mapped_inputs.status, 0) << mapped_inputs.err;

  const Record expected = simulate(f.model, f.record.u, Vec::Zero(2), Mat::Zero(2, 2), Mat::Zero(1, 1), 1);
  for (const char* file : {"s_full.csv", "s_inputs.csv", "s_own.csv", "s_inputs_own.csv"}) {
    const Record s = io::read_record_csv((work_dir() / file).string());
    ASSERT_EQ(s.samples(), f.record.samples()) << file;
    ASSERT_EQ(s.ny(), 1) << file;
    EXPECT_LT((s.y - expected.y).cwiseAbs().maxCoeff(), 1e-9) << file;
    EXPECT_LT((s.t - f.record.t).cwiseAbs().maxCoeff(), 1e-9) << file;
    EXPECT_LT((s.u - f.record.u).cwiseAbs().maxCoeff(), 1e-12) << file;
  }
}

TEST_F(CliColumns, SimulateInputsOnlyBadRecordsAreExit2) {
  // A non-number in a u cell: the message names the file, the line and the file's own column.
  write("bad_inputs.csv", "t_s,u_V\n0,1\n4,abc\n");
  Outcome r = bomhe("simulate --model model.json --record bad_inputs.csv --columns t=t_s,u=u_V -o bad.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("bad_inputs.csv:3"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("u_V"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(work_dir() / "bad.csv"));
  // A wrong number of inputs for the model.
  write("two_inputs.csv", "t,u1,u2\n0,1,2\n1,1,2\n");
  r = bomhe("simulate --model model.json --record two_inputs.csv -o bad.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("two_inputs.csv"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(work_dir() / "bad.csv"));
  // An unknown column in an unmapped record is still refused.
  write("odd.csv", "t,u1,volts\n0,1,2\n1,1,2\n");
  r = bomhe("simulate --model model.json --record odd.csv -o bad.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("volts"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(work_dir() / "bad.csv"));
  // --columns without --record.
  r = bomhe("simulate --system leak --columns t=t_s,u=u_V -o bad.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_FALSE(fs::exists(work_dir() / "bad.csv"));
}

}  // namespace
