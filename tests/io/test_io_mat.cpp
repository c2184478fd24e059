// MATLAB records (io/record_mat): v5 and v7.3 files written with libmatio read back exactly;
// the column map, orientation rules and errors.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>

#include "io/file_error.hpp"
#include "io/record_mat.hpp"

#ifdef BOMHE_TEST_HAVE_MATIO
#include <matio.h>
#endif

namespace fs = std::filesystem;
using bomhe::Mat;
using bomhe::io::read_record_file;
using bomhe::io::read_record_mat;

namespace {

fs::path temp_file(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("bomhe_test_io_mat_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir / name;
}

#ifdef BOMHE_TEST_HAVE_MATIO
// libmatio writes the files: an implementation independent of the reader under test.
void write_mat(const fs::path& path, mat_ft version, const std::vector<std::pair<std::string, Mat>>& vars,
               matio_compression compression = MAT_COMPRESSION_NONE) {
  mat_t* mat = Mat_CreateVer(path.c_str(), nullptr, version);
  ASSERT_NE(mat, nullptr) << path;
  for (const auto& [name, m] : vars) {
    size_t dims[2] = {static_cast<size_t>(m.rows()), static_cast<size_t>(m.cols())};
    Mat copy = m;  // column-major, as MATLAB
    matvar_t* v = Mat_VarCreate(name.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, copy.data(), 0);
    ASSERT_NE(v, nullptr);
    ASSERT_EQ(Mat_VarWrite(mat, v, compression), 0);
    Mat_VarFree(v);
  }
  Mat_Close(mat);
}

std::string bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}
#endif

}  // namespace

TEST(RecordMat, SupportMatchesTheBuild) {
#ifdef BOMHE_TEST_HAVE_MATIO
  EXPECT_TRUE(bomhe::io::mat_files_supported());
#else
  EXPECT_FALSE(bomhe::io::mat_files_supported());
  EXPECT_THROW(read_record_file("x.mat", "y=y"), bomhe::io::FileError);
#endif
}

#ifdef BOMHE_TEST_HAVE_MATIO
class RecordMatVersions : public ::testing::TestWithParam<mat_ft> {};

TEST_P(RecordMatVersions, ReadsBackExactly) {
  const int T = 7;
  Mat u(T, 2), y(1, T), x(T, 3), t(T, 1);  // u, x: samples x channels; y: a row vector
  for (int k = 0; k < T; ++k) {
    t(k, 0) = 0.5 * k;
    u(k, 0) = std::sin(k) / 3.0;
    u(k, 1) = 1e-300 * k;
    y(0, k) = k == 3 ? std::numeric_limits<double>::quiet_NaN() : std::exp(k) / 7.0;
    for (int i = 0; i < 3; ++i) x(k, i) = k * 10.0 + i + 0.1;
  }
  const fs::path path = temp_file(GetParam() == MAT_FT_MAT73 ? "v73.mat" : "v5.mat");
  write_mat(path, GetParam(), {{"time", t}, {"uu", u}, {"yy", y}, {"xx", x}});
  const bomhe::Record r = read_record_file(path.string(), "t=time,u=uu,y=yy,x=xx");
  ASSERT_EQ(r.samples(), T);
  ASSERT_EQ(r.nu(), 2);
  ASSERT_EQ(r.ny(), 1);
  ASSERT_EQ(r.x.rows(), 3);
  for (int k = 0; k < T; ++k) {
    EXPECT_EQ(r.t[k], t(k, 0));
    EXPECT_EQ(r.u(0, k), u(k, 0));
    EXPECT_EQ(r.u(1, k), u(k, 1));
    if (k == 3)
      EXPECT_TRUE(std::isnan(r.y(0, k)));
    else
      EXPECT_EQ(r.y(0, k), y(0, k));
    for (int i = 0; i < 3; ++i) EXPECT_EQ(r.x(i, k), x(k, i));
  }
  // Repeated roles stack channels in order; without t the time is 0..T.
  const bomhe::Record r2 = read_record_file(path.string(), "y=yy,y=time");
  EXPECT_EQ(r2.ny(), 2);
  EXPECT_EQ(r2.y(1, 4), 2.0);
  EXPECT_EQ(r2.t[6], 6.0);
}

INSTANTIATE_TEST_SUITE_P(V5AndV73, RecordMatVersions, ::testing::Values(MAT_FT_MAT5, MAT_FT_MAT73));

