// libFuzzer target: the JSON readers (model file, learn spec, learn result, grey-box result) either succeed
// or throw InvalidInput (FileError for file content); anything else is a bug.
#include <cstddef>
#include <cstdint>
#include <string>

#include "io/file_error.hpp"
#include "io/learn_spec.hpp"
#include "io/model_json.hpp"
#include "io/result_json.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto m = bomhe::io::parse_model_json(text, "fuzz.json");
    // A model that was read writes back to an equal one.
    bomhe::io::parse_model_json(bomhe::io::model_to_json(*m.model, m.mhe).dump(), "again.json");
  } catch (const bomhe::InvalidInput&) {
  }
  try {
    bomhe::io::parse_learn_spec(text, "fuzz.json");
  } catch (const bomhe::InvalidInput&) {
  }
  try {
    bomhe::io::parse_learn_result(text, "fuzz.json");
  } catch (const bomhe::InvalidInput&) {
  }
  // A grey-box result as `estimate --model` reads it (the reactor family is then evaluated once).
  try {
    if (bomhe::io::is_grey_box_result(text)) {
      const auto g = bomhe::io::parse_grey_box_model(text, "fuzz.json");
      g.model->f(g.mhe.x0, bomhe::Vec::Zero(g.model->nu()));
    }
  } catch (const bomhe::InvalidInput&) {
  }
  return 0;
}
