// The extension module bomhe._bomhe: conversions and the Python surface over the engine (and the
// bomhe command's file formats in io, so that files and messages are the CLI's). No numerics
// here. Every C++ run releases the GIL; callbacks into Python re-acquire it.
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bomhe/engine/bomhe_learner.hpp"
#include "bomhe/engine/initial_state.hpp"
#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/engine/smoothing.hpp"
#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "bomhe/solvers/filter/kalman.hpp"
#include "convert.hpp"
#include "identify_validate.hpp"
#include "io/learn_spec.hpp"
#include "io/model_json.hpp"
#include "io/record_checks.hpp"
#include "io/record_csv.hpp"
#include "io/record_mat.hpp"
#include "io/result_json.hpp"
#include "python_model.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace bomhe::python {

namespace {

// pybind11 holders are non-const; the engine takes shared_ptr<const Model>.
using ModelPtr = std::shared_ptr<Model>;

// Rethrows the Python error a callback of `model` raised during the last run, if any.
void rethrow_callback_error(const Model& model) {
  if (auto* pm = dynamic_cast<const PythonModel*>(&model)) pm->error().rethrow_if_set();
}

// Runs `body` without the GIL; a Python error raised in a model callback is rethrown afterwards,
// in preference to the C++ exception it caused.
template <class F>
auto without_gil(const Model& model, F&& body) -> decltype(body()) {
  try {
    py::gil_scoped_release release;
    return body();
  } catch (...) {
    rethrow_callback_error(model);
    throw;
  }
}

template <class F>
auto run_model(const Model& model, F&& body) -> decltype(body()) {
  auto result = without_gil(model, std::forward<F>(body));
  rethrow_callback_error(model);  // a failure Ipopt absorbed as a failed window
  return result;
}

// The names of the `solver` argument (window_solver_name gives the report's spelling).
const char* solver_name(WindowSolver s) {
  switch (s) {
    case WindowSolver::cholmod:
      return "cholmod";
    case WindowSolver::qp:
      return "qp";
    case WindowSolver::sqp:
      return "sqp";
    case WindowSolver::ipopt:
      return "ipopt";
    case WindowSolver::prediction:
      return "prediction";
  }
  return "?";
}

// What bomhe.estimate returns.
struct Estimate {
  std::string method;
  Mat x_hat, y_hat, x_variance;  // channels x samples
  Mat y_pred;                    // the one-step prediction h(x̂_{t|t−1}) (column 0: h(x0))
  Mat x_smooth, y_smooth;        // x̂_{t|T} and h(x̂_{t|T}) with smooth=True (else empty)
  Vec window_cost;
  double total_cost = std::numeric_limits<double>::quiet_NaN();
  double neg_log_likelihood = 0.0;
  double log_likelihood = std::numeric_limits<double>::quiet_NaN();  // full Gaussian (½ log 2π included)
  std::vector<WindowStats> windows;
  MheSummary summary;
};

Mat outputs_of(const Model& model, const Mat& x_hat) {
  Mat y(model.ny(), x_hat.cols());
  for (Eigen::Index k = 0; k < x_hat.cols(); ++k) y.col(k) = model.h(x_hat.col(k));
  return y;
}

Estimate from_mhe(const Model& model, MheResult r) {
  Estimate e;
  e.method = "mhe";
  e.y_hat = outputs_of(model, r.x_hat);
  e.x_hat = std::move(r.x_hat);
  e.x_variance = std::move(r.P_filtered_diagonal);
  e.y_pred = std::move(r.y_predicted);
  e.window_cost = std::move(r.window_cost);
  e.total_cost = r.total_cost;
  e.neg_log_likelihood = r.neg_log_likelihood;
  e.windows = std::move(r.windows);
  e.summary = r.summary;
  return e;
}

Bounds make_bounds(int nx, const py::object& x_lo, const py::object& x_hi, const py::object& w_lo,
                   const py::object& w_hi) {
  const double inf = std::numeric_limits<double>::infinity();
  auto side = [&](const py::object& o, const char* name, double fill) {
    if (o.is_none()) return Vec(Vec::Constant(nx, fill));
    const auto a = real_array(o, name);
    if (a.ndim() == 0) return Vec(Vec::Constant(nx, a.data()[0]));
    return vector(o, name, nx);
  };
  Bounds b;
  if (!x_lo.is_none() || !x_hi.is_none()) {
    b.x_lo = side(x_lo, "x_lo", -inf);
    b.x_hi = side(x_hi, "x_hi", inf);
  }
  if (!w_lo.is_none() || !w_hi.is_none()) {
    b.w_lo = side(w_lo, "w_lo", -inf);
    b.w_hi = side(w_hi, "w_hi", inf);
  }
  return b;
}

MheOptions make_options(const Model& model, int horizon, const py::object& Q, const py::object& R,
                        const py::object& P0, const py::object& x0, const Bounds& bounds,
                        const std::string& arrival, const std::string& solver) {
  MheOptions o;
  o.horizon = horizon;
  o.Q = covariance(Q, "Q", model.nx());
  o.R = covariance(R, "R", model.ny());
  o.P0 = covariance(P0, "P0", model.nx());
  o.x0 = x0.is_none() ? Vec(Vec::Zero(model.nx())) : vector(x0, "x0", model.nx());
  o.bounds = bounds;
  if (arrival == "filtering")
    o.arrival = ArrivalUpdate::filtering;
  else if (arrival == "smoothing")
    o.arrival = ArrivalUpdate::smoothing;
  else if (arrival == "fixed")
    o.arrival = ArrivalUpdate::fixed;
  else
    throw InvalidInput("arrival: expected \"filtering\", \"smoothing\" or \"fixed\", got \"" + arrival +
                       "\"");
  o.solver = parse_solver_choice(solver);
  return o;
}

Record make_record(const py::object& t, const py::object& u, const py::object& y, const py::object& x) {
  Record r;
  r.y = signal(y, "y");
  const int T = static_cast<int>(r.y.cols());
  r.t = t.is_none() ? Vec(Vec::LinSpaced(T, 0, T - 1)) : vector(t, "t", T);
  r.u = u.is_none() ? Mat(0, T) : signal(u, "u", -1, T);
  if (!x.is_none()) r.x = signal(x, "x", -1, T);
  for (Eigen::Index k = 0; k < r.u.cols(); ++k)
    for (Eigen::Index i = 0; i < r.u.rows(); ++i)
      if (!std::isfinite(r.u(i, k)))
        throw InvalidInput("u: input u" + std::to_string(i + 1) + " at sample " + std::to_string(k) +
                           " is not finite (u must be complete)");
  r.validate();
  return r;
}

py::dict model_file_dict(const io::ModelFile& m) {
  py::dict d;
  d["model"] = std::const_pointer_cast<Model>(std::static_pointer_cast<const Model>(m.model));
  d["Q"] = matrix_array(m.mhe.Q);
  d["R"] = matrix_array(m.mhe.R);
  d["P0"] = matrix_array(m.mhe.P0);
  d["x0"] = vector_array(m.mhe.x0);
  d["horizon"] = m.mhe.horizon;
  if (m.K.size()) d["K"] = matrix_array(m.K);  // the innovation form's predictor gain (prediction-error)
  py::dict b;
  if (m.mhe.bounds.x_lo.size()) {
    b["x_lo"] = vector_array(m.mhe.bounds.x_lo);
    b["x_hi"] = vector_array(m.mhe.bounds.x_hi);
  }
  if (m.mhe.bounds.w_lo.size()) {
    b["w_lo"] = vector_array(m.mhe.bounds.w_lo);
    b["w_hi"] = vector_array(m.mhe.bounds.w_hi);
  }
  d["bounds"] = b.size() ? py::object(b) : py::object(py::none());
  return d;
}

// What bomhe.learn returns; save() writes the file `bomhe learn -o` writes.
struct Learned {
  LearnResult result;
  LearnerOptions options;
  std::vector<std::string> theta_names;
  std::vector<int> mae_states;
  Record record;
  Estimate estimates, bo_estimates;
};

std::optional<io::LearnMetrics> learn_metrics(const Learned& l) {
  if (!l.record.has_truth() || l.record.x.rows() != l.result.model->nx()) return std::nullopt;
  io::LearnMetrics m;
  m.mae_states = l.mae_states;
  m.mae = mean_absolute_error(l.record.x, l.result.estimates.x_hat, l.mae_states);
  m.rmse = root_mean_square_error(l.record.x, l.result.estimates.x_hat, l.mae_states);
  m.output_mae = output_mean_absolute_error(l.result.model->C(), l.record.x, l.result.estimates.x_hat);
  m.bo_mae = mean_absolute_error(l.record.x, l.result.bo_estimates.x_hat, l.mae_states);
  return m;
}

// The progress callback's state: the first Python error (KeyboardInterrupt from the signal check or
// anything the user's callback raised) stops the learner; later reports throw at once.
struct LearnInterrupted : std::runtime_error {
  LearnInterrupted() : std::runtime_error("learning interrupted from Python") {}
};

std::shared_ptr<Learned> learn(const Record& record, const std::string& spec_text,
                               const std::string& spec_path, const py::object& progress,
                               const std::string& checkpoint, bool resume, int batch, int threads, int budget,
                               long long seed) {
  const std::string source = spec_path.empty() ? std::string("spec") : spec_path;
  io::LearnSpec spec =
      spec_path.empty() ? io::parse_learn_spec(spec_text, source) : io::read_learn_spec(spec_path);
  io::check_record_fits(record, "record", *spec.base, source + " (base)");
  if (resume && checkpoint.empty()) throw InvalidInput("resume: needs a checkpoint file");
  io::check_horizon(spec.options.mhe.horizon, record, source);
  io::LearnSetup setup = io::prepare_learn(spec, record);  // the CLI's steps, its notes on stderr
  for (const std::string& note : setup.notes) std::cerr << "identify: " << note << "\n";
  LearnerOptions& options = setup.options;
  const ModelParametrization& param = setup.param;
  if (batch > 0) options.batch = batch;
  if (threads > 0) options.threads = threads;
  if (budget > 0) options.budget = budget;
  if (seed >= 0) options.seed = static_cast<std::uint64_t>(seed);
  options.checkpoint = checkpoint;
  options.resume = resume;

  auto out = std::make_shared<Learned>();
  out->options = options;
  out->mae_states = spec.mae_states;
  out->record = record;
  for (int i = 0; i < param.dimension(); ++i) out->theta_names.push_back(param.describe(i));

  CallbackError error;
  BomheLearner learner(param, options);
  const int total = options.budget;
  learner.on_progress([&error, &progress, total](const LearnEvaluation& e, double best) {
    if (error.set()) throw LearnInterrupted();
    py::gil_scoped_acquire gil;
    try {
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      if (!progress.is_none())
        progress(py::dict("iteration"_a = e.iteration, "budget"_a = total, "theta"_a = vector_array(e.theta),
                          "value"_a = e.value, "finite"_a = e.finite, "best"_a = best,
                          "refinement"_a = e.refinement, "seconds"_a = e.evaluation_seconds));
    } catch (py::error_already_set& err) {
      error.store(std::move(err));
      throw LearnInterrupted();
    }
  });
  try {
    py::gil_scoped_release release;
    out->result = learner.learn(record);
  } catch (const LearnInterrupted&) {
    error.rethrow_if_set();
    throw;
  }
  error.rethrow_if_set();  // interrupted during the refinement, which stops at once but returns
  const LinearModel& m = *out->result.model;
  out->estimates = from_mhe(m, out->result.estimates);
  out->bo_estimates = from_mhe(m, out->result.bo_estimates);
  return out;
}

template <class T>
py::array field_view(py::handle self, const T& m, bool signal_layout) {
  if constexpr (std::is_same_v<T, Vec>)
    return vector_view(m, self);
  else
    return signal_layout ? signal_view(m, self) : matrix_view(m, self);
}

}  // namespace

}  // namespace bomhe::python

