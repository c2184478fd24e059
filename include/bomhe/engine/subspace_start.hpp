#pragma once
// The model a learn run starts from with "initial": "subspace": identified from the record at the
// block-row count whose model has the best objective.

#include <string>
#include <vector>

#include "bomhe/engine/bomhe_learner.hpp"
#include "bomhe/solvers/identification/identified_model.hpp"

namespace bomhe {

struct SubspaceStart {
  IdentifiedModel model;           // in SLICOT's coordinates, with its Q, R, P0 and x0 for the record
  std::vector<std::string> notes;  // for the user: the block rows chosen, retries, the warnings
};

// A model of order nx identified from the record (identify_model, combined method; with `offset` on
// the centred data, then B, c and x0 refitted on the raw record). The number of block rows s decides
// how good that model is on a short record (on the 101-sample heat record the objective of the
// s = 4..12 models spans a factor 2): every s from nx + 1 to the automatic one is identified, and the
// model with the best objective of `options` on the record (its own Q, R, P0, x0, the other MHE
// settings of options.mhe; a stable A unless options.allow_unstable) is kept. An input that is not
// exciting enough for the automatic s (e.g. a band-limited multisine) is retried with fewer block
// rows, down to nx + 1. When no identified model is stable, the first one is returned with a note.
// Throws InvalidInput ("identify: ...") when no s gives a model.
SubspaceStart identify_learner_start(const Record& record, int nx, bool offset,
                                     const LearnerOptions& options);

}  // namespace bomhe
