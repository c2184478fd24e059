#pragma once
// Model files (JSON): a linear model and the estimator's weights.
//
//   { "A": [[..], ..],  "B": [[..], ..] (optional: no input),  "C": [[..], ..],  "c": [..] (optional),
//     "Q": cov, "R": cov, "P0": cov,  "x0": [..] (optional, zeros),  "horizon": N (optional, 10),
//     "x_lo", "x_hi", "w_lo", "w_hi": bounds (optional; a number or a list, "inf"/"-inf" allowed),
//     "K": [[..], ..] (optional, nx x ny: the predictor gain of the innovation form x⁺ = A x + B u + c + K e,
//          y = C x + e with cov(e) = R, which a prediction-error learn writes; validation's one-step
//          prediction and likelihood then use this predictor, the MHE keeps Q and R) }
//
// A covariance is a number s (s·I), a list (its diagonal) or a full matrix, and must be SPD (the
// costs use its inverse, docs/conventions.md, "Estimation"); "P0" may also be "diffuse". A learn-result file
// is accepted too: its "model" member is read. Errors throw FileError naming the file and the field path,
// e.g. `m.json: field 'C[1]': ...`.

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/symbolic_model.hpp"
#include "io/json_fields.hpp"

namespace bomhe::io {

struct ModelFile {
  std::shared_ptr<const LinearModel> model;
  MheOptions mhe;  // Q, R, P0, x0, horizon, bounds
  // "P0": "diffuse" (mhe.P0 is then left empty; the command sizes it from the record).
  bool P0_diffuse = false;
  // A learn result's free parameters (its θ entries, "theta_names"); -1 for a plain model file, whose
  // count follows model_parameter_count (engine/model_validation.hpp).
  int parameters = -1;
  Mat K;  // "K": the innovation form's predictor gain (empty when absent)
};

ModelFile parse_model_json(const std::string& text, const std::string& file);
ModelFile model_file_from_json(const nlohmann::json& document, const std::string& file);  // parsed text
ModelFile read_model_json(const std::string& path);

// Reads a model object at JSON path `path` ("" for the top level). With weights_required = false
// the weights may be absent (their matrices are then left empty), as in a learn spec's "base".
ModelFile model_from_json(const nlohmann::json& j, const std::string& file, const std::string& path,
                          bool weights_required = true);

// The estimator part of a model object (Q, R, P0, x0, horizon, bounds) for a model of nx states and ny
// outputs, read into out.mhe / out.P0_diffuse and written from mhe; grey-box results keep theirs so.
void estimator_from_json(const nlohmann::json& j, const std::string& file, const std::string& path, int nx,
                         int ny, bool weights_required, ModelFile& out);
void estimator_to_json(const MheOptions& mhe, nlohmann::json& j);
// "solver_options": {"sqp.max_iterations": 200, "ipopt.mu_strategy": "monotone", ..} (names and values as
// engine/solver_options.hpp; a number, true/false or a string each), applied to mhe; errors name
// path.<option>. estimator_to_json writes the options that differ from the defaults.
void read_solver_options(const JsonFields& in, const nlohmann::json& j, const std::string& path,
                         MheOptions& mhe);
// The inverse of parse_model_json (what `bomhe learn` writes for the learned model).
nlohmann::json model_to_json(const LinearModel& model, const MheOptions& mhe, const Mat& K = Mat());
void write_model_json(const std::string& path, const LinearModel& model, const MheOptions& mhe);  // atomic

// Any model file, told apart by "format": a symbolic model file ("bomhe-symbolic-model",
// symbolic_model_json.hpp), else a linear model file or a linear learn result (as above).
struct AnyModelFile {
  std::shared_ptr<const Model> model;             // always set
  std::shared_ptr<const LinearModel> linear;      // a linear model file (null otherwise)
  std::shared_ptr<const SymbolicModel> symbolic;  // a symbolic model file (null otherwise)
  MheOptions mhe;
  bool P0_diffuse = false;
  int parameters = -1;  // as ModelFile::parameters (a linear learn result's θ entries; else -1)
  Mat K;                // as ModelFile::K (a linear model file's innovation-form gain; else empty)
};
AnyModelFile any_model_file_from_json(const nlohmann::json& document, const std::string& text,
                                      const std::string& file);
AnyModelFile parse_any_model_json(const std::string& text, const std::string& file);
AnyModelFile read_any_model_json(const std::string& path);

}  // namespace bomhe::io
