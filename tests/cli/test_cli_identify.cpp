// bomhe identify end to end (the built binary): a record with its own column names (--columns),
// the model file it writes used by estimate and learn, the bad inputs (exit 2, one line, no file),
// and the real Cascaded Tanks records (skipped when ../shared/data/real is absent).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <complex>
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
  struct Bad {
    std::string args, fragment;
  };
  const std::vector<Bad> cases = {
      {"--record rec.csv " + kColumns + " --order 20", "order 20 is too large for 15 block rows"},
      {"--record rec.csv " + kColumns + " --order 0", "--order: expected auto or a positive integer"},
      {"--record rec.csv " + kColumns + " --block-rows 200",
       "too few samples for 200 block rows: 1000 samples"},
      {"--record const.csv " + kColumns, "input u1 is constant"},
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

// Missing outputs (empty cells) are accepted: isolated samples and runs of gaps; the model is that
// of the complete record to the noise level.
TEST_F(CliIdentify, MissingSamplesAreAccepted) {
  write("full.csv", own_record(3000));
  std::string text = own_record(3000);
  // Blank the output (4th field) of samples 40, 41, 700..739 and 2000..2004.
  std::istringstream in(text);
  std::ostringstream out;
  std::string line;
  std::getline(in, line);
  out << line << "\n";
  for (int k = 0; std::getline(in, line); ++k) {
    if (k == 40 || k == 41 || (k >= 700 && k < 740) || (k >= 2000 && k < 2005)) {
      std::vector<std::string> f;
      std::stringstream ls(line);
      std::string cell;
      while (std::getline(ls, cell, ',')) f.push_back(cell);
      line = f[0] + "," + f[1] + "," + f[2] + ",," + f[4];
    }
    out << line << "\n";
  }
  write("gaps.csv", out.str());
  const Outcome a = bomhe("identify --record full.csv " + kColumns + " --order 2 -o full.json");
  ASSERT_EQ(a.status, 0) << a.err;
  const Outcome b = bomhe("identify --record gaps.csv " + kColumns + " --order 2 -o gaps.json");
  ASSERT_EQ(b.status, 0) << b.err;
  const bomhe::io::ModelFile mf = bomhe::io::read_model_json((work_dir() / "full.json").string());
  const bomhe::io::ModelFile mg = bomhe::io::read_model_json((work_dir() / "gaps.json").string());
  const Mat I = Mat::Identity(2, 2);
  const double g_true = (kC * (I - kA).inverse() * kB)(0);
  for (const auto* m : {&mf, &mg}) {
    const double g = (m->model->C() * (I - m->model->A()).inverse() * m->model->B())(0);
    EXPECT_NEAR(g, g_true, 0.02 * std::abs(g_true));
  }
  const Eigen::VectorXcd ef = mf.model->A().eigenvalues(), eg = mg.model->A().eigenvalues();
  EXPECT_LT(std::abs(ef.prod() - eg.prod()) + std::abs(ef.sum() - eg.sum()), 2e-2);
  // The automatic order too, and validate / estimate on the record with gaps.
  const Outcome c = bomhe("identify --record gaps.csv " + kColumns + " -o auto.json");
  ASSERT_EQ(c.status, 0) << c.err;
  EXPECT_NE(c.out.find("order n = 2 (auto"), std::string::npos) << c.out;
  EXPECT_EQ(bomhe("validate --record gaps.csv " + kColumns + " --model auto.json").status, 0);
}

// The feedthrough warning compares like with like (the free-run fits with and without a direct term
// on the same data): it fires for a plant with a feedthrough and not for one without. The plant is
// slow; driven by a band-limited multisine, SLICOT's D and B trade off (its D read up to 139 % of the
// output range without any feedthrough), and a feedthrough cannot be told from a fast state there
// (u_k ≈ u_{k−1}); driven by white noise it can.
std::string feedthrough_record(double D, std::uint64_t seed, bool band_limited) {
  bomhe::Rng rng(seed);
  const int T = 1024;
  Vec phase(20);
  for (int i = 0; i < 20; ++i) phase[i] = 2 * M_PI * rng.uniform();
  double x1 = 0.0, x2 = 0.0;
  std::ostringstream os;
  os.precision(17);
  os << "time,volts_in,level\n";
  for (int k = 0; k < T; ++k) {
    double u = 0.0;
    for (int i = 0; i < 20; ++i) u += std::cos(2 * M_PI * (i + 1) * k / T + phase[i]);
    u = 1.0 + 0.5 * (band_limited ? u / std::sqrt(20.0) : rng.normal());
    os << k << ',' << u << ',' << x2 + D * u + 0.02 * rng.normal() << "\n";
    const double n1 = 0.96 * x1 + 0.04 * u + 0.002 * rng.normal();
    x2 = 0.05 * x1 + 0.9 * x2 + 0.002 * rng.normal();
    x1 = n1;
  }
  return os.str();
}

TEST_F(CliIdentify, FeedthroughWarningComparesLikeWithLike) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    for (bool band_limited : {true, false}) {
      write("ft0.csv", feedthrough_record(0.0, seed, band_limited));
      const Outcome none = bomhe("identify --record ft0.csv " + kColumns + " -o ft0.json");
      ASSERT_EQ(none.status, 0) << none.err;
      EXPECT_EQ(none.err.find("feedthrough"), std::string::npos)
          << "seed " << seed << (band_limited ? ", multisine: " : ", white: ") << none.err;
    }
    write("ft1.csv", feedthrough_record(0.3, seed, false));
    const Outcome some = bomhe("identify --record ft1.csv " + kColumns + " -o ft1.json");
    ASSERT_EQ(some.status, 0) << some.err;
    EXPECT_NE(some.err.find("the record suggests a direct feedthrough"), std::string::npos)
        << "seed " << seed << ": " << some.err;
  }
}

