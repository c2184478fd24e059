#pragma once
// bomhe estimate with a nonlinear model: a symbolic model file (io/symbolic_model_json.hpp) or a
// grey-box result (cmd_estimate_grey_box.cpp). MHE, the EKF, and with --smooth the full-information
// smoother (mhe) or the extended RTS smoother (ekf).

#include <memory>
#include <string>

#include "cmd_estimate_grey_box.hpp"
#include "io/symbolic_model_json.hpp"

namespace bomhe::cli {

struct NonlinearModelRun {
  std::shared_ptr<const Model> model;
  MheOptions mhe;  // the file's settings
  bool P0_diffuse = false;
  std::string header;   // the first line printed, e.g. "symbolic model, 3 states, ..."
  std::string x0_from;  // what the file's x0 is, e.g. "the model file's"
};

// Returns the exit status.
int estimate_nonlinear(const EstimateArgs& args, NonlinearModelRun run);
int estimate_symbolic(const EstimateArgs& args, io::SymbolicModelFile model);

}  // namespace bomhe::cli
