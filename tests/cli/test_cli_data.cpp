// The data jobs of the bomhe command end to end (docs/data-jobs.md): validate, the estimate file's
// yhat/ypred/var_x columns and --smooth, simulate --model --record, --x0/--P0 and the diffuse prior.
// Each checked against the library's Kalman filter / RTS smoother or a hand-written loop.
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
#include "bomhe/solvers/filter/kalman.hpp"
#include "io/plot.hpp"
#include "io/record_csv.hpp"
#include "support/cli_test.hpp"

namespace {

namespace fs = std::filesystem;
using namespace bomhe;

// A CSV table: header names and one row per sample.
struct Table {
  std::vector<std::string> names;
  Mat values;  // samples x columns
  // The numbered block `prefix1..prefixN` as an N x samples matrix.
  Mat block(const std::string& prefix) const {
    std::vector<int> cols;
    for (int i = 1;; ++i) {
      const auto it = std::find(names.begin(), names.end(), prefix + std::to_string(i));
      if (it == names.end()) break;
      cols.push_back(static_cast<int>(it - names.begin()));
    }
    Mat m(cols.size(), values.rows());
    for (std::size_t i = 0; i < cols.size(); ++i)
      m.row(static_cast<Eigen::Index>(i)) = values.col(cols[i]).transpose();
    return m;
  }
};

Table read_csv_table(const std::string& name) {
  std::ifstream in(work_dir() / name);
  Table t;
  std::string line, cell;
  std::getline(in, line);
  std::stringstream hs(line);
  while (std::getline(hs, cell, ',')) t.names.push_back(cell);
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream ss(line);
    while (std::getline(ss, cell, ',')) row.push_back(std::strtod(cell.c_str(), nullptr));
    rows.push_back(row);
  }
  t.values.resize(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(t.names.size()));
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t j = 0; j < rows[i].size(); ++j)
      t.values(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = rows[i][j];
  return t;
}

double max_abs_diff(const Mat& a, const Mat& b) {
  EXPECT_EQ(a.rows(), b.rows());
  EXPECT_EQ(a.cols(), b.cols());
  if (a.rows() != b.rows() || a.cols() != b.cols()) return INFINITY;
  return (a - b).cwiseAbs().maxCoeff();
}

// A 2-state SISO model with C not a selection (so yhat = C x̂ is a real check).
const char* kModel = R"({"A": [[0.9, 0.2], [-0.1, 0.7]], "B": [[0.5], [1.0]], "C": [[1.0, 0.3]],
  "Q": [0.04, 0.02], "R": 0.1, "P0": 1, "x0": [2, -1], "horizon": 8})";

LinearModel model_of_kModel() {
  Mat A(2, 2), B(2, 1), C(1, 2);
  A << 0.9, 0.2, -0.1, 0.7;
  B << 0.5, 1.0;
  C << 1.0, 0.3;
  return LinearModel(A, B, C);
}

// t,u1,y1 with a seeded input; y1 is ignored by simulate.
void write_inputs(const std::string& name, int n) {
  std::string s = "t,u1,y1\n";
  for (int k = 0; k < n; ++k)
    s += std::to_string(0.5 * k) + "," + std::to_string(std::sin(0.3 * k) + (k % 7 == 0)) + ",0\n";
  write(name, s);
}

class CliData : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cli_missing()) GTEST_SKIP() << "the bomhe binary is not built";
    write("m.json", kModel);
    write_inputs("inputs.csv", 150);
  }
};

TEST_F(CliData, SimulateAModelFileOnInputsIsSeededAndNoiseFreeWithoutNoise) {
  EXPECT_EQ(bomhe("validate --help").status, 0);
  ASSERT_EQ(bomhe("simulate --model m.json --record inputs.csv -o clean.csv").status, 0);
  const Record inputs = io::read_record_csv((work_dir() / "inputs.csv").string());
  const Record clean = io::read_record_csv((work_dir() / "clean.csv").string());
  ASSERT_EQ(clean.samples(), 150);
  EXPECT_EQ(clean.t, inputs.t);
  // A hand-written free run from the model file's x0.
  const LinearModel m = model_of_kModel();
  Vec x = (Vec(2) << 2, -1).finished();
  for (int k = 0; k < 150; ++k) {
    EXPECT_NEAR(clean.y(0, k), (m.C() * x)(0), 1e-12) << k;
    EXPECT_NEAR(clean.x(1, k), x[1], 1e-12) << k;
    x = m.A() * x + m.B() * inputs.u.col(k);
  }
  ASSERT_EQ(bomhe("simulate --model m.json --record inputs.csv --noise --seed 4 -o a.csv").status, 0);
  ASSERT_EQ(bomhe("simulate --model m.json --record inputs.csv --noise --seed 4 -o b.csv").status, 0);
  ASSERT_EQ(bomhe("simulate --model m.json --record inputs.csv --noise --seed 5 -o c.csv").status, 0);
  EXPECT_EQ(slurp(work_dir() / "a.csv"), slurp(work_dir() / "b.csv"));
  EXPECT_NE(slurp(work_dir() / "a.csv"), slurp(work_dir() / "c.csv"));
  EXPECT_NE(slurp(work_dir() / "a.csv"), slurp(work_dir() / "clean.csv"));
  EXPECT_EQ(bomhe("simulate --model m.json -o d.csv").status, 2);  // --record missing
  EXPECT_EQ(bomhe("simulate --model m.json --record inputs.csv --system leak -o d.csv").status, 2);
  EXPECT_FALSE(fs::exists(work_dir() / "d.csv"));
}

