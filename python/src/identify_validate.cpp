// bomhe.identify (solvers/identification/identified_model.hpp, as apps/cmd_identify.cpp) and
// bomhe.validate (engine/model_validation.hpp, as apps/cmd_validate.cpp). No numerics here.
#include "identify_validate.hpp"

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <memory>
#include <optional>
#include <string>

#include "bomhe/engine/initial_state.hpp"
#include "bomhe/engine/model_validation.hpp"
#include "bomhe/models/symbolic_model.hpp"
#include "bomhe/models/validation.hpp"
#include "bomhe/solvers/identification/identified_model.hpp"
#include "convert.hpp"
#include "files.hpp"
#include "io/model_json.hpp"
#include "io/record_checks.hpp"
#include "io/run_files.hpp"
#include "results.hpp"
#include "state.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace bomhe::python {

namespace {

int parse_order(const py::object& order) {
  if (py::isinstance<py::str>(order)) {
    const std::string s = order.cast<std::string>();
    if (s == "auto") return 0;
    throw InvalidInput("order: expected \"auto\" or a positive integer, got \"" + s + "\"");
  }
  if (py::isinstance<py::bool_>(order) || !py::isinstance<py::int_>(order))
    throw InvalidInput("order: expected \"auto\" or a positive integer, got " +
                       std::string(py::str(order.get_type().attr("__name__"))));
  const long long n = order.cast<long long>();
  if (n < 1 || n > 100000)
    throw InvalidInput("order: expected \"auto\" or a positive integer, got " + std::to_string(n));
  return static_cast<int>(n);
}

int parse_block_rows(const py::object& block_rows) {
  if (block_rows.is_none()) return 0;
  if (py::isinstance<py::bool_>(block_rows) || !py::isinstance<py::int_>(block_rows))
    throw InvalidInput("block_rows: expected None or an integer in 2..10000, got " +
                       std::string(py::str(block_rows.get_type().attr("__name__"))));
  const long long s = block_rows.cast<long long>();
  if (s < 2 || s > 10000)
    throw InvalidInput("block_rows: expected None or an integer in 2..10000, got " + std::to_string(s));
  return static_cast<int>(s);
}

std::shared_ptr<Identified> identify(const py::object& record_obj, const py::object& order,
                                     const std::string& method, const py::object& block_rows, bool detrend) {
  const Record& record = record_argument(record_obj);
  SubspaceOptions opt;
  opt.order = parse_order(order);
  opt.block_rows = parse_block_rows(block_rows);
  if (method == "moesp")
    opt.method = SubspaceMethod::moesp;
  else if (method == "n4sid")
    opt.method = SubspaceMethod::n4sid;
  else if (method == "combined")
    opt.method = SubspaceMethod::combined;
  else
    throw InvalidInput("method: expected \"combined\", \"moesp\" or \"n4sid\", got \"" + method + "\"");
  auto out = std::make_shared<Identified>();
  out->method = method;
  out->inputs = sources_of(record_obj);
  try {
    py::gil_scoped_release release;
    out->im = identify_model(record.u, record.y, opt, detrend);
  } catch (const InvalidInput& e) {
    throw InvalidInput(std::string("record: ") + e.what());
  } catch (const NumericalFailure& e) {  // a SLICOT routine failed on these data: RuntimeError
    throw NumericalFailure(std::string("record: ") + e.what() + " (try another order, method or block_rows)");
  }
  out->model = std::make_shared<LinearModel>(out->im.model());
  return out;
}

Mat given_covariance(const py::object& obj, const char* name, int n) {
  Mat M = covariance(obj, name, n);
  require_spd(M, name, n);
  return M;
}

std::shared_ptr<Validated> validate(const py::object& record_obj, const py::object& model_obj,
                                    const py::object& Q, const py::object& R, const py::object& x0,
                                    const py::object& P0, int lags) {
  const Record& record = record_argument(record_obj);
  io::AnyModelFile file;
  std::string model_name = "model";
  const std::optional<std::string> path = path_argument(model_obj);
  const bool from_file = path.has_value();
  if (from_file) {
    model_name = *path;
    file = io::read_any_model_json(model_name);
  } else {
    std::shared_ptr<Model> m;
    try {
      m = model_obj.cast<std::shared_ptr<Model>>();
    } catch (const py::cast_error&) {
    }
    if (!std::dynamic_pointer_cast<LinearModel>(m) && !std::dynamic_pointer_cast<SymbolicModel>(m))
      throw InvalidInput("model: expected a LinearModel, a symbolic model or a model file path, got " +
                         std::string(py::str(model_obj.get_type().attr("__name__"))));
    file.model = m;
  }
  const Model& model = *file.model;
  const bool linear = model.as_linear() != nullptr;
  const int nx = model.nx(), ny = model.ny();
  io::check_record_fits(record, "record", model, model_name);

  ValidationOptions opt;
  opt.max_lag = lags;
  opt.parameters = file.parameters;  // a learn result's θ entries; -1: counted from the model
  // A model file's innovation-form gain (a prediction-error learn's "K"), unless Q or R are given.
  if (from_file && Q.is_none() && R.is_none()) opt.K = file.K;
  if (!Q.is_none())
    opt.Q = given_covariance(Q, "Q", nx);
  else if (from_file)
    opt.Q = file.mhe.Q;
  else
    throw InvalidInput("Q: missing (needed with a LinearModel; a model file gives its own)");
  if (!R.is_none())
    opt.R = given_covariance(R, "R", ny);
  else if (from_file)
    opt.R = file.mhe.R;
  else
    throw InvalidInput("R: missing (needed with a LinearModel; a model file gives its own)");

  if (py::isinstance<py::str>(x0) || (x0.is_none() && !linear)) {
    // A nonlinear model's x0 is not estimated: "estimate" (the default) is a model file's x0.
    const std::string s = x0.is_none() ? "estimate" : x0.cast<std::string>();
    if ((s == "model" || (s == "estimate" && !linear)) && from_file)
      opt.x0 = file.mhe.x0.size() ? file.mhe.x0 : Vec(Vec::Zero(nx));
    else if (s == "estimate" && !linear)
      throw InvalidInput("x0: a nonlinear model's initial state is not estimated; give x0");
    else if (s != "estimate")
      throw InvalidInput("x0: expected None or \"estimate\" (estimated for the record), " +
                         std::string(from_file ? "\"model\" (the model file's), " : "") + "or " +
                         std::to_string(nx) + " numbers, got \"" + s + "\"");
  } else if (!x0.is_none()) {
    opt.x0 = vector(x0, "x0", nx);
  }

  auto out = std::make_shared<Validated>();
  const bool diffuse_text = py::isinstance<py::str>(P0);
  if (diffuse_text && P0.cast<std::string>() != "diffuse")
    throw InvalidInput("P0: expected None, \"diffuse\" or a covariance, got \"" + P0.cast<std::string>() +
                       "\"");
  if (diffuse_text || (P0.is_none() && (!from_file || file.P0_diffuse))) {
    opt.P0 = diffuse_covariance(nx, record.y);
    opt.P0_diffuse = true;
  } else if (P0.is_none()) {
    opt.P0 = file.mhe.P0;
  } else {
    opt.P0 = covariance(P0, "P0", nx);
  }
  if (!opt.P0_diffuse) require_spd(opt.P0, "P0", nx);
  if (lags < 1) throw InvalidInput("lags: must be at least 1, got " + std::to_string(lags));
  if (lags >= record.samples())
    throw InvalidInput("lags: " + std::to_string(lags) + " is not shorter than the record (" +
                       std::to_string(record.samples()) + " samples)");
  out->P0 = opt.P0;
  out->P0_diffuse = opt.P0_diffuse;
  py::gil_scoped_release release;
  out->v = validate_model(model, record, opt);
  return out;
}

// (ny·nu) x L, row i·nu + j  ->  a (ny, nu, L) array.
py::array cross_correlation_array(const Mat& m, int ny, int nu) {
  py::array_t<double> a({ny, nu, static_cast<int>(m.cols())});
  auto r = a.mutable_unchecked<3>();
  for (int i = 0; i < ny; ++i)
    for (int j = 0; j < nu; ++j)
      for (Eigen::Index k = 0; k < m.cols(); ++k) r(i, j, k) = m(i * nu + j, k);
  return std::move(a);
}

}  // namespace

