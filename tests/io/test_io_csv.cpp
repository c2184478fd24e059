// CSV records (io/record_csv): exact round trips and every bad-input case with its message.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>

#include "io/file_error.hpp"
#include "io/record_csv.hpp"
#include "io/table_csv.hpp"

namespace bomhe::io {
namespace {

namespace fs = std::filesystem;
const double nan = std::numeric_limits<double>::quiet_NaN();

// The exact message of the FileError `f` throws (and that it is an InvalidInput).
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const FileError& e) {
    const InvalidInput& base = e;
    EXPECT_STREQ(base.what(), e.what());
    return e.what();
  } catch (const std::exception& e) {
    return std::string("not a FileError: ") + e.what();
  }
  return "no error";
}

std::string parse_error(const std::string& text) {
  return error_of([&] { parse_record_csv(text, "r.csv"); });
}

// Bitwise equality with NaN == NaN.
void expect_same(const Mat& a, const Mat& b) {
  ASSERT_EQ(a.rows(), b.rows());
  ASSERT_EQ(a.cols(), b.cols());
  for (Eigen::Index i = 0; i < a.rows(); ++i)
    for (Eigen::Index j = 0; j < a.cols(); ++j) {
      if (std::isnan(a(i, j)))
        EXPECT_TRUE(std::isnan(b(i, j))) << i << "," << j;
      else
        EXPECT_EQ(a(i, j), b(i, j)) << i << "," << j;
    }
}

Record sample_record() {
  Record r;
  r.t = Vec::LinSpaced(6, 0.0, 2.5);
  r.u.resize(2, 6);
  r.y.resize(3, 6);
  r.x.resize(2, 6);
  for (int k = 0; k < 6; ++k) {
    r.u(0, k) = 0.1 * k + 1.0 / 3.0;
    r.u(1, k) = -3.5e12 * k;
    r.y(0, k) = std::sqrt(2.0) * k;
    r.y(1, k) = 1e-300 * (k + 1);
    r.y(2, k) = 4.9e-324 * k;  // denormals survive
    r.x(0, k) = std::exp(k);
    r.x(1, k) = -k / 7.0;
  }
  r.y(1, 2) = nan;
  r.y(0, 5) = nan;
  return r;
}

TEST(RecordCsv, RoundTripIsExact) {
  const Record r = sample_record();
  const std::string text = format_record_csv(r);
  EXPECT_EQ(text.substr(0, text.find('\n')), "t,u1,u2,y1,y2,y3,x1,x2");
  const Record back = parse_record_csv(text, "r.csv");
  expect_same(r.t, back.t);
  expect_same(r.u, back.u);
  expect_same(r.y, back.y);
  expect_same(r.x, back.x);
  EXPECT_TRUE(back.has_truth());
}

TEST(RecordCsv, FileRoundTrip) {
  const fs::path dir = fs::path(BOMHE_BINARY_DIR) / "test_io_csv";
  fs::create_directories(dir);
  const std::string path = (dir / "record.csv").string();
  const Record r = sample_record();
  write_record_csv(path, r);
  const Record back = read_record_csv(path);
  expect_same(r.y, back.y);
  expect_same(r.x, back.x);
}

TEST(RecordCsv, ColumnsByNameInAnyOrder) {
  const Record r = parse_record_csv("y2,x1,t,u1,y1\n5,6,0,7,8\n9,10,1,11,12\n", "r.csv");
  ASSERT_EQ(r.samples(), 2);
  EXPECT_EQ(r.t[1], 1.0);
  EXPECT_EQ(r.u(0, 0), 7.0);
  EXPECT_EQ(r.y(0, 0), 8.0);
  EXPECT_EQ(r.y(1, 1), 9.0);
  EXPECT_EQ(r.x(0, 1), 10.0);
}

