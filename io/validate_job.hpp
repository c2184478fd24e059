#pragma once
// One `bomhe validate` run as a function: a model (file or its text) and a record in, the metrics
// (engine/model_validation.hpp) and the JSON `bomhe validate --json` writes out. The command
// (apps/cmd_validate.cpp) and a fleet row (io/fleet.hpp) both use it, so they write the same file.

#include <nlohmann/json.hpp>
#include <string>

#include "bomhe/engine/model_validation.hpp"
#include "io/initial_condition.hpp"
#include "io/model_json.hpp"

namespace bomhe::io {

struct ValidateJob {
  std::string record, columns;  // the record's path as given, the --columns text
  std::string model;            // the model file's name as given (read unless model_text is set)
  std::string model_text;       // the model file's content, when it is not (yet) on disk
  InitialOptions initial;
  int lags = 25;
};

struct ValidateJobResult {
  Record record;
  ValidationResult validation;
  InitialCondition initial;
  nlohmann::json json;  // what --json writes ("format": "bomhe-validation")
  std::string report;   // what `bomhe validate` prints
};

// Throws InvalidInput / FileError on bad input (the record, the model, --lags, --x0, --P0).
// `before_compute` runs after every input is read and checked (outputs are claimed there).
ValidateJobResult run_validate_job(const ValidateJob& job, const std::function<void()>& before_compute = {});

// The JSON text --json writes: json.dump(2) and a newline.
std::string validation_file(const ValidateJobResult& result);

}  // namespace bomhe::io