TEST_F(CliData, EstimateWritesYhatYpredAndVarXAsTheKalmanFilter) {
  ASSERT_EQ(bomhe("simulate --model m.json --record inputs.csv --noise --seed 2 -o rec.csv").status, 0);
  const Record rec = io::read_record_csv((work_dir() / "rec.csv").string());
  const LinearModel m = model_of_kModel();
  const Vec x0 = (Vec(2) << 0.5, 0.25).finished();
  const KalmanOptions k{Vec((Vec(2) << 0.04, 0.02).finished()).asDiagonal(), 0.1 * Mat::Identity(1, 1),
                        Mat::Identity(2, 2), x0};
  const KalmanResult kf = kalman_filter(m, rec.u, rec.y, k);
  const SmootherResult rts = rts_smoother(m, rec.u, rec.y, k);
  Mat var(2, rec.samples());
  for (int i = 0; i < rec.samples(); ++i) var.col(i) = kf.P_filtered[static_cast<std::size_t>(i)].diagonal();

  for (const std::string method : {"mhe", "kf"}) {
    const Outcome r = bomhe("estimate --record rec.csv --model m.json --method " + method +
                            " --x0 0.5,0.25 --smooth -o est_" + method + ".csv");
    ASSERT_EQ(r.status, 0) << r.err;
    const Table t = read_csv_table("est_" + method + ".csv");
    const Mat xhat = t.block("xhat");
    EXPECT_LT(max_abs_diff(xhat, kf.x_filtered), 1e-9) << method;
    EXPECT_LT(max_abs_diff(t.block("yhat"), m.C() * xhat), 1e-12) << method;
    EXPECT_LT(max_abs_diff(t.block("ypred"), m.C() * kf.x_predicted), 1e-9) << method;
    EXPECT_LT(max_abs_diff(t.block("var_x"), var), 1e-9) << method;
    EXPECT_LT(max_abs_diff(t.block("xsmooth"), rts.x_smoothed), 1e-9) << method;
    // The smoothed outputs C x̂_{t|T}, beside the states.
    EXPECT_LT(max_abs_diff(t.block("ysmooth"), m.C() * rts.x_smoothed), 1e-9) << method;
  }
  // --x0 model is the model file's x0; the default estimates x0 for the record instead.
  ASSERT_EQ(bomhe("estimate --record rec.csv --model m.json --method kf --x0 model -o model_x0.csv").status,
            0);
  const Mat x_model = read_csv_table("model_x0.csv").block("xhat");
  const KalmanResult kf_model =
      kalman_filter(m, rec.u, rec.y, KalmanOptions{k.Q, k.R, k.P0, Vec((Vec(2) << 2, -1).finished())});
  EXPECT_LT(max_abs_diff(x_model, kf_model.x_filtered), 1e-9);
  ASSERT_EQ(bomhe("estimate --record rec.csv --model m.json --method kf -o default.csv").status, 0);
  EXPECT_GT(max_abs_diff(read_csv_table("default.csv").block("xhat"), x_model), 1e-6);
}

