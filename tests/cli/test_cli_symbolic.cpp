// A symbolic model file (docs/examples/reactor.json) is a model file like any other for the bomhe
// command: simulate --model, estimate (MHE, EKF, both smoothers) and validate, each checked against the
// library run on the built-in reactor; a typo in an expression exits 2 naming the file, the field and the
// column, and writes nothing. Skipped while the binary is not built.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bomhe/engine/full_information_smoother.hpp"
#include "bomhe/engine/model_validation.hpp"
#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "bomhe/solvers/filter/kalman.hpp"
#include "io/atomic_file.hpp"
#include "io/record_csv.hpp"
#include "support/cli_test.hpp"

// A namespace of its own: the tests of a folder are compiled in unity batches.
namespace cli_symbolic_test {
namespace {

namespace fs = std::filesystem;
using namespace bomhe;
using bomhe::test::bomhe;  // the command, not the namespace (found first from here)

const std::string kReactor = std::string(BOMHE_SOURCE_DIR) + "/docs/examples/reactor.json";

// The numbered columns prefix1..prefixN of a CSV file as an N x samples matrix.
Mat block(const std::string& file, const std::string& prefix) {
  std::ifstream in(work_dir() / file);
  std::string line, cell;
  std::getline(in, line);
  std::vector<std::string> names;
  std::stringstream hs(line);
  while (std::getline(hs, cell, ',')) names.push_back(cell);
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream ss(line);
    while (std::getline(ss, cell, ',')) row.push_back(std::strtod(cell.c_str(), nullptr));
    rows.push_back(row);
  }
  std::vector<std::size_t> cols;
  for (int i = 1;; ++i) {
    const auto it = std::find(names.begin(), names.end(), prefix + std::to_string(i));
    if (it == names.end()) break;
    cols.push_back(static_cast<std::size_t>(it - names.begin()));
  }
  Mat m(static_cast<Eigen::Index>(cols.size()), static_cast<Eigen::Index>(rows.size()));
  for (std::size_t i = 0; i < cols.size(); ++i)
    for (std::size_t k = 0; k < rows.size(); ++k)
      m(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) = rows[k][cols[i]];
  return m;
}

double max_abs_diff(const Mat& a, const Mat& b) {
  EXPECT_EQ(a.rows(), b.rows());
  EXPECT_EQ(a.cols(), b.cols());
  if (a.rows() != b.rows() || a.cols() != b.cols()) return INFINITY;
  return (a - b).cwiseAbs().maxCoeff();
}

class CliSymbolic : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cli_missing()) GTEST_SKIP() << "the bomhe binary is not built";
    if (!fs::exists(work_dir() / "rec.csv")) {
      ASSERT_EQ(bomhe("simulate --system reactor --seed 4 -o rec.csv").status, 0);
    }
  }
  const ReferenceSystem sys = reactor_system();
  Record record() const { return io::read_record_csv((work_dir() / "rec.csv").string()); }
};

TEST_F(CliSymbolic, EstimateRunsMheAndBothSmoothersAsTheBuiltInReactor) {
  const Record rec = record();
  const MheOptions o = estimator_options(sys);
  const MheResult ref = MovingHorizonEstimator(sys.model, o).run(rec);
  auto r = bomhe("estimate --record rec.csv --model '" + kReactor + "' --smooth -o mhe.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("121 SQP"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("x0 the model file's"), std::string::npos) << r.out;
  EXPECT_LT(max_abs_diff(block("mhe.csv", "xhat"), ref.x_hat), 1e-9);
  EXPECT_LT(max_abs_diff(block("mhe.csv", "ypred"), ref.y_predicted), 1e-9);
  Mat yhat(1, rec.samples());
  for (int k = 0; k < rec.samples(); ++k) yhat.col(k) = sys.model->h(ref.x_hat.col(k));
  EXPECT_LT(max_abs_diff(block("mhe.csv", "yhat"), yhat), 1e-9);
  const SmootherSolution fis = full_information_smoother(*sys.model, rec, o, ref.x_hat);
  ASSERT_TRUE(fis.success);
  EXPECT_LT(max_abs_diff(block("mhe.csv", "xsmooth"), fis.x), 1e-9);

  r = bomhe("estimate --record rec.csv --model '" + kReactor + "' --method ekf --smooth -o ekf.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  const KalmanOptions k{sys.Q, sys.R, sys.P0, sys.x0_prior};
  EXPECT_LT(max_abs_diff(block("ekf.csv", "xhat"), kalman_filter(*sys.model, rec.u, rec.y, k).x_filtered),
            1e-9);
  EXPECT_LT(max_abs_diff(block("ekf.csv", "xsmooth"), rts_smoother(*sys.model, rec.u, rec.y, k).x_smoothed),
            1e-9);

  // --x0 and the Ipopt path.
  r = bomhe("estimate --record rec.csv --model '" + kReactor + "' --x0 0.5,0.05,0 --solver ipopt -o ip.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  MheOptions oi = o;
  oi.solver = "ipopt";
  oi.x0 = sys.x0;
  EXPECT_LT(max_abs_diff(block("ip.csv", "xhat"), MovingHorizonEstimator(sys.model, oi).run(rec).x_hat),
            1e-9);
}

TEST_F(CliSymbolic, ValidateAndSimulateUseTheModelsOwnExpressions) {
  const Record rec = record();
  auto r = bomhe("validate --record rec.csv --model '" + kReactor + "' --json v.json");
  ASSERT_EQ(r.status, 0) << r.err;
  ValidationOptions vo{sys.Q, sys.R, sys.P0, false, sys.x0_prior, 25};
  const ValidationResult v = validate_model(*sys.model, rec, vo);
  const auto j = nlohmann::json::parse(io::read_text_file((work_dir() / "v.json").string()));
  EXPECT_NEAR(j["log_likelihood"].get<double>(), v.log_likelihood, 1e-9 * std::abs(v.log_likelihood));
  EXPECT_NEAR(j["one_step_rms"][0].get<double>(), v.one_step_rms[0], 1e-9);
  EXPECT_NEAR(j["fit_percent"][0].get<double>(), v.fit_percent[0], 1e-9 * std::abs(v.fit_percent[0]));

  r = bomhe("simulate --model '" + kReactor + "' --record rec.csv -o sim.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  const Record sim =
      simulate(*sys.model, Mat(0, rec.samples()), sys.x0_prior, Mat::Zero(3, 3), Mat::Zero(1, 1), 1);
  EXPECT_EQ(max_abs_diff(block("sim.csv", "x"), sim.x), 0.0);  // the same arithmetic, bit for bit
}

TEST_F(CliSymbolic, TyposExitTwoNamingTheFieldAndTheColumn) {
  std::string text = io::read_text_file(kReactor);
  text.replace(text.find("\"r1 - 2*r2\""), 11, "\"r1 - 2*r3\"");
  write("typo.json", text);
  for (const std::string cmd : {"estimate --record rec.csv --model typo.json -o out.csv",
                                "validate --record rec.csv --model typo.json",
                                "simulate --model typo.json --record rec.csv -o out.csv"}) {
    const auto r = bomhe(cmd);
    EXPECT_EQ(r.status, 2) << cmd;
    EXPECT_NE(r.err.find("typo.json: ode[1]: column 8: unknown name \"r3\""), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(work_dir() / "out.csv")) << cmd;
  }
  const auto r = bomhe("estimate --record rec.csv --model '" + kReactor + "' --method kf -o out.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("use --method ekf"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace cli_symbolic_test
