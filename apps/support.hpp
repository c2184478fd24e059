#pragma once
// Helpers shared by the subcommands: option parsing, record/model consistency, figure sets.

#include <string>
#include <vector>

#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "io/plot.hpp"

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

// Creates `dir` (and parents) or throws FileError.
void make_directory(const std::string& dir);

}  // namespace bomhe::cli