TEST_F(CliData, ValidateWritesTheMetricsAndTheTrueModelFitsWell) {
  ASSERT_EQ(bomhe("simulate --model m.json --record inputs.csv --noise --seed 3 -o val.csv").status, 0);
  const Outcome r = bomhe("validate --record val.csv --model m.json --json v.json --figures figs");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("fit %"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("log-likelihood"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(slurp(work_dir() / "v.json"));
  for (const char* key : {"fit_percent", "one_step_rms", "simulation_rms", "whiteness_fraction_inside",
                          "cross_correlation_fraction_inside"}) {
    ASSERT_TRUE(j.contains(key)) << key;
    ASSERT_EQ(j[key].size(), 1u) << key;
  }
  EXPECT_GT(j["fit_percent"][0].get<double>(), 50.0);
  EXPECT_LT(j["one_step_rms"][0].get<double>(), j["simulation_rms"][0].get<double>());
  EXPECT_GE(j["whiteness_fraction_inside"][0].get<double>(), 0.8);
  EXPECT_TRUE(j["log_likelihood"].is_number());
  if (io::gnuplot_available()) {
    EXPECT_GT(fs::file_size(work_dir() / "figs" / "validation.svg"), 1000u);
  }

  // A wrong model fits worse.
  write("wrong.json", R"({"A": [[0.3, 0], [0, 0.3]], "B": [[0.5], [1.0]], "C": [[1.0, 0.3]],
    "Q": [0.04, 0.02], "R": 0.1, "P0": 1})");
  ASSERT_EQ(bomhe("validate --record val.csv --model wrong.json --json w.json").status, 0);
  const auto w = nlohmann::json::parse(slurp(work_dir() / "w.json"));
  EXPECT_LT(w["fit_percent"][0].get<double>(), j["fit_percent"][0].get<double>());
}

TEST_F(CliData, DiffusePriorInTheModelFileEqualsTheOption) {
  ASSERT_EQ(bomhe("simulate --model m.json --record inputs.csv --noise --seed 6 -o rec.csv").status, 0);
  std::string diffuse = kModel;
  diffuse.replace(diffuse.find("\"P0\": 1"), 7, "\"P0\": \"diffuse\"");
  write("diffuse.json", diffuse);
  ASSERT_EQ(bomhe("estimate --record rec.csv --model diffuse.json --method kf -o a.csv").status, 0);
  ASSERT_EQ(bomhe("estimate --record rec.csv --model m.json --method kf --P0 diffuse -o b.csv").status, 0);
  EXPECT_EQ(slurp(work_dir() / "a.csv"), slurp(work_dir() / "b.csv"));
  const Outcome v = bomhe("validate --record rec.csv --model diffuse.json --json d.json");
  ASSERT_EQ(v.status, 0) << v.err;
  EXPECT_GT(nlohmann::json::parse(slurp(work_dir() / "d.json"))["diffuse_samples"].get<int>(), 0);
}

// validate prints and writes the parameter count, AIC and BIC, in the full Gaussian convention of its
// log-likelihood: AIC = −2 log L + 2 p, BIC = −2 log L + p log N.
TEST_F(CliData, ValidateWritesParametersAicAndBic) {
  ASSERT_EQ(bomhe("simulate --model m.json --record inputs.csv --noise --seed 3 -o val.csv").status, 0);
  const Outcome r = bomhe("validate --record val.csv --model m.json --json v.json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("AIC"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("BIC"), std::string::npos) << r.out;
  const auto j = nlohmann::json::parse(slurp(work_dir() / "v.json"));
  ASSERT_TRUE(j.contains("parameters") && j.contains("aic") && j.contains("bic") &&
              j.contains("observations"));
  // n (2l + m) = 2 (2 + 1) for A, C, B and the predictor gain, + n for the x0 estimated for the record.
  EXPECT_EQ(j["parameters"].get<int>(), 8);
  EXPECT_EQ(j["observations"].get<int>(), 150);
  const double ll = j["log_likelihood"].get<double>();
  EXPECT_NEAR(j["aic"].get<double>(), -2.0 * ll + 2.0 * 8, 1e-9 * std::abs(ll));
  EXPECT_NEAR(j["bic"].get<double>(), -2.0 * ll + 8 * std::log(150.0), 1e-9 * std::abs(ll));
  // The given x0 is not a parameter of the record.
  ASSERT_EQ(bomhe("validate --record val.csv --model m.json --x0 model --json g.json").status, 0);
  EXPECT_EQ(nlohmann::json::parse(slurp(work_dir() / "g.json"))["parameters"].get<int>(), 6);
}

// learn's summary and result use the same likelihood convention as validate (½ log 2π included), with
// the parameter count (the free θ entries), AIC and BIC: validate on the learn result, with its x0 and
// P0, gives the result's log-likelihood.
TEST_F(CliData, LearnReportsTheLikelihoodAsValidateDoes) {
  ASSERT_EQ(bomhe("simulate --model m.json --record inputs.csv --noise --seed 8 -o rec.csv").status, 0);
  write("spec.json", R"({"base": "m.json", "free": "nonzeros_of_A", "bounds": [-2, 2],
    "objective": "likelihood", "budget": 12, "refine": false, "seed": 2})");
  const Outcome l = bomhe("learn --quiet --record rec.csv --spec spec.json -o res.json");
  ASSERT_EQ(l.status, 0) << l.err;
  const auto res = nlohmann::json::parse(slurp(work_dir() / "res.json"));
  ASSERT_TRUE(res.contains("likelihood")) << res.dump().substr(0, 400);
  const auto& lk = res["likelihood"];
  const double constant = 0.5 * std::log(2 * M_PI) * 150;
  EXPECT_NEAR(res["objective_constant"].get<double>(), constant, 1e-9);
  EXPECT_EQ(lk["parameters"].get<int>(), 4);  // the nonzeros of A
  EXPECT_EQ(lk["observations"].get<int>(), 150);
  const double ll = lk["log_likelihood"].get<double>();
  EXPECT_NEAR(ll, -(res["final"]["value"].get<double>() + constant), 1e-9 * std::abs(ll));
  EXPECT_NEAR(lk["aic"].get<double>(), -2 * ll + 2 * 4, 1e-9 * std::abs(ll));
  EXPECT_NEAR(lk["bic"].get<double>(), -2 * ll + 4 * std::log(150.0), 1e-9 * std::abs(ll));
  // The summary prints −log L in the same convention.
  char best[64];
  std::snprintf(best, sizeof best, "BO best %.6g", res["bo"]["value"].get<double>() + constant);
  EXPECT_NE(l.out.find(best), std::string::npos) << l.out;
  EXPECT_NE(l.out.find("final model: log-likelihood"), std::string::npos) << l.out;
  // validate: the same number, and the θ count as its parameters.
  const Outcome v = bomhe("validate --record rec.csv --model res.json --x0 model --P0 model --json v.json");
  ASSERT_EQ(v.status, 0) << v.err;
  const auto vj = nlohmann::json::parse(slurp(work_dir() / "v.json"));
  EXPECT_NEAR(vj["log_likelihood"].get<double>(), ll, 1e-9 * std::abs(ll));
  EXPECT_EQ(vj["parameters"].get<int>(), 4);
  EXPECT_NEAR(vj["aic"].get<double>(), lk["aic"].get<double>(), 1e-9 * std::abs(ll));
}

// A filter that breaks down on valid input is a numerical failure: exit 1 with the reason, not 2
// (bad input). Here the state overflows (a mode growing as 1e6^k that the output does not see).
TEST_F(CliData, NumericalFailureIsExitOne) {
  ASSERT_EQ(bomhe("simulate --model m.json --record inputs.csv -o rec.csv").status, 0);
  write("blowup.json", R"({"A": [[1e6, 0], [0, 0.5]], "B": [[1.0], [1.0]], "C": [[0.0, 1.0]],
    "Q": 1, "R": 1, "P0": 1, "x0": [1, 0]})");
  const Outcome r = bomhe("estimate --record rec.csv --model blowup.json --method kf --x0 model -o out.csv");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("numerical failure"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(work_dir() / "out.csv"));
}

