#pragma once
// The paper's loop (docs/gaussian-process.md): the GP on every record, each proposal the maximiser
// of log EI on the whole box (DIRECT-L, then LBFGS polishes: maximize_acquisition), a batch by the
// kriging believer. No state beyond the GP's: observe() has nothing to do.

#include <memory>

#include "bomhe/solvers/bo/bo_strategy.hpp"

namespace bomhe {

class GlobalEi final : public BoStrategy {
 public:
  BoBatch propose(BoRun& run, int b, int q) override;
};

std::unique_ptr<BoStrategy> make_global_ei(const BoRun& run);

}  // namespace bomhe