// --method: SLICOT gives moesp and n4sid the same A and C (docs/identification.md); identify says so
// and writes the same model.
TEST_F(CliIdentify, MoespAndN4sidShareTheModelAndSaySo) {
  write("rec.csv", own_record(2000));
  const Outcome a = bomhe("identify --record rec.csv " + kColumns + " --order 2 --method moesp -o mo.json");
  const Outcome b = bomhe("identify --record rec.csv " + kColumns + " --order 2 --method n4sid -o n4.json");
  ASSERT_EQ(a.status, 0) << a.err;
  ASSERT_EQ(b.status, 0) << b.err;
  EXPECT_NE(b.out.find("note: SLICOT weights its N4SID projection as MOESP does"), std::string::npos)
      << b.out;
  const bomhe::io::ModelFile ma = bomhe::io::read_model_json((work_dir() / "mo.json").string());
  const bomhe::io::ModelFile mb = bomhe::io::read_model_json((work_dir() / "n4.json").string());
  const Mat I = Mat::Identity(2, 2);
  for (double w : {0.1, 0.7, 2.0}) {
    const std::complex<double> z = std::polar(1.0, w);
    const auto tf = [&](const bomhe::LinearModel& m) {
      const Eigen::MatrixXcd M = z * Eigen::MatrixXcd::Identity(2, 2) - m.A().cast<std::complex<double>>();
      return (m.C().cast<std::complex<double>>() * M.inverse() * m.B().cast<std::complex<double>>())(0);
    };
    EXPECT_LT(std::abs(tf(*ma.model) - tf(*mb.model)), 1e-9 * std::abs(tf(*ma.model)));
  }
  (void)I;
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
      // The held-out order is not the one-state model the largest singular-value gap gave (1.089 V),
      // and it simulates at the published best linear approximation (0.757 V, within 2 %).
      EXPECT_NE(r.out.find("held-out free-run error by order (identified on samples 1..683"),
                std::string::npos)
          << r.out;
      EXPECT_GE(n, 2);
      EXPECT_LE(rms, 1.02 * 0.757);
      // No physical feedthrough: the like-with-like check stays quiet (SLICOT's D read 290 % of the
      // output range).
      EXPECT_EQ(r.err.find("feedthrough"), std::string::npos) << r.err;
    }
    std::printf(
        "Cascaded Tanks, order %s (n = %d): free-run simulation RMS on the validation record %.4f V\n", order,
        n, rms);
  }
}

}  // namespace
