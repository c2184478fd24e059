// bomhe estimate --model <grey-box result>: the nonlinear estimate (cmd_estimate_nonlinear.cpp) with the
// learned constants.
#include "cmd_estimate_grey_box.hpp"

#include <sstream>

#include "cmd_estimate_nonlinear.hpp"

namespace bomhe::cli {

int estimate_grey_box(const EstimateArgs& a, io::GreyBoxModelFile g) {
  std::ostringstream header;
  header << g.system << " with the learned constants:";
  for (std::size_t i = 0; i < g.parameter_names.size(); ++i)
    header << " " << g.parameter_names[i] << " = " << g.parameters[static_cast<Eigen::Index>(i)];
  NonlinearModelRun run;
  run.header = header.str();
  run.x0_from = "the learn run's prior";
  run.model = std::move(g.model);
  run.mhe = std::move(g.mhe);
  return estimate_nonlinear(a, std::move(run));
}

}  // namespace bomhe::cli
