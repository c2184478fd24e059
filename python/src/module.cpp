// The extension module bomhe._bomhe: conversions and the Python surface over the engine (and the
// bomhe command's file formats in io, so that files, defaults and messages are the CLI's). No
// numerics here. Every C++ run releases the GIL; callbacks into Python re-acquire it. Every
// function that writes a file is one run of the output rule (io/run_files.hpp, RunScope).
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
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
#include "bomhe/engine/solver_options.hpp"
#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "bomhe/models/symbolic_model.hpp"
#include "bomhe/models/validation.hpp"
#include "bomhe/solvers/filter/kalman.hpp"
#include "convert.hpp"
#include "files.hpp"
#include "fleet.hpp"
#include "grey_box.hpp"
#include "identify_validate.hpp"
#include "io/arguments.hpp"
#include "io/atomic_file.hpp"
#include "io/file_error.hpp"
#include "io/initial_condition.hpp"
#include "io/learn_spec.hpp"
#include "io/model_json.hpp"
#include "io/number_format.hpp"
#include "io/record_checks.hpp"
#include "io/record_csv.hpp"
#include "io/record_mat.hpp"
#include "io/result_json.hpp"
#include "io/run_files.hpp"
#include "io/symbolic_model_json.hpp"
#include "learn_progress.hpp"
#include "python_model.hpp"
#include "results.hpp"
#include "state.hpp"
#include "symbolic.hpp"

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

void set_arrival_and_solver(MheOptions& o, const std::string& arrival, const std::string& solver) {
  if (arrival == "filtering")
    o.arrival = ArrivalUpdate::filtering;
  else if (arrival == "smoothing")
    o.arrival = ArrivalUpdate::smoothing;
  else if (arrival == "fixed")
    o.arrival = ArrivalUpdate::fixed;
  else
    throw InvalidInput("arrival: expected \"filtering\", \"smoothing\" or \"fixed\", got \"" + arrival +
                       "\"");
  check_window_solver_choice(solver, "solver");
  o.solver = solver;
}

// solver_options={"sqp.max_iterations": 200, ...}: the window solver options by their C++ names
// (engine/solver_options.hpp), as `--solver-option` and the files' "solver_options" take them.
void set_solver_options(MheOptions& o, const py::object& options) {
  if (options.is_none()) return;
  if (!py::isinstance<py::dict>(options))
    throw InvalidInput(
        "solver_options: expected a dict of window solver options by name, e.g. "
        "{\"sqp.max_iterations\": 200}");
  for (const auto& item : options.cast<py::dict>()) {
    if (!py::isinstance<py::str>(item.first)) throw InvalidInput("solver_options: the names must be strings");
    const std::string name = item.first.cast<std::string>();
    const py::handle v = item.second;
    std::string value;
    if (py::isinstance<py::bool_>(v))
      value = v.cast<bool>() ? "true" : "false";
    else if (py::isinstance<py::int_>(v))
      value = py::str(v).cast<std::string>();
    else if (py::isinstance<py::float_>(v))
      value = io::format_number(v.cast<double>());
    else if (py::isinstance<py::str>(v))
      value = v.cast<std::string>();
    else
      throw InvalidInput("solver_options[\"" + name + "\"]: expected a number, a bool or a string");
    try {
      set_solver_option(o, name, value);
    } catch (const InvalidInput& e) {
      throw InvalidInput(std::string("solver_options: ") + e.what());
    }
  }
}

// A model argument: a Model, or a model file's path (str or os.PathLike), whose settings then are
// the defaults of every argument left None — as `--model` is for the CLI.
struct ModelArgument {
  ModelPtr model;
  std::optional<io::ModelFile> file;
  std::string name = "model";  // for messages: the path, or "model"
};

ModelArgument model_argument(const py::object& obj) {
  ModelArgument m;
  const std::optional<std::string> path = path_argument(obj);
  if (path) {
    m.file = io::read_model_json(*path);
    m.model = std::const_pointer_cast<Model>(std::static_pointer_cast<const Model>(m.file->model));
    m.name = *path;
    return m;
  }
  if (obj.is_none()) throw InvalidInput("model: missing (None)");
  try {
    m.model = obj.cast<ModelPtr>();
  } catch (const py::cast_error&) {
    throw InvalidInput("model: expected a LinearModel, a Model or a model file's path, got " +
                       std::string(py::str(obj.get_type().attr("__name__"))));
  }
  return m;
}

// Q and R: given, else the model file's, else missing.
Mat weight(const py::object& given, const char* name, int n, const ModelArgument& m, const Mat& file_value) {
  if (!given.is_none()) return covariance(given, name, n);
  if (m.file && file_value.size()) return file_value;
  throw InvalidInput(std::string(name) +
                     ": missing (needed with a model object; a model file gives its own)");
}

