#pragma once
// A table of numbered column blocks as CSV: `t,xhat1..,yhat1..,ypred1..,var_x1..` and the like.
// Shortest round-trip numbers, "nan" for a missing value.

#include <string>
#include <vector>

#include "bomhe/models/types.hpp"

namespace bomhe::io {

struct CsvBlock {
  std::string name;  // column name, or prefix of numbered columns (name1, name2, ...)
  Mat values;        // one row per column, one column per sample
  bool numbered = true;
};

// Throws InvalidInput when the blocks differ in their number of samples.
std::string format_table_csv(const std::vector<CsvBlock>& blocks);

}  // namespace bomhe::io
