#pragma once
// The estimator settings docs/conventions.md, "Reference systems" gives each reference system (Q, R, P0, x̂0,
// N and its state bounds), as MheOptions: one place for the studies in apps/, tests/ and bench/.

#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/models/reference_systems.hpp"

namespace bomhe {

MheOptions estimator_options(const ReferenceSystem& sys);

}  // namespace bomhe
