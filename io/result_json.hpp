#pragma once
// The run summary `bomhe learn` writes (JSON) and `bomhe report` reads:
//
//   { "format": "bomhe-learn-result", "version": "<bomhe version>", "objective": "mhe-cost",
//     "model": {model file: the learned model and the weights; `bomhe estimate --model` reads it},
//     "theta_names": ["A(1,1)", ..],
//     "bo": {"theta": [..], "value": J, "seconds": s},  "final": {"theta": [..], "value": J, "refined": b,
//     "seconds": s}, "metrics": {"mae": .., "rmse": .., "output_mae": .., "bo_mae": .., "mae_states":
//     [1-based]} (only when the record holds the truth), "history": [{"iteration": i, "theta": [..], "value":
//     J or null, "refinement": b}, ..], "trajectory": {"t": [..], "y": [[..] per output], "x": [[..] per
//     state] (truth, optional),
//                    "x_hat": [[..] per state], "C": [[..]]} }
//
// Non-finite numbers are written as null.

#include <memory>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "bomhe/engine/bomhe_learner.hpp"
#include "bomhe/engine/grey_box_learner.hpp"
#include "io/model_json.hpp"
#include "io/symbolic_model_json.hpp"

namespace bomhe::io {

// Errors of the learned estimator against the record's truth (computed by the caller with the
// engine's metrics; the file layer does no numerics).
struct LearnMetrics {
  double mae = 0.0, rmse = 0.0, output_mae = 0.0;  // final model
  double bo_mae = 0.0;                             // the BO phase's best model
  std::vector<int> mae_states;                     // 0-based; empty = all
};

std::string format_learn_result(const LearnResult& result, const LearnerOptions& options,
                                const std::vector<std::string>& theta_names, const Record& record,
                                const std::optional<LearnMetrics>& metrics, const std::string& version);
void write_learn_result(const std::string& path, const LearnResult& result, const LearnerOptions& options,
                        const std::vector<std::string>& theta_names, const Record& record,
                        const std::optional<LearnMetrics>& metrics, const std::string& version);  // atomic

// The grey-box result (`bomhe learn` with a "system" spec; `bomhe report` reads it as well):
//
//   { "format": "bomhe-grey-box-result", "version": .., "system": "reactor" (or a symbolic model file's
//   stem),
//     "objective": "mhe-cost" | "likelihood",
//     "constants": {"k1": {"value": v, "free": true, "std_dev": s or null, "lo": .., "hi": ..,
//                          "poorly_determined": b},
//                   "km1": {"value": v, "free": false}, ..},
//     "warnings": [{"constant": "k2", "kind": "large-std-dev" | "on-bound" | "near-singular",
//                   "message": "..", "advice": ".."}, ..]  (GreyBoxWarning, engine/grey_box_learner.hpp),
//     "theta_names": [..], "J": J, "seconds": {"bo": .., "refinement": .., "hessian": .., "total": ..},
//     "bo": {"theta": [..], "value": J}, "final": {"theta": [..], "value": J, "refined": b},
//     "uncertainty": {"std_dev": [..], "covariance": [[..]], "hessian": [[..]], "correlation": [[..]],
//                     "positive_definite": b,
//                     "windows_per_sample": m, "covariance_scale": c (cov = c H^-1), "scaling": "..",
//                     "note": ".."},
//     "estimator": "<the final pass's summary>", "metrics": {"mae": .., "rmse": .., "mae_states": [..]}
//     (only with the truth), "settings": {..}, "estimator_settings": {Q, R, P0, x0, horizon, x_lo, ..
//     as in a model file}, "history": [..],
//     "trajectory": {"t": [..], "y": [[..]], "x": [[..]] (truth, optional), "x_hat": [[..]]},
//     "model": {a symbolic model file at the learned constants} (last; only for a symbolic model) }
struct GreyBoxMetrics {
  double mae = 0.0, rmse = 0.0;
  std::vector<int> mae_states;  // 0-based; empty = all
};
std::string format_grey_box_result(const GreyBoxResult& result, const GreyBoxParametrization& param,
                                   const GreyBoxOptions& options, const Record& record,
                                   const std::optional<GreyBoxMetrics>& metrics, const std::string& version);
void write_grey_box_result(const std::string& path, const GreyBoxResult& result,
                           const GreyBoxParametrization& param, const GreyBoxOptions& options,
                           const Record& record, const std::optional<GreyBoxMetrics>& metrics,
                           const std::string& version);  // atomic

// What `bomhe report` needs back, from either result: a linear learn result, or a grey-box one
// (then `system` and `constants` are set, C is zero — h is nonlinear, no output is a state — and
// the metrics' output_mae and bo_mae are NaN).
struct GreyBoxConstant {
  std::string name;
  double value = 0.0;
  bool free = false;
  double std_dev = 0.0;  // NaN when not available (fixed, or the Hessian was not positive definite)
};
struct LearnResultFile {
  std::string system;                      // grey-box results only
  std::vector<GreyBoxConstant> constants;  // grey-box results only, alphabetical (the JSON object's)
  std::string objective;
  std::vector<std::string> theta_names;
  Vec bo_theta, theta;
  double bo_value = 0.0, value = 0.0;
  std::vector<int> iterations;
  std::vector<double> values;  // NaN for a failed evaluation
  // Added to bo_value, value and values on reading: −log L in the full convention for the likelihood
  // objective (the file's "objective_constant"; 0 when absent).
  double objective_constant = 0.0;
  std::vector<bool> refinement;
  Vec t;
  Mat y, x, x_hat, C;  // x is 0 x 0 without truth
  std::optional<LearnMetrics> metrics;
};

LearnResultFile parse_learn_result(const std::string& text, const std::string& file);

// The learned grey-box model and its estimator settings ("estimator_settings": Q, R, P0, x0,
// horizon, bounds as in a model file), for `bomhe estimate --model`: the system's family (or the
// result's symbolic "model") at the file's constants. Errors throw FileError naming the file and the field.
struct GreyBoxModelFile {
  std::string system;
  std::vector<std::string> parameter_names;  // the family's order
  Vec parameters;
  std::shared_ptr<const Model> model;
  MheOptions mhe;
};
GreyBoxModelFile parse_grey_box_model(const std::string& text, const std::string& file);
// `bomhe estimate --model`: a grey-box result, a symbolic model file (symbolic_model_json.hpp), or
// else a model file or linear learn result (parse_model_json), told apart by "format" in one parse of
// the text.
std::variant<ModelFile, GreyBoxModelFile, SymbolicModelFile> parse_estimate_model(const std::string& text,
                                                                                  const std::string& file);
LearnResultFile read_learn_result(const std::string& path);

}  // namespace bomhe::io
