#pragma once
// Checks and reads shared by the bomhe command and the Python module: does a record fit a model,
// is a horizon usable on it, and the record reader with its warnings.

#include <string>

#include "bomhe/models/model.hpp"
#include "bomhe/models/types.hpp"
#include "io/record_csv.hpp"

namespace bomhe::io {

// InvalidInput naming both files when the record's u/y columns do not fit the model.
void check_record_fits(const Record& record, const std::string& record_file, const Model& model,
                       const std::string& model_file);
// N >= 1 and shorter than the record; `source` names where N came from.
void check_horizon(int horizon, const Record& record, const std::string& source);

// Reads a record (CSV, or MATLAB .mat by its extension) through the column map `columns` (`--columns` syntax,
// see io/record_csv.hpp; empty: the canonical names, or `fallback` when that is not empty, e.g. a learn
// spec's map) and prints a warning on stderr when its time stamps are irregular.
Record read_record(const std::string& path, const std::string& columns,
                   const ColumnMap& fallback = ColumnMap());

// Warns on stderr when values in the record are so large that squared residuals overflow (the
// windows then fail, and the run says so).
void warn_extreme_values(const Record& record, const std::string& file);
// The warnings warn_extreme_values prints, one a line without the last newline ("" when none).
std::string extreme_value_warning(const Record& record, const std::string& file);

}  // namespace bomhe::io
