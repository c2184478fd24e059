#pragma once
// Reading typed fields out of a JSON document with errors that name the file and the field path
// (e.g. `model.json: field 'A[2]': expected 5 numbers, got 4`). Shared by the model, learn-spec
// and result readers.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bomhe/models/types.hpp"

namespace bomhe::io {

// Parses JSON text; a syntax error becomes FileError at the line (and column) nlohmann reports.
nlohmann::json parse_json_text(const std::string& text, const std::string& file);

class JsonFields {
 public:
  explicit JsonFields(std::string file) : file_(std::move(file)) {}
  const std::string& file() const { return file_; }

  [[noreturn]] void fail(const std::string& field, const std::string& problem) const;

  // Object member (nullptr when absent); fails when `obj` is not an object.
  const nlohmann::json* member(const nlohmann::json& obj, const std::string& key,
                               const std::string& path) const;
  const nlohmann::json& required(const nlohmann::json& obj, const std::string& key,
                                 const std::string& path) const;
  // Fails on a key not in `known`.
  void only_keys(const nlohmann::json& obj, const std::vector<std::string>& known,
                 const std::string& path) const;

  double number(const nlohmann::json& j, const std::string& path) const;  // finite
  double bound(const nlohmann::json& j, const std::string& path) const;   // number or "inf"/"-inf"
  long long integer(const nlohmann::json& j, const std::string& path) const;
  bool boolean(const nlohmann::json& j, const std::string& path) const;
  std::string string(const nlohmann::json& j, const std::string& path) const;
  Vec vector(const nlohmann::json& j, const std::string& path, int n = -1) const;  // n < 0: any size
  // Rows of numbers, all of equal length. rows/cols < 0: any. `null` entries read as NaN when allowed.
  Mat matrix(const nlohmann::json& j, const std::string& path, int rows = -1, int cols = -1,
             bool allow_null = false) const;
  // A covariance: a number s (s·I), a list (its diagonal) or a full n x n matrix; SPD.
  Mat covariance(const nlohmann::json& j, const std::string& path, int n) const;
  // A bound vector: a number (every component) or a list of n numbers / "inf" / "-inf".
  Vec bound_vector(const nlohmann::json& j, const std::string& path, int n) const;

 private:
  std::string file_;
};

// JSON for numbers that may be non-finite: NaN and ±inf become null (JSON has no such numbers).
nlohmann::json to_json(const Vec& v);
nlohmann::json to_json(const Mat& m);        // list of rows
nlohmann::json bound_to_json(const Vec& v);  // ±inf as "inf"/"-inf"

// JSON path helpers: "A" + index(2) -> "A[2]"; join("model", "A") -> "model.A".
std::string index_path(const std::string& path, std::size_t i);
std::string join_path(const std::string& prefix, const std::string& key);

}  // namespace bomhe::io
