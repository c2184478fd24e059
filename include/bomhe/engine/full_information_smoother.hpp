#pragma once
// The fixed-interval smoother x̂_{t|T} of any model as the full-information problem (SPEC §2 with
// s = 0: the window over the whole record with the prior (x̂0, P0) on x_0): for a linear model
// without bounds the CHOLMOD batch (solvers/window/full_information.hpp, which equals the RTS
// smoother); otherwise one long window solved by the Gauss–Newton SQP with the model's exact
// Hessians, started from `guess` (e.g. the MHE estimates x̂_{t|t}), and by Ipopt when the SQP fails.

#include <string>

#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/models/model.hpp"

namespace bomhe {

struct SmootherSolution {
  Mat x;                           // nx x (T+1): x̂_{t|T}
  Mat w;                           // nx x T
  double cost = 0.0;               // the full-information objective at x, w
  bool success = false;            // false: no solver converged (x is the last iterate)
  std::string solver = "cholmod";  // the window solver that produced x (its registry name)
  std::string reason;              // why a solver failed, "" when none did
};

// options: Q, R, P0, x0, bounds (horizon, arrival and solver are ignored; the SQP and Ipopt
// options are options.sqp and options.ipopt). guess: nx x (T+1) or empty. Throws InvalidInput for
// sizes that do not fit or non-SPD covariances.
SmootherSolution full_information_smoother(const Model& model, const Record& record,
                                           const MheOptions& options, const Mat& guess = Mat());

}  // namespace bomhe
