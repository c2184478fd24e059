// bomhe identify end to end (the built binary): a record with its own column names (--columns),
// the model file it writes used by estimate and learn, the bad inputs (exit 2, one line, no file),
// and the real Cascaded Tanks records (skipped when ../shared/data/real is absent).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "bomhe/models/random.hpp"
#include "io/model_json.hpp"
#include "io/record_csv.hpp"
#include "support/cli_test.hpp"

namespace {

namespace fs = std::filesystem;
using bomhe::Mat;
using bomhe::Vec;

// A SISO record of x+ = A x + B u + K e, y = C x + e + 3 (an output offset), written with the
// column names k,time,volts_in,level,note (k and note are not data).
const Mat kA = (Mat(2, 2) << 1.5, -0.7, 1.0, 0.0).finished();
const Mat kB = (Mat(2, 1) << 1.0, 0.0).finished();
const Mat kC = (Mat(1, 2) << 1.0, 0.5).finished();
const Mat kK = (Mat(2, 1) << 0.6, 0.2).finished();

std::string own_record(int T, bool constant_input = false, int nan_at = -1) {
  bomhe::Rng rng(5);
  Vec x = Vec::Zero(2);
  std::ostringstream os;
  os.precision(17);
  os << "k,time,volts_in,level,note\n";
  for (int k = 0; k < T; ++k) {
    const double u = constant_input ? 1.0 : 2.0 + rng.normal(), e = 0.05 * rng.normal();
    const double y = (kC * x)(0) + e + 3.0;
    os << k << ',' << 0.5 * k << ',' << u << ',';
    if (k == nan_at)
      os << "";
    else
      os << y;
    os << ",n/a\n";
    x = kA * x + kB * Vec::Constant(1, u) + kK * Vec::Constant(1, e);
  }
  return os.str();
}

const std::string kColumns = "--columns t=time,u=volts_in,y=level";

double spectral_radius(const Mat& A) { return A.eigenvalues().cwiseAbs().maxCoeff(); }

class CliIdentify : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cli_missing()) GTEST_SKIP() << "the bomhe binary is not built";
  }
};

