#pragma once
// The prior of x_0 — one set of defaults for `bomhe estimate`, `bomhe validate` and the Python
// functions (docs/user-guide.md, "Defaults"), decided here once:
//   x0: estimate (default) | model | x1,x2,...     the prior mean: estimated for the record at hand
//                                                   (engine/initial_state.hpp), the model file's, or given
//   P0: model (default) | diffuse | k | p1,p2,...  the prior covariance: the model file's, the
//                                                   diffuse prior, k·I, or a diagonal
// The model file's x0 belongs to the record the model was learned on and is used only when asked
// for ("model"). The CLI's --x0 / --P0 (apps/initial_condition.hpp) and Python's x0= / P0= arguments
// are parsed into InitialOptions and resolved by the same code.

#include <string>

#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/types.hpp"
#include "io/model_json.hpp"

namespace bomhe::io {

struct InitialOptions {
  std::string x0 = "estimate", P0 = "model";
  // Set instead of the text when the caller has the numbers (Python arrays): used as given.
  Vec x0_value;
  Mat P0_value;
  std::string x0_option = "--x0", P0_option = "--P0";  // named in messages
};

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

// The estimator's x0: the condition's, or (empty) estimated for the record by the RTS smoother
// under the diffuse prior (engine/initial_state.hpp), as `bomhe estimate` does by default.
Vec resolved_x0(const InitialCondition& ic, const LinearModel& model, const Record& record, const Mat& Q,
                const Mat& R);

}  // namespace bomhe::io
