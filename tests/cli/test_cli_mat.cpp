// `bomhe estimate|learn --record x.mat --columns ...`: a MATLAB record (v7.3 here, written with
// libmatio) gives exactly the estimates of the same record as CSV; bad maps are exit 2.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "io/record_csv.hpp"
#include "support/cli_test.hpp"

#ifdef BOMHE_TEST_HAVE_MATIO
#include <matio.h>
#endif

namespace {

namespace fs = std::filesystem;

// A work directory of this test process and the CLI run in it (support/cli_run.hpp).
struct Work {
  fs::path dir = work_dir();
  int run(const std::string& args, std::string* err = nullptr) const {
    const bomhe::test::CliOutcome r = bomhe::test::run_cli(kCli, dir, args);
    if (err) *err = r.err;
    return r.status;
  }
};

}  // namespace

TEST(CliMat, EstimateFromMatEqualsCsv) {
#ifndef BOMHE_TEST_HAVE_MATIO
  GTEST_SKIP() << "built without libmatio";
#else
  if (cli_missing()) GTEST_SKIP() << "bomhe binary not built";
  Work w;
  // A one-input, one-output record with a missing measurement.
  const int T = 40;
  bomhe::Record r;
  r.t = bomhe::Vec::LinSpaced(T, 0, T - 1);
  r.u.resize(1, T);
  r.y.resize(1, T);
  for (int k = 0; k < T; ++k) {
    r.u(0, k) = std::sin(0.3 * k);
    r.y(0, k) = k == 5 ? std::nan("") : std::cos(0.2 * k) / 3.0 + 0.01 * k;
  }
  bomhe::io::write_record_csv((w.dir / "rec.csv").string(), r);
  mat_t* mat = Mat_CreateVer((w.dir / "rec.mat").c_str(), nullptr, MAT_FT_MAT73);
  ASSERT_NE(mat, nullptr);
  for (const auto& [name, m] : {std::pair<const char*, bomhe::Mat>{"uIn", r.u.transpose()}, {"yOut", r.y}}) {
    size_t dims[2] = {static_cast<size_t>(m.rows()), static_cast<size_t>(m.cols())};
    bomhe::Mat copy = m;
    matvar_t* v = Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, copy.data(), 0);
    ASSERT_EQ(Mat_VarWrite(mat, v, MAT_COMPRESSION_NONE), 0);
    Mat_VarFree(v);
  }
  Mat_Close(mat);
  std::ofstream(w.dir / "m.json")
      << R"({"A": [[0.9]], "B": [[0.5]], "C": [[1]], "Q": 0.1, "R": 0.2, "P0": 1})";

  ASSERT_EQ(w.run("estimate --record rec.csv --model m.json -o csv.csv"), 0);
  std::string err;
  ASSERT_EQ(w.run("estimate --record rec.mat --columns u=uIn,y=yOut --model m.json -o mat.csv", &err), 0)
      << err;
  EXPECT_EQ(bomhe::test::slurp(w.dir / "mat.csv"), bomhe::test::slurp(w.dir / "csv.csv"));

  EXPECT_EQ(w.run("estimate --record rec.mat --columns u=uIn,y=nothing --model m.json -o x.csv", &err), 2);
  EXPECT_EQ(err, "bomhe estimate: rec.mat: field 'nothing': no such variable in the file\n");
  EXPECT_EQ(w.run("estimate --record rec.csv --columns u=uIn,y=yOut --model m.json -o x.csv", &err), 2);
  EXPECT_NE(err.find("no such column (named by --columns for u)"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(w.dir / "x.csv"));
#endif
}
