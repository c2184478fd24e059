// Record column maps (--columns, the learn spec's "columns") and the irregular-time warning.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "io/file_error.hpp"
#include "io/learn_spec.hpp"
#include "io/record_csv.hpp"

namespace {

using bomhe::InvalidInput;
using bomhe::io::ColumnMap;
using bomhe::io::FileError;
using bomhe::io::parse_column_map;
using bomhe::io::parse_record_csv;

const std::string kText =
    "k,t_s,flow,valve,level,note\n"
    "0,0.0,1.5,0.1,5.0,a\n"
    "\n"
    "1,4.0,1.6,0.2,,b\n"
    "2,8.0,1.7,0.3,5.2,c\n";

TEST(ColumnMap, ParsesRolesInOrder) {
  const ColumnMap m = parse_column_map("t=t_s,u=flow,u=valve,y=level,x=h1");
  EXPECT_EQ(m.t, "t_s");
  EXPECT_EQ(m.u, (std::vector<std::string>{"flow", "valve"}));
  EXPECT_EQ(m.y, (std::vector<std::string>{"level"}));
  EXPECT_EQ(m.x, (std::vector<std::string>{"h1"}));
}

TEST(ColumnMap, MalformedMapsNameTheOption) {
  for (const char* bad : {"t=t_s,u=flow", "t=a,t=b,y=c", "y=a,u=a", "z=a,y=b", "y=", "level"}) {
    try {
      parse_column_map(bad, "--columns");
      ADD_FAILURE() << bad;
    } catch (const InvalidInput& e) {
      EXPECT_EQ(std::string(e.what()).rfind("--columns: ", 0), 0u) << e.what();
    }
  }
}

TEST(ColumnMap, ReadsTheMappedColumnsAndIgnoresTheRest) {
  const bomhe::Record r =
      parse_record_csv(kText, "rec.csv", parse_column_map("t=t_s,u=valve,u=flow,y=level"));
  ASSERT_EQ(r.samples(), 3);
  ASSERT_EQ(r.nu(), 2);
  EXPECT_DOUBLE_EQ(r.u(0, 2), 0.3);  // valve first, as mapped
  EXPECT_DOUBLE_EQ(r.u(1, 2), 1.7);
  EXPECT_TRUE(std::isnan(r.y(0, 1)));  // an empty y cell is a missing measurement
  EXPECT_DOUBLE_EQ(r.t(2), 8.0);
  // Without t: the sample index.
  const bomhe::Record s = parse_record_csv(kText, "rec.csv", parse_column_map("u=flow,y=level"));
  EXPECT_DOUBLE_EQ(s.t(2), 2.0);
}

TEST(ColumnMap, ErrorsUseTheFileNamesAndLines) {
  try {
    parse_record_csv(kText, "rec.csv", parse_column_map("t=t_s,u=pump,y=level"));
    ADD_FAILURE();
  } catch (const FileError& e) {
    EXPECT_EQ(std::string(e.what()), "rec.csv:1: field 'pump': no such column (named by --columns for u)");
  }
  try {
    parse_record_csv(kText, "rec.csv", parse_column_map("t=t_s,u=note,y=level"));
    ADD_FAILURE();
  } catch (const FileError& e) {
    EXPECT_EQ(e.line(), 2);
    EXPECT_EQ(e.field(), "note");  // the file's name, not u1
  }
}

TEST(ColumnMap, IrregularTimeWarning) {
  const bomhe::Record r = parse_record_csv(kText, "rec.csv", parse_column_map("t=t_s,y=level"));
  EXPECT_EQ(bomhe::io::irregular_time_warning(r, "rec.csv"), "");
  const bomhe::Record q = parse_record_csv("a,b\n0,1\n1,2\n3,1\n", "q.csv", parse_column_map("t=a,y=b"));
  EXPECT_NE(bomhe::io::irregular_time_warning(q, "q.csv").find("q.csv: warning: irregular time stamps"),
            std::string::npos);
}

TEST(ColumnMap, LearnSpecColumns) {
  const std::string base = R"("base": {"A": [[0.5]], "B": [[1]], "C": [[1]], "Q": 1, "R": 1, "P0": 1}, )";
  const auto spec = bomhe::io::parse_learn_spec(
      "{" + base +
          R"("free": "nonzeros_of_A", "bounds": [-1, 1], "columns": {"t": "t_s", "u": ["flow"], "y": "level"}})",
      "s.json");
  EXPECT_EQ(spec.columns.t, "t_s");
  EXPECT_EQ(spec.columns.u, (std::vector<std::string>{"flow"}));
  EXPECT_EQ(spec.columns.y, (std::vector<std::string>{"level"}));
  EXPECT_THROW(
      bomhe::io::parse_learn_spec(
          "{" + base + R"("free": "nonzeros_of_A", "bounds": [-1, 1], "columns": {"y": "a", "w": "b"}})",
          "s.json"),
      InvalidInput);
  EXPECT_THROW(
      bomhe::io::parse_learn_spec(
          "{" + base + R"("free": "nonzeros_of_A", "bounds": [-1, 1], "columns": {"u": ["a"]}})", "s.json"),
      InvalidInput);
  EXPECT_THROW(
      bomhe::io::parse_learn_spec(
          "{" + base + R"("free": "nonzeros_of_A", "bounds": [-1, 1], "columns": {"y": ["a,b"]}})", "s.json"),
      InvalidInput);
}

}  // namespace