TEST_F(CliIdentify, ModelFileForEstimateAndLearn) {
  write("rec.csv", own_record(3000));
  Outcome r = bomhe("identify --record rec.csv " + kColumns + " -o m.json --figure sv.svg");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("order n = 2 (auto"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("singular values: "), std::string::npos) << r.out;
  const bomhe::io::ModelFile m = bomhe::io::read_model_json((work_dir() / "m.json").string());
  ASSERT_EQ(m.model->nx(), 2);
  // Same eigenvalues as the true A (0.75 +- 0.37i) and the same steady-state gain from u to y.
  const Eigen::VectorXcd ei = m.model->A().eigenvalues(), et = kA.eigenvalues();
  const double d1 = std::abs(ei(0) - et(0)) + std::abs(ei(1) - et(1)),
               d2 = std::abs(ei(0) - et(1)) + std::abs(ei(1) - et(0));
  EXPECT_LT(std::min(d1, d2), 2e-2) << ei.transpose();
  const Mat I = Mat::Identity(2, 2);
  const double g_true = (kC * (I - kA).inverse() * kB)(0);
  const double g_id = (m.model->C() * (I - m.model->A()).inverse() * m.model->B())(0);
  EXPECT_NEAR(g_id, g_true, 0.02 * std::abs(g_true));
  // The output offset 3 is carried by c: the steady state for u = 2 (the input mean) gives y = 3 + 2 g.
  const Vec xs = (I - m.model->A()).inverse() * (m.model->B() * Vec::Constant(1, 2.0) + m.model->c());
  EXPECT_NEAR((m.model->C() * xs)(0), 3.0 + 2.0 * g_true, 0.05);
  if (fs::exists(work_dir() / "sv.svg")) {
    EXPECT_NE(slurp(work_dir() / "sv.svg").find("<svg"), std::string::npos);
  }

  r = bomhe("estimate --record rec.csv " + kColumns + " --model m.json --method kf -o est.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(work_dir() / "est.csv"));

  // learn accepts it as its base, with the spec's own column map.
  std::ofstream(work_dir() / "short.csv") << own_record(200);
  write("learn.json", R"({"base": "m.json", "free": "nonzeros_of_A", "bounds": [-2, 2], "budget": 3,
    "initial_points": 2, "refine": false, "seed": 1,
    "columns": {"t": "time", "u": ["volts_in"], "y": "level"}})");
  r = bomhe("learn --quiet --record short.csv --spec learn.json -o result.json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(work_dir() / "result.json"));
}

// "initial": "subspace": the record's identified model, in canonical form, is the first design point
// and centres the box. The base gives only the order and shapes, so an unobservable one is fine.
TEST_F(CliIdentify, LearnStartsFromTheSubspaceModel) {
  write("rec_s.csv", own_record(400));
  // A 2-state base whose second state is invisible (C = [1 0], A diagonal): not observable.
  write("base_s.json", R"({"A": [[0.5, 0], [0, 0.5]], "B": [[1], [0]], "C": [[1, 0]], "Q": 1, "R": 1,
    "P0": 1, "x0": [0, 0]})");
  write("spec_s.json", R"({"base": "base_s.json", "free": "observable-canonical", "initial": "subspace",
    "objective": "likelihood", "offset": true, "budget": 12, "refine": false, "seed": 1,
    "columns": {"t": "time", "u": ["volts_in"], "y": "level"}})");
  Outcome r = bomhe("learn --quiet --record rec_s.csv --spec spec_s.json -o res_s.json --checkpoint s.jsonl");
  ASSERT_EQ(r.status, 0) << r.err;
  // The first evaluation is the identified model (A's canonical row ≈ the true characteristic
  // polynomial's (−0.7, 1.5)): feasible, finite, and better than every Latin-hypercube point of the
  // design around it.
  std::ifstream cp(work_dir() / "s.jsonl");
  std::string line;
  std::getline(cp, line);  // header
  std::vector<nlohmann::json> records;
  while (std::getline(cp, line)) records.push_back(nlohmann::json::parse(line));
  ASSERT_EQ(records.size(), 12u);
  const auto& e0 = records[0];
  ASSERT_TRUE(e0["finite"].get<bool>()) << e0.dump();
  EXPECT_NEAR(e0["theta"][0].get<double>(), -0.7, 0.02) << e0.dump();
  EXPECT_NEAR(e0["theta"][1].get<double>(), 1.5, 0.02) << e0.dump();
  for (std::size_t i = 1; i < 10; ++i) {
    if (records[i]["finite"].get<bool>()) {
      EXPECT_LT(e0["value"].get<double>(), records[i]["value"].get<double>()) << i;
    }
  }
  const auto res = nlohmann::json::parse(slurp(work_dir() / "res_s.json"));
  EXPECT_LE(res["bo"]["value"].get<double>(), e0["value"].get<double>());
  // initial_theta cannot go with it: the canonical layout is known only after identification.
  write("spec_t.json", R"({"base": "base_s.json", "free": "observable-canonical", "initial": "subspace",
    "objective": "likelihood", "initial_theta": [[0, 0, 0, 0]], "budget": 3})");
  r = bomhe("learn --quiet --record rec_s.csv " + kColumns + " --spec spec_t.json -o res_t.json");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_NE(r.err.find("'initial_theta'"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(work_dir() / "res_t.json"));
}

TEST_F(CliIdentify, BadInputExitsTwoWithoutOutput) {
  write("rec.csv", own_record(1000));
  write("const.csv", own_record(1000, true));
  write("nan.csv", own_record(1000, false, 40));
  struct Bad {
    std::string args, fragment;
  };
  const std::vector<Bad> cases = {
      {"--record rec.csv " + kColumns + " --order 20", "order 20 is too large for 15 block rows"},
      {"--record rec.csv " + kColumns + " --order 0", "--order: expected auto or a positive integer"},
      {"--record rec.csv " + kColumns + " --block-rows 200",
       "too few samples for 200 block rows: 1000 samples"},
      {"--record const.csv " + kColumns, "input u1 is constant"},
      {"--record nan.csv " + kColumns, "y component 1 at sample 40 is NaN"},
      {"--record rec.csv --columns t=time,u=pump,y=level",
       "field 'pump': no such column (named by --columns"},
      {"--record rec.csv --columns t=time,u=volts_in", "--columns: no output column"},
      {"--record rec.csv", "field 'k': unknown column"},
  };
  for (const Bad& b : cases) {
    const Outcome r = bomhe("identify " + b.args + " -o out.json");
    EXPECT_EQ(r.status, 2) << b.args << "\n" << r.err;
    EXPECT_NE(r.err.find(b.fragment), std::string::npos) << b.args << "\n" << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(work_dir() / "out.json")) << b.args;
  }
}

