#pragma once
// A learn run in observable canonical form ("free": "observable-canonical", docs/identification.md):
// the model the run starts from converted to the form (models/observable_canonical.hpp), with the
// estimator's state-space quantities moved to the canonical coordinates z = T x.

#include <memory>
#include <utility>
#include <vector>

#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/models/observable_canonical.hpp"
#include "bomhe/solvers/identification/identified_model.hpp"

namespace bomhe {

struct CanonicalStart {
  std::shared_ptr<const LinearModel> base;  // the model in canonical form
  std::vector<std::pair<int, int>> free_A;  // its α entries (ObservableCanonical::free_A)
  std::vector<int> indices;                 // the observability indices
  Mat K;  // an identified model's Kalman gain in the canonical coordinates (T K; empty otherwise)
};

// The spec's base in canonical form; Q, P0 and x0 of `mhe` (given in the base's coordinates) become
// T Q Tᵀ, T P0 Tᵀ and T x0; R is unchanged. Throws InvalidInput when (A, C) is not observable.
CanonicalStart canonical_start(const LinearModel& base, MheOptions& mhe);

// An identified model (engine/subspace_start.hpp) in canonical form; Q, R, P0 and x0 of `mhe` become
// the identified model's, with Q, P0 and x0 in the canonical coordinates (Q and P0 symmetrised
// against what the transformation leaves slightly asymmetric).
CanonicalStart canonical_start(const IdentifiedModel& identified, MheOptions& mhe);

}  // namespace bomhe
