// Symbolic model files (io/symbolic_model_json.hpp): the shipped reactor, the estimator settings, the
// write → read round trip (same tapes), the dispatch on "format", and the message of every bad-input
// class: file, field and, for an expression, the column.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>

#include "io/atomic_file.hpp"
#include "io/file_error.hpp"
#include "io/model_json.hpp"
#include "io/result_json.hpp"
#include "io/symbolic_model_json.hpp"
#include "support/symbolic_systems.hpp"

// A namespace of its own: the tests of a folder are compiled in unity batches.
namespace bomhe::io::symbolic_json_test {
namespace {

namespace fs = std::filesystem;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const FileError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("not a FileError: ") + e.what();
  }
  return "no error";
}

const std::string kPlant = R"json({
  "format": "bomhe-symbolic-model",
  "states": ["h1", "h2"],
  "inputs": ["q"],
  "outputs": ["level"],
  "parameters": {"a2": 0.4, "a1": 0.5, "A": 2.0},
  "definitions": {"out1": "a1*sqrt(max(h1, 0) + 1e-6)", "out2": "a2*sqrt(max(h2, 0) + 1e-6)"},
  "ode": ["(q - out1)/A", "(out1 - out2)/A"],
  "sample_time": 0.5,
  "integrator": {"method": "rk4", "steps": 4},
  "output": ["h2"],
  "Q": [0.01, 0.02], "R": 0.1, "P0": 1, "x0": [1, 0.5], "horizon": 8,
  "x_lo": 0
})json";

// kPlant with `from` replaced by `to` (which must occur).
std::string plant_with(const std::string& from, const std::string& to) {
  std::string s = kPlant;
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}
std::string plant_error(const std::string& from, const std::string& to) {
  return error_of([&] { parse_symbolic_model_json(plant_with(from, to), "plant.json"); });
}

TEST(SymbolicModelJson, ReadsTheModelAndTheSettingsInTheFilesOrder) {
  const SymbolicModelFile f = parse_symbolic_model_json(kPlant, "plant.json");
  ASSERT_TRUE(f.model);
  EXPECT_EQ(f.model->nx(), 2);
  EXPECT_EQ(f.model->nu(), 1);
  EXPECT_EQ(f.model->ny(), 1);
  // Parameters and definitions keep the file's order (a JSON object is unordered once parsed).
  EXPECT_EQ(f.model->parameter_names(), (std::vector<std::string>{"a2", "a1", "A"}));
  EXPECT_EQ(f.model->parameter_values(), (Vec(3) << 0.4, 0.5, 2.0).finished());
  EXPECT_EQ(f.model->text().definitions[0].first, "out1");
  EXPECT_TRUE(f.model->continuous());
  EXPECT_EQ(f.model->integrator_steps(), 4);
  EXPECT_EQ(f.model->sample_time(), 0.5);
  EXPECT_EQ(f.mhe.Q, (Vec(2) << 0.01, 0.02).finished().asDiagonal().toDenseMatrix());
  EXPECT_EQ(f.mhe.R, Mat::Constant(1, 1, 0.1));
  EXPECT_EQ(f.mhe.P0, Mat::Identity(2, 2));
  EXPECT_EQ(f.mhe.x0, (Vec(2) << 1, 0.5).finished());
  EXPECT_EQ(f.mhe.horizon, 8);
  EXPECT_EQ(f.mhe.bounds.x_lo, Vec::Zero(2));
  EXPECT_FALSE(f.P0_diffuse);
}

TEST(SymbolicModelJson, WrittenFilesReadBackToTheSameTapes) {
  const fs::path dir = fs::path(BOMHE_BINARY_DIR) / "test_io_symbolic_model";
  fs::create_directories(dir);
  const SymbolicModelFile f = parse_symbolic_model_json(kPlant, "plant.json");
  const std::string path = (dir / "plant-written.json").string();
  write_symbolic_model_json(path, *f.model, f.mhe);
  const SymbolicModelFile back = parse_symbolic_model_json(read_text_file(path), path);
  for (const char* which : {"f", "h", "f_jacobian", "h_jacobian", "f_hessian", "h_hessian"})
    EXPECT_EQ(back.model->tape_listing(which), f.model->tape_listing(which)) << which;
  EXPECT_EQ(back.mhe.Q, f.mhe.Q);
  EXPECT_EQ(back.mhe.R, f.mhe.R);
  EXPECT_EQ(back.mhe.P0, f.mhe.P0);
  EXPECT_EQ(back.mhe.x0, f.mhe.x0);
  EXPECT_EQ(back.mhe.horizon, f.mhe.horizon);
  EXPECT_EQ(back.mhe.bounds.x_lo, f.mhe.bounds.x_lo);
  EXPECT_EQ(back.mhe.bounds.x_hi, f.mhe.bounds.x_hi);
  // Written again, byte for byte the same file.
  const std::string again = (dir / "plant-again.json").string();
  write_symbolic_model_json(again, *back.model, back.mhe);
  EXPECT_EQ(read_text_file(again), read_text_file(path));
}

