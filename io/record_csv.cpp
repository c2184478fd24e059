#include "io/record_csv.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <string_view>
#include <vector>

#include "io/atomic_file.hpp"
#include "io/file_error.hpp"
#include "io/number_format.hpp"
#include "io/run_files.hpp"

namespace bomhe::io {

namespace {

struct Column {
  char kind = 't';  // 't', 'u', 'y' or 'x'
  int index = 0;    // 0-based component (0 for t)
  std::string name;
};

// "t", or one of u/y/x followed by a positive integer without leading zeros.
std::optional<Column> parse_column_name(std::string_view name) {
  if (name == "t") return Column{'t', 0, "t"};
  if (name.size() < 2 || (name[0] != 'u' && name[0] != 'y' && name[0] != 'x')) return std::nullopt;
  if (name[1] == '0' || name.size() > 8) return std::nullopt;
  int k = 0;
  for (std::size_t i = 1; i < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9') return std::nullopt;
    k = 10 * k + (name[i] - '0');
  }
  return Column{name[0], k - 1, std::string(name)};
}

std::vector<std::string_view> split_fields(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  for (;;) {
    const auto comma = line.find(',', start);
    out.push_back(
        trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  // A quoted cell ("y1") is read as its content; CSV writers quote header names.
  for (auto& f : out)
    if (f.size() >= 2 && f.front() == '"' && f.back() == '"') f = f.substr(1, f.size() - 2);
  return out;
}

bool is_nan_text(std::string_view s) {
  if (s.size() != 3) return false;
  return (s[0] == 'n' || s[0] == 'N') && (s[1] == 'a' || s[1] == 'A') && (s[2] == 'n' || s[2] == 'N');
}

// The largest index per kind, checking that 1..max are all present.
int count_of(const std::vector<Column>& cols, char kind, const std::string& file, int header_line) {
  std::vector<bool> seen;
  for (const auto& c : cols)
    if (c.kind == kind) {
      if (static_cast<int>(seen.size()) <= c.index) seen.resize(static_cast<std::size_t>(c.index) + 1, false);
      seen[static_cast<std::size_t>(c.index)] = true;
    }
  for (std::size_t i = 0; i < seen.size(); ++i)
    if (!seen[i])
      throw FileError(file, header_line, std::string(1, kind) + std::to_string(i + 1),
                      "missing column (" + std::string(1, kind) + " columns must be numbered 1.." +
                          std::to_string(seen.size()) + " without gaps)");
  return static_cast<int>(seen.size());
}

std::string quoted(std::string_view s) {
  constexpr std::size_t kMax = 40;
  std::string q(s.substr(0, kMax));
  if (s.size() > kMax) q += "...";
  return "\"" + q + "\"";
}

}  // namespace

Record parse_record_csv(const std::string& text, const std::string& file, Outputs outputs) {
  // A UTF-8 byte order mark is skipped, as the JSON reader does; UTF-16 and NUL bytes are refused.
  std::string_view body(text);
  if (body.substr(0, 3) == "\xef\xbb\xbf") body.remove_prefix(3);
  if (body.size() >= 2 &&
      ((body[0] == '\xff' && body[1] == '\xfe') || (body[0] == '\xfe' && body[1] == '\xff')))
    throw FileError(file, 1, "", "UTF-16 text (byte order mark); save the record as UTF-8 or ASCII");
  if (const auto nul = body.find('\0'); nul != std::string_view::npos) {
    const int line =
        1 + static_cast<int>(std::count(body.begin(), body.begin() + static_cast<long>(nul), '\n'));
    throw FileError(file, line, "", "NUL byte (a binary or UTF-16 file?); a record is CSV text");
  }
  // Lines with their 1-based numbers; blank lines are skipped, CRLF accepted.
  std::vector<std::pair<int, std::string_view>> lines;
  {
    std::string_view rest(body);
    int number = 0;
    while (!rest.empty()) {
      const auto nl = rest.find('\n');
      std::string_view line = rest.substr(0, nl);
      rest = nl == std::string_view::npos ? std::string_view() : rest.substr(nl + 1);
      ++number;
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      if (!trim(line).empty()) lines.emplace_back(number, line);
    }
  }
  if (lines.empty()) throw FileError(file, 0, "", "empty record: no header line");

  const int header_line = lines.front().first;
  const auto names = split_fields(lines.front().second);
  std::vector<Column> cols;
  std::map<std::string, int> position;
  for (std::size_t j = 0; j < names.size(); ++j) {
    if (names[j].empty())
      throw FileError(file, header_line, "", "empty column name in position " + std::to_string(j + 1));
    const auto col = parse_column_name(names[j]);
    if (!col)
      throw FileError(file, header_line, std::string(names[j]),
                      "unknown column (expected t, u1.., y1.. and optionally x1..)");
    if (!position.emplace(col->name, static_cast<int>(j)).second)
      throw FileError(file, header_line, col->name, "duplicate column");
    cols.push_back(*col);
  }
  if (!position.count("t")) throw FileError(file, header_line, "t", "missing column");
  if (outputs == Outputs::required && !position.count("y1"))
    throw FileError(file, header_line, "y1", "missing column");
  const int nu = count_of(cols, 'u', file, header_line), ny = count_of(cols, 'y', file, header_line),
            nx = count_of(cols, 'x', file, header_line);

  const auto samples = static_cast<Eigen::Index>(lines.size() - 1);
  if (samples == 0) throw FileError(file, 0, "", "empty record: a header but no data rows");
  Record r;
  r.t.resize(samples);
  r.u.resize(nu, samples);
  r.y.resize(ny, samples);
  r.x.resize(nx, samples);

  for (Eigen::Index k = 0; k < samples; ++k) {
    const auto& [line_no, line] = lines[static_cast<std::size_t>(k) + 1];
    const auto cells = split_fields(line);
    if (cells.size() != cols.size())
      throw FileError(file, line_no, "",
                      "ragged row: " + std::to_string(cells.size()) + " fields, the header has " +
                          std::to_string(cols.size()));
    for (std::size_t j = 0; j < cols.size(); ++j) {
      const Column& c = cols[j];
      const std::string_view cell = cells[j];
      double v;
      if (c.kind == 'y' && (cell.empty() || is_nan_text(cell))) {
        v = std::numeric_limits<double>::quiet_NaN();
      } else if (cell.empty()) {
        throw FileError(file, line_no, c.name, "empty cell (missing values are allowed only in y columns)");
      } else if (is_nan_text(cell)) {
        throw FileError(file, line_no, c.name, "NaN (missing values are allowed only in y columns)");
      } else {
        const auto parsed = parse_number(cell);
        if (!parsed) throw FileError(file, line_no, c.name, "not a number: " + quoted(cell));
        if (!std::isfinite(*parsed)) throw FileError(file, line_no, c.name, "not finite: " + quoted(cell));
        v = *parsed;
      }
      switch (c.kind) {
        case 't':
          r.t[k] = v;
          break;
        case 'u':
          r.u(c.index, k) = v;
          break;
        case 'y':
          r.y(c.index, k) = v;
          break;
        default:
          r.x(c.index, k) = v;
          break;
      }
    }
    if (k > 0 && !(r.t[k] > r.t[k - 1]))
      throw FileError(file, line_no, "t",
                      "not increasing: " + format_number(r.t[k]) + " after " + format_number(r.t[k - 1]));
  }
  if (nx == 0) r.x.resize(0, 0);
  return r;
}

Record read_record_csv(const std::string& path) { return parse_record_csv(read_text_file(path), path); }

std::string format_record_csv(const Record& r) {
  r.validate();
  const Eigen::Index T1 = r.y.cols();
  const bool truth = r.has_truth();
  std::string s = "t";
  for (Eigen::Index i = 0; i < r.u.rows(); ++i) s += ",u" + std::to_string(i + 1);
  for (Eigen::Index i = 0; i < r.y.rows(); ++i) s += ",y" + std::to_string(i + 1);
  if (truth)
    for (Eigen::Index i = 0; i < r.x.rows(); ++i) s += ",x" + std::to_string(i + 1);
  s += '\n';
  for (Eigen::Index k = 0; k < T1; ++k) {
    s += format_number(r.t.size() ? r.t[k] : static_cast<double>(k));
    for (Eigen::Index i = 0; i < r.u.rows(); ++i) s += "," + format_number(r.u(i, k));
    for (Eigen::Index i = 0; i < r.y.rows(); ++i) s += "," + format_number(r.y(i, k));
    if (truth)
      for (Eigen::Index i = 0; i < r.x.rows(); ++i) s += "," + format_number(r.x(i, k));
    s += '\n';
  }
  return s;
}

void write_record_csv(const std::string& path, const Record& r) { write_output(path, format_record_csv(r)); }

std::string format_estimate_csv(const Vec& t, const Mat& x_hat, const Vec& extra,
                                const std::string& extra_name) {
  if (t.size() != x_hat.cols() || (extra.size() && extra.size() != x_hat.cols()))
    throw InvalidInput("estimate table: t, x_hat and " + extra_name + " differ in length");
  std::string s = "t";
  for (Eigen::Index i = 0; i < x_hat.rows(); ++i) s += ",xhat" + std::to_string(i + 1);
  if (extra.size()) s += "," + extra_name;
  s += '\n';
  for (Eigen::Index k = 0; k < x_hat.cols(); ++k) {
    s += format_number(t[k]);
    for (Eigen::Index i = 0; i < x_hat.rows(); ++i) s += "," + format_number(x_hat(i, k));
    if (extra.size()) s += "," + format_number(extra[k]);
    s += '\n';
  }
  return s;
}

// ---- column maps

ColumnMap parse_column_map(const std::string& text, const std::string& option, Outputs outputs) {
  ColumnMap map;
  map.option = option;
  std::vector<std::string> seen;
  const auto fail = [&](const std::string& problem) -> void {
    throw InvalidInput(option + ": " + problem + " (expected role=name pairs, e.g. t=t_s,u=u_V,y=y_V)");
  };
  for (std::string_view item : split_fields(text)) {
    const auto eq = item.find('=');
    if (eq == std::string_view::npos) fail("\"" + std::string(item) + "\" is not role=name");
    const std::string role(trim(item.substr(0, eq))), name(trim(item.substr(eq + 1)));
    if (name.empty()) fail("empty column name for " + role);
    if (std::find(seen.begin(), seen.end(), name) != seen.end()) fail("column \"" + name + "\" mapped twice");
    seen.push_back(name);
    if (role == "t") {
      if (!map.t.empty()) fail("t mapped twice");
      map.t = name;
    } else if (role == "u") {
      map.u.push_back(name);
    } else if (role == "y") {
      map.y.push_back(name);
    } else if (role == "x") {
      map.x.push_back(name);
    } else {
      fail("unknown role \"" + role + "\" (roles are t, u, y, x)");
    }
  }
  if (outputs == Outputs::required && map.y.empty()) fail("no output column (y=name)");
  return map;
}

// The mapped columns are copied, in role order, into a table with canonical names (t, u1.., y1..,
// x1..) that the plain parser reads; blank lines are kept so line numbers stay those of the file.
// Errors from the plain parser are given back with the file's own column names.
Record parse_record_csv(const std::string& text, const std::string& file, const ColumnMap& map,
                        Outputs outputs) {
  if (map.empty()) return parse_record_csv(text, file, outputs);
  std::vector<std::pair<std::string, std::string>> roles;  // (canonical, file name)
  if (!map.t.empty()) roles.emplace_back("t", map.t);
  for (std::size_t i = 0; i < map.u.size(); ++i) roles.emplace_back("u" + std::to_string(i + 1), map.u[i]);
  for (std::size_t i = 0; i < map.y.size(); ++i) roles.emplace_back("y" + std::to_string(i + 1), map.y[i]);
  for (std::size_t i = 0; i < map.x.size(); ++i) roles.emplace_back("x" + std::to_string(i + 1), map.x[i]);

  std::string out;
  std::vector<std::size_t> pick;
  bool header_done = false;
  int line_no = 0, row = 0;
  std::string_view rest(text);
  while (!rest.empty()) {
    const auto nl = rest.find('\n');
    std::string_view line = rest.substr(0, nl);
    rest = nl == std::string_view::npos ? std::string_view() : rest.substr(nl + 1);
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (trim(line).empty()) {
      out += '\n';
      continue;
    }
    const auto cells = split_fields(line);
    if (!header_done) {
      header_done = true;
      for (const auto& [canonical, name] : roles) {
        const auto it = std::find(cells.begin(), cells.end(), name);
        if (it == cells.end())
          throw FileError(file, line_no, name,
                          "no such column (named by " + map.option + " for " + canonical.substr(0, 1) + ")");
        pick.push_back(static_cast<std::size_t>(it - cells.begin()));
      }
      if (map.t.empty()) out += "t";
      for (std::size_t j = 0; j < roles.size(); ++j) out += (j || map.t.empty() ? "," : "") + roles[j].first;
      out += '\n';
      continue;
    }
    const std::size_t width = pick.empty() ? 0 : *std::max_element(pick.begin(), pick.end()) + 1;
    if (cells.size() < width)
      throw FileError(file, line_no, "", "ragged row: " + std::to_string(cells.size()) + " fields");
    if (map.t.empty()) out += std::to_string(row);
    for (std::size_t j = 0; j < pick.size(); ++j) {
      if (j || map.t.empty()) out += ',';
      out += cells[pick[j]];
    }
    out += '\n';
    ++row;
  }
  try {
    return parse_record_csv(out, file, outputs);
  } catch (const FileError& e) {
    for (const auto& [canonical, name] : roles)
      if (e.field() == canonical) throw FileError(e.file(), e.line(), name, e.problem());
    throw;
  }
}

Record read_record_csv(const std::string& path, const ColumnMap& map, Outputs outputs) {
  return parse_record_csv(read_text_file(path), path, map, outputs);
}

std::string irregular_time_warning(const Record& r, const std::string& file) {
  if (r.t.size() < 3) return "";
  const Vec dt = r.t.tail(r.t.size() - 1) - r.t.head(r.t.size() - 1);
  const double lo = dt.minCoeff(), hi = dt.maxCoeff(), mean = dt.mean();
  if (!(hi - lo > 1e-6 * std::abs(mean))) return "";
  std::ostringstream os;
  os << file << ": warning: irregular time stamps (steps from " << format_number(lo) << " to "
     << format_number(hi) << "); the model is discrete-time, one step per sample";
  return os.str();
}

}  // namespace bomhe::io