TEST(RecordCsv, OptionalColumnsMissingValuesAndLayout) {
  // No u, no x; CRLF, blank lines, spaces, quoted header names; empty / NaN / nan = missing.
  const Record r =
      parse_record_csv("\"t\", \"y1\" ,y2\r\n0, 1.5,\r\n\r\n1,NaN, +2\n2 ,nan,-1e3\n\n", "r.csv");
  ASSERT_EQ(r.samples(), 3);
  EXPECT_EQ(r.nu(), 0);
  EXPECT_EQ(r.u.cols(), 3);
  EXPECT_FALSE(r.has_truth());
  EXPECT_EQ(r.y(0, 0), 1.5);
  EXPECT_TRUE(std::isnan(r.y(1, 0)));
  EXPECT_TRUE(std::isnan(r.y(0, 1)));
  EXPECT_EQ(r.y(1, 1), 2.0);
  EXPECT_TRUE(std::isnan(r.y(0, 2)));
  EXPECT_EQ(r.y(1, 2), -1000.0);
  EXPECT_NO_THROW(r.validate());
}

TEST(RecordCsv, MissingFile) {
  EXPECT_EQ(error_of([] { read_record_csv("no/such/record.csv"); }),
            "no/such/record.csv: cannot open: No such file or directory");
  EXPECT_EQ(error_of([] { read_record_csv("."); }), ".: cannot open: is a directory");
}

TEST(RecordCsv, MissingColumns) {
  EXPECT_EQ(parse_error("y1,u1\n1,2\n"), "r.csv:1: field 't': missing column");
  EXPECT_EQ(parse_error("t,u1\n1,2\n"), "r.csv:1: field 'y1': missing column");
  EXPECT_EQ(parse_error("t,y2\n1,2\n"), "r.csv:1: field 'y1': missing column");
  EXPECT_EQ(parse_error("t,y1,y3,y4\n1,2,3,4\n"),
            "r.csv:1: field 'y2': missing column (y columns must be numbered 1..4 without gaps)");
  EXPECT_EQ(parse_error("t,y1,u2\n1,2,3\n"),
            "r.csv:1: field 'u1': missing column (u columns must be numbered 1..2 without gaps)");
  EXPECT_EQ(parse_error("\n\nt,y1,x2\n1,2,3\n"),
            "r.csv:3: field 'x1': missing column (x columns must be numbered 1..2 without gaps)");
}

TEST(RecordCsv, BadHeader) {
  EXPECT_EQ(parse_error("t,y1,y1\n1,2,3\n"), "r.csv:1: field 'y1': duplicate column");
  EXPECT_EQ(parse_error("t,y1,speed\n1,2,3\n"),
            "r.csv:1: field 'speed': unknown column (expected t, u1.., y1.. and optionally x1..)");
  EXPECT_EQ(parse_error("t,y01\n1,2\n"),
            "r.csv:1: field 'y01': unknown column (expected t, u1.., y1.. and optionally x1..)");
  EXPECT_EQ(parse_error("t,,y1\n1,2,3\n"), "r.csv:1: empty column name in position 2");
}

TEST(RecordCsv, RaggedRow) {
  EXPECT_EQ(parse_error("t,u1,y1\n0,1,2\n1,2\n"), "r.csv:3: ragged row: 2 fields, the header has 3");
  EXPECT_EQ(parse_error("t,u1,y1\n0,1,2,\n"), "r.csv:2: ragged row: 4 fields, the header has 3");
}

TEST(RecordCsv, NonNumericCellNamesLineAndField) {
  std::string text = "t,u1,y1\n";
  for (int k = 0; k < 15; ++k) text += std::to_string(k) + ",1,2\n";
  text += "15,abc,2\n";  // line 17
  EXPECT_EQ(parse_error(text), "r.csv:17: field 'u1': not a number: \"abc\"");
  EXPECT_EQ(parse_error("t,y1\n0,1.5.2\n"), "r.csv:2: field 'y1': not a number: \"1.5.2\"");
  EXPECT_EQ(parse_error("t,y1\n0,0x10\n"), "r.csv:2: field 'y1': not a number: \"0x10\"");
  EXPECT_EQ(parse_error("t,y1\n0,1e999\n"), "r.csv:2: field 'y1': not a number: \"1e999\"");
  EXPECT_EQ(parse_error("t,u1,y1\n0,inf,1\n"), "r.csv:2: field 'u1': not finite: \"inf\"");
}