void expect_bad(const std::string& args, const std::string& needle, const std::string& output) {
  fs::remove(work_dir() / output);
  const Outcome r = bomhe(args);
  EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << args << "\nstderr: " << r.err;
  EXPECT_FALSE(fs::exists(work_dir() / output)) << args;
}

TEST_F(CliData, BadX0AndP0AreNamed) {
  ASSERT_EQ(bomhe("simulate --model m.json --record inputs.csv -o rec.csv").status, 0);
  for (const std::string cmd : {"estimate --record rec.csv --model m.json -o out.csv",
                                "validate --record rec.csv --model m.json --json out.csv"}) {
    expect_bad(cmd + " --x0 1,2,3", "--x0", "out.csv");
    expect_bad(cmd + " --x0 abc", "--x0", "out.csv");
    expect_bad(cmd + " --x0 1,", "--x0", "out.csv");
    expect_bad(cmd + " --P0 -1", "--P0", "out.csv");
    expect_bad(cmd + " --P0 1,0", "--P0", "out.csv");
    expect_bad(cmd + " --P0 1,2,3", "--P0", "out.csv");
    expect_bad(cmd + " --P0 wide", "--P0", "out.csv");
  }
  write("badp0.json", R"({"A": [[1]], "C": [[1]], "Q": 1, "R": 1, "P0": "wide"})");
  expect_bad("validate --record rec.csv --model badp0.json", "field 'P0'", "none");
  expect_bad("estimate --record rec.csv --model m.json --method mhe --bounds 0,1 --smooth -o out.csv",
             "--smooth", "out.csv");
}

}  // namespace