TEST(RecordMat, ErrorsNameFileAndVariable) {
  const fs::path path = temp_file("bad.mat");
  Mat y(5, 1), u(4, 1), un(5, 1), t(5, 1);
  y.setOnes();
  u.setOnes();
  un.setOnes();
  un(2, 0) = std::numeric_limits<double>::quiet_NaN();
  t << 0, 1, 1, 2, 3;
  write_mat(path, MAT_FT_MAT5, {{"y", y}, {"short", u}, {"unan", un}, {"tbad", t}});
  auto message = [&](const std::string& columns) {
    try {
      read_record_file(path.string(), columns);
    } catch (const bomhe::InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message("y=y,u=short"), path.string() + ": field 'short': has 4 samples, y has 5");
  EXPECT_EQ(message("y=y,u=unan"),
            path.string() +
                ": field 'unan': contains a NaN or infinite value (missing values are allowed only in y)");
  EXPECT_EQ(message("y=y,u=gone"), path.string() + ": field 'gone': no such variable in the file");
  EXPECT_NE(message("y=y,t=tbad").find("field 'tbad': not increasing at sample 2"), std::string::npos);
  // A malformed map is refused as for a CSV record (the same parser).
  EXPECT_EQ(message("u=short"),
            "--columns: no output column (y=name) (expected role=name pairs, e.g. t=t_s,u=u_V,y=y_V)");
  EXPECT_NE(message("y").find("--columns: \"y\" is not role=name"), std::string::npos);
  EXPECT_EQ(read_record_mat(path.string()).samples(), 5);  // default names: y
  EXPECT_THROW(read_record_file(temp_file("none.mat").string(), "y=y"), bomhe::io::FileError);
  EXPECT_THROW(read_record_file("x.csv", "y=y"), bomhe::io::FileError);  // maps are for .mat
}

// Cut at every byte, a file gives the record it holds exactly or a FileError naming the file — never
// a shorter record, zeros or stale values (plain and zlib-compressed elements).
TEST(RecordMat, CutAnywhereIsTheRecordOrAnError) {
  const int T = 9;
  Mat u(T, 1), y(T, 2);
  for (int k = 0; k < T; ++k) {
    u(k, 0) = 0.5 * k - 1;
    y(k, 0) = std::sin(k);
    y(k, 1) = std::cos(k) * 1e3;
  }
  for (const matio_compression c : {MAT_COMPRESSION_NONE, MAT_COMPRESSION_ZLIB}) {
    const fs::path path = temp_file(c == MAT_COMPRESSION_NONE ? "whole.mat" : "whole_z.mat");
    write_mat(path, MAT_FT_MAT5, {{"u", u}, {"y", y}}, c);
    const std::string bytes = bytes_of(path);
    int refused = 0;
    for (std::size_t n = 0; n < bytes.size(); ++n) {
      try {
        const bomhe::Record r = bomhe::io::parse_record_mat(bytes.substr(0, n), "cut.mat",
                                                            bomhe::io::parse_column_map("u=u,y=y"));
        EXPECT_EQ(r.u, u.transpose()) << n;
        EXPECT_EQ(r.y, y.transpose()) << n;
      } catch (const bomhe::io::FileError& e) {
        EXPECT_EQ(e.file(), "cut.mat");
        ++refused;
      }
    }
    EXPECT_GE(refused, static_cast<int>(bytes.size()) - 8) << "only the padding may be cut";
    const bomhe::Record whole =
        bomhe::io::parse_record_mat(bytes, "whole.mat", bomhe::io::parse_column_map("u=u,y=y"));
    EXPECT_EQ(whole.y, y.transpose());
  }
}

// Columns of a matrix variable (samples x channels) as channels: name:k and name:j-k.
TEST(RecordMat, ColumnsOfAMatrixVariable) {
  const int T = 6;
  Mat data(T, 4);
  for (int k = 0; k < T; ++k)
    for (int j = 0; j < 4; ++j) data(k, j) = 10.0 * j + k;
  const fs::path path = temp_file("columns.mat");
  write_mat(path, MAT_FT_MAT5, {{"data", data}});
  const bomhe::Record r = read_record_file(path.string(), "u=data:1,y=data:2-3,x=data:4");
  ASSERT_EQ(r.nu(), 1);
  ASSERT_EQ(r.ny(), 2);
  EXPECT_EQ(r.u.row(0), data.col(0).transpose());
  EXPECT_EQ(r.y.row(0), data.col(1).transpose());
  EXPECT_EQ(r.y.row(1), data.col(2).transpose());
  EXPECT_EQ(r.x.row(0), data.col(3).transpose());
  try {
    read_record_file(path.string(), "y=data:3-5");
    ADD_FAILURE() << "column 5 of 4 accepted";
  } catch (const bomhe::io::FileError& e) {
    EXPECT_EQ(std::string(e.what()), path.string() +
                                         ": field 'data:3-5': selects column 5, but data has 4 columns "
                                         "(as samples x channels)");
  }
}

TEST(RecordMat, CascadedTanksOriginalHasTheBenchmarkSize) {
  const char* name = "cascaded_tanks_dataBenchmark_ORIGINAL.mat";
  fs::path mat = fs::path(BOMHE_SOURCE_DIR) / ".." / "shared" / "data" / "real" / name;
  if (!fs::exists(mat)) mat = fs::path(BOMHE_SOURCE_DIR) / ".." / ".." / "shared" / "data" / "real" / name;
  if (!fs::exists(mat)) GTEST_SKIP() << "shared/data/real is absent";
  const bomhe::Record r = read_record_file(mat.string(), "u=uEst,y=yEst");
  EXPECT_EQ(r.samples(), 1024);
  // The first row of the full-precision CSV conversion (python/tests/test_mat.py: every row).
  EXPECT_EQ(r.u(0, 0), 3.2567230505556095);
  EXPECT_EQ(r.y(0, 0), 5.2050049591821166);
}
#endif