TEST(RecordCsv, MissingValuesOnlyInY) {
  EXPECT_EQ(parse_error("t,u1,y1\n0,,1\n"),
            "r.csv:2: field 'u1': empty cell (missing values are allowed only in y columns)");
  EXPECT_EQ(parse_error("t,u1,y1\n0,1,1\n1,NaN,1\n"),
            "r.csv:3: field 'u1': NaN (missing values are allowed only in y columns)");
  EXPECT_EQ(parse_error("t,y1\n,1\n"),
            "r.csv:2: field 't': empty cell (missing values are allowed only in y columns)");
  EXPECT_EQ(parse_error("t,y1,x1\n0,1,nan\n"),
            "r.csv:2: field 'x1': NaN (missing values are allowed only in y columns)");
}

TEST(RecordCsv, TimeMustIncrease) {
  EXPECT_EQ(parse_error("t,y1\n0,1\n1,1\n0.5,1\n"), "r.csv:4: field 't': not increasing: 0.5 after 1");
  EXPECT_EQ(parse_error("t,y1\n1,1\n1,1\n"), "r.csv:3: field 't': not increasing: 1 after 1");
}

TEST(RecordCsv, EmptyRecord) {
  EXPECT_EQ(parse_error(""), "r.csv: empty record: no header line");
  EXPECT_EQ(parse_error("\n \n"), "r.csv: empty record: no header line");
  EXPECT_EQ(parse_error("t,y1\n"), "r.csv: empty record: a header but no data rows");
}

TEST(RecordCsv, ErrorCarriesFileLineField) {
  try {
    parse_record_csv("t,y1\n0,1\n1,x\n", "data/r.csv");
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), "data/r.csv");
    EXPECT_EQ(e.line(), 3);
    EXPECT_EQ(e.field(), "y1");
    EXPECT_EQ(e.problem(), "not a number: \"x\"");
  }
}

TEST(RecordCsv, LongCellIsShortenedInTheMessage) {
  const std::string cell(100, 'z');
  EXPECT_EQ(parse_error("t,y1\n0," + cell + "\n"),
            "r.csv:2: field 'y1': not a number: \"" + std::string(40, 'z') + "...\"");
}

TEST(EstimateCsv, Layout) {
  Mat x(2, 2);
  x << 1, 2, 3, 4.5;
  EXPECT_EQ(format_estimate_csv(Vec::LinSpaced(2, 0, 1), x, Vec::Constant(2, 0.25)),
            "t,xhat1,xhat2,window_cost\n0,1,3,0.25\n1,2,4.5,0.25\n");
  EXPECT_EQ(format_estimate_csv(Vec::LinSpaced(2, 0, 1), x), "t,xhat1,xhat2\n0,1,3\n1,2,4.5\n");
  EXPECT_THROW(format_estimate_csv(Vec::LinSpaced(3, 0, 1), x), InvalidInput);
}

TEST(TableCsv, NumberedBlocksAndSingleColumns) {
  Mat x(2, 2);
  x << 1, 2, 3, 4.5;
  const Mat t = Vec::LinSpaced(2, 0, 1).transpose();
  Mat y(1, 2);
  y << std::numeric_limits<double>::quiet_NaN(), 0.1;
  EXPECT_EQ(format_table_csv({{"t", t, false}, {"xhat", x}, {"ypred", y}}),
            "t,xhat1,xhat2,ypred1\n0,1,3,nan\n1,2,4.5,0.1\n");
  EXPECT_THROW(format_table_csv({{"t", t, false}, {"xhat", Mat::Zero(2, 3)}}), InvalidInput);
}

}  // namespace
}  // namespace bomhe::io
