// Hostile input through the built bomhe: numbers that make the arithmetic meaningless, messages that
// must name their field, and MATLAB files that claim more than they hold, are cut, or come from
// h5py-like writers. Every refusal is exit 2 with one line naming the file and the field; nothing
// is written.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "support/cli_test.hpp"

namespace hostile_tests {  // named: the folder is compiled in unity batches

namespace fs = std::filesystem;
using bomhe::test::CliOutcome;
using bomhe::test::slurp;

const char* cli() { return bomhe::test::kCli; }

fs::path dir() { return bomhe::test::work_dir(); }  // the suite's folder (support/cli_test.hpp)
CliOutcome bomhe_run(const std::string& args) { return bomhe::test::run_cli(cli(), dir(), args); }
void write(const std::string& name, const std::string& text) {
  std::ofstream(dir() / name, std::ios::binary) << text;
}
std::string read(const std::string& name) { return slurp(dir() / name); }
bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
int lines_of(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

// A MATLAB v5 file holding double matrices, written byte by byte (MAT-File Format, level 5):
// `declared_rows` < 0 declares the true size; else the dimensions claim that many rows.
struct MatVariable {
  std::string name;
  int rows, cols;
  std::vector<double> values;  // column-major
  long long declared_rows = -1;
};

std::string u32(std::uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); }

std::string v5_file(const std::vector<MatVariable>& vars) {
  std::string header = "MATLAB 5.0 MAT-file, written by bomhe's tests";
  header.resize(116, ' ');
  header += std::string(8, '\0') + std::string("\x00\x01", 2) + "IM";
  std::string out = header;
  for (const MatVariable& v : vars) {
    std::string body;
    body += u32(6) + u32(8) + u32(6) + u32(0);  // array flags: mxDOUBLE_CLASS
    const auto rows = static_cast<std::uint32_t>(v.declared_rows >= 0 ? v.declared_rows : v.rows);
    body += u32(5) + u32(8) + u32(rows) + u32(static_cast<std::uint32_t>(v.cols));
    std::string name = v.name;
    body += u32(1) + u32(static_cast<std::uint32_t>(name.size()));
    name.resize((name.size() + 7) / 8 * 8, '\0');
    body += name;
    body += u32(9) + u32(static_cast<std::uint32_t>(8 * v.values.size()));
    body += std::string(reinterpret_cast<const char*>(v.values.data()), 8 * v.values.size());
    out += u32(14) + u32(static_cast<std::uint32_t>(body.size())) + body;
  }
  return out;
}

std::vector<double> ramp(int n, double scale) {
  std::vector<double> v(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) v[static_cast<std::size_t>(k)] = scale * std::sin(0.1 * k) + 0.01 * k;
  return v;
}

class Hostile : public ::testing::Test {
 protected:
  void SetUp() override {
    if (std::string(cli()).empty() || !fs::exists(cli())) GTEST_SKIP() << "the bomhe binary is not built";
    ASSERT_EQ(
        bomhe_run("simulate --system leak --steps 40 --seed 2 -o rec.csv --model-out model.json").status, 0);
  }
  // exit 2, one line holding every part, no output written.
  void refused(const std::string& args, std::initializer_list<const char*> parts,
               const char* output = "out.x") {
    fs::remove(dir() / output);
    const CliOutcome r = bomhe_run(args);
    EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
    EXPECT_EQ(lines_of(r.err), 1) << args << "\n" << r.err;
    for (const char* p : parts) EXPECT_TRUE(contains(r.err, p)) << args << ": no '" << p << "' in " << r.err;
    EXPECT_FALSE(fs::exists(dir() / output)) << args << " wrote " << output;
  }
  // model.json with one field replaced.
  void model_with(const std::string& name, const std::string& key, const std::string& value) {
    std::string m = read("model.json");
    const std::size_t at = m.find("\"" + key + "\"");
    ASSERT_NE(at, std::string::npos);
    // The value runs to the next top-level key (the file is one key per top-level line group).
    const std::size_t next = m.find("\n  \"", at + 1);
    m.replace(at, (next == std::string::npos ? m.rfind('}') : next) - at,
              "\"" + key + "\": " + value + (next == std::string::npos ? "\n" : ","));
    write(name, m);
  }
};

// Covariances whose arithmetic is meaningless in double precision are bad input naming the field
// (they used to give estimates: exit 0 with "finite-looking" numbers, or a solver's message).
TEST_F(Hostile, MeaninglessCovariancesNameTheirField) {
  model_with("q.json", "Q", "5e-324");
  model_with("p.json", "P0", "1e308");
  for (const char* method : {"mhe", "kf"}) {
    refused(std::string("estimate --record rec.csv --model q.json -o out.x --method ") + method,
            {"q.json: field 'Q'", "outside [1e-100, 1e100]"});
    refused(std::string("estimate --record rec.csv --model p.json -o out.x --method ") + method,
            {"p.json: field 'P0'", "outside [1e-100, 1e100]"});
  }
  refused("validate --record rec.csv --model q.json --json out.x", {"q.json: field 'Q'"});
  refused("estimate --record rec.csv --model model.json --P0 1e308 -o out.x", {"P0"});
}

// Learn specs whose faults used to be reported by the engine without the field.
TEST_F(Hostile, LearnSpecFaultsNameTheirField) {
  write("zero.json",
        R"({"base": {"A": [[0,0],[0,0]], "C": [[1,0]]}, "free": "nonzeros_of_A", "bounds": [0,1],)"
        R"( "Q": 1, "R": 1, "P0": 1})");
  write("r1.csv", "t,y1\n0,1\n1,2\n2,0\n3,1\n4,2\n5,0\n6,1\n7,2\n8,0\n9,1\n10,2\n11,0\n12,1\n");
  refused("learn --record r1.csv --spec zero.json -o out.x",
          {"zero.json: field 'free'", "no non-zero entry"});
  write("init.json",
        R"({"base": {"A": [[0.5,0],[0,0.5]], "C": [[1,0]]}, "free": "nonzeros_of_A",)"
        R"( "bounds": [0,1], "Q": 1, "R": 1, "P0": 1, "initial_theta": [[0.5, 0.5], [2, 0.5]]})");
  refused("learn --record r1.csv --spec init.json -o out.x",
          {"init.json: field 'initial_theta[1][0]'", "A(1,1) = 2 lies outside its box [0, 1]"});
}

TEST_F(Hostile, HorizonOnOneSample) {
  const std::string rec = read("rec.csv");
  write("one.csv", rec.substr(0, rec.find('\n', rec.find('\n') + 1) + 1));
  refused("estimate --record one.csv --model model.json --horizon 1 -o out.x",
          {"--horizon: MHE needs a record of at least 2 samples", "this one has 1", "kf"});
  EXPECT_EQ(bomhe_run("estimate --record one.csv --model model.json --method kf -o out.x").status, 0);
}

TEST_F(Hostile, NulBytesAfterAJsonDocumentAreNamed) {
  write("nul.json", read("model.json") + std::string(16, '\0'));
  refused("estimate --record rec.csv --model nul.json -o out.x",
          {"nul.json:", "NUL bytes after the JSON document"});
  std::string inside = read("model.json");
  inside[inside.find("\"A\"") + 1] = '\0';
  write("nul2.json", inside);
  refused("estimate --record rec.csv --model nul2.json -o out.x", {"nul2.json:", "a NUL byte"});
}

// A constant output has no fit %: the report says so instead of printing nan.
TEST_F(Hostile, ValidateOnAConstantOutput) {
  std::string csv = "t,y1\n";
  for (int k = 0; k < 40; ++k) csv += std::to_string(k) + ",3.5\n";
  write("const.csv", csv);
  write("m1.json", R"({"A": [[0.9]], "C": [[1]], "Q": 1, "R": 1, "P0": 1})");
  const CliOutcome r = bomhe_run("validate --record const.csv --model m1.json --json v.json");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_FALSE(contains(r.out, "nan")) << r.out;
  EXPECT_TRUE(contains(r.out, "y1: fit % undefined")) << r.out;
  EXPECT_TRUE(contains(read("v.json"), "\"fit_percent\": [\n    null")) << read("v.json");
}

// A 1.8 KB .mat whose dimensions claim 2^31 - 1 samples: refused at once, before any allocation.
TEST_F(Hostile, MatFileClaimingMoreThanItHolds) {
  write("huge.mat", v5_file({{"y", 200, 1, ramp(200, 1.0), 2147483647}}));
  ASSERT_LT(fs::file_size(dir() / "huge.mat"), 2000u);
  const auto start = std::chrono::steady_clock::now();
  write("m1.json", R"({"A": [[0.9]], "C": [[1]], "Q": 1, "R": 1, "P0": 1})");
  refused("estimate --record huge.mat --columns y=y --model m1.json -o out.x",
          {"huge.mat: field 'y':", "2147483647x1 values declared, 200 stored"});
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 5.0);
}