void bind_identify_validate(py::module_& mod) {
  using I = Identified;
  py::class_<I, std::shared_ptr<I>> identified(mod, "IdentifyResult");
  identified.def_property_readonly("model", [](const I& r) { return r.model; })
      .def_readonly("method", &I::method)
      .def_property_readonly("A",
                             [](py::object s) { return matrix_view(s.cast<const I&>().im.subspace.A, s); })
      .def_property_readonly("B", [](py::object s) { return matrix_view(s.cast<const I&>().im.B, s); })
      .def_property_readonly("C",
                             [](py::object s) { return matrix_view(s.cast<const I&>().im.subspace.C, s); })
      .def_property_readonly("K",
                             [](py::object s) { return matrix_view(s.cast<const I&>().im.subspace.K, s); })
      .def_property_readonly("S",
                             [](py::object s) { return matrix_view(s.cast<const I&>().im.subspace.S, s); })
      .def_property_readonly("c", [](py::object s) { return vector_view(s.cast<const I&>().im.c, s); })
      .def_property_readonly("Q", [](py::object s) { return matrix_view(s.cast<const I&>().im.Q, s); })
      .def_property_readonly("R", [](py::object s) { return matrix_view(s.cast<const I&>().im.R, s); })
      .def_property_readonly("P0", [](py::object s) { return matrix_view(s.cast<const I&>().im.P0, s); })
      .def_property_readonly("x0", [](py::object s) { return vector_view(s.cast<const I&>().im.x0, s); })
      .def_property_readonly("subspace_Q",
                             [](py::object s) { return matrix_view(s.cast<const I&>().im.subspace.Q, s); })
      .def_property_readonly("subspace_R",
                             [](py::object s) { return matrix_view(s.cast<const I&>().im.subspace.R, s); })
      .def_property_readonly("subspace_B",
                             [](py::object s) { return matrix_view(s.cast<const I&>().im.subspace.B, s); })
      .def_property_readonly("subspace_x0",
                             [](py::object s) { return vector_view(s.cast<const I&>().im.subspace.x0, s); })
      .def_property_readonly("u_mean",
                             [](py::object s) { return vector_view(s.cast<const I&>().im.u_mean, s); })
      .def_property_readonly("y_mean",
                             [](py::object s) { return vector_view(s.cast<const I&>().im.y_mean, s); })
      .def_property_readonly(
          "singular_values",
          [](py::object s) { return vector_view(s.cast<const I&>().im.subspace.singular_values, s); })
      .def_property_readonly("D",
                             [](py::object s) { return matrix_view(s.cast<const I&>().im.subspace.D, s); })
      .def_property_readonly(
          "order_score",
          [](py::object s) { return vector_view(s.cast<const I&>().im.subspace.order_score, s); })
      .def_property_readonly("held_out_from", [](const I& r) { return r.im.subspace.held_out_from; })
      .def_property_readonly("order", [](const I& r) { return r.im.subspace.order; })
      .def_property_readonly("block_rows", [](const I& r) { return r.im.subspace.block_rows; })
      .def_property_readonly("warnings", [](const I& r) { return r.im.subspace.warnings; })
      .def_property_readonly("gain_difference", [](const I& r) { return r.im.gain_difference; })
      .def(
          "save",
          [](const I& r, const py::object& path_obj) {
            const std::string path = output_path_argument(path_obj);
            py::gil_scoped_release release;
            io::RunScope run(io::Stdout::refuse, r.inputs);  // not onto the record it came from
            io::claim_output(path, "path");
            io::write_model_json(path, *r.model, r.file_options());
          },
          "path"_a, "The model file `bomhe identify -o` writes (JSON)")
      .def(py::pickle([](const I& r) { return py::make_tuple(state_of(r)); },
                      [](const py::tuple& t) {
                        if (t.size() != 1 || !py::isinstance<py::str>(t[0]))
                          throw InvalidInput(
                              "IdentifyResult.__setstate__: not the state of a bomhe IdentifyResult");
                        return identified_from_state(t[0].cast<std::string>());
                      }))
      .def("__repr__", [](const I& r) {
        return "IdentifyResult(method=" + r.method + ", order=" + std::to_string(r.im.subspace.order) +
               ", block_rows=" + std::to_string(r.im.subspace.block_rows) + ")";
      });
  mod.def("identify", &identify, "record"_a, "order"_a = "auto", "method"_a = "combined",
          "block_rows"_a = py::none(), "detrend"_a = true);

  using V = Validated;
  py::class_<V, std::shared_ptr<V>>(mod, "ValidationResult")
      .def(py::pickle([](const V& r) { return py::make_tuple(state_of(r)); },
                      [](const py::tuple& t) {
                        if (t.size() != 1 || !py::isinstance<py::str>(t[0]))
                          throw InvalidInput(
                              "ValidationResult.__setstate__: not the state of a bomhe ValidationResult");
                        return validated_from_state(t[0].cast<std::string>());
                      }))
      .def_property_readonly("fit_percent",
                             [](py::object s) { return vector_view(s.cast<const V&>().v.fit_percent, s); })
      .def_property_readonly("one_step_rms",
                             [](py::object s) { return vector_view(s.cast<const V&>().v.one_step_rms, s); })
      .def_property_readonly("simulation_rms",
                             [](py::object s) { return vector_view(s.cast<const V&>().v.simulation_rms, s); })
      .def_property_readonly(
          "whiteness_fraction_inside",
          [](py::object s) { return vector_view(s.cast<const V&>().v.whiteness_fraction_inside, s); })
      .def_property_readonly(
          "cross_correlation_fraction_inside",
          [](py::object s) { return vector_view(s.cast<const V&>().v.cross_correlation_fraction_inside, s); })
      .def_property_readonly("log_likelihood", [](const V& r) { return r.v.log_likelihood; })
      .def_property_readonly("innovation_samples", [](const V& r) { return r.v.innovation_samples; })
      .def_property_readonly("diffuse_samples", [](const V& r) { return r.v.diffuse_samples; })
      .def_property_readonly("parameters", [](const V& r) { return r.v.parameters; })
      .def_property_readonly("observations", [](const V& r) { return r.v.observations; })
      .def_property_readonly("aic", [](const V& r) { return r.v.aic; })
      .def_property_readonly("bic", [](const V& r) { return r.v.bic; })
      .def_property_readonly("band", [](const V& r) { return r.v.band; })
      .def_property_readonly("lags", [](const V& r) { return static_cast<int>(r.v.autocorrelation.cols()); })
      .def_property_readonly(
          "autocorrelation",
          [](py::object s) { return signal_view(s.cast<const V&>().v.autocorrelation, s); })
      .def_property_readonly("cross_correlation",
                             [](const V& r) {
                               const int ny = static_cast<int>(r.v.fit_percent.size());
                               const int nu =
                                   ny > 0 ? static_cast<int>(r.v.cross_correlation.rows()) / ny : 0;
                               return cross_correlation_array(r.v.cross_correlation, ny, nu);
                             })
      .def_property_readonly("x0_simulation",
                             [](py::object s) { return vector_view(s.cast<const V&>().v.x0_simulation, s); })
      .def_property_readonly("x0_predictor",
                             [](py::object s) { return vector_view(s.cast<const V&>().v.x0_predictor, s); })
      .def_property_readonly("y_simulated",
                             [](py::object s) { return signal_view(s.cast<const V&>().v.y_simulated, s); })
      .def_property_readonly("y_one_step",
                             [](py::object s) { return signal_view(s.cast<const V&>().v.y_one_step, s); })
      .def_property_readonly("innovations",
                             [](py::object s) { return signal_view(s.cast<const V&>().v.innovations, s); })
      .def_property_readonly("P0", [](py::object s) { return matrix_view(s.cast<const V&>().P0, s); })
      .def_readonly("P0_diffuse", &V::P0_diffuse)
      .def("report", [](const V& r) { return r.v.report(); })
      .def("__repr__", [](const V& r) { return r.v.report(); });
  mod.def("validate", &validate, "record"_a, "model"_a, "Q"_a = py::none(), "R"_a = py::none(),
          "x0"_a = py::none(), "P0"_a = py::none(), "lags"_a = 25);
}

}  // namespace bomhe::python