// The x0 / P0 arguments as the shared InitialOptions (io/initial_condition.hpp): None is the
// default, "estimate" / "model" / "diffuse" the CLI's words, an array the numbers.
io::InitialOptions initial_options(const py::object& x0, const py::object& P0, int nx, bool from_file) {
  io::InitialOptions o;
  o.x0_option = "x0";
  o.P0_option = "P0";
  if (py::isinstance<py::str>(x0)) {
    o.x0 = x0.cast<std::string>();
    if (o.x0 != "estimate" && !(o.x0 == "model" && from_file))
      throw InvalidInput("x0: expected None or \"estimate\" (estimated for the record), " +
                         std::string(from_file ? "\"model\" (the model file's), " : "") + "or " +
                         std::to_string(nx) + " numbers, got \"" + o.x0 + "\"");
  } else if (!x0.is_none()) {
    o.x0_value = vector(x0, "x0", nx);
  }
  if (py::isinstance<py::str>(P0)) {
    o.P0 = P0.cast<std::string>();
    if (o.P0 != "diffuse" && !(o.P0 == "model" && from_file))
      throw InvalidInput("P0: expected None, \"diffuse\"" + std::string(from_file ? ", \"model\"" : "") +
                         " or a covariance, got \"" + o.P0 + "\"");
  } else if (!P0.is_none()) {
    o.P0_value = covariance(P0, "P0", nx);
  } else if (!from_file) {
    throw InvalidInput("P0: missing (needed with a model object; a model file gives its own)");
  }
  return o;
}

// MheOptions for an online estimator: x0 None is the model file's, zeros for a LinearModel
// (online there is no record to estimate it from), and required for a nonlinear model.
MheOptions online_options(const ModelArgument& m, const py::object& horizon, const py::object& Q,
                          const py::object& R, const py::object& P0, const py::object& x0,
                          const Bounds& bounds, const std::string& arrival, const std::string& solver,
                          const py::object& solver_options) {
  const Model& model = *m.model;
  MheOptions o = m.file ? m.file->mhe : MheOptions();
  o.horizon = horizon.is_none() ? (m.file ? o.horizon : 10)
                                : static_cast<int>(int_argument(horizon, "horizon", 1, io::kMaxHorizon));
  o.Q = weight(Q, "Q", model.nx(), m, m.file ? m.file->mhe.Q : Mat());
  o.R = weight(R, "R", model.ny(), m, m.file ? m.file->mhe.R : Mat());
  if (!P0.is_none())
    o.P0 = covariance(P0, "P0", model.nx());
  else if (!m.file || m.file->P0_diffuse || o.P0.size() == 0)
    throw InvalidInput(
        m.file ? "P0: the model file's is \"diffuse\", sized from a record; give P0 for online use"
               : "P0: missing (needed with a model object; a model file gives its own)");
  if (!x0.is_none())
    o.x0 = vector(x0, "x0", model.nx());
  else if (m.file)
    o.x0 = o.x0.size() ? o.x0 : Vec(Vec::Zero(model.nx()));
  else if (model.as_linear())
    o.x0 = Vec::Zero(model.nx());
  else
    throw InvalidInput("x0: needed for a nonlinear model (the prior mean of x_0 has no default)");
  if (bounds.any() || !m.file) o.bounds = bounds;
  set_arrival_and_solver(o, arrival, solver);
  set_solver_options(o, solver_options);
  return o;
}

// A decreasing or repeated time is refused as the CSV reader refuses it.
void require_increasing_time(const Vec& t) {
  for (Eigen::Index k = 0; k < t.size(); ++k) {
    if (!std::isfinite(t[k])) throw InvalidInput("t: not finite at sample " + std::to_string(k));
    if (k > 0 && !(t[k] > t[k - 1]))
      throw InvalidInput("t: not increasing at sample " + std::to_string(k) + ": " + io::format_number(t[k]) +
                         " after " + io::format_number(t[k - 1]));
  }
}

Record make_record(const py::object& t, const py::object& u, const py::object& y, const py::object& x) {
  Record r;
  // The number of samples: t's length when t is given (so that a transposed u or y is what is
  // blamed), else y's rows.
  const int T = t.is_none() ? -1 : static_cast<int>(vector(t, "t").size());
  r.y = signal(y, "y", -1, T);
  const int samples = static_cast<int>(r.y.cols());
  r.t = t.is_none() ? Vec(Vec::LinSpaced(samples, 0, samples - 1)) : vector(t, "t", samples);
  require_increasing_time(r.t);
  r.u = u.is_none() ? Mat(0, samples) : signal(u, "u", -1, samples);
  if (!x.is_none()) r.x = signal(x, "x", -1, samples);
  for (Eigen::Index k = 0; k < r.u.cols(); ++k)
    for (Eigen::Index i = 0; i < r.u.rows(); ++i)
      if (!std::isfinite(r.u(i, k)))
        throw InvalidInput("u: input u" + std::to_string(i + 1) + " at sample " + std::to_string(k) +
                           " is not finite (u must be complete)");
  r.validate();
  return r;
}