TEST(SymbolicModelJson, TheShippedReactorIsTheBuiltInReactor) {
  const std::string path = std::string(BOMHE_SOURCE_DIR) + "/docs/examples/reactor.json";
  const SymbolicModelFile f = parse_symbolic_model_json(read_text_file(path), path);
  const SymbolicModel ref(bomhe::testing::symbolic_reactor_text());
  for (const char* which : {"f", "h", "f_jacobian", "h_jacobian", "f_hessian", "h_hessian"})
    EXPECT_EQ(f.model->tape_listing(which), ref.tape_listing(which)) << which;
}

TEST(SymbolicModelJson, AnyModelFileDispatchesOnFormat) {
  const AnyModelFile s = parse_any_model_json(kPlant, "plant.json");
  EXPECT_TRUE(s.symbolic);
  EXPECT_FALSE(s.linear);
  EXPECT_EQ(s.model.get(), s.symbolic.get());
  const AnyModelFile l =
      parse_any_model_json(R"({"A": [[0.9]], "C": [[1]], "Q": 1, "R": 1, "P0": 1})", "linear.json");
  EXPECT_TRUE(l.linear);
  EXPECT_FALSE(l.symbolic);
  EXPECT_TRUE(std::holds_alternative<SymbolicModelFile>(parse_estimate_model(kPlant, "plant.json")));
  // A linear file with a format of another kind keeps the linear reader's message.
  EXPECT_NE(error_of([] {
              parse_any_model_json(R"({"format": "x", "A": [[1]], "C": [[1]]})", "m.json");
            }).find("field 'format': unknown field"),
            std::string::npos);
}

TEST(SymbolicModelJson, ExpressionErrorsNameTheFileTheFieldAndTheColumn) {
  EXPECT_EQ(plant_error("\"(out1 - out2)/A\"", "\"(out1 - out2)/A + k3\""),
            "plant.json: ode[1]: column 19: unknown name \"k3\"");
  EXPECT_EQ(plant_error("\"output\": [\"h2\"]", "\"output\": [\"h2 +\"]"),
            "plant.json: output[0]: column 5: expected a number, a name or '(' at the end of the expression");
  EXPECT_EQ(
      plant_error("a1*sqrt(max(h1, 0) + 1e-6)", "a1*sqrt(max(h1 0) + 1e-6)"),
      "plant.json: definitions.out1: column 16: expected ',' or ')' in the arguments of max, got number");
  EXPECT_EQ(plant_error("a2*sqrt(max(h2, 0) + 1e-6)", "a2*sqrt(max(h2, 0) + 1e-6) + out3"),
            "plant.json: definitions.out2: column 30: unknown name \"out3\"");
  EXPECT_EQ(
      plant_error("a1*sqrt(max(h1, 0) + 1e-6)", "a1*sqrt(max(h1, 0) + out2)"),
      "plant.json: definitions.out1: column 22: \"out2\" is defined later (definitions are evaluated in "
      "order)");
  EXPECT_EQ(
      plant_error("\"output\": [\"h2\"]", "\"output\": [\"h2 + q\"]"),
      "plant.json: output[0]: column 6: \"q\" is an input; outputs depend on the states and parameters only");
  EXPECT_EQ(plant_error("\"(q - out1)/A\"", "\"(q - out1)/A)\""),
            "plant.json: ode[0]: column 13: unmatched ')'");
}

