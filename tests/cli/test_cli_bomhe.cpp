// The bomhe command end to end: runs the built binary. Skipped while the binary is not built.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "io/record_csv.hpp"
#include "io/result_json.hpp"
#include "support/cli_test.hpp"

namespace {

namespace fs = std::filesystem;

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cli_missing()) GTEST_SKIP() << "the bomhe binary is not built";
  }
};

// Columns of an estimate file (t,xhat1..) as a matrix, one row per sample.
Eigen::MatrixXd read_table(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) row.push_back(std::strtod(cell.c_str(), nullptr));
    rows.push_back(row);
  }
  Eigen::MatrixXd M(rows.size(), rows.empty() ? 0 : rows[0].size());
  for (std::size_t i = 0; i < rows.size(); ++i)
    for (std::size_t j = 0; j < rows[i].size(); ++j) M(i, j) = rows[i][j];
  return M;
}

TEST_F(Cli, VersionHelpAndUsageErrors) {
  Outcome r = bomhe("--version");
  EXPECT_EQ(r.status, 0);
  EXPECT_NE(r.out.find("bomhe 0."), std::string::npos) << r.out;
  for (const char* sub : {"", "simulate ", "estimate ", "learn ", "demo ", "report "}) {
    r = bomhe(std::string(sub) + "--help");
    EXPECT_EQ(r.status, 0) << sub;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << sub;
  }
  EXPECT_EQ(bomhe("").status, 2);
  EXPECT_EQ(bomhe("frobnicate").status, 2);
  EXPECT_EQ(bomhe("simulate --system nosuch -o x.csv").status, 2);
  EXPECT_EQ(bomhe("simulate --system leak").status, 2);  // -o missing
  EXPECT_FALSE(fs::exists(work_dir() / "x.csv"));
}

TEST_F(Cli, SimulateIsSeeded) {
  ASSERT_EQ(bomhe("simulate --system leak --seed 3 -o a.csv --model-out leak.json").status, 0);
  ASSERT_EQ(bomhe("simulate --system leak --seed 3 -o b.csv").status, 0);
  ASSERT_EQ(bomhe("simulate --system leak --seed 4 -o seed4.csv").status, 0);
  EXPECT_EQ(slurp(work_dir() / "a.csv"), slurp(work_dir() / "b.csv"));
  EXPECT_NE(slurp(work_dir() / "a.csv"), slurp(work_dir() / "seed4.csv"));
  const bomhe::Record r = bomhe::io::read_record_csv((work_dir() / "a.csv").string());
  EXPECT_EQ(r.samples(), 91);  // T = 90
  EXPECT_EQ(r.ny(), 5);
  EXPECT_TRUE(r.has_truth());
  EXPECT_EQ(bomhe("simulate --system reactor -o r.csv --model-out r.json").status, 2);  // not linear
  EXPECT_FALSE(fs::exists(work_dir() / "r.csv"));
}

