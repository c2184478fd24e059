#pragma once
// Helpers shared by the subcommands: option parsing, record/model consistency, figure sets.

#include <cstdint>
#include <string>
#include <vector>

#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "io/plot.hpp"
#include "io/record_csv.hpp"

namespace bomhe::cli {

// The estimator settings a reference system prescribes (SPEC §6): Q, R, P0, prior, N, bounds.

// InvalidInput naming both files when the record's u/y columns do not fit the model.
// N >= 1 and shorter than the record (SPEC §7); `source` names where N came from.
void check_horizon(int horizon, const Record& record, const std::string& source);
void check_record_fits(const Record& record, const std::string& record_file, const Model& model,
                       const std::string& model_file);

// "3,5" -> {2, 4} (1-based on the command line), each in 1..nx.
std::vector<int> parse_states(const std::string& text, int nx, const std::string& option);

// "lo,hi" (every state) or "lo1,hi1,lo2,hi2,..." (one pair per state); "inf"/"-inf" allowed.
void parse_state_bounds(const std::string& text, int nx, const std::string& option, Vec& lo, Vec& hi);

// Estimates / error / J figures into `dir`; on a PlotError prints it as a warning and returns false
// (figures are a by-product; the run's numbers and files stand without them) unless `required`.
bool write_figures(const std::string& dir, const io::TrajectoryFigure& trajectory,
                   const std::vector<double>& values, const std::vector<bool>& refinement, bool required,
                   const std::string& value_label = "J(theta)");

// Reads a record (CSV, or MATLAB .mat by its extension) through the column map `columns` (`--columns` syntax,
// see io/record_csv.hpp; empty: the canonical names, or `fallback` when that is not empty, e.g. a learn
// spec's map) and prints a warning on stderr when its time stamps are irregular.
Record read_record(const std::string& path, const std::string& columns,
                   const io::ColumnMap& fallback = io::ColumnMap());
// A seed: a decimal integer in 0..2^64-1, nothing else (no sign, no clamping); InvalidInput naming
// `option` otherwise.
std::uint64_t parse_seed(const std::string& text, const std::string& option);

// Options that take a seed use this type name in --help.
inline constexpr const char* kSeedType = "UINT64";

// Warns on stderr when values in the record are so large that squared residuals overflow (the
// windows then fail, and the run says so).
void warn_extreme_values(const Record& record, const std::string& file);

// Creates `dir` (and parents) or throws FileError.
void make_directory(const std::string& dir);

}  // namespace bomhe::cli