// A file cut anywhere is refused with one line naming it (and the variable, when its header survived).
TEST_F(Hostile, TruncatedMatFilesAreRefused) {
  const std::string full = v5_file({{"u", 60, 1, ramp(60, 2.0)}, {"y", 60, 1, ramp(60, 1.0)}});
  write("m2.json", R"({"A": [[0.9]], "B": [[0.5]], "C": [[1]], "Q": 1, "R": 1, "P0": 1})");
  write("full.mat", full);
  ASSERT_EQ(bomhe_run("estimate --record full.mat --columns u=u,y=y --model m2.json -o out.x").status, 0);
  for (const double fraction : {0.1, 0.5, 0.9, 0.99}) {
    write("cut.mat", full.substr(0, static_cast<std::size_t>(fraction * static_cast<double>(full.size()))));
    refused("estimate --record cut.mat --columns u=u,y=y --model m2.json -o out.x", {"cut.mat", "truncated"});
  }
}

// `simulate --record` reads .mat records too, and a matrix variable's columns can be picked by
// --columns name:k / name:j-k; both give what the CSV gives.
TEST_F(Hostile, MatRecordsForSimulateAndMatrixColumns) {
  const int T = 30;
  const std::vector<double> u = ramp(T, 2.0), y = ramp(T, 1.0);
  std::vector<double> data = u;  // a T x 3 matrix: u, y, y again
  data.insert(data.end(), y.begin(), y.end());
  data.insert(data.end(), y.begin(), y.end());
  write("d.mat", v5_file({{"data", T, 3, data}, {"u", T, 1, u}, {"y", T, 1, y}}));
  std::string csv = "t,u1,y1\n";
  char line[128];
  for (int k = 0; k < T; ++k) {
    std::snprintf(line, sizeof line, "%d,%.17g,%.17g\n", k, u[static_cast<std::size_t>(k)],
                  y[static_cast<std::size_t>(k)]);
    csv += line;
  }
  write("d.csv", csv);
  write("m2.json", R"({"A": [[0.9]], "B": [[0.5]], "C": [[1]], "Q": 1, "R": 1, "P0": 1, "x0": [0.2]})");
  ASSERT_EQ(bomhe_run("simulate --model m2.json --record d.csv -o s_csv.csv").status, 0);
  const CliOutcome r = bomhe_run("simulate --model m2.json --record d.mat --columns u=u -o s_mat.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(read("s_mat.csv"), read("s_csv.csv"));
  ASSERT_EQ(bomhe_run("estimate --record d.csv --model m2.json -o e_csv.csv").status, 0);
  const CliOutcome m =
      bomhe_run("estimate --record d.mat --columns u=data:1,y=data:2 --model m2.json -o e_mat.csv");
  ASSERT_EQ(m.status, 0) << m.err;
  EXPECT_EQ(read("e_mat.csv"), read("e_csv.csv"));
  // Columns 2-3: two outputs.
  write("m3.json", R"({"A": [[0.9]], "B": [[0.5]], "C": [[1], [1]], "Q": 1, "R": 1, "P0": 1})");
  EXPECT_EQ(
      bomhe_run("estimate --record d.mat --columns u=data:1,y=data:2-3 --model m3.json -o e2.csv").status, 0);
  refused("estimate --record d.mat --columns u=data:1,y=data:4 --model m2.json -o out.x",
          {"d.mat: field 'data:4': selects column 4, but data has 3 columns"});
}

}  // namespace hostile_tests
