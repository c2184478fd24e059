#pragma once
// Symbolic model files (JSON; docs/user-guide.md, "Symbolic model file"):
//
//   { "format": "bomhe-symbolic-model",
//     "states": ["cA", ..], "inputs": [..] (optional), "outputs": ["P", ..],
//     "parameters": {"k1": 0.5, ..} (optional), "definitions": {"r1": "k1*cA - ..", ..} (optional, in order),
//     "ode": ["-r1", ..], "sample_time": 0.25, "integrator": {"method": "rk4", "steps": 2}   (continuous
//     time) or "step": ["..", ..]                                                                  (discrete
//     time), "output": ["RT*(cA + cB + cC)", ..], the estimator settings of a linear model file: "Q", "R",
//     "P0", "x0", "horizon", "x_lo", "x_hi", "w_lo", "w_hi" (model_json.hpp), and "name", "description"
//     (ignored) }
//
// The expressions are parsed by models/expression_parser.hpp into a SymbolicModel. Errors throw
// FileError naming the file and the field; an expression's also the column:
//   plant.json: ode[1]: column 14: unknown name "k3"

#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/models/symbolic_model.hpp"

namespace bomhe::io {

inline constexpr const char* kSymbolicModelFormat = "bomhe-symbolic-model";

struct SymbolicModelFile {
  std::shared_ptr<const SymbolicModel> model;
  MheOptions mhe;           // Q, R, P0, x0, horizon, bounds
  bool P0_diffuse = false;  // "P0": "diffuse" (mhe.P0 then empty)
};

// Whether a parsed document says "format": "bomhe-symbolic-model".
bool is_symbolic_model_json(const nlohmann::json& document);

// `document` is the parsed text; `text` the text itself (the order of "parameters" and "definitions"
// is read from it: JSON objects are unordered once parsed).
SymbolicModelFile symbolic_model_from_json(const nlohmann::json& document, const std::string& text,
                                           const std::string& file);
SymbolicModelFile parse_symbolic_model_json(const std::string& text, const std::string& file);

// The file of a model (its text(), expressions printed from its graph) with the estimator settings:
// reading it back gives the same tapes.
nlohmann::ordered_json symbolic_model_to_json(const SymbolicModel& model, const MheOptions& mhe);
void write_symbolic_model_json(const std::string& path, const SymbolicModel& model,
                               const MheOptions& mhe);  // atomic

}  // namespace bomhe::io