TEST_F(CliIdentify, IrregularTimeStampsWarn) {
  write("irr.csv", "time,volts_in,level\n0,1,0\n1,2,1\n3,1,0\n4,0,1\n");
  write("m1.json", R"({"A": [[0.5]], "B": [[1]], "C": [[1]], "Q": 1, "R": 1, "P0": 1, "horizon": 2})");
  const Outcome r2 = bomhe("estimate --record irr.csv " + kColumns + " --model m1.json --method kf -o e.csv");
  EXPECT_EQ(r2.status, 0) << r2.err;
  EXPECT_NE(r2.err.find("irr.csv: warning: irregular time stamps (steps from 1 to 2)"), std::string::npos)
      << r2.err;
}

// Cascaded Tanks: identify on the estimation record; the model is stable and its free-run
// simulation on the validation record has a finite RMS (printed; the published best linear
// approximation reaches 0.757 V). x0 for the validation record: least squares on its first
// 100 samples (as MATLAB's compare does), computed here independently of the tool.
TEST_F(CliIdentify, CascadedTanks) {
  const fs::path real = fs::path(BOMHE_SOURCE_DIR) / ".." / "shared" / "data" / "real";
  if (!fs::exists(real / "cascaded_tanks_est.csv")) GTEST_SKIP() << "no real data at " << real;
  const std::string cols = "--columns t=t_s,u=u_V,y=y_V";
  for (const char* order : {"auto", "2"}) {
    const Outcome r = bomhe("identify --record '" + (real / "cascaded_tanks_est.csv").string() + "' " + cols +
                            " --order " + order + " -o tanks.json");
    ASSERT_EQ(r.status, 0) << r.err;
    const bomhe::io::ModelFile m = bomhe::io::read_model_json((work_dir() / "tanks.json").string());
    const bomhe::LinearModel& lm = *m.model;
    EXPECT_LT(spectral_radius(lm.A()), 1.0);
    bomhe::io::ColumnMap map = bomhe::io::parse_column_map("t=t_s,u=u_V,y=y_V");
    const bomhe::Record val = bomhe::io::read_record_csv((real / "cascaded_tanks_val.csv").string(), map);
    const int n = lm.nx(), T = val.samples();
    // Zero-state response, then the initial-state fit.
    Mat y0(1, T), O(T, n);
    Vec x = Vec::Zero(n);
    Mat Ak = Mat::Identity(n, n);
    for (int k = 0; k < T; ++k) {
      y0(0, k) = (lm.C() * x)(0);
      O.row(k) = lm.C() * Ak;
      x = lm.A() * x + lm.drive(val.u.col(k));
      Ak = lm.A() * Ak;
    }
    const int fit = 100;
    const Vec rhs = (val.y.leftCols(fit) - y0.leftCols(fit)).transpose();
    const Vec x0 = O.topRows(fit).colPivHouseholderQr().solve(rhs);
    const Vec sim = y0.row(0).transpose() + O * x0;
    const double rms = std::sqrt((val.y.row(0).transpose() - sim).squaredNorm() / T);
    EXPECT_TRUE(std::isfinite(rms));
    if (std::string(order) == "auto") {
      // The BIC order is not the one-state model the largest singular-value gap gave (1.089 V), and
      // it simulates within the published best linear approximation.
      EXPECT_NE(r.out.find("BIC of the one-step prediction errors by order: 1: "), std::string::npos)
          << r.out;
      EXPECT_GE(n, 2);
      EXPECT_LE(rms, 0.757);
    }
    std::printf(
        "Cascaded Tanks, order %s (n = %d): free-run simulation RMS on the validation record %.4f V\n", order,
        n, rms);
  }
}

}  // namespace
