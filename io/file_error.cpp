#include "io/file_error.hpp"

#include <utility>

namespace bomhe::io {

std::string printable(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  auto escape = [&](unsigned char c) {
    static const char* hex = "0123456789abcdef";
    out += "\\x";
    out += hex[c >> 4];
    out += hex[c & 15];
  };
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
      ++i;
      continue;
    }
    // A well-formed UTF-8 sequence (other than the invisible U+FEFF, the BOM) is kept as it is.
    std::size_t n = c >= 0xc2 && c <= 0xdf ? 2 : c >= 0xe0 && c <= 0xef ? 3 : c >= 0xf0 && c <= 0xf4 ? 4 : 0;
    bool ok = n > 0 && i + n <= s.size();
    for (std::size_t k = 1; ok && k < n; ++k) ok = (static_cast<unsigned char>(s[i + k]) & 0xc0) == 0x80;
    if (ok && s.compare(i, 3, "\xef\xbb\xbf") == 0) ok = false;
    if (ok) {
      out.append(s, i, n);
      i += n;
    } else {
      escape(c);
      ++i;
    }
  }
  return out;
}

namespace {
std::string compose(const std::string& file, int line, const std::string& field, const std::string& problem) {
  std::string s = file;
  if (line > 0) s += ":" + std::to_string(line);
  s += ": ";
  if (!field.empty()) s += "field '" + field + "': ";
  return s + problem;
}
}  // namespace

FileError::FileError(std::string file, int line, std::string field, std::string problem)
    : InvalidInput(compose(printable(file), line, printable(field), printable(problem))),
      file_(std::move(file)),
      line_(line),
      field_(std::move(field)),
      problem_(std::move(problem)) {}

}  // namespace bomhe::io
