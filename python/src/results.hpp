#pragma once
// What the Python functions return (EstimateResult, LearnResult, IdentifyResult, ValidationResult)
// and the object behind bomhe.MovingHorizonEstimator. Results are immutable once made, so any
// number of threads may read them; the estimator is guarded by its own lock (Estimator below).

#include <atomic>
#include <limits>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "bomhe/engine/bomhe_learner.hpp"
#include "bomhe/engine/model_validation.hpp"
#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/solvers/identification/identified_model.hpp"
#include "io/run_files.hpp"

namespace bomhe::python {

// The summary of a Kalman filter / EKF pass: what bomhe.estimate(method="kf"/"ekf") reports in
// place of the MHE's window counts (a filter has no windows).
struct FilterSummary {
  std::string method;  // "kf" or "ekf"
  int samples = 0;
  double neg_log_likelihood = 0.0;
  double total_seconds = 0.0;
  std::string brief_report() const;
};

// What bomhe.estimate returns.
struct Estimate {
  std::string method;
  Mat x_hat, y_hat, x_variance;  // channels x samples
  Mat y_pred;                    // the one-step prediction h(x̂_{t|t−1}) (column 0: h(x0))
  Mat x_smooth, y_smooth;        // x̂_{t|T} and h(x̂_{t|T}) with smooth=True (else empty)
  Vec window_cost;
  double total_cost = std::numeric_limits<double>::quiet_NaN();
  double neg_log_likelihood = 0.0;
  double log_likelihood = std::numeric_limits<double>::quiet_NaN();  // full Gaussian (½ log 2π included)
  std::vector<WindowStats> windows;
  MheSummary summary;            // method "mhe"
  FilterSummary filter_summary;  // methods "kf", "ekf"
};

// What bomhe.learn returns; save() writes the file `bomhe learn -o` writes. An unpickled result
// keeps that file's text (file) instead of the options and record it was made from.
struct Learned {
  LearnResult result;
  LearnerOptions options;
  std::vector<std::string> theta_names;
  std::vector<int> mae_states;
  Record record;
  Estimate estimates, bo_estimates;
  std::vector<io::InputFile> inputs;  // the learn run's inputs: save() may not overwrite them
  std::string file;                   // the result file's text, when restored from a pickle
};

// What bomhe.identify returns: the identification and the model file `bomhe identify -o` writes.
struct Identified {
  IdentifiedModel im;
  std::shared_ptr<LinearModel> model;
  std::string method;
  std::vector<io::InputFile> inputs;  // the record's files: save() may not overwrite them
  MheOptions file_options() const {
    MheOptions o;
    o.Q = im.Q;
    o.R = im.R;
    o.P0 = im.P0;
    o.x0 = im.x0;
    return o;
  }
};

// What bomhe.validate returns: the metrics and the prior used.
struct Validated {
  ValidationResult v;
  Mat P0;
  bool P0_diffuse = false;
};

// bomhe.MovingHorizonEstimator: the engine's estimator and the lock that makes it safe to share
// between Python threads. Every method takes the lock after releasing the GIL (a thread waiting
// for it never holds the GIL a model callback of the holder needs); a call from inside the
// estimator's own model callback (same thread) raises instead of waiting for itself.
struct Estimator {
  std::unique_ptr<MovingHorizonEstimator> mhe;
  std::mutex mutex;
  std::atomic<std::thread::id> owner{};
};

}  // namespace bomhe::python
