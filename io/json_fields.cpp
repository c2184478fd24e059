#include "io/json_fields.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "bomhe/models/validation.hpp"
#include "io/file_error.hpp"

namespace bomhe::io {

using nlohmann::json;

namespace {

std::string type_name(const json& j) {
  if (j.is_null()) return "null";
  if (j.is_boolean()) return "a boolean";
  if (j.is_number()) return "a number";
  if (j.is_string()) return "a string";
  if (j.is_array()) return "an array";
  return "an object";
}

}  // namespace

namespace {

// Duplicate keys are bad input (nlohmann keeps the last one silently): the parser callback tracks
// the keys of every open object and the path to it.
struct DuplicateKey {
  std::string path;
};

class KeyTracker {
 public:
  bool operator()(int, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
        element_starts();
        frames_.push_back({true, {}, "", -1});
        break;
      case json::parse_event_t::array_start:
        element_starts();
        frames_.push_back({false, {}, "", -1});
        break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        if (!frames_.empty()) frames_.pop_back();
        break;
      case json::parse_event_t::key: {
        Frame& f = frames_.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second) throw DuplicateKey{path()};
        break;
      }
      case json::parse_event_t::value:
        element_starts();
        break;
    }
    return true;
  }

 private:
  struct Frame {
    bool object;
    std::set<std::string> keys;
    std::string key;
    long index;
  };
  void element_starts() {
    if (!frames_.empty() && !frames_.back().object) ++frames_.back().index;
  }
  std::string path() const {
    std::string p;
    for (const Frame& f : frames_)
      p = f.object ? join_path(p, f.key) : index_path(p, static_cast<std::size_t>(std::max(0L, f.index)));
    return p;
  }
  std::vector<Frame> frames_;
};

}  // namespace

json parse_json_text(const std::string& text, const std::string& file) {
  if (text.size() >= 2 &&
      ((text[0] == '\xff' && text[1] == '\xfe') || (text[0] == '\xfe' && text[1] == '\xff')))
    throw FileError(file, 1, "", "UTF-16 text (byte order mark); save the file as UTF-8");
  if (const auto nul = text.find('\0'); nul != std::string::npos) {
    // nlohmann reports a NUL as an invalid literal; say what it is and where.
    int line = 1;
    std::size_t line_start = 0;
    for (std::size_t i = 0; i < nul; ++i)
      if (text[i] == '\n') {
        ++line;
        line_start = i + 1;
      }
    const bool after = json::accept(text.substr(0, nul));
    throw FileError(file, line, "",
                    "column " + std::to_string(nul - line_start + 1) +
                        (after ? ": NUL bytes after the JSON document (a file padded with zeros?)"
                               : ": a NUL byte (not JSON text)"));
  }
  try {
    return json::parse(text, KeyTracker());
  } catch (const DuplicateKey& d) {
    throw FileError(file, 0, d.path, "duplicate key (each key may appear once in an object)");
  } catch (const json::parse_error& e) {
    // nlohmann gives a byte offset (1-based, one past the offending character); turn it into
    // line:column of the text.
    const std::size_t byte = std::min<std::size_t>(e.byte == 0 ? 0 : e.byte - 1, text.size());
    int line = 1;
    std::size_t line_start = 0;
    for (std::size_t i = 0; i < byte; ++i)
      if (text[i] == '\n') {
        ++line;
        line_start = i + 1;
      }
    std::string msg = e.what();
    // "[json.exception.parse_error.101] parse error at line 1, column 2: syntax error ..." -> the reason.
    const auto colon = msg.find(": ", msg.find("parse error"));
    if (colon != std::string::npos) msg = msg.substr(colon + 2);
    throw FileError(file, text.empty() ? 0 : line, "",
                    "column " + std::to_string(byte - line_start + 1) + ": invalid JSON: " + msg);
  } catch (const json::exception& e) {
    // Anything else the parser throws, e.g. out_of_range 406 for a number like 7e777.
    std::string msg = e.what();
    const auto bracket = msg.find("] ");
    if (bracket != std::string::npos) msg = msg.substr(bracket + 2);
    throw FileError(file, 0, "", "invalid JSON: " + msg);
  }
}

void JsonFields::fail(const std::string& field, const std::string& problem) const {
  throw FileError(file_, 0, field, problem);
}

const json* JsonFields::member(const json& obj, const std::string& key, const std::string& path) const {
  if (!obj.is_object())
    fail(path.empty() ? "(top level)" : path, "expected an object, got " + type_name(obj));
  const auto it = obj.find(key);
  return it == obj.end() ? nullptr : &*it;
}

const json& JsonFields::required(const json& obj, const std::string& key, const std::string& path) const {
  const json* j = member(obj, key, path);
  if (!j) fail(join_path(path, key), "missing");
  return *j;
}

void JsonFields::only_keys(const json& obj, const std::vector<std::string>& known,
                           const std::string& path) const {
  if (!obj.is_object())
    fail(path.empty() ? "(top level)" : path, "expected an object, got " + type_name(obj));
  for (const auto& item : obj.items())
    if (std::find(known.begin(), known.end(), item.key()) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      fail(join_path(path, item.key()), "unknown field (known: " + list + ")");
    }
}