py::dict model_file_dict(const io::AnyModelFile& m) {
  py::dict d;
  d["model"] = std::const_pointer_cast<Model>(m.model);
  d["Q"] = matrix_array(m.mhe.Q);
  d["R"] = matrix_array(m.mhe.R);
  d["P0"] = m.P0_diffuse ? py::object(py::str("diffuse")) : py::object(matrix_array(m.mhe.P0));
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

std::shared_ptr<Estimate> estimate(const py::object& record_obj, const py::object& model_obj,
                                   const std::string& method, const py::object& horizon_obj,
                                   const py::object& Q, const py::object& R, const py::object& P0,
                                   const py::object& x0, const py::object& x_lo, const py::object& x_hi,
                                   const py::object& w_lo, const py::object& w_hi, const std::string& arrival,
                                   const std::string& solver, bool smooth, const py::object& solver_options) {
  const Record& record = record_argument(record_obj);
  const ModelArgument m = model_argument(model_obj);
  const ModelPtr& model = m.model;
  if (method != "mhe" && method != "kf" && method != "ekf")
    throw InvalidInput("method: expected \"mhe\", \"kf\" or \"ekf\", got \"" + method + "\"");
  io::check_record_fits(record, "record", *model, m.name);
  Bounds bounds = make_bounds(model->nx(), x_lo, x_hi, w_lo, w_hi);
  if (method != "mhe" && bounds.any()) throw InvalidInput("bounds: apply to method \"mhe\" only");
  if (method == "kf" && !model->as_linear())
    throw InvalidInput("method: \"kf\" needs a linear model (use \"ekf\")");
  if (smooth && method == "mhe" && (bounds.any() || !model->as_linear()))
    throw InvalidInput(
        "smooth: the full-information smoother of method \"mhe\" needs a linear model without bounds");
  // The defaults of `bomhe estimate --model <file>`: the file's settings, x0 estimated for the
  // record (io/initial_condition.hpp decides them for both).
  MheOptions o = m.file ? m.file->mhe : MheOptions();
  o.horizon = horizon_obj.is_none()
                  ? (m.file ? o.horizon : 10)
                  : static_cast<int>(int_argument(horizon_obj, "horizon", 1, io::kMaxHorizon));
  if (bounds.any() || !m.file) o.bounds = bounds;
  o.Q = weight(Q, "Q", model->nx(), m, m.file ? m.file->mhe.Q : Mat());
  o.R = weight(R, "R", model->ny(), m, m.file ? m.file->mhe.R : Mat());
  set_arrival_and_solver(o, arrival, solver);
  if (!solver_options.is_none() && method != "mhe")
    throw InvalidInput("solver_options: the window solver applies to method \"mhe\" only");
  set_solver_options(o, solver_options);
  // Checked before x0 is estimated with them, in the estimator's words.
  require_spd(o.Q, "process noise covariance Q", model->nx());
  require_spd(o.R, "measurement noise covariance R", model->ny());
  const io::InitialOptions init = initial_options(x0, P0, model->nx(), m.file.has_value());
  const bool estimate_x0 = init.x0 == "estimate" && init.x0_value.size() == 0;
  if (estimate_x0 && !model->as_linear())
    throw InvalidInput(
        "x0: needed for a nonlinear model (it is not estimated for the record; give an array)");
  MheOptions file_mhe = o;
  if (!m.file) file_mhe.P0 = init.P0_value;
  const io::InitialCondition ic = io::resolve_initial_condition(init, model->nx(), file_mhe,
                                                                m.file && m.file->P0_diffuse, record, m.name);
  o.P0 = ic.P0;
  if (method == "mhe")
    io::check_horizon(o.horizon, record, horizon_obj.is_none() && m.file ? m.name : "horizon");
  auto out = std::make_shared<Estimate>();
  *out = run_model(*model, [&] {
    if (estimate_x0)
      o.x0 = io::resolved_x0(ic, *model->as_linear(), record, o.Q, o.R);
    else
      o.x0 = ic.x0;
    if (method == "mhe") {
      MovingHorizonEstimator mhe(model, o);
      Estimate e = from_mhe(*model, mhe.run(record));
      e.log_likelihood = -(e.neg_log_likelihood + log_likelihood_constant(record.y));
      if (smooth) {
        const SmoothedRecord sm = smooth_record(*model, record, o, SmootherKind::full_information);
        e.x_smooth = sm.x;
        e.y_smooth = sm.y;
      }
      return e;
    }
    const auto start = std::chrono::steady_clock::now();
    // The square-root filter; with a diffuse P0 its exact diffuse initialisation (as the CLI's).
    KalmanOptions k{o.Q, o.R, o.P0, o.x0};
    if (ic.P0_diffuse) k.prior = KalmanPrior::diffuse;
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
      const SmoothedRecord sm = smooth_record(*model, record, o, SmootherKind::rts, ic.P0_diffuse);
      e.x_smooth = sm.x;
      e.y_smooth = sm.y;
    }
    e.filter_summary =
        FilterSummary{method, record.samples(), r.neg_log_likelihood,
                      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()};
    return e;
  });
  return out;
}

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

