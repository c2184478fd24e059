#pragma once
// Records as CSV (docs/conventions.md, "Files and errors"). Header `t,u1..,y1..[,x1..]`: columns are found by
// name in any order, u and x (the true state) are optional, numbering has no gaps. A missing measurement is
// an empty cell or NaN in a y column; t, u and x cells must be finite numbers, t strictly increasing. Every
// problem throws FileError naming the file, the line and the column, e.g.
//   record.csv:17: field 'u1': not a number: "abc"

#include <string>
#include <vector>

#include "bomhe/models/types.hpp"

namespace bomhe::io {

// Whether a record must have measurement columns: an estimation record must; a table of inputs
// (`simulate --record`) need not, and then has y with 0 rows.
enum class Outputs { required, optional };

// `file` is the name used in error messages.
Record parse_record_csv(const std::string& text, const std::string& file,
                        Outputs outputs = Outputs::required);
Record read_record_csv(const std::string& path);

// Shortest round-trip numbers, "nan" for a missing measurement. An empty r.t is written as 0..T.
std::string format_record_csv(const Record& r);
void write_record_csv(const std::string& path, const Record& r);  // atomic

// Estimates: `t,xhat1..[,<extra name>]`; extra (e.g. the window cost J'_t) may be empty.
std::string format_estimate_csv(const Vec& t, const Mat& x_hat, const Vec& extra = Vec(),
                                const std::string& extra_name = "window_cost");

// ---- Mapping a record's own column names to the roles t, u, y, x (`--columns`, learn spec
// "columns"). Syntax: comma-separated role=name pairs, a role repeated for several columns in
// order:  t=t_s,u=u_V,y=y_V   or   u=flow,u=valve,y=level,x=h1,x=h2.  The map names the columns to
// read; every other column of the file is ignored. t may be left out (t = 0, 1, 2, ...); at least
// one y is required. A mapped name absent from the header is an error naming the column and
// `option` (the command-line option or spec field the map came from).
struct ColumnMap {
  std::string t;  // empty: t = sample index
  std::vector<std::string> u, y, x;
  std::string option = "--columns";
  bool empty() const { return t.empty() && u.empty() && y.empty() && x.empty(); }
};

// Throws InvalidInput naming `option` for a malformed map (unknown role, empty name, a name used
// twice, two t, no y unless outputs are optional).
ColumnMap parse_column_map(const std::string& text, const std::string& option = "--columns",
                           Outputs outputs = Outputs::required);

// With an empty map these are the plain readers above.
Record parse_record_csv(const std::string& text, const std::string& file, const ColumnMap& map,
                        Outputs outputs = Outputs::required);
Record read_record_csv(const std::string& path, const ColumnMap& map, Outputs outputs = Outputs::required);

// A warning (empty when none) when the time stamps are not evenly spaced (relative spread of the
// steps above 1e-6): the models are discrete-time, one step per sample.
std::string irregular_time_warning(const Record& r, const std::string& file);

}  // namespace bomhe::io
