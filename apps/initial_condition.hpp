#pragma once
// --x0 and --P0 of `estimate` and `validate` (docs/data-jobs.md):
//   --x0 estimate (default) | model | x1,x2,...     the prior mean of x_0
//   --P0 model (default) | diffuse | k | p1,p2,...  the prior covariance: the model file's, the
//                                                    diffuse prior, k·I, or a diagonal
// "estimate" means x0 estimated for the record at hand (engine/initial_state.hpp); the model file's
// x0 belongs to the record the model was learned on and is used only with --x0 model.

#include <CLI/CLI.hpp>
#include <string>

#include "bomhe/models/types.hpp"
#include "io/model_json.hpp"

namespace bomhe::cli {

struct InitialOptions {
  std::string x0 = "estimate", P0 = "model";
};

void add_initial_options(CLI::App* app, InitialOptions& o);

struct InitialCondition {
  Vec x0;  // empty: estimate for the record
  Mat P0;
  bool P0_diffuse = false;
  // e.g. "x0 estimated for the record, P0 diffuse (exact for the Kalman filter; 1.2e13 I for MHE)"
  std::string describe() const;
};

// Parses the options (InvalidInput naming --x0 / --P0 on bad text, wrong length, non-SPD) and
// sizes a diffuse P0 from the record (the large-κ form the MHE uses; the Kalman filter and validate
// use the exact diffuse initialisation instead).
InitialCondition resolve_initial_condition(const InitialOptions& o, const io::ModelFile& m,
                                           const Record& record, const std::string& model_file);
// The same for a model of nx states whose file holds `mhe` (x0, P0) and P0_diffuse.
InitialCondition resolve_initial_condition(const InitialOptions& o, int nx, const MheOptions& mhe,
                                           bool P0_diffuse, const Record& record,
                                           const std::string& model_file);

}  // namespace bomhe::cli