// The result file's text (what save() writes and `bomhe learn -o` writes).
std::string learn_result_text(const Learned& l) {
  if (!l.file.empty()) return l.file;
  return io::format_learn_result(l.result, l.options, l.theta_names, l.record, learn_metrics(l),
                                 BOMHE_VERSION);
}

py::object learn(const py::object& record_obj, const std::string& spec_text, const std::string& spec_path,
                 const py::object& progress, const std::string& checkpoint, bool resume,
                 const py::object& batch, const py::object& threads, const py::object& budget,
                 const py::object& seed) {
  const Record& record = record_argument(record_obj);
  // One run of the output rule: the record's files, the spec and its base are inputs; the
  // checkpoint may be none of them.
  io::RunScope run(io::Stdout::refuse, sources_of(record_obj));
  const std::string source = spec_path.empty() ? std::string("spec") : spec_path;
  const std::string text = spec_path.empty() ? spec_text : io::read_text_file(spec_path);
  // A spec naming a built-in "system" or a symbolic "model": the grey-box learner (grey_box.cpp).
  if (io::is_grey_box_spec(text))
    return learn_grey_box(record_obj, text, source, progress, checkpoint, resume, batch, threads, budget,
                          seed, run);
  io::LearnSpec spec = io::parse_learn_spec(text, source);
  io::check_record_fits(record, "record", *spec.base, source + " (base)");
  if (!record.y.array().isFinite().any())
    throw InvalidInput("record: no observed output (every y is missing); learn needs measurements");
  if (resume && checkpoint.empty()) throw InvalidInput("resume: needs a checkpoint file");
  // The CLI's ranges and messages (io/arguments.hpp).
  const int n_batch = batch.is_none() ? 0 : static_cast<int>(int_argument(batch, "batch", 1, kMaxBatch));
  const std::optional<long long> n_threads =
      threads.is_none() ? std::nullopt
                        : std::optional<long long>(int_argument(threads, "threads", 1, kMaxThreads));
  const std::optional<long long> n_budget =
      budget.is_none() ? std::nullopt
                       : std::optional<long long>(int_argument(budget, "budget", 1, io::kMaxBudget));
  const std::optional<std::uint64_t> the_seed = seed_argument(seed);
  io::check_horizon(spec.options.mhe.horizon, record, source);
  io::LearnSetup setup = io::prepare_learn(spec, record, source);  // the CLI's steps, its notes on stderr
  for (const std::string& note : setup.notes) std::cerr << "identify: " << note << "\n";
  LearnerOptions& options = setup.options;
  const ModelParametrization& param = setup.param;
  if (n_batch > 0) options.batch = n_batch;
  if (n_threads) options.threads = static_cast<int>(*n_threads);
  if (n_budget) options.budget = static_cast<int>(*n_budget);
  if (the_seed) options.seed = *the_seed;
  options.checkpoint = checkpoint;
  options.resume = resume;
  if (!checkpoint.empty()) io::claim_output(checkpoint, "checkpoint", io::OutputKind::appended);

  auto out = std::make_shared<Learned>();
  out->options = options;
  out->mae_states = spec.mae_states;
  out->record = record;
  out->inputs = run.inputs();
  for (int i = 0; i < param.dimension(); ++i) out->theta_names.push_back(param.describe(i));

  CallbackError error;
  BomheLearner learner(param, options);
  learner.on_progress(learn_progress(error, progress, options.budget));
  try {
    py::gil_scoped_release release;
    out->result = learner.learn(record);
  } catch (const LearnInterrupted&) {
    error.rethrow_if_set();
    throw;
  }
  error.rethrow_if_set();  // interrupted during the refinement, which stops at once but returns
  const LinearModel& lm = *out->result.model;
  out->estimates = from_mhe(lm, out->result.estimates);
  out->bo_estimates = from_mhe(lm, out->result.bo_estimates);
  return py::cast(out);
}

// ---- bomhe.MovingHorizonEstimator: its lock (results.hpp).
class EstimatorUse {
 public:
  explicit EstimatorUse(Estimator& e, const char* method) : e_(e) {
    if (e.owner.load() == std::this_thread::get_id())
      throw InvalidInput(std::string("MovingHorizonEstimator.") + method +
                         ": called from inside its own model callback; an estimator cannot be re-entered "
                         "(use another estimator)");
  }
  // With the GIL released: waits for the estimator, then owns it until destroyed.
  struct Lock {
    explicit Lock(Estimator& e) : e(e), guard(e.mutex) { e.owner.store(std::this_thread::get_id()); }
    ~Lock() { e.owner.store(std::thread::id()); }
    Estimator& e;
    std::lock_guard<std::mutex> guard;
  };
  Estimator& estimator() { return e_; }

 private:
  Estimator& e_;
};

// Creating or destroying an estimator takes Ipopt's process-wide lock (it owns an Ipopt
// application): never with the GIL held, or a thread solving with a Python model, which needs the
// GIL for its callbacks, would wait for this one and this one for it.
std::shared_ptr<Estimator> make_estimator(const ModelPtr& model, MheOptions options) {
  auto* e = new Estimator;
  try {
    py::gil_scoped_release release;
    e->mhe = std::make_unique<MovingHorizonEstimator>(model, std::move(options));
  } catch (...) {
    delete e;
    throw;
  }
  return std::shared_ptr<Estimator>(e, [](Estimator* p) {
    if (PyGILState_Check()) {
      py::gil_scoped_release release;
      delete p;
    } else {
      delete p;
    }
  });
}