TEST(SymbolicModelJson, DeclarationAndSettingErrorsNameTheField) {
  EXPECT_EQ(plant_error("\"A\": 2.0", "\"h1\": 2.0"),
            "plant.json: field 'parameters.h1': duplicate name \"h1\" (also states[0])");
  EXPECT_EQ(plant_error("\"inputs\": [\"q\"]", "\"inputs\": [\"q\", \"q\"]"),
            "plant.json: field 'inputs[1]': duplicate name \"q\" (also inputs[0])");
  EXPECT_EQ(
      plant_error("\"states\": [\"h1\", \"h2\"]", "\"states\": [\"h1\", \"2h\"]"),
      "plant.json: field 'states[1]': \"2h\" is not a valid name (letters, digits and _, not starting with a "
      "digit)");
  EXPECT_EQ(plant_error("\"outputs\": [\"level\"]", "\"outputs\": [\"log\"]"),
            "plant.json: field 'outputs[0]': \"log\" is the name of a function; choose another name");
  EXPECT_EQ(
      plant_error("\"ode\": [\"(q - out1)/A\", ", "\"ode\": ["),
      "plant.json: field 'ode': 1 expressions for 2 states (one per state, in the order of \"states\")");
  EXPECT_EQ(plant_error("\"output\": [\"h2\"]", "\"output\": [\"h2\", \"h1\"]"),
            "plant.json: field 'output': 2 expressions for 1 outputs (one per name in \"outputs\")");
  EXPECT_EQ(plant_error("\"a2\": 0.4", "\"a2\": \"0.4\""),
            "plant.json: field 'parameters.a2': expected a number, got a string");
  EXPECT_EQ(plant_error("\"A\": 2.0", "\"A\": 2.0, \"A\": 3.0"),
            "plant.json: field 'parameters.A': duplicate key (each key may appear once in an object)");
  EXPECT_EQ(plant_error("\"sample_time\": 0.5,", ""),
            "plant.json: field 'sample_time': missing (a continuous-time model, \"ode\", is sampled every "
            "sample_time)");
  EXPECT_EQ(plant_error("\"sample_time\": 0.5", "\"sample_time\": -0.5"),
            "plant.json: field 'sample_time': must be positive");
  EXPECT_EQ(plant_error("\"steps\": 4", "\"steps\": 0"),
            "plant.json: field 'integrator.steps': must be in 1..1000, got 0");
  EXPECT_EQ(plant_error("\"steps\": 4", "\"steps\": 2.5"),
            "plant.json: field 'integrator.steps': expected an integer, got 2.5");
  EXPECT_EQ(plant_error("\"method\": \"rk4\"", "\"method\": \"euler\""),
            "plant.json: field 'integrator.method': expected \"rk4\" (classical Runge-Kutta), got \"euler\"");
  EXPECT_EQ(
      plant_error("\"ode\":", "\"step\": [\"h1\", \"h2\"], \"ode\":"),
      "plant.json: field 'step': a model has either \"ode\" (continuous time) or \"step\" (discrete time), "
      "not both");
  EXPECT_EQ(
      plant_error("\"ode\":", "\"odes\":"),
      "plant.json: field 'odes': unknown field (known: format, name, description, states, inputs, outputs, "
      "parameters, definitions, ode, step, sample_time, integrator, output, Q, R, P0, x0, horizon, x_lo, "
      "x_hi, w_lo, w_hi, solver_options)");
  EXPECT_EQ(plant_error("\"states\": [\"h1\", \"h2\"]", "\"states\": \"h1\""),
            "plant.json: field 'states': expected an array of strings");
  EXPECT_EQ(plant_error("\"Q\": [0.01, 0.02]", "\"Q\": [0.01]"),
            "plant.json: field 'Q': expected 2 numbers, got 1");
  EXPECT_EQ(plant_error("\"R\": 0.1,", ""), "plant.json: field 'R': missing (a covariance of size 1)");
  EXPECT_EQ(plant_error("\"x0\": [1, 0.5]", "\"x0\": [1]"),
            "plant.json: field 'x0': expected 2 numbers, got 1");
  EXPECT_EQ(error_of([] {
              parse_symbolic_model_json(
                  R"({"format": "bomhe-symbolic-model", "states": ["x"], "outputs": ["y"],
                "step": ["x"], "integrator": {"steps": 2}, "output": ["x"], "Q": 1, "R": 1, "P0": 1})",
                  "d.json");
            }),
            "d.json: field 'integrator': only for a continuous-time model (\"ode\")");
}

}  // namespace
}  // namespace bomhe::io::symbolic_json_test
