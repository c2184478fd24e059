#include "io/symbolic_model_json.hpp"

#include <cmath>

#include "io/atomic_file.hpp"
#include "io/file_error.hpp"
#include "io/json_fields.hpp"
#include "io/model_json.hpp"
#include "io/run_files.hpp"

namespace bomhe::io {

using nlohmann::json;
using nlohmann::ordered_json;

namespace {

const std::vector<std::string> kSymbolicKeys = {
    "format",      "name",       "description",   "states", "inputs",
    "outputs",     "parameters", "definitions",   "ode",    "step",
    "sample_time", "integrator", "output",        "Q",      "R",
    "P0",          "x0",         "horizon",       "x_lo",   "x_hi",
    "w_lo",        "w_hi",       "solver_options"};

std::vector<std::string> strings(const JsonFields& in, const json& j, const std::string& path) {
  if (!j.is_array()) in.fail(path, "expected an array of strings");
  std::vector<std::string> out;
  for (std::size_t i = 0; i < j.size(); ++i) out.push_back(in.string(j[i], index_path(path, i)));
  return out;
}

// The keys of the object at `key` in the order the text gives them.
std::vector<std::string> ordered_keys(const ordered_json& doc, const char* key) {
  std::vector<std::string> keys;
  const auto it = doc.find(key);
  if (it == doc.end() || !it->is_object()) return keys;
  for (const auto& item : it->items()) keys.push_back(item.key());
  return keys;
}

}  // namespace

bool is_symbolic_model_json(const json& j) {
  if (!j.is_object()) return false;
  const auto it = j.find("format");
  return it != j.end() && it->is_string() && it->get<std::string>() == kSymbolicModelFormat;
}

SymbolicModelFile symbolic_model_from_json(const json& j, const std::string& text, const std::string& file) {
  const JsonFields in(file);
  in.only_keys(j, kSymbolicKeys, "");
  if (!is_symbolic_model_json(j)) in.fail("format", std::string("expected \"") + kSymbolicModelFormat + "\"");
  // Valid JSON already (j is its parse): only the order of the objects' keys is read here.
  const ordered_json ordered = ordered_json::parse(text);

  SymbolicModelText t;
  t.states = strings(in, in.required(j, "states", ""), "states");
  if (const json* ji = in.member(j, "inputs", "")) t.inputs = strings(in, *ji, "inputs");
  t.outputs = strings(in, in.required(j, "outputs", ""), "outputs");
  if (const json* jp = in.member(j, "parameters", "")) {
    if (!jp->is_object()) in.fail("parameters", "expected an object of numbers ({\"name\": value, ...})");
    for (const std::string& key : ordered_keys(ordered, "parameters"))
      t.parameters.push_back({key, in.number(jp->at(key), join_path("parameters", key))});
  }
  if (const json* jd = in.member(j, "definitions", "")) {
    if (!jd->is_object())
      in.fail("definitions", "expected an object of expressions ({\"name\": \"expression\", ...})");
    for (const std::string& key : ordered_keys(ordered, "definitions"))
      t.definitions.push_back({key, in.string(jd->at(key), join_path("definitions", key))});
  }
  const json* ode = in.member(j, "ode", "");
  const json* step = in.member(j, "step", "");
  if (ode && step)
    in.fail("step", "a model has either \"ode\" (continuous time) or \"step\" (discrete time), not both");
  if (!ode && !step)
    in.fail(
        "ode",
        "missing: give \"ode\" (dx/dt, continuous time) or \"step\" (x at the next sample, discrete time)");
  t.continuous = ode != nullptr;
  t.dynamics = strings(in, ode ? *ode : *step, ode ? "ode" : "step");
  t.output = strings(in, in.required(j, "output", ""), "output");
  if (const json* js = in.member(j, "sample_time", "")) {
    t.sample_time = in.number(*js, "sample_time");
    if (!(t.sample_time > 0.0)) in.fail("sample_time", "must be positive");
  } else if (t.continuous) {
    in.fail("sample_time", "missing (a continuous-time model, \"ode\", is sampled every sample_time)");
  }
  if (const json* jg = in.member(j, "integrator", "")) {
    if (!t.continuous) in.fail("integrator", "only for a continuous-time model (\"ode\")");
    in.only_keys(*jg, {"method", "steps"}, "integrator");
    if (const json* jm = in.member(*jg, "method", "integrator")) {
      const std::string method = in.string(*jm, "integrator.method");
      if (method != "rk4")
        in.fail("integrator.method", "expected \"rk4\" (classical Runge-Kutta), got \"" + method + "\"");
    }
    if (const json* jk = in.member(*jg, "steps", "integrator")) {
      const long long k = in.integer(*jk, "integrator.steps");
      if (k < 1 || k > kMaxIntegratorSteps)
        in.fail("integrator.steps",
                "must be in 1.." + std::to_string(kMaxIntegratorSteps) + ", got " + std::to_string(k));
      t.integrator_steps = static_cast<int>(k);
    }
  }

  SymbolicModelFile out;
  try {
    out.model = std::make_shared<const SymbolicModel>(t);
  } catch (const SymbolicModelError& e) {
    if (e.column() > 0)
      throw FileError(file, 0, "", e.field() + ": column " + std::to_string(e.column()) + ": " + e.problem());
    throw FileError(file, 0, e.field(), e.problem());
  }
  ModelFile weights;
  estimator_from_json(j, file, "", out.model->nx(), out.model->ny(), true, weights);
  out.mhe = weights.mhe;
  out.P0_diffuse = weights.P0_diffuse;
  return out;
}

SymbolicModelFile parse_symbolic_model_json(const std::string& text, const std::string& file) {
  return symbolic_model_from_json(parse_json_text(text, file), text, file);
}

ordered_json symbolic_model_to_json(const SymbolicModel& model, const MheOptions& mhe) {
  const SymbolicModelText t = model.text();
  ordered_json j;
  j["format"] = kSymbolicModelFormat;
  j["states"] = t.states;
  if (!t.inputs.empty()) j["inputs"] = t.inputs;
  j["outputs"] = t.outputs;
  if (!t.parameters.empty()) {
    ordered_json p = ordered_json::object();
    for (const auto& [name, value] : t.parameters) p[name] = value;
    j["parameters"] = p;
  }
  if (!t.definitions.empty()) {
    ordered_json d = ordered_json::object();
    for (const auto& [name, text] : t.definitions) d[name] = text;
    j["definitions"] = d;
  }
  j[t.continuous ? "ode" : "step"] = t.dynamics;
  if (std::isfinite(t.sample_time)) j["sample_time"] = t.sample_time;
  if (t.continuous) j["integrator"] = {{"method", "rk4"}, {"steps", t.integrator_steps}};
  j["output"] = t.output;
  json settings;
  estimator_to_json(mhe, settings);
  for (const char* key : {"Q", "R", "P0", "x0", "horizon", "x_lo", "x_hi", "w_lo", "w_hi", "solver_options"})
    if (settings.contains(key)) j[key] = settings[key];
  return j;
}

void write_symbolic_model_json(const std::string& path, const SymbolicModel& model, const MheOptions& mhe) {
  write_output(path, symbolic_model_to_json(model, mhe).dump(2) + "\n");
}

}  // namespace bomhe::io
