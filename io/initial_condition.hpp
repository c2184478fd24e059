#pragma once
// The prior of x_0 that `estimate`, `validate` and a fleet row use (docs/data-jobs.md): the text of
// --x0 and --P0 (apps/initial_condition.hpp adds the options) resolved for a model and a record:
//   --x0 estimate (default) | model | x1,x2,...     the prior mean of x_0
//   --P0 model (default) | diffuse | k | p1,p2,...  the prior covariance: the model file's, the
//                                                    diffuse prior, k·I, or a diagonal
// "estimate" means x0 estimated for the record at hand (engine/initial_state.hpp); the model file's
// x0 belongs to the record the model was learned on and is used only with --x0 model.

#include <string>

#include "bomhe/models/types.hpp"
#include "io/model_json.hpp"

namespace bomhe::io {

struct InitialOptions {
  std::string x0 = "estimate", P0 = "model";
};

struct InitialCondition {
  Vec x0;  // empty: estimate for the record
  Mat P0;
  bool P0_diffuse = false;
  std::string describe() const;  // e.g. "x0 estimated for the record, P0 diffuse (1.2e13 I)"
};

// Parses the options (InvalidInput naming --x0 / --P0 on bad text, wrong length, non-SPD) and
// sizes a diffuse P0 from the record.
InitialCondition resolve_initial_condition(const InitialOptions& o, const ModelFile& m, const Record& record,
                                           const std::string& model_file);
// The same for a model of nx states whose file holds `mhe` (x0, P0) and P0_diffuse.
InitialCondition resolve_initial_condition(const InitialOptions& o, int nx, const MheOptions& mhe,
                                           bool P0_diffuse, const Record& record,
                                           const std::string& model_file);

}  // namespace bomhe::io