template <class T, class Class>
void add_pickle(Class& cls, std::string (*get)(const T&), std::shared_ptr<T> (*set)(const std::string&)) {
  cls.def(py::pickle([get](const T& v) { return py::make_tuple(get(v)); },
                     [set](const py::tuple& t) {
                       if (t.size() != 1 || !py::isinstance<py::str>(t[0]))
                         throw InvalidInput("__setstate__: not the state of a bomhe object");
                       return set(t[0].cast<std::string>());
                     }));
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
    } catch (const io::MachineError& e) {  // disk full, a file size limit, an I/O error
      PyErr_SetString(PyExc_OSError, e.what());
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

  py::class_<LinearModel, Model, std::shared_ptr<LinearModel>> linear(mod, "LinearModel",
                                                                      "x+ = A x + B u + c + w,  y = C x + v");
  linear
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
  add_pickle<LinearModel>(linear, state_of, linear_model_from_state);

  py::class_<PythonModel, Model, std::shared_ptr<PythonModel>>(mod, "Model",
                                                               "A nonlinear model from Python callables")
      .def(py::init([](py::object f, py::object h, int nx, int nu, int ny, py::object jf, py::object jh,
                       const std::string& hessian) {
             return std::make_shared<PythonModel>(std::move(f), std::move(h), nx, nu, ny, std::move(jf),
                                                  std::move(jh), parse_hessian_mode(hessian));
           }),
           "f"_a, "h"_a, "nx"_a, "nu"_a, "ny"_a, "jacobian_f"_a = py::none(), "jacobian_h"_a = py::none(),
           "hessian"_a = "gauss-newton")
      .def_property_readonly("hessian",
                             [](const PythonModel& m) {
                               return m.hessian() == HessianMode::gauss_newton ? "gauss-newton"
                                                                               : "finite-difference";
                             })
      // Pickled as its callables (a Python model has no JSON form): module-level functions pickle,
      // lambdas do not (pickle says so).
      .def(py::pickle(
          [](const PythonModel& m) {
            return py::make_tuple(
                m.f_callable(), m.h_callable(), m.nx(), m.nu(), m.ny(), m.jacobian_f_callable(),
                m.jacobian_h_callable(),
                m.hessian() == HessianMode::gauss_newton ? "gauss-newton" : "finite-difference");
          },
          [](const py::tuple& t) {
            if (t.size() != 8) throw InvalidInput("Model.__setstate__: not the state of a bomhe Model");
            return std::make_shared<PythonModel>(t[0], t[1], t[2].cast<int>(), t[3].cast<int>(),
                                                 t[4].cast<int>(), t[5], t[6],
                                                 parse_hessian_mode(t[7].cast<std::string>()));
          }))
      .def("__repr__", [](const PythonModel& m) {
        return "Model(nx=" + std::to_string(m.nx()) + ", nu=" + std::to_string(m.nu()) +
               ", ny=" + std::to_string(m.ny()) + ")";
      });

  // ---- symbolic models (bomhe.sym)
  bind_symbolic(mod);

  // ---- records (dynamic attributes: a record read from a file remembers it, io/run_files.hpp)
  py::class_<Record, std::shared_ptr<Record>> record_class(
      mod, "Record", py::dynamic_attr(), "A record: t (T,), u (T, nu), y (T, ny; NaN = missing), x (T, nx)");
  record_class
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
      .def(py::pickle([](const Record& r) { return py::make_tuple(state_of(r)); },
                      [](const py::tuple& t) {
                        if (t.size() != 1 || !py::isinstance<py::str>(t[0]))
                          throw InvalidInput("Record.__setstate__: not the state of a bomhe Record");
                        return record_from_state(t[0].cast<std::string>());
                      }))
      .def("__repr__", [](const Record& r) {
        return "Record(samples=" + std::to_string(r.samples()) + ", nu=" + std::to_string(r.nu()) +
               ", ny=" + std::to_string(r.ny()) + (r.has_truth() ? ", with truth" : "") + ")";
      });

  mod.def(
      "read_record",
      [](const py::object& path_obj, const std::string& columns) {
        const std::string path = path_argument(path_obj).value_or(std::string());
        if (path.empty()) throw InvalidInput("path: expected a file name");
        std::shared_ptr<Record> r;
        std::vector<io::InputFile> inputs;
        {
          py::gil_scoped_release release;
          io::RunScope run;
          r = std::make_shared<Record>(io::read_record_file(
              path, columns.empty() ? io::ColumnMap() : io::parse_column_map(columns, "columns")));
          inputs = run.inputs();
        }
        py::object o = py::cast(r);
        set_sources(o, inputs);
        return o;
      },
      "path"_a, "columns"_a = "", "A record file as `--record` reads it (CSV, or MATLAB .mat with columns)");
  mod.def(
      "write_record",
      [](const py::object& path_obj, const py::object& record_obj) {
        const std::string path = output_path_argument(path_obj);
        const Record& r = record_argument(record_obj);
        const std::vector<io::InputFile> inputs = sources_of(record_obj);
        py::gil_scoped_release release;
        io::RunScope run(io::Stdout::refuse, inputs);  // a record may not overwrite the file it came from
        io::claim_output(path, "path");
        io::write_record_csv(path, r);
      },
      "path"_a, "record"_a, "The record as CSV (t,u1..,y1..[,x1..]), by the CLI's output rule");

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
      "name"_a, "A reference system (docs/user-guide.md): its model and the estimator settings");
  mod.def(
      "simulate_system",
      [](const std::string& name, const py::object& seed, const py::object& steps) {
        const ReferenceSystem sys = reference_system(name);
        const std::uint64_t s = seed_argument(seed).value_or(1);
        const int n = steps.is_none() ? -1 : static_cast<int>(int_argument(steps, "steps", 1, io::kMaxSteps));
        py::gil_scoped_release release;
        return std::make_shared<Record>(simulate(sys, s, n));
      },
      "name"_a, "seed"_a = 1, "steps"_a = py::none());
  mod.def(
      "simulate_model",
      [](const py::object& model_obj, const py::object& u, const py::object& steps_obj, const py::object& x0,
         const py::object& Q, const py::object& R, const py::object& seed, double dt) {
        const ModelArgument m = model_argument(model_obj);
        const ModelPtr& model = m.model;
        const int steps =
            steps_obj.is_none() ? -1 : static_cast<int>(int_argument(steps_obj, "steps", 1, io::kMaxSteps));
        const std::uint64_t s = seed_argument(seed).value_or(1);
        if (!(dt > 0.0 && std::isfinite(dt)))
          throw InvalidInput("dt: expected a positive finite sample time, got " + io::format_number(dt));
        Mat inputs;
        if (!u.is_none()) {
          inputs = signal(u, "u", model->nu(), steps >= 0 ? steps + 1 : -1);
        } else {
          if (model->nu() > 0)
            throw InvalidInput("u: missing (the model has " + std::to_string(model->nu()) + " inputs)");
          if (steps < 0) throw InvalidInput("steps: needed when the model has no input");
          inputs = Mat(0, steps + 1);
        }
        // x0: given; else a model file's (zeros when it has none, as `bomhe simulate --model`), zeros
        // for a LinearModel; a nonlinear model's has no default.
        Vec x;
        if (!x0.is_none())
          x = vector(x0, "x0", model->nx());
        else if (m.file && m.file->mhe.x0.size())
          x = m.file->mhe.x0;
        else if (model->as_linear())
          x = Vec::Zero(model->nx());
        else
          throw InvalidInput("x0: needed for a nonlinear model (the initial state has no default)");
        const Mat q =
            Q.is_none() ? Mat(Mat::Zero(model->nx(), model->nx())) : covariance(Q, "Q", model->nx());
        const Mat r =
            R.is_none() ? Mat(Mat::Zero(model->ny(), model->ny())) : covariance(R, "R", model->ny());
        return run_model(*model,
                         [&] { return std::make_shared<Record>(simulate(*model, inputs, x, q, r, s, dt)); });
      },
      "model"_a, "u"_a = py::none(), "steps"_a = py::none(), "x0"_a = py::none(), "Q"_a = py::none(),
      "R"_a = py::none(), "seed"_a = 1, "dt"_a = 1.0);

  // ---- estimation
  py::class_<WindowStats>(mod, "WindowStats")
      .def_readonly("t", &WindowStats::t)
      .def_readonly("solver", &WindowStats::solver)
      .def_readonly("success", &WindowStats::success)
      .def_readonly("status", &WindowStats::status)
      .def_readonly("iterations", &WindowStats::iterations)
      .def_readonly("seconds", &WindowStats::seconds);

  py::class_<MheSummary>(mod, "MheSummary")
      .def_readonly("windows", &MheSummary::windows)
      // Windows per registered solver ({"riccati": 91, "cholmod": 0, ...}), and the per-solver
      // attributes of earlier versions, read from it.
      .def_property_readonly("solver_windows",
                             [](const MheSummary& s) {
                               py::dict d;
                               for (const SolverTally& t : s.solvers) d[py::str(t.name)] = t.windows;
                               return d;
                             })
      .def_property_readonly("riccati_windows", [](const MheSummary& s) { return s.windows_by("riccati"); })
      .def_property_readonly("cholmod_windows", [](const MheSummary& s) { return s.windows_by("cholmod"); })
      .def_property_readonly("qp_windows", [](const MheSummary& s) { return s.windows_by("qp"); })
      .def_property_readonly("sqp_windows", [](const MheSummary& s) { return s.windows_by("sqp"); })
      .def_property_readonly("ipopt_windows", [](const MheSummary& s) { return s.windows_by("ipopt"); })
      .def_readonly("fallback_windows", &MheSummary::fallback_windows)
      .def_readonly("failed_windows", &MheSummary::failed_windows)
      .def_property_readonly("ipopt_iterations", [](const MheSummary& s) { return s.iterations_by("ipopt"); })
      .def_readonly("total_seconds", &MheSummary::total_seconds)
      .def_readonly("max_window_seconds", &MheSummary::max_window_seconds)
      .def("brief_report", &MheSummary::brief_report)
      .def("full_report", &MheSummary::full_report)
      .def("__repr__", &MheSummary::brief_report);

  py::class_<FilterSummary>(mod, "FilterSummary",
                            "What a Kalman filter or EKF pass reports (it has no windows)")
      .def_readonly("method", &FilterSummary::method)
      .def_readonly("samples", &FilterSummary::samples)
      .def_readonly("neg_log_likelihood", &FilterSummary::neg_log_likelihood)
      .def_readonly("total_seconds", &FilterSummary::total_seconds)
      .def("brief_report", &FilterSummary::brief_report)
      .def("full_report", &FilterSummary::brief_report)
      .def("__repr__", &FilterSummary::brief_report);

  py::class_<Estimate, std::shared_ptr<Estimate>> estimate_class(mod, "EstimateResult");
  estimate_class.def_readonly("method", &Estimate::method)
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
      // MHE: the window counts (MheSummary); a filter: its own summary (no windows to count).
      .def_property_readonly("summary",
                             [](py::object s) -> py::object {
                               const Estimate& e = s.cast<const Estimate&>();
                               if (e.method == "mhe")
                                 return py::cast(&e.summary, py::return_value_policy::reference_internal, s);
                               return py::cast(&e.filter_summary, py::return_value_policy::reference_internal,
                                               s);
                             })
      .def("__repr__", [](const Estimate& e) {
        return "EstimateResult(method=" + e.method + ", samples=" + std::to_string(e.x_hat.cols()) + ")";
      });
  add_pickle<Estimate>(estimate_class, state_of, estimate_from_state);

  mod.def("estimate", &estimate, "record"_a, "model"_a, "method"_a = "mhe", "horizon"_a = py::none(),
          "Q"_a = py::none(), "R"_a = py::none(), "P0"_a = py::none(), "x0"_a = py::none(),
          "x_lo"_a = py::none(), "x_hi"_a = py::none(), "w_lo"_a = py::none(), "w_hi"_a = py::none(),
          "arrival"_a = "filtering", "solver"_a = "automatic", "smooth"_a = false,
          "solver_options"_a = py::none());

  py::class_<Estimator, std::shared_ptr<Estimator>>(mod, "MovingHorizonEstimator")
      .def(py::init([](const py::object& model_obj, const py::object& horizon, const py::object& Q,
                       const py::object& R, const py::object& P0, const py::object& x0,
                       const py::object& x_lo, const py::object& x_hi, const py::object& w_lo,
                       const py::object& w_hi, const std::string& arrival, const std::string& solver,
                       const py::object& solver_options) {
             const ModelArgument m = model_argument(model_obj);
             const Bounds bounds = make_bounds(m.model->nx(), x_lo, x_hi, w_lo, w_hi);
             return make_estimator(
                 m.model, online_options(m, horizon, Q, R, P0, x0, bounds, arrival, solver, solver_options));
           }),
           "model"_a, "horizon"_a = py::none(), "Q"_a = py::none(), "R"_a = py::none(), "P0"_a = py::none(),
           "x0"_a = py::none(), "x_lo"_a = py::none(), "x_hi"_a = py::none(), "w_lo"_a = py::none(),
           "w_hi"_a = py::none(), "arrival"_a = "filtering", "solver"_a = "automatic",
           "solver_options"_a = py::none())
      .def(
          "step",
          [](Estimator& e, const py::object& y, const py::object& u) {
            EstimatorUse use(e, "step");
            const Model& m = e.mhe->model();
            const Vec yv = vector(y, "y", m.ny());
            const Vec uv = u.is_none() ? Vec() : vector(u, "u", m.nu());
            if (u.is_none() && m.nu() > 0)
              throw InvalidInput("u: missing (the model has " + std::to_string(m.nu()) + " inputs)");
            return vector_array(run_model(m, [&] {
              EstimatorUse::Lock lock(e);
              return e.mhe->step(yv, uv);
            }));
          },
          "y"_a, "u"_a = py::none(), "One sample: y_t (NaN = missing) and u_t; returns x̂_{t|t}")
      .def(
          "run",
          [](Estimator& e, const py::object& record_obj) {
            EstimatorUse use(e, "run");
            const Record& record = record_argument(record_obj);
            const Model& m = e.mhe->model();
            return std::make_shared<Estimate>(run_model(m, [&] {
              EstimatorUse::Lock lock(e);
              return from_mhe(m, e.mhe->run(record));
            }));
          },
          "record"_a, "The whole record from a fresh start (C++ loop of step); an EstimateResult")
      .def("reset",
           [](Estimator& e) {
             EstimatorUse use(e, "reset");
             py::gil_scoped_release release;
             EstimatorUse::Lock lock(e);
             e.mhe->reset();
           })
      .def_property_readonly("time",
                             [](Estimator& e) {
                               EstimatorUse use(e, "time");
                               py::gil_scoped_release release;
                               EstimatorUse::Lock lock(e);
                               return e.mhe->time();
                             })
      .def("result", [](Estimator& e) {
        EstimatorUse use(e, "result");
        const Model& m = e.mhe->model();
        return std::make_shared<Estimate>(run_model(m, [&] {
          EstimatorUse::Lock lock(e);
          return from_mhe(m, e.mhe->result());
        }));
      });

  // ---- model files
  mod.def(
      "read_model",
      [](const py::object& path_obj) {
        const std::string path = path_argument(path_obj).value_or(std::string());
        if (path.empty()) throw InvalidInput("path: expected a file name");
        return model_file_dict(io::read_any_model_json(path));
      },
      "path"_a,
      "A model file (linear or symbolic, or a `bomhe learn` result) as a dict: model, Q, R, P0, x0, horizon, "
      "bounds");
  mod.def(
      "write_model",
      [](const py::object& path_obj, const ModelPtr& any, const py::object& Q, const py::object& R,
         const py::object& P0, const py::object& x0, const py::object& horizon, const py::object& x_lo,
         const py::object& x_hi, const py::object& w_lo, const py::object& w_hi) {
        const std::string path = output_path_argument(path_obj);
        if (!any) throw InvalidInput("model: missing (None)");
        const auto model = std::dynamic_pointer_cast<LinearModel>(any);
        const auto symbolic = std::dynamic_pointer_cast<SymbolicModel>(any);
        if (!model && !symbolic)
          throw InvalidInput(
              "model: only a LinearModel or a symbolic model (bomhe.sym.model, read_model) has a "
              "model file; a model of Python callables has none");
        const Model& m = *any;
        MheOptions o;
        if (!Q.is_none()) o.Q = covariance(Q, "Q", m.nx());
        if (!R.is_none()) o.R = covariance(R, "R", m.ny());
        if (!P0.is_none()) o.P0 = covariance(P0, "P0", m.nx());
        if (!x0.is_none()) o.x0 = vector(x0, "x0", m.nx());
        o.horizon = static_cast<int>(int_argument(horizon, "horizon", 1, io::kMaxHorizon));
        o.bounds = make_bounds(m.nx(), x_lo, x_hi, w_lo, w_hi);
        // Reading the file back must succeed: check what the reader checks, before writing.
        if (symbolic)
          io::parse_symbolic_model_json(io::symbolic_model_to_json(*symbolic, o).dump(), path);
        else
          io::parse_model_json(io::model_to_json(*model, o).dump(), path);
        py::gil_scoped_release release;
        io::RunScope run;
        io::claim_output(path, "path");
        if (symbolic)
          io::write_symbolic_model_json(path, *symbolic, o);
        else
          io::write_model_json(path, *model, o);
      },
      "path"_a, "model"_a, "Q"_a, "R"_a, "P0"_a, "x0"_a = py::none(), "horizon"_a = 10, "x_lo"_a = py::none(),
      "x_hi"_a = py::none(), "w_lo"_a = py::none(), "w_hi"_a = py::none());

  // ---- learning
  py::class_<Learned, std::shared_ptr<Learned>> learned(mod, "LearnResult");
  learned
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
          [](const Learned& l, const py::object& path_obj) {
            const std::string path = output_path_argument(path_obj);
            const std::string text = learn_result_text(l);
            py::gil_scoped_release release;
            io::RunScope run(io::Stdout::refuse, l.inputs);  // not onto the learn run's inputs
            io::claim_output(path, "path");
            io::write_output(path, text);
          },
          "path"_a, "The result file `bomhe learn -o` writes (JSON; `estimate --model` reads it)")
      .def(py::pickle([](const Learned& l) { return py::make_tuple(state_of(l, learn_result_text(l))); },
                      [](const py::tuple& t) {
                        if (t.size() != 1 || !py::isinstance<py::str>(t[0]))
                          throw InvalidInput(
                              "LearnResult.__setstate__: not the state of a bomhe LearnResult");
                        return learned_from_state(t[0].cast<std::string>());
                      }))
      .def("__repr__", [](const Learned& l) { return l.result.brief_report(); });

  bind_grey_box(mod);

  // ---- identification and validation
  bind_identify_validate(mod);
  bind_fleet(mod);

  mod.def(
      "learn", &learn, "record"_a, "spec"_a = "", "spec_path"_a = "", "progress"_a = py::none(),
      "checkpoint"_a = "", "resume"_a = false, "batch"_a = py::none(), "threads"_a = py::none(),
      "budget"_a = py::none(), "seed"_a = py::none(),
      "BOMHE over the record; spec is the JSON text of a learn specification (a grey-box one: \"system\" or "
      "\"model\")");
}
