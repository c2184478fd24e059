#pragma once
// Helpers shared by the subcommands: option parsing, figure sets, directories (the record checks
// the Python module shares are in io/record_checks.hpp).

#include <cstdint>
#include <string>
#include <vector>

#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "io/plot.hpp"
#include "io/record_checks.hpp"
#include "io/record_csv.hpp"

namespace bomhe::cli {

// "3,5" -> {2, 4} (1-based on the command line), each in 1..nx.
std::vector<int> parse_states(const std::string& text, int nx, const std::string& option);

// "lo,hi" (every state) or "lo1,hi1,lo2,hi2,..." (one pair per state); "inf"/"-inf" allowed.
void parse_state_bounds(const std::string& text, int nx, const std::string& option, Vec& lo, Vec& hi);

// Estimates / error / J figures into `dir`; on a PlotError prints it as a warning and returns false
// (figures are a by-product; the run's numbers and files stand without them) unless `required`.
bool write_figures(const std::string& dir, const io::TrajectoryFigure& trajectory,
                   const std::vector<double>& values, const std::vector<bool>& refinement, bool required,
                   const std::string& value_label = "J(theta)");

// A seed: a decimal integer in 0..2^64-1, nothing else (no sign, no clamping); InvalidInput naming
// `option` otherwise.
std::uint64_t parse_seed(const std::string& text, const std::string& option);

// Options that take a seed use this type name in --help.
inline constexpr const char* kSeedType = "UINT64";

// Creates `dir` (and parents) or throws FileError.
void make_directory(const std::string& dir);

}  // namespace bomhe::cli
