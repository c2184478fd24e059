#pragma once
// bomhe estimate with a symbolic model file as --model (io/symbolic_model_json.hpp): MHE, the EKF,
// and with --smooth the full-information smoother (mhe) or the extended RTS smoother (ekf), on a
// nonlinear model of the user's own.

#include "cmd_estimate_grey_box.hpp"
#include "io/symbolic_model_json.hpp"

namespace bomhe::cli {

// Returns the exit status.
int estimate_symbolic(const EstimateArgs& args, io::SymbolicModelFile model);

}  // namespace bomhe::cli