TEST_F(Cli, EstimateMheEqualsKalmanFilterForALinearModel) {
  ASSERT_EQ(bomhe("simulate --system leak --seed 5 -o rec.csv --model-out leak.json").status, 0);
  Outcome r = bomhe("estimate --record rec.csv --model leak.json --method mhe --mae-states 3,5 -o mhe.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("MAE "), std::string::npos) << r.out;
  r = bomhe("estimate --record rec.csv --model leak.json --method kf -o kf.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  const Eigen::MatrixXd mhe = read_table(work_dir() / "mhe.csv"), kf = read_table(work_dir() / "kf.csv");
  ASSERT_EQ(mhe.rows(), 91);
  ASSERT_EQ(mhe.cols(), 1 + 4 * 5 + 1);  // t, xhat1..5, yhat1..5, ypred1..5, var_x1..5, window_cost
  ASSERT_EQ(kf.cols(), 1 + 4 * 5);
  // SPEC §2: without bounds the MHE estimate is the Kalman filter's.
  EXPECT_LT((mhe.middleCols(1, 20) - kf.middleCols(1, 20)).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_EQ(bomhe("estimate --record rec.csv --model leak.json --bounds 0,inf -o b.csv").status, 0);
  EXPECT_EQ(bomhe("estimate --record rec.csv --model leak.json --bounds 1,0 -o b2.csv").status, 2);
  EXPECT_EQ(bomhe("estimate --record rec.csv --model leak.json --method kf --bounds 0,1 -o b2.csv").status,
            2);
  EXPECT_FALSE(fs::exists(work_dir() / "b2.csv"));
}

TEST_F(Cli, EstimateSolverChoice) {
  ASSERT_EQ(bomhe("simulate --system leak --seed 3 -o rec.csv --model-out leak.json").status, 0);
  // Bounds that are active on some windows: the structured QP and the Ipopt reference agree.
  const std::string est = "estimate --record rec.csv --model leak.json --bounds 0,1.5 ";
  Outcome r = bomhe(est + "--solver qp -o qp.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("(91 QP-IPM, 0 failed)"), std::string::npos) << r.out;
  r = bomhe(est + "--solver ipopt -o ipopt.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("(91 Ipopt, 0 failed)"), std::string::npos) << r.out;
  ASSERT_EQ(bomhe(est + "--solver sqp -o sqp.csv").status, 0);
  const Eigen::MatrixXd qp = read_table(work_dir() / "qp.csv"), ip = read_table(work_dir() / "ipopt.csv"),
                        sqp = read_table(work_dir() / "sqp.csv");
  ASSERT_EQ(qp.rows(), ip.rows());
  EXPECT_LT((qp.middleCols(1, 5) - ip.middleCols(1, 5)).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT((sqp.middleCols(1, 5) - ip.middleCols(1, 5)).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LE(qp.middleCols(1, 5).maxCoeff(), 1.5 + 1e-9);
  // cholmod cannot enforce bounds; a solver applies to MHE only; unknown names are refused.
  r = bomhe(est + "--solver cholmod -o c.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("with --solver cholmod: MHE solver 'cholmod' cannot enforce bounds"),
            std::string::npos)
      << r.err;
  r = bomhe("estimate --record rec.csv --model leak.json --method kf --solver qp -o c.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--solver: the window solver applies to --method mhe only"), std::string::npos)
      << r.err;
  r = bomhe("estimate --record rec.csv --model leak.json --solver fast -o c.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("--solver"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(work_dir() / "c.csv"));
  EXPECT_EQ(bomhe("estimate --record rec.csv --model leak.json --solver cholmod -o c.csv").status, 0);
}

TEST_F(Cli, BadInputExitsTwoWithOneMessageAndKeepsTheOutput) {
  ASSERT_EQ(bomhe("simulate --system leak --seed 1 -o rec.csv --model-out leak.json").status, 0);
  write("keep.csv", "previous content\n");
  write("bad.csv", "t,y1,y2,y3,y4,y5\n0,1,2,3,4,5\n1,abc,2,3,4,5\n");
  Outcome r = bomhe("estimate --record bad.csv --model leak.json -o keep.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.err, "bomhe estimate: bad.csv:3: field 'y1': not a number: \"abc\"\n");
  EXPECT_EQ(slurp(work_dir() / "keep.csv"), "previous content\n");

  write("nonspd.json", R"({"A": [[1]], "C": [[1]], "Q": -1, "R": 1, "P0": 1})");
  write("one.csv", "t,y1\n0,1\n1,2\n");
  r = bomhe("estimate --record one.csv --model nonspd.json -o keep.csv");
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("nonspd.json: field 'Q': must be positive definite"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(work_dir() / "keep.csv"), "previous content\n");

  r = bomhe("estimate --record one.csv --model leak.json -o keep.csv");  // 1 output vs 5
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("one.csv has 1 measurement columns"), std::string::npos) << r.err;
  EXPECT_EQ(bomhe("estimate --record missing.csv --model leak.json -o keep.csv").status, 2);
  EXPECT_EQ(bomhe("estimate --record rec.csv --model leak.json --horizon 0 -o keep.csv").status, 2);
  EXPECT_EQ(slurp(work_dir() / "keep.csv"), "previous content\n");
}

TEST_F(Cli, LearnReportAndEstimateWithTheLearnedModel) {
  ASSERT_EQ(bomhe("simulate --system leak --seed 2 -o rec.csv --model-out leak.json").status, 0);
  write("learn.json", R"({"base": "leak.json", "free": "nonzeros_of_A", "bounds": [0, 5], "budget": 14,
    "initial_points": 10, "refine": false, "seed": 9, "mae_states": [3, 5], "allow_unstable": true})");
  Outcome r = bomhe("learn --record rec.csv --spec learn.json -o result.json --checkpoint run.jsonl");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.err.find("iteration 14/14"), std::string::npos) << r.err;  // not a TTY: plain lines
  const auto res = bomhe::io::read_learn_result((work_dir() / "result.json").string());
  EXPECT_EQ(res.values.size(), 14u);
  EXPECT_EQ(res.theta.size(), 9);
  ASSERT_TRUE(res.metrics);
  EXPECT_TRUE(std::isfinite(res.metrics->mae));
  EXPECT_TRUE(fs::exists(work_dir() / "run.jsonl"));

  r = bomhe(
      "learn --record rec.csv --spec learn.json -o result2.json --checkpoint run.jsonl --resume --budget 16");
  ASSERT_EQ(r.status, 0) << r.err;

  ASSERT_EQ(bomhe("estimate --record rec.csv --model result.json -o learned.csv").status, 0);
  r = bomhe("report result.json --out figs");
  if (r.status == 1 && r.err.find("gnuplot") != std::string::npos) GTEST_SKIP() << "gnuplot not installed";
  ASSERT_EQ(r.status, 0) << r.err;
  for (const char* f : {"estimates.svg", "estimates.png", "error.svg", "error.png", "cost.svg", "cost.png"})
    EXPECT_GT(fs::file_size(work_dir() / "figs" / f), 1000u) << f;
  EXPECT_EQ(bomhe("report rec.csv").status, 2);  // not a result file
}

// The result depends on the spec, not on --threads: "batch" (proposals per BO iteration) fixes the
// sequence, and one or two threads give the same bits, BO phase, refinement and estimates. The
// checkpoint's fingerprint holds the batch where it held the thread count: a batch-1 run keeps the
// fingerprint one thread gave before "batch" existed, a batch-2 run the one of two threads (the
// values below were written by that version), so those checkpoints still resume.
TEST_F(Cli, LearnGivesTheSameBitsWithAnyThreadCount) {
  ASSERT_EQ(bomhe("simulate --system leak --seed 7 -o leak7.csv --model-out leak7.json").status, 0);
  const std::string spec = R"({"base": "leak7.json", "free": "nonzeros_of_A", "bounds": [0, 1.2],
    "budget": 14, "refine": true, "refine_evaluations": 60, "seed": 9, "mae_states": [3, 5])";
  write("b1.json", spec + "}");
  write("b2.json", spec + R"(, "batch": 2})");
  auto header = [](const std::string& file) {
    std::istringstream in(slurp(work_dir() / file));
    std::string line;
    std::getline(in, line);
    return line;
  };
  // Everything but the timings.
  auto result = [](const std::string& file) {
    nlohmann::json j = nlohmann::json::parse(slurp(work_dir() / file));
    for (const char* k : {"seconds", "fit_seconds", "acquisition_seconds", "evaluation_seconds"}) {
      j["bo"].erase(k);
      j["final"].erase(k);
    }
    for (auto& h : j["history"]) h.erase("seconds");
    j.erase("settings");
    return j;
  };
  for (const char* batch : {"b1", "b2"}) {
    for (const char* threads : {"1", "2"}) {
      const std::string name = std::string(batch) + "_t" + threads;
      const Outcome r = bomhe("learn --record leak7.csv --spec " + std::string(batch) + ".json -o " + name +
                              ".json --checkpoint " + name + ".jsonl --threads " + threads + " --quiet");
      ASSERT_EQ(r.status, 0) << r.err;
    }
    const std::string one = std::string(batch) + "_t1", two = std::string(batch) + "_t2";
    EXPECT_EQ(result(one + ".json"), result(two + ".json")) << batch;
    EXPECT_EQ(header(one + ".jsonl"), header(two + ".jsonl")) << batch;
    EXPECT_EQ(nlohmann::json::parse(slurp(work_dir() / (two + ".json")))["settings"]["threads"], 2);
  }
  EXPECT_NE(result("b1_t1.json"), result("b2_t1.json"));  // the batch does change the sequence
  EXPECT_EQ(header("b1_t1.jsonl"), R"({"bomhe_checkpoint":2,"fingerprint":"1c7f4abb674760ef"})");
  EXPECT_EQ(header("b2_t1.jsonl"), R"({"bomhe_checkpoint":2,"fingerprint":"0aa7591244e2dc8e"})");
  // --batch overrides the spec's, as --threads does; out of range is a usage error.
  ASSERT_EQ(bomhe("learn --record leak7.csv --spec b1.json -o b2_cli.json --batch 2 --quiet").status, 0);
  EXPECT_EQ(result("b2_cli.json"), result("b2_t1.json"));
  EXPECT_EQ(bomhe("learn --record leak7.csv --spec b1.json -o x.json --batch 0 --quiet").status, 2);
}

TEST_F(Cli, DemoPrintsTableOne) {
  Outcome r = bomhe("demo --seed 1 --budget 12 --out demo --quiet");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("MHE-TRUE"), std::string::npos);
  EXPECT_NE(r.out.find("8.513"), std::string::npos);
  EXPECT_NE(r.out.find("8.522"), std::string::npos);
  EXPECT_TRUE(fs::exists(work_dir() / "demo" / "record.csv"));
  EXPECT_TRUE(fs::exists(work_dir() / "demo" / "result.json"));
}

}  // namespace

namespace {

// One bad-input case of SPEC §7 / the CLI issue: exit status 2, one line on stderr that contains
// `needle` (file, line or field), and the output file `output` does not appear.
void expect_bad_input(const std::string& args, const std::string& needle, const std::string& output) {
  fs::remove(work_dir() / output);
  const Outcome r = bomhe(args);
  EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << args << "\nstderr: " << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one message line expected: " << r.err;
  EXPECT_FALSE(fs::exists(work_dir() / output)) << args << " left " << output;
}

TEST_F(Cli, EveryBadInputCaseIsNamedAndLeavesNoOutput) {
  ASSERT_EQ(bomhe("simulate --system leak --seed 1 -o rec.csv --model-out leak.json").status, 0);
  ASSERT_EQ(bomhe("simulate --system heat --seed 1 -o heat.csv --model-out heat.json").status, 0);
  const std::string est = "estimate --model leak.json -o out.csv --record ";
  expect_bad_input(est + "missing.csv", "missing.csv", "out.csv");
  write("nocol.csv", "t,u1\n0,1\n1,2\n");
  expect_bad_input(est + "nocol.csv", "y1", "out.csv");
  write("ragged.csv", "t,y1,y2,y3,y4,y5\n0,1,2,3,4,5\n1,2,3\n");
  expect_bad_input(est + "ragged.csv", "ragged.csv:3", "out.csv");
  write("text.csv", "t,y1,y2,y3,y4,y5\n0,1,2,3,4,5\n1,abc,2,3,4,5\n");
  expect_bad_input(est + "text.csv", "text.csv:3: field 'y1'", "out.csv");
  {
    std::ifstream in(work_dir() / "heat.csv");
    std::string header, first, rest, line;
    std::getline(in, header);
    std::getline(in, first);
    while (std::getline(in, line)) rest += line + "\n";
    // heat.csv starts t,u1,...: put NaN into u1 of the first sample.
    const auto comma = first.find(',');
    const auto next = first.find(',', comma + 1);
    write("nan_u.csv", header + "\n" + first.substr(0, comma + 1) + "nan" + first.substr(next) + "\n" + rest);
  }
  expect_bad_input("estimate --model heat.json -o out.csv --record nan_u.csv", "u1", "out.csv");
  write("one.csv", "t,y1\n0,1\n1,2\n");
  expect_bad_input(est + "one.csv", "one.csv has 1 measurement columns", "out.csv");
  write("nonspd.json", R"({"A": [[1]], "C": [[1]], "Q": -1, "R": 1, "P0": 1})");
  expect_bad_input("estimate --record one.csv --model nonspd.json -o out.csv", "field 'Q'", "out.csv");
  expect_bad_input(est + "rec.csv --horizon 0", "horizon", "out.csv");
  expect_bad_input(est + "rec.csv --horizon 500", "longer than the record", "out.csv");
  expect_bad_input(est + "rec.csv --bounds 5,1", "bounds", "out.csv");
  expect_bad_input("simulate --system nope --seed 1 -o sim.csv", "leak", "sim.csv");

  // A checkpoint from a different spec.
  write("learn.json", R"({"base": "leak.json", "free": "nonzeros_of_A", "bounds": [0, 5], "budget": 12,
    "refine": false, "seed": 1, "allow_unstable": true})");
  ASSERT_EQ(
      bomhe("learn --quiet --record rec.csv --spec learn.json -o r1.json --checkpoint run.jsonl").status, 0);
  expect_bad_input(
      "learn --quiet --record rec.csv --spec learn.json -o r2.json --checkpoint run.jsonl --resume --seed 7",
      "different run", "r2.json");
}

}  // namespace
