// bomhe.learn with a grey-box spec and its result. The result object is the result file `bomhe learn -o`
// writes (io/result_json.hpp), parsed once: what it shows, saves and pickles is that file, so a pickled
// or saved result gives `bomhe estimate --model` the same model.
#include "grey_box.hpp"

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <iostream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

#include "bomhe/engine/grey_box_learner.hpp"
#include "bomhe/engine/solver_options.hpp"
#include "convert.hpp"
#include "files.hpp"
#include "io/arguments.hpp"
#include "io/learn_spec.hpp"
#include "io/record_checks.hpp"
#include "io/result_json.hpp"
#include "io/run_files.hpp"
#include "io/symbolic_model_json.hpp"
#include "learn_progress.hpp"
#include "python_model.hpp"

namespace bomhe::python {

namespace py = pybind11;
using namespace pybind11::literals;
using nlohmann::json;

namespace {

struct GreyBoxLearned {
  std::string file;  // the result file's text
  std::string brief, full;
  json j;
  io::GreyBoxModelFile model;
  std::vector<io::InputFile> inputs;  // the learn run's inputs: save() may not overwrite them
};

std::shared_ptr<GreyBoxLearned> from_text(std::string text, std::string brief, std::string full) {
  auto out = std::make_shared<GreyBoxLearned>();
  out->j = json::parse(text);
  out->model = io::parse_grey_box_model(text, "GreyBoxLearnResult");
  out->file = std::move(text);
  out->brief = std::move(brief);
  out->full = std::move(full);
  return out;
}

double number(const json& v) {
  return v.is_number() ? v.get<double>() : std::numeric_limits<double>::quiet_NaN();
}

Vec vector_of(const json& a) {
  Vec v(static_cast<Eigen::Index>(a.size()));
  for (std::size_t i = 0; i < a.size(); ++i) v[static_cast<Eigen::Index>(i)] = number(a[i]);
  return v;
}

// A matrix written as rows of numbers (null for NaN).
Mat matrix_of(const json& a) {
  const auto rows = static_cast<Eigen::Index>(a.size());
  const auto cols = rows ? static_cast<Eigen::Index>(a[0].size()) : 0;
  Mat m(rows, cols);
  for (Eigen::Index i = 0; i < rows; ++i)
    for (Eigen::Index k = 0; k < cols; ++k)
      m(i, k) = number(a[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)]);
  return m;
}

}  // namespace

py::object learn_grey_box(const py::object& record_obj, const std::string& spec_text,
                          const std::string& source, const py::object& progress,
                          const std::string& checkpoint, bool resume, const py::object& batch,
                          const py::object& threads, const py::object& budget, const py::object& seed,
                          const io::RunScope& run) {
  const Record& record = record_argument(record_obj);
  io::GreyBoxSpec spec = io::parse_grey_box_spec(spec_text, source);
  io::check_grey_box_learn(spec, record, "record", source);
  if (resume && checkpoint.empty()) throw InvalidInput("resume: needs a checkpoint file");
  GreyBoxOptions options = spec.options;
  if (!batch.is_none()) options.batch = static_cast<int>(int_argument(batch, "batch", 1, kMaxBatch));
  if (!threads.is_none())
    options.threads = static_cast<int>(int_argument(threads, "threads", 1, kMaxThreads));
  if (!budget.is_none()) options.budget = static_cast<int>(int_argument(budget, "budget", 1, io::kMaxBudget));
  if (const std::optional<std::uint64_t> s = seed_argument(seed)) options.seed = *s;
  options.checkpoint = checkpoint;
  options.resume = resume;
  if (!checkpoint.empty()) io::claim_output(checkpoint, "checkpoint", io::OutputKind::appended);

  CallbackError error;
  GreyBoxLearner learner(spec.parametrization(), options);
  learner.on_progress(learn_progress(error, progress, options.budget));
  GreyBoxResult result;
  try {
    py::gil_scoped_release release;
    result = learner.learn(record);
  } catch (const LearnInterrupted&) {
    error.rethrow_if_set();
    throw;
  }
  error.rethrow_if_set();
  for (const GreyBoxWarning& w : result.warnings) {
    const std::string text = w.message + "; " + w.advice;
    PyErr_WarnEx(PyExc_UserWarning, text.c_str(), 1);
  }
  std::optional<io::GreyBoxMetrics> metrics;
  if (record.has_truth() && record.x.rows() == result.model->nx()) {
    io::GreyBoxMetrics m;
    m.mae_states = spec.mae_states;
    m.mae = mean_absolute_error(record.x, result.estimates.x_hat, spec.mae_states);
    m.rmse = root_mean_square_error(record.x, result.estimates.x_hat, spec.mae_states);
    metrics = m;
  }
  auto out = from_text(
      io::format_grey_box_result(result, learner.parametrization(), options, record, metrics, BOMHE_VERSION),
      result.brief_report(), result.full_report());
  out->inputs = run.inputs();
  return py::cast(out);
}

