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

// The stems of the figure set write_figures draws into `dir`: estimates, error (with the truth),
// cost (with values).
std::vector<std::string> figure_stems(const std::string& dir, bool truth, bool values);
// Claims every file of that set before the work (io/plot.hpp's claim_figure; the output rule).
void claim_figures(const std::string& dir, const io::TrajectoryFigure& trajectory,
                   const std::vector<double>& values, const std::string& option);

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

// An output directory (demo --out, report --out, validate --figures): created with its parents
// when missing (FileError otherwise; "-" is refused, naming `option`), and removed again — the
// directories this call made, if still empty — when the guard is destroyed before keep(), so that a
// run refused after creating it leaves nothing behind.
class OutputDirectory {
 public:
  OutputDirectory(const std::string& dir, const std::string& option);
  ~OutputDirectory();
  OutputDirectory(const OutputDirectory&) = delete;
  OutputDirectory& operator=(const OutputDirectory&) = delete;
  void keep() { created_.clear(); }

 private:
  std::vector<std::string> created_;  // outermost first
};

}  // namespace bomhe::cli
