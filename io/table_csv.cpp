#include "io/table_csv.hpp"

#include "io/number_format.hpp"

namespace bomhe::io {

std::string format_table_csv(const std::vector<CsvBlock>& blocks) {
  if (blocks.empty()) return "";
  const Eigen::Index n = blocks.front().values.cols();
  std::string s;
  for (const CsvBlock& b : blocks) {
    if (b.values.cols() != n)
      throw InvalidInput("table: column '" + b.name + "' has " + std::to_string(b.values.cols()) +
                         " samples, expected " + std::to_string(n));
    for (Eigen::Index i = 0; i < b.values.rows(); ++i)
      s += (s.empty() ? "" : ",") + b.name + (b.numbered ? std::to_string(i + 1) : "");
  }
  s += '\n';
  for (Eigen::Index k = 0; k < n; ++k) {
    bool first = true;
    for (const CsvBlock& b : blocks)
      for (Eigen::Index i = 0; i < b.values.rows(); ++i) {
        if (!first) s += ',';
        s += format_number(b.values(i, k));
        first = false;
      }
    s += '\n';
  }
  return s;
}

}  // namespace bomhe::io