void bind_grey_box(py::module_& mod) {
  mod.def("solver_option_names", &solver_option_names,
          "The window solver options by their C++ names (estimate's and MovingHorizonEstimator's "
          "solver_options)");
  mod.def(
      "_symbolic_model_text",
      [](const std::shared_ptr<SymbolicModel>& model) {
        return io::symbolic_model_to_json(*model, MheOptions{}).dump();
      },
      "model"_a, "A symbolic model as the JSON text of a symbolic model file (no estimator settings)");
  py::class_<GreyBoxLearned, std::shared_ptr<GreyBoxLearned>>(
      mod, "GreyBoxLearnResult",
      "What bomhe.learn returns for a grey-box spec (\"system\" or \"model\"): the constants learned, their "
      "uncertainty and warnings; the content of the result file `bomhe learn -o` writes")
      .def_property_readonly("system", [](const GreyBoxLearned& l) { return l.model.system; })
      .def_property_readonly("objective",
                             [](const GreyBoxLearned& l) { return l.j.at("objective").get<std::string>(); })
      .def_property_readonly(
          "theta_names",
          [](const GreyBoxLearned& l) { return l.j.at("theta_names").get<std::vector<std::string>>(); })
      .def_property_readonly(
          "theta",
          [](const GreyBoxLearned& l) { return vector_array(vector_of(l.j.at("final").at("theta"))); })
      .def_property_readonly("value",
                             [](const GreyBoxLearned& l) { return number(l.j.at("final").at("value")); })
      .def_property_readonly(
          "bo_theta",
          [](const GreyBoxLearned& l) { return vector_array(vector_of(l.j.at("bo").at("theta"))); })
      .def_property_readonly("bo_value",
                             [](const GreyBoxLearned& l) { return number(l.j.at("bo").at("value")); })
      .def_property_readonly(
          "constants",
          [](const GreyBoxLearned& l) {
            py::dict d;
            for (std::size_t i = 0; i < l.model.parameter_names.size(); ++i)
              d[py::str(l.model.parameter_names[i])] = l.model.parameters[static_cast<Eigen::Index>(i)];
            return d;
          },
          "Every constant of the model at the learned values (a dict, the model's order)")
      .def_property_readonly("std_dev",
                             [](const GreyBoxLearned& l) {
                               return vector_array(vector_of(l.j.at("uncertainty").at("std_dev")));
                             })
      .def_property_readonly("covariance",
                             [](const GreyBoxLearned& l) {
                               return matrix_array(matrix_of(l.j.at("uncertainty").at("covariance")));
                             })
      .def_property_readonly("correlation",
                             [](const GreyBoxLearned& l) {
                               return matrix_array(matrix_of(l.j.at("uncertainty").at("correlation")));
                             })
      .def_property_readonly("hessian",
                             [](const GreyBoxLearned& l) {
                               return matrix_array(matrix_of(l.j.at("uncertainty").at("hessian")));
                             })
      .def_property_readonly(
          "warnings",
          [](const GreyBoxLearned& l) {
            py::list out;
            for (const json& w : l.j.at("warnings"))
              out.append(py::dict("constant"_a = w.at("constant").get<std::string>(),
                                  "kind"_a = w.at("kind").get<std::string>(),
                                  "message"_a = w.at("message").get<std::string>(),
                                  "advice"_a = w.at("advice").get<std::string>()));
            return out;
          },
          "One dict per poorly determined constant (constant, kind: large-std-dev | "
          "on-bound | near-singular, message, advice)")
      .def_property_readonly("poorly_determined",
                             [](const GreyBoxLearned& l) {
                               std::vector<std::string> names;
                               for (const json& w : l.j.at("warnings")) {
                                 const std::string n = w.at("constant").get<std::string>();
                                 if (std::find(names.begin(), names.end(), n) == names.end())
                                   names.push_back(n);
                               }
                               return names;
                             })
      .def_property_readonly(
          "model", [](const GreyBoxLearned& l) { return std::const_pointer_cast<Model>(l.model.model); },
          "The model at the learned constants (a SymbolicModel for a symbolic model)")
      .def_property_readonly(
          "x_hat",
          [](const GreyBoxLearned& l) { return signal_array(matrix_of(l.j.at("trajectory").at("x_hat"))); })
      .def_property_readonly("history",
                             [](const GreyBoxLearned& l) {
                               const json& h = l.j.at("history");
                               const auto n = static_cast<Eigen::Index>(h.size());
                               const auto d = static_cast<Eigen::Index>(l.j.at("theta_names").size());
                               Mat theta(d, n);
                               Vec value(n);
                               std::vector<bool> refinement;
                               for (Eigen::Index i = 0; i < n; ++i) {
                                 const json& e = h[static_cast<std::size_t>(i)];
                                 theta.col(i) = vector_of(e.at("theta"));
                                 value[i] = number(e.at("value"));
                                 refinement.push_back(e.at("refinement").get<bool>());
                               }
                               return py::dict("theta"_a = signal_array(std::move(theta)),
                                               "value"_a = vector_array(std::move(value)),
                                               "refinement"_a = py::array(py::cast(refinement)));
                             })
      .def("brief_report", [](const GreyBoxLearned& l) { return l.brief; })
      .def("full_report", [](const GreyBoxLearned& l) { return l.full; })
      .def(
          "save",
          [](const GreyBoxLearned& l, const py::object& path_obj) {
            const std::string path = output_path_argument(path_obj);
            py::gil_scoped_release release;
            io::RunScope run(io::Stdout::refuse, l.inputs);  // not onto the learn run's inputs
            io::claim_output(path, "path");
            io::write_output(path, l.file);
          },
          "path"_a, "The result file `bomhe learn -o` writes (JSON; `bomhe estimate --model` reads it)")
      .def(py::pickle([](const GreyBoxLearned& l) { return py::make_tuple(l.file, l.brief, l.full); },
                      [](const py::tuple& t) {
                        if (t.size() != 3 || !py::isinstance<py::str>(t[0]))
                          throw InvalidInput(
                              "GreyBoxLearnResult.__setstate__: not the state of a bomhe "
                              "GreyBoxLearnResult");
                        return from_text(t[0].cast<std::string>(), t[1].cast<std::string>(),
                                         t[2].cast<std::string>());
                      }))
      .def("__repr__", [](const GreyBoxLearned& l) { return l.brief; });
}

}  // namespace bomhe::python
