#pragma once
// The fixed-interval smoother x̂_{t|T} of a record, as `bomhe estimate --smooth` writes it and the
// Python estimate(smooth=True) returns it (docs/data-jobs.md): the MHE's own batch form (the whole
// record as one window, solvers/window/full_information.hpp; linear models without bounds) or the
// Rauch–Tung–Striebel smoother on top of the Kalman filter / EKF (solvers/filter/kalman.hpp), with
// the exact diffuse prior when asked.

#include "bomhe/engine/moving_horizon_estimator.hpp"

namespace bomhe {

enum class SmootherKind { full_information, rts };

struct SmoothedRecord {
  Mat x;  // nx x (T+1): x̂_{t|T}
  Mat y;  // ny x (T+1): h(x̂_{t|T}) (C x̂_{t|T} for a linear model)
};

// `options` gives Q, R, P0 and x0 (the prior on x_0); with `diffuse` the RTS smoother uses the exact
// diffuse prior (P0 and x0 unused) and the full-information batch the large-κ P0 given in options.
// Throws InvalidInput for a nonlinear model with full_information, or bad sizes.
SmoothedRecord smooth_record(const Model& model, const Record& record, const MheOptions& options,
                             SmootherKind kind, bool diffuse = false);

}  // namespace bomhe
