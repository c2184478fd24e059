#pragma once
// bomhe estimate with a grey-box result as --model: the nonlinear estimate (cmd_estimate_nonlinear.hpp)
// with the learned constants of the built-in system (the result file in io/result_json.hpp).

#include <memory>
#include <string>

#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "initial_condition.hpp"
#include "io/result_json.hpp"

namespace bomhe::cli {

struct EstimateArgs {
  std::string record, model, output, method = "mhe", bounds, mae_states, columns, solver;
  std::vector<std::string> solver_options;  // --solver-option name=value, repeated
  int horizon = 0;
  bool smooth = false;
  InitialOptions initial;
};

// Estimates with the grey-box result read from the --model file; returns the exit status.
int estimate_grey_box(const EstimateArgs& args, io::GreyBoxModelFile model);

// The MHE pass of both forms (cmd_estimate.cpp): a progress line on stderr for a long pass, the
// library's InvalidInput re-thrown naming the model file and the options that changed its
// settings, the summary printed and failed windows warned about.
MheResult run_estimate_mhe(const EstimateArgs& args, const std::shared_ptr<const Model>& model,
                           const MheOptions& options, const Record& record);

}  // namespace bomhe::cli