double JsonFields::number(const json& j, const std::string& path) const {
  if (!j.is_number()) fail(path, "expected a number, got " + type_name(j));
  const double v = j.get<double>();
  if (!std::isfinite(v)) fail(path, "not finite");
  return v;
}

double JsonFields::bound(const json& j, const std::string& path) const {
  if (j.is_string()) {
    const auto s = j.get<std::string>();
    if (s == "inf" || s == "+inf") return std::numeric_limits<double>::infinity();
    if (s == "-inf") return -std::numeric_limits<double>::infinity();
    fail(path, "expected a number, \"inf\" or \"-inf\", got \"" + s + "\"");
  }
  return number(j, path);
}

long long JsonFields::integer(const json& j, const std::string& path) const {
  if (j.is_number_integer()) return j.get<long long>();
  if (j.is_number_float()) {
    const double v = j.get<double>();
    if (std::isfinite(v) && v == std::floor(v) && std::fabs(v) < 9e15) return static_cast<long long>(v);
  }
  fail(path, "expected an integer, got " + (j.is_number() ? j.dump() : type_name(j)));
}

bool JsonFields::boolean(const json& j, const std::string& path) const {
  if (!j.is_boolean()) fail(path, "expected true or false, got " + type_name(j));
  return j.get<bool>();
}

std::string JsonFields::string(const json& j, const std::string& path) const {
  if (!j.is_string()) fail(path, "expected a string, got " + type_name(j));
  return j.get<std::string>();
}

Vec JsonFields::vector(const json& j, const std::string& path, int n) const {
  if (!j.is_array()) fail(path, "expected an array of numbers, got " + type_name(j));
  if (n >= 0 && static_cast<int>(j.size()) != n)
    fail(path, "expected " + std::to_string(n) + " numbers, got " + std::to_string(j.size()));
  Vec v(static_cast<Eigen::Index>(j.size()));
  for (std::size_t i = 0; i < j.size(); ++i)
    v[static_cast<Eigen::Index>(i)] = number(j[i], index_path(path, i));
  return v;
}

Mat JsonFields::matrix(const json& j, const std::string& path, int rows, int cols, bool allow_null) const {
  if (!j.is_array()) fail(path, "expected an array of rows, got " + type_name(j));
  if (rows >= 0 && static_cast<int>(j.size()) != rows)
    fail(path, "expected " + std::to_string(rows) + " rows, got " + std::to_string(j.size()));
  if (j.empty()) return Mat(0, cols > 0 ? cols : 0);
  for (std::size_t i = 0; i < j.size(); ++i)
    if (!j[i].is_array())
      fail(index_path(path, i), "expected a row (an array of numbers), got " + type_name(j[i]));
  const int c = cols >= 0 ? cols : static_cast<int>(j[0].size());
  Mat M(static_cast<Eigen::Index>(j.size()), c);
  for (std::size_t i = 0; i < j.size(); ++i) {
    const auto row = index_path(path, i);
    if (static_cast<int>(j[i].size()) != c)
      fail(row, "expected " + std::to_string(c) + " numbers, got " + std::to_string(j[i].size()));
    for (std::size_t k = 0; k < j[i].size(); ++k) {
      const auto& e = j[i][k];
      M(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(k)) =
          allow_null && e.is_null() ? std::numeric_limits<double>::quiet_NaN()
                                    : number(e, index_path(row, k));
    }
  }
  return M;
}

Mat JsonFields::covariance(const json& j, const std::string& path, int n) const {
  Mat M;
  if (j.is_number()) {
    M = number(j, path) * Mat::Identity(n, n);
  } else if (j.is_array() && (j.empty() || !j[0].is_array())) {
    M = vector(j, path, n).asDiagonal();
  } else {
    M = matrix(j, path, n, n);
  }
  try {
    require_spd(M, path, n);
  } catch (const InvalidInput& e) {
    // require_spd's message starts with `what`; keep its reason only.
    std::string reason = e.what();
    if (reason.rfind(path + ": ", 0) == 0) reason = reason.substr(path.size() + 2);
    fail(path,
         reason + " (a covariance: a number, its diagonal, or a full symmetric positive definite matrix)");
  }
  return M;
}

Vec JsonFields::bound_vector(const json& j, const std::string& path, int n) const {
  if (!j.is_array()) return Vec::Constant(n, bound(j, path));
  if (static_cast<int>(j.size()) != n)
    fail(path, "expected " + std::to_string(n) + " bounds, got " + std::to_string(j.size()));
  Vec v(n);
  for (int i = 0; i < n; ++i)
    v[i] = bound(j[static_cast<std::size_t>(i)], index_path(path, static_cast<std::size_t>(i)));
  return v;
}

json to_json(const Vec& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(std::isfinite(v[i]) ? json(v[i]) : json(nullptr));
  return a;
}

json to_json(const Mat& m) {
  json a = json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) a.push_back(to_json(Vec(m.row(i).transpose())));
  return a;
}

json bound_to_json(const Vec& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (std::isinf(v[i]))
      a.push_back(v[i] > 0 ? "inf" : "-inf");
    else
      a.push_back(v[i]);
  }
  return a;
}

std::string index_path(const std::string& path, std::size_t i) {
  return path + "[" + std::to_string(i) + "]";
}

std::string join_path(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : prefix + "." + key;
}

}  // namespace bomhe::io
