#pragma once
// The fast exact J(θ) evaluation (docs/conventions.md, "Window solvers", issue "CHOLMOD batch solver"): a
// whole MHE pass over a record with a linear model, no bounds and the filtering arrival cost, every window
// solved by CHOLMOD. The workspace is kept between evaluations, so repeated passes with models of the same
// shape allocate nothing after the first (CHOLMOD's symbolic analyses are done once per window
// length). Gives the same numbers as MovingHorizonEstimator on the same problem.

#include <memory>
#include <vector>

#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/models/linear_model.hpp"

namespace bomhe {

struct PassOutput {
  Mat x_hat;                        // nx x (T+1): x̂_{t|t}
  Vec window_cost;                  // J'_t
  double total_cost = 0.0;          // J(θ) = Σ_t J'_t
  double neg_log_likelihood = 0.0;  // innovation NLL of the same pass
  bool success = true;              // false when a window factorisation failed (then J = NaN)
  bool finite() const;
};

class LinearMhePass {
 public:
  // Validates the record and options (bounds and the arrival choice are ignored: this is the
  // unbounded filtering-arrival pass). Keeps a copy of the prepared measurements.
  LinearMhePass(const Record& record, const MheOptions& options);
  ~LinearMhePass();
  LinearMhePass(LinearMhePass&&) noexcept;
  LinearMhePass& operator=(LinearMhePass&&) noexcept;

  // One pass with `model` (sizes must match the record). Returns a reference to the workspace's
  // output, valid until the next call.
  const PassOutput& evaluate(const LinearModel& model);

 private:
  struct Workspace;
  std::unique_ptr<Workspace> ws_;
};

}  // namespace bomhe