using namespace bomhe;
using namespace bomhe::python;

PYBIND11_MODULE(_bomhe, mod) {
  mod.doc() = "bomhe: data-driven moving horizon estimation (C++ extension; use the bomhe package)";
  mod.attr("__version__") = BOMHE_VERSION;
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InvalidInput& e) {  // io::FileError included
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });

  // ---- models
  py::class_<Model, ModelPtr>(mod, "ModelBase", "A system x+ = f(x, u) + w, y = h(x) + v")
      .def_property_readonly("nx", &Model::nx)
      .def_property_readonly("nu", &Model::nu)
      .def_property_readonly("ny", &Model::ny)
      .def_property_readonly("is_linear", [](const Model& m) { return m.as_linear() != nullptr; })
      .def(
          "f",
          [](const Model& m, const py::object& x, const py::object& u) {
            const Vec xv = vector(x, "x", m.nx());
            const Vec uv = u.is_none() ? Vec(Vec::Zero(m.nu())) : vector(u, "u", m.nu());
            return vector_array(run_model(m, [&] { return m.f(xv, uv); }));
          },
          "x"_a, "u"_a = py::none(), "x_{k+1} = f(x_k, u_k) (without noise)")
      .def(
          "h",
          [](const Model& m, const py::object& x) {
            const Vec xv = vector(x, "x", m.nx());
            return vector_array(run_model(m, [&] { return m.h(xv); }));
          },
          "x"_a, "y_k = h(x_k) (without noise)")
      .def(
          "jacobian_f",
          [](const Model& m, const py::object& x, const py::object& u) {
            const Vec xv = vector(x, "x", m.nx());
            const Vec uv = u.is_none() ? Vec(Vec::Zero(m.nu())) : vector(u, "u", m.nu());
            return matrix_array(run_model(m, [&] { return m.f_jacobian(xv, uv); }));
          },
          "x"_a, "u"_a = py::none())
      .def(
          "jacobian_h",
          [](const Model& m, const py::object& x) {
            const Vec xv = vector(x, "x", m.nx());
            return matrix_array(run_model(m, [&] { return m.h_jacobian(xv); }));
          },
          "x"_a);

  py::class_<LinearModel, Model, std::shared_ptr<LinearModel>>(mod, "LinearModel",
                                                               "x+ = A x + B u + c + w,  y = C x + v")
      .def(py::init([](const py::object& A, const py::object& B, const py::object& C, const py::object& c) {
             const Mat a = matrix(A, "A");
             if (a.rows() == 0 || a.rows() != a.cols())
               throw InvalidInput("A: must be a non-empty square matrix, got " + std::to_string(a.rows()) +
                                  "x" + std::to_string(a.cols()));
             const int nx = static_cast<int>(a.rows());
             const Mat b = B.is_none() ? Mat(nx, 0) : matrix(B, "B", nx);
             const Mat cm = matrix(C, "C", -1, nx);
             const Vec cv = c.is_none() ? Vec() : vector(c, "c", nx);
             return std::make_shared<LinearModel>(a, b, cm, cv);
           }),
           "A"_a, "B"_a, "C"_a, "c"_a = py::none())
      .def_property_readonly(
          "A", [](py::object self) { return matrix_view(self.cast<const LinearModel&>().A(), self); })
      .def_property_readonly(
          "B", [](py::object self) { return matrix_view(self.cast<const LinearModel&>().B(), self); })
      .def_property_readonly(
          "C", [](py::object self) { return matrix_view(self.cast<const LinearModel&>().C(), self); })
      .def_property_readonly(
          "c", [](py::object self) { return vector_view(self.cast<const LinearModel&>().c(), self); })
      .def("__repr__", [](const LinearModel& m) {
        return "LinearModel(nx=" + std::to_string(m.nx()) + ", nu=" + std::to_string(m.nu()) +
               ", ny=" + std::to_string(m.ny()) + ")";
      });

  py::class_<PythonModel, Model, std::shared_ptr<PythonModel>>(mod, "Model",
                                                               "A nonlinear model from Python callables")
      .def(py::init([](py::object f, py::object h, int nx, int nu, int ny, py::object jf, py::object jh,
                       const std::string& hessian) {
             HessianMode mode;
             if (hessian == "gauss-newton")
               mode = HessianMode::gauss_newton;
             else if (hessian == "finite-difference")
               mode = HessianMode::finite_difference;
             else
               throw InvalidInput("hessian: expected \"gauss-newton\" or \"finite-difference\", got \"" +
                                  hessian + "\"");
             return std::make_shared<PythonModel>(std::move(f), std::move(h), nx, nu, ny, std::move(jf),
                                                  std::move(jh), mode);
           }),
           "f"_a, "h"_a, "nx"_a, "nu"_a, "ny"_a, "jacobian_f"_a = py::none(), "jacobian_h"_a = py::none(),
           "hessian"_a = "gauss-newton")
      .def_property_readonly("hessian",
                             [](const PythonModel& m) {
                               return m.hessian() == HessianMode::gauss_newton ? "gauss-newton"
                                                                               : "finite-difference";
                             })
      .def("__repr__", [](const PythonModel& m) {
        return "Model(nx=" + std::to_string(m.nx()) + ", nu=" + std::to_string(m.nu()) +
               ", ny=" + std::to_string(m.ny()) + ")";
      });

  // ---- records
  py::class_<Record, std::shared_ptr<Record>>(
      mod, "Record", "A record: t (T,), u (T, nu), y (T, ny; NaN = missing), x (T, nx)")
      .def(py::init([](const py::object& t, const py::object& u, const py::object& y, const py::object& x) {
             return std::make_shared<Record>(make_record(t, u, y, x));
           }),
           "t"_a, "u"_a, "y"_a, "x"_a = py::none())
      .def_property_readonly("t",
                             [](py::object self) { return vector_view(self.cast<const Record&>().t, self); })
      .def_property_readonly("u",
                             [](py::object self) { return signal_view(self.cast<const Record&>().u, self); })
      .def_property_readonly("y",
                             [](py::object self) { return signal_view(self.cast<const Record&>().y, self); })
      .def_property_readonly("x",
                             [](py::object self) -> py::object {
                               const Record& r = self.cast<const Record&>();
                               if (!r.has_truth()) return py::none();
                               return signal_view(r.x, self);
                             })
      .def_property_readonly("samples", &Record::samples)
      .def_property_readonly("nu", &Record::nu)
      .def_property_readonly("ny", &Record::ny)
      .def_property_readonly("has_truth", &Record::has_truth)
      .def("__repr__", [](const Record& r) {
        return "Record(samples=" + std::to_string(r.samples()) + ", nu=" + std::to_string(r.nu()) +
               ", ny=" + std::to_string(r.ny()) + (r.has_truth() ? ", with truth" : "") + ")";
      });

  mod.def(
      "read_record",
      [](const std::string& path, const std::string& columns) {
        py::gil_scoped_release release;
        return std::make_shared<Record>(io::read_record_file(
            path, columns.empty() ? io::ColumnMap() : io::parse_column_map(columns, "columns")));
      },
      "path"_a, "columns"_a = "", "A record file as `--record` reads it (CSV, or MATLAB .mat with columns)");
  mod.def(
      "write_record",
      [](const std::string& path, const Record& r) {
        py::gil_scoped_release release;
        io::write_record_csv(path, r);
      },
      "path"_a, "record"_a, "The record as CSV (t,u1..,y1..[,x1..]), written atomically");

  // ---- reference systems and simulation
  mod.def("reference_system_names", &reference_system_names);
  mod.def(
      "reference_system",
      [](const std::string& name) {
        const ReferenceSystem sys = reference_system(name);
        const MheOptions o = estimator_options(sys);
        py::dict d;
        d["name"] = sys.name;
        d["model"] = std::const_pointer_cast<Model>(
            sys.linear ? std::static_pointer_cast<const Model>(sys.linear) : sys.model);
        d["Q"] = matrix_array(o.Q);
        d["R"] = matrix_array(o.R);
        d["P0"] = matrix_array(o.P0);
        d["x0"] = vector_array(o.x0);
        d["horizon"] = o.horizon;
        py::dict b;
        if (o.bounds.x_lo.size()) {
          b["x_lo"] = vector_array(o.bounds.x_lo);
          b["x_hi"] = vector_array(o.bounds.x_hi);
        }
        d["bounds"] = b.size() ? py::object(b) : py::object(py::none());
        d["dt"] = sys.dt;
        d["steps"] = sys.steps;
        d["process_noise"] = matrix_array(sys.process_noise);
        d["measurement_noise"] = matrix_array(sys.measurement_noise);
        d["x0_true"] = vector_array(sys.x0);
        d["mae_states"] = sys.mae_states;
        return d;
      },
      "name"_a, "A reference system (SPEC §6): its model and the estimator settings");
  mod.def(
      "simulate_system",
      [](const std::string& name, std::uint64_t seed, int steps) {
        const ReferenceSystem sys = reference_system(name);
        py::gil_scoped_release release;
        return std::make_shared<Record>(simulate(sys, seed, steps));
      },
      "name"_a, "seed"_a = 1, "steps"_a = -1);
  mod.def(
      "simulate_model",
      [](const ModelPtr& model, const py::object& u, int steps, const py::object& x0, const py::object& Q,
         const py::object& R, std::uint64_t seed, double dt) {
        if (!model) throw InvalidInput("model: missing (None)");
        Mat inputs;
        if (!u.is_none()) {
          inputs = signal(u, "u", model->nu(), steps >= 0 ? steps + 1 : -1);
        } else {
          if (model->nu() > 0)
            throw InvalidInput("u: missing (the model has " + std::to_string(model->nu()) + " inputs)");
          if (steps < 0) throw InvalidInput("steps: needed when the model has no input");
          inputs = Mat(0, steps + 1);
        }
        const Vec x = x0.is_none() ? Vec(Vec::Zero(model->nx())) : vector(x0, "x0", model->nx());
        const Mat q =
            Q.is_none() ? Mat(Mat::Zero(model->nx(), model->nx())) : covariance(Q, "Q", model->nx());
        const Mat r =
            R.is_none() ? Mat(Mat::Zero(model->ny(), model->ny())) : covariance(R, "R", model->ny());
        return run_model(
            *model, [&] { return std::make_shared<Record>(simulate(*model, inputs, x, q, r, seed, dt)); });
      },
      "model"_a, "u"_a = py::none(), "steps"_a = -1, "x0"_a = py::none(), "Q"_a = py::none(),
      "R"_a = py::none(), "seed"_a = 1, "dt"_a = 1.0);

  // ---- estimation
  py::class_<WindowStats>(mod, "WindowStats")
      .def_readonly("t", &WindowStats::t)
      .def_property_readonly("solver", [](const WindowStats& w) { return solver_name(w.solver); })
      .def_readonly("success", &WindowStats::success)
      .def_readonly("status", &WindowStats::status)
      .def_readonly("iterations", &WindowStats::iterations)
      .def_readonly("seconds", &WindowStats::seconds);

  py::class_<MheSummary>(mod, "MheSummary")
      .def_readonly("windows", &MheSummary::windows)
      .def_readonly("cholmod_windows", &MheSummary::cholmod_windows)
      .def_readonly("qp_windows", &MheSummary::qp_windows)
      .def_readonly("sqp_windows", &MheSummary::sqp_windows)
      .def_readonly("ipopt_windows", &MheSummary::ipopt_windows)
      .def_readonly("fallback_windows", &MheSummary::fallback_windows)
      .def_readonly("failed_windows", &MheSummary::failed_windows)
      .def_readonly("ipopt_iterations", &MheSummary::ipopt_iterations)
      .def_readonly("total_seconds", &MheSummary::total_seconds)
      .def_readonly("max_window_seconds", &MheSummary::max_window_seconds)
      .def("brief_report", &MheSummary::brief_report)
      .def("full_report", &MheSummary::full_report)
      .def("__repr__", &MheSummary::brief_report);

  py::class_<Estimate, std::shared_ptr<Estimate>>(mod, "EstimateResult")
      .def_readonly("method", &Estimate::method)
      .def_property_readonly("x_hat",
                             [](py::object s) { return signal_view(s.cast<const Estimate&>().x_hat, s); })
      .def_property_readonly("y_hat",
                             [](py::object s) { return signal_view(s.cast<const Estimate&>().y_hat, s); })
      .def_property_readonly(
          "x_variance", [](py::object s) { return signal_view(s.cast<const Estimate&>().x_variance, s); })
      .def_property_readonly("y_pred",
                             [](py::object s) { return signal_view(s.cast<const Estimate&>().y_pred, s); })
      .def_property_readonly("x_smooth",
                             [](py::object s) -> py::object {
                               const Estimate& e = s.cast<const Estimate&>();
                               if (e.x_smooth.size() == 0) return py::none();
                               return signal_view(e.x_smooth, s);
                             })
      .def_property_readonly("y_smooth",
                             [](py::object s) -> py::object {
                               const Estimate& e = s.cast<const Estimate&>();
                               if (e.y_smooth.size() == 0) return py::none();
                               return signal_view(e.y_smooth, s);
                             })
      .def_property_readonly(
          "window_cost", [](py::object s) { return vector_view(s.cast<const Estimate&>().window_cost, s); })
      .def_readonly("total_cost", &Estimate::total_cost)
      .def_readonly("neg_log_likelihood", &Estimate::neg_log_likelihood)
      .def_readonly("log_likelihood", &Estimate::log_likelihood)
      .def_readonly("windows", &Estimate::windows)
      .def_readonly("summary", &Estimate::summary)
      .def("__repr__", [](const Estimate& e) {
        return "EstimateResult(method=" + e.method + ", samples=" + std::to_string(e.x_hat.cols()) + ")";
      });

  mod.def(
      "estimate",
      [](const Record& record, const ModelPtr& model, const std::string& method, int horizon,
         const py::object& Q, const py::object& R, const py::object& P0, const py::object& x0,
         const py::object& x_lo, const py::object& x_hi, const py::object& w_lo, const py::object& w_hi,
         const std::string& arrival, const std::string& solver, bool smooth) {
        if (!model) throw InvalidInput("model: missing (None)");
        if (method != "mhe" && method != "kf" && method != "ekf")
          throw InvalidInput("method: expected \"mhe\", \"kf\" or \"ekf\", got \"" + method + "\"");
        io::check_record_fits(record, "record", *model, "model");
        const Bounds bounds = make_bounds(model->nx(), x_lo, x_hi, w_lo, w_hi);
        if (method != "mhe" && bounds.any()) throw InvalidInput("bounds: apply to method \"mhe\" only");
        if (smooth && method == "mhe" && (bounds.any() || !model->as_linear()))
          throw InvalidInput(
              "smooth: the full-information smoother of method \"mhe\" needs a linear model without bounds");
        if (method == "kf" && !model->as_linear())
          throw InvalidInput("method: \"kf\" needs a linear model (use \"ekf\")");
        // x0="estimate": the state at k = 0 estimated for this record, as `bomhe estimate` does by
        // default (engine/initial_state.hpp; linear models).
        const bool estimate_x0 = py::isinstance<py::str>(x0) && x0.cast<std::string>() == "estimate";
        if (py::isinstance<py::str>(x0) && !estimate_x0)
          throw InvalidInput("x0: expected \"estimate\", an array or None, got \"" + x0.cast<std::string>() +
                             "\"");
        if (estimate_x0 && !model->as_linear())
          throw InvalidInput("x0: \"estimate\" needs a linear model (give x0 for a nonlinear one)");
        // P0="diffuse": the exact diffuse prior for kf/ekf, its large-κ form for mhe (as the CLI's --P0).
        const bool diffuse = py::isinstance<py::str>(P0) && P0.cast<std::string>() == "diffuse";
        if (py::isinstance<py::str>(P0) && !diffuse)
          throw InvalidInput("P0: expected a covariance, None or \"diffuse\", got \"" +
                             P0.cast<std::string>() + "\"");
        MheOptions o = make_options(*model, horizon, Q, R, diffuse ? py::object(py::float_(1.0)) : P0,
                                    estimate_x0 ? py::none() : x0, bounds, arrival, solver);
        if (diffuse) o.P0 = diffuse_covariance(model->nx(), record.y);
        if (estimate_x0) o.x0 = smoothed_initial_state(*model->as_linear(), record.u, record.y, o.Q, o.R);
        auto out = std::make_shared<Estimate>();
        if (method == "mhe") {
          io::check_horizon(horizon, record, "horizon");
          *out = run_model(*model, [&] {
            MovingHorizonEstimator mhe(model, o);
            return from_mhe(*model, mhe.run(record));
          });
          out->log_likelihood = -(out->neg_log_likelihood + log_likelihood_constant(record.y));
          if (smooth) {
            const SmoothedRecord sm = smooth_record(*model, record, o, SmootherKind::full_information);
            out->x_smooth = sm.x;
            out->y_smooth = sm.y;
          }
        } else {
          KalmanOptions k{o.Q, o.R, o.P0, o.x0};
          if (diffuse) k.prior = KalmanPrior::diffuse;
          *out = run_model(*model, [&] {
            KalmanResult r = kalman_filter(*model, record.u, record.y, k);
            Estimate e;
            e.method = method;
            e.x_variance.resize(model->nx(), r.x_filtered.cols());
            for (std::size_t i = 0; i < r.P_filtered.size(); ++i)
              e.x_variance.col(static_cast<Eigen::Index>(i)) = r.P_filtered[i].diagonal();
            e.y_hat = outputs_of(*model, r.x_filtered);
            e.y_pred = outputs_of(*model, r.x_predicted);
            e.x_hat = std::move(r.x_filtered);
            e.neg_log_likelihood = r.neg_log_likelihood;
            e.log_likelihood = r.log_likelihood;
            if (smooth) {
              const SmoothedRecord sm = smooth_record(*model, record, o, SmootherKind::rts, diffuse);
              e.x_smooth = sm.x;
              e.y_smooth = sm.y;
            }
            return e;
          });
        }
        return out;
      },
      "record"_a, "model"_a, "method"_a = "mhe", "horizon"_a = 10, "Q"_a = py::none(), "R"_a = py::none(),
      "P0"_a = py::none(), "x0"_a = py::none(), "x_lo"_a = py::none(), "x_hi"_a = py::none(),
      "w_lo"_a = py::none(), "w_hi"_a = py::none(), "arrival"_a = "filtering", "solver"_a = "automatic",
      "smooth"_a = false);

  py::class_<MovingHorizonEstimator, std::shared_ptr<MovingHorizonEstimator>>(mod, "MovingHorizonEstimator")
      .def(py::init([](const ModelPtr& model, int horizon, const py::object& Q, const py::object& R,
                       const py::object& P0, const py::object& x0, const py::object& x_lo,
                       const py::object& x_hi, const py::object& w_lo, const py::object& w_hi,
                       const std::string& arrival, const std::string& solver) {
             if (!model) throw InvalidInput("model: missing (None)");
             const Bounds bounds = make_bounds(model->nx(), x_lo, x_hi, w_lo, w_hi);
             return std::make_shared<MovingHorizonEstimator>(
                 model, make_options(*model, horizon, Q, R, P0, x0, bounds, arrival, solver));
           }),
           "model"_a, "horizon"_a = 10, "Q"_a = py::none(), "R"_a = py::none(), "P0"_a = py::none(),
           "x0"_a = py::none(), "x_lo"_a = py::none(), "x_hi"_a = py::none(), "w_lo"_a = py::none(),
           "w_hi"_a = py::none(), "arrival"_a = "filtering", "solver"_a = "automatic")
      .def(
          "step",
          [](MovingHorizonEstimator& mhe, const py::object& y, const py::object& u) {
            const Model& m = mhe.model();
            const Vec yv = vector(y, "y", m.ny());
            const Vec uv = u.is_none() ? Vec() : vector(u, "u", m.nu());
            if (u.is_none() && m.nu() > 0)
              throw InvalidInput("u: missing (the model has " + std::to_string(m.nu()) + " inputs)");
            return vector_array(run_model(m, [&] { return mhe.step(yv, uv); }));
          },
          "y"_a, "u"_a = py::none(), "One sample: y_t (NaN = missing) and u_t; returns x̂_{t|t}")
      .def(
          "run",
          [](MovingHorizonEstimator& mhe, const Record& record) {
            const Model& m = mhe.model();
            return std::make_shared<Estimate>(run_model(m, [&] { return from_mhe(m, mhe.run(record)); }));
          },
          "record"_a, "The whole record from a fresh start (C++ loop of step); an EstimateResult")
      .def("reset", &MovingHorizonEstimator::reset)
      .def_property_readonly("time", &MovingHorizonEstimator::time)
      .def("result", [](const MovingHorizonEstimator& mhe) {
        return std::make_shared<Estimate>(from_mhe(mhe.model(), mhe.result()));
      });

  // ---- model files
  mod.def(
      "read_model", [](const std::string& path) { return model_file_dict(io::read_model_json(path)); },
      "path"_a, "A model file (or a `bomhe learn` result) as a dict: model, Q, R, P0, x0, horizon, bounds");
  mod.def(
      "write_model",
      [](const std::string& path, const std::shared_ptr<LinearModel>& model, const py::object& Q,
         const py::object& R, const py::object& P0, const py::object& x0, int horizon, const py::object& x_lo,
         const py::object& x_hi, const py::object& w_lo, const py::object& w_hi) {
        if (!model) throw InvalidInput("model: missing (None)");
        MheOptions o;
        if (!Q.is_none()) o.Q = covariance(Q, "Q", model->nx());
        if (!R.is_none()) o.R = covariance(R, "R", model->ny());
        if (!P0.is_none()) o.P0 = covariance(P0, "P0", model->nx());
        if (!x0.is_none()) o.x0 = vector(x0, "x0", model->nx());
        if (horizon < 1) throw InvalidInput("horizon: must be at least 1, got " + std::to_string(horizon));
        o.horizon = horizon;
        o.bounds = make_bounds(model->nx(), x_lo, x_hi, w_lo, w_hi);
        // Reading the file back must succeed: check what the reader checks, before writing.
        io::parse_model_json(io::model_to_json(*model, o).dump(), path);
        io::write_model_json(path, *model, o);
      },
      "path"_a, "model"_a, "Q"_a, "R"_a, "P0"_a, "x0"_a = py::none(), "horizon"_a = 10, "x_lo"_a = py::none(),
      "x_hi"_a = py::none(), "w_lo"_a = py::none(), "w_hi"_a = py::none());

  // ---- learning
  py::class_<Learned, std::shared_ptr<Learned>>(mod, "LearnResult")
      .def_property_readonly("objective",
                             [](const Learned& l) { return learn_objective_name(l.result.objective); })
      .def_property_readonly("K",
                             [](const Learned& l) -> py::object {
                               if (!l.result.K.size()) return py::none();
                               return matrix_array(l.result.K);
                             })
      .def_property_readonly("start_value", [](const Learned& l) { return l.result.start_value; })
      .def_property_readonly("on_bound", [](const Learned& l) { return l.result.on_bound; })
      .def_property_readonly(
          "theta", [](py::object s) { return vector_view(s.cast<const Learned&>().result.theta, s); })
      .def_property_readonly("value", [](const Learned& l) { return l.result.value; })
      .def_property_readonly(
          "bo_theta", [](py::object s) { return vector_view(s.cast<const Learned&>().result.bo_theta, s); })
      .def_property_readonly("bo_value", [](const Learned& l) { return l.result.bo_value; })
      .def_property_readonly(
          "model", [](const Learned& l) { return std::const_pointer_cast<LinearModel>(l.result.model); })
      .def_readonly("theta_names", &Learned::theta_names)
      .def_readonly("estimates", &Learned::estimates)
      .def_readonly("bo_estimates", &Learned::bo_estimates)
      .def_property_readonly("bo_seconds", [](const Learned& l) { return l.result.bo_seconds; })
      .def_property_readonly("refine_seconds", [](const Learned& l) { return l.result.refine_seconds; })
      .def_property_readonly("history",
                             [](const Learned& l) {
                               const auto& h = l.result.history;
                               const int d = static_cast<int>(l.result.theta.size());
                               Mat theta(d, static_cast<Eigen::Index>(h.size()));
                               Vec value(static_cast<Eigen::Index>(h.size()));
                               std::vector<bool> refinement;
                               for (std::size_t i = 0; i < h.size(); ++i) {
                                 theta.col(static_cast<Eigen::Index>(i)) = h[i].theta;
                                 value[static_cast<Eigen::Index>(i)] =
                                     h[i].finite ? h[i].value : std::numeric_limits<double>::quiet_NaN();
                                 refinement.push_back(h[i].refinement);
                               }
                               return py::dict("theta"_a = signal_array(std::move(theta)),
                                               "value"_a = vector_array(std::move(value)),
                                               "refinement"_a = py::array(py::cast(refinement)));
                             })
      .def("brief_report", [](const Learned& l) { return l.result.brief_report(); })
      .def("full_report", [](const Learned& l) { return l.result.full_report(); })
      .def(
          "save",
          [](const Learned& l, const std::string& path) {
            io::write_learn_result(path, l.result, l.options, l.theta_names, l.record, learn_metrics(l),
                                   BOMHE_VERSION);
          },
          "path"_a, "The result file `bomhe learn -o` writes (JSON; `estimate --model` reads it)")
      .def("__repr__", [](const Learned& l) { return l.result.brief_report(); });

  // ---- identification and validation
  bind_identify_validate(mod);

  mod.def("learn", &learn, "record"_a, "spec"_a = "", "spec_path"_a = "", "progress"_a = py::none(),
          "checkpoint"_a = "", "resume"_a = false, "batch"_a = 0, "threads"_a = 0, "budget"_a = 0,
          "seed"_a = -1, "BOMHE over the record; spec is the JSON text of a learn specification");
}
