// libFuzzer target: the JSON readers (model file, symbolic model file, learn spec, learn result, grey-box
// result) either succeed or throw InvalidInput (FileError for file content); anything else is a bug.
#include <cstddef>
#include <cstdint>
#include <string>

#include "io/file_error.hpp"
#include "io/learn_spec.hpp"
#include "io/model_json.hpp"
#include "io/result_json.hpp"
#include "io/symbolic_model_json.hpp"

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
  // Any file as `estimate --model` reads it; a grey-box result's reactor family is evaluated once.
  try {
    const auto file = bomhe::io::parse_estimate_model(text, "fuzz.json");
    if (const auto* g = std::get_if<bomhe::io::GreyBoxModelFile>(&file))
      g->model->f(g->mhe.x0, bomhe::Vec::Zero(g->model->nu()));
    // A symbolic model is evaluated (any value, NaN included, is fine) and written back to a file that
    // reads again.
    if (const auto* s = std::get_if<bomhe::io::SymbolicModelFile>(&file)) {
      const bomhe::SymbolicModel& m = *s->model;
      const bomhe::Vec x = s->mhe.x0.size() ? s->mhe.x0 : bomhe::Vec(bomhe::Vec::Zero(m.nx()));
      const bomhe::Vec u = bomhe::Vec::Zero(m.nu());
      m.f_hessian(x, u, bomhe::Vec::Ones(m.nx()));
      m.h_hessian(x, bomhe::Vec::Ones(m.ny()));
      bomhe::io::parse_symbolic_model_json(bomhe::io::symbolic_model_to_json(m, s->mhe).dump(), "again.json");
    }
  } catch (const bomhe::InvalidInput&) {
  }
  return 0;
}
