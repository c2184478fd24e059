#include "io/record_checks.hpp"

#include <cmath>
#include <iostream>

#include "io/number_format.hpp"
#include "io/record_mat.hpp"

namespace bomhe::io {

void check_record_fits(const Record& record, const std::string& record_file, const Model& model,
                       const std::string& model_file) {
  if (record.ny() != model.ny())
    throw InvalidInput(record_file + " has " + std::to_string(record.ny()) +
                       " measurement columns (y1..), but " + model_file + " has " +
                       std::to_string(model.ny()) + " outputs (rows of C)");
  if (record.nu() != model.nu())
    throw InvalidInput(record_file + " has " + std::to_string(record.nu()) + " input columns (u1..), but " +
                       model_file + " has " + std::to_string(model.nu()) + " inputs (columns of B)");
}

void check_horizon(int horizon, const Record& record, const std::string& source) {
  if (horizon < 1) throw InvalidInput(source + ": horizon N must be >= 1, got " + std::to_string(horizon));
  if (record.samples() < 2)
    throw InvalidInput(
        source +
        ": MHE needs a record of at least 2 samples (a horizon N >= 1, a window of N + 1), this one has " +
        std::to_string(record.samples()) + " (the Kalman filter, method kf, runs on one sample)");
  if (horizon >= record.samples())
    throw InvalidInput(source + ": horizon N = " + std::to_string(horizon) + " is longer than the record (" +
                       std::to_string(record.samples()) + " samples)");
}

Record read_record(const std::string& path, const std::string& columns, const ColumnMap& fallback) {
  const ColumnMap map = columns.empty() ? fallback : parse_column_map(columns, "--columns");
  Record r = read_record_file(path, map);
  const std::string warning = irregular_time_warning(r, path);
  if (!warning.empty()) std::cerr << warning << "\n";
  return r;
}

void warn_extreme_values(const Record& record, const std::string& file) {
  // sqrt(DBL_MAX) ~ 1.34e154: beyond it a squared residual is inf.
  const double limit = 1e154;
  auto check = [&](const Mat& m, const char* kind) {
    for (Eigen::Index k = 0; k < m.cols(); ++k)
      for (Eigen::Index i = 0; i < m.rows(); ++i)
        if (std::isfinite(m(i, k)) && std::abs(m(i, k)) > limit) {
          std::cerr << "bomhe: warning: " << file << ": sample " << k + 1 << ", column " << kind << i + 1
                    << ": " << format_number(m(i, k))
                    << " is so large that the costs overflow; the windows that see it fail\n";
          return;
        }
  };
  check(record.u, "u");
  check(record.y, "y");
}

}  // namespace bomhe::io
