#include "io/result_json.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "io/atomic_file.hpp"
#include "io/file_error.hpp"
#include "io/json_fields.hpp"
#include "io/learn_spec.hpp"
#include "io/model_json.hpp"
#include "io/run_files.hpp"

namespace bomhe::io {

using nlohmann::json;

namespace {

constexpr const char* kFormat = "bomhe-learn-result";
constexpr const char* kGreyBoxFormat = "bomhe-grey-box-result";

json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

double number_or_nan(const JsonFields& in, const json& j, const std::string& path) {
  return j.is_null() ? std::numeric_limits<double>::quiet_NaN() : in.number(j, path);
}

json states_json(const std::vector<int>& states) {
  json a = json::array();
  for (int s : states) a.push_back(s + 1);
  return a;
}

// The record and the estimates for figures: t (0..T−1 when the record has none), y, x (with a
// truth) and x_hat.
json trajectory(const Record& record, const Mat& x_hat) {
  json tr;
  tr["t"] = to_json(record.times());
  tr["y"] = to_json(record.y);
  if (record.has_truth()) tr["x"] = to_json(record.x);
  tr["x_hat"] = to_json(x_hat);
  return tr;
}

// The "constants" object of a grey-box result, in its (alphabetical) order.
std::vector<GreyBoxConstant> grey_box_constants(const JsonFields& in, const json& j) {
  const json& cs = in.required(j, "constants", "");
  if (!cs.is_object()) in.fail("constants", "expected an object of named constants");
  std::vector<GreyBoxConstant> out;
  for (auto it = cs.begin(); it != cs.end(); ++it) {
    const std::string p = "constants." + it.key();
    GreyBoxConstant c;
    c.name = it.key();
    c.value = in.number(in.required(*it, "value", p), p + ".value");
    c.free = in.boolean(in.required(*it, "free", p), p + ".free");
    const json* sd = in.member(*it, "std_dev", p);
    c.std_dev = sd ? number_or_nan(in, *sd, p + ".std_dev") : std::numeric_limits<double>::quiet_NaN();
    out.push_back(c);
  }
  return out;
}

}  // namespace

std::string format_learn_result(const LearnResult& result, const LearnerOptions& options,
                                const std::vector<std::string>& theta_names, const Record& record,
                                const std::optional<LearnMetrics>& metrics, const std::string& version) {
  if (!result.model) throw InvalidInput("learn result: no model");
  json j;
  j["format"] = kFormat;
  j["version"] = version;
  j["objective"] = learn_objective_name(result.objective);
  MheOptions mhe = options.mhe;
  mhe.bounds = Bounds();  // the learner ignores bounds; the learned model is stated without them
  if (result.Q.size()) mhe.Q = result.Q;  // learned when θ holds noise log-variances
  if (result.R.size()) mhe.R = result.R;
  if (result.x0.size()) mhe.x0 = result.x0;  // estimated by the error objectives
  j["model"] = model_to_json(*result.model, mhe, result.K);
  if (std::isfinite(result.start_value)) j["start_value"] = result.start_value;
  json bound = json::array();
  for (const std::string& b : result.on_bound) bound.push_back(b);
  j["on_bound"] = std::move(bound);
  j["theta_names"] = theta_names;
  j["bo"] = {{"theta", to_json(result.bo_theta)},
             {"value", finite_or_null(result.bo_value)},
             {"seconds", result.bo_seconds},
             {"fit_seconds", result.fit_seconds},
             {"acquisition_seconds", result.acquisition_seconds},
             {"evaluation_seconds", result.evaluation_seconds},
             {"gp_fits", result.gp_fits},
             {"strategy", result.bo_strategy},
             {"trust_region_restarts", result.trust_region_restarts}};
  j["final"] = {{"theta", to_json(result.theta)},
                {"value", finite_or_null(result.value)},
                {"refined", result.theta.size() == result.bo_theta.size() && result.theta != result.bo_theta},
                {"seconds", result.refine_seconds},
                {"method", result.refine_method},
                {"projected_gradient", finite_or_null(result.projected_gradient)},
                {"spectral_radius", finite_or_null(result.spectral_radius)}};
  j["infeasible"] = {{"bo", result.bo_infeasible}, {"refinement", result.refine_infeasible}};
  // The values above are the objective as minimised; for the likelihood objective −log L lacks
  // objective_constant (½ log 2π per observed output). "likelihood" is the final model's, in the
  // convention of bomhe validate (full Gaussian), with its parameter count, AIC and BIC.
  j["objective_constant"] = result.objective_constant;
  j["likelihood"] = {{"log_likelihood", finite_or_null(result.log_likelihood)},
                     {"parameters", result.parameters},
                     {"observations", result.observations},
                     {"aic", finite_or_null(result.aic)},
                     {"bic", finite_or_null(result.bic)}};
  j["states_up_to_similarity"] = result.similarity_freedom;
  j["settings"] = {{"budget", options.budget},   {"seed", options.seed},
                   {"refine", options.refine},   {"batch", options.batch},
                   {"threads", options.threads}, {"horizon", options.mhe.horizon}};
  if (metrics)
    j["metrics"] = {{"mae", finite_or_null(metrics->mae)},
                    {"rmse", finite_or_null(metrics->rmse)},
                    {"output_mae", finite_or_null(metrics->output_mae)},
                    {"bo_mae", finite_or_null(metrics->bo_mae)},
                    {"mae_states", states_json(metrics->mae_states)}};
  json h = json::array();
  for (const auto& e : result.history)
    h.push_back({{"iteration", e.iteration},
                 {"theta", to_json(e.theta)},
                 {"value", e.finite ? finite_or_null(e.value) : json(nullptr)},
                 {"refinement", e.refinement},
                 {"feasible", e.feasible}});
  j["history"] = std::move(h);
  json tr = trajectory(record, result.estimates.x_hat);
  tr["C"] = to_json(result.model->C());
  j["trajectory"] = std::move(tr);
  return j.dump(1) + "\n";
}

void write_learn_result(const std::string& path, const LearnResult& result, const LearnerOptions& options,
                        const std::vector<std::string>& theta_names, const Record& record,
                        const std::optional<LearnMetrics>& metrics, const std::string& version) {
  write_output(path, format_learn_result(result, options, theta_names, record, metrics, version));
}

std::string format_grey_box_result(const GreyBoxResult& result, const GreyBoxParametrization& param,
                                   const GreyBoxOptions& options, const Record& record,
                                   const std::optional<GreyBoxMetrics>& metrics, const std::string& version) {
  if (!result.model) throw InvalidInput("grey-box result: no model");
  json j;
  j["format"] = kGreyBoxFormat;
  j["version"] = version;
  j["system"] = param.family().name;
  const bool likelihood = options.objective == LearnObjective::likelihood;
  j["objective"] = likelihood ? "likelihood" : "mhe-cost";
  json constants = json::object();
  const ModelFamily& family = param.family();
  for (int i = 0; i < family.parameters(); ++i)
    constants[family.parameter_names[static_cast<std::size_t>(i)]] = {{"value", result.parameters[i]},
                                                                      {"free", false}};
  for (int i = 0; i < param.dimension(); ++i) {
    const FreeParameter& f = param.free_parameters()[static_cast<std::size_t>(i)];
    constants[f.name] = {{"value", result.theta[i]},
                         {"free", true},
                         {"std_dev", finite_or_null(result.std_dev[i])},
                         {"lo", f.lo},
                         {"hi", f.hi}};
  }
  j["constants"] = std::move(constants);
  j["theta_names"] = result.names;
  j["J"] = finite_or_null(result.value);
  j["seconds"] = {{"bo", result.bo_seconds},
                  {"refinement", result.refine_seconds},
                  {"hessian", result.hessian_seconds},
                  {"total", result.total_seconds}};
  j["bo"] = {{"theta", to_json(result.bo_theta)},
             {"value", finite_or_null(result.bo_value)},
             {"gp_fits", result.gp_fits},
             {"strategy", result.bo_strategy},
             {"trust_region_restarts", result.trust_region_restarts}};
  j["final"] = {{"theta", to_json(result.theta)},
                {"value", finite_or_null(result.value)},
                {"refined", result.theta != result.bo_theta}};
  j["uncertainty"] = {{"std_dev", to_json(result.std_dev)},
                      {"covariance", to_json(result.covariance)},
                      {"hessian", to_json(result.hessian)},
                      {"correlation", to_json(result.correlation)},
                      {"positive_definite", result.hessian_spd},
                      {"windows_per_sample", finite_or_null(result.windows_per_sample)},
                      {"covariance_scale", finite_or_null(result.covariance_scale)},
                      {"scaling", likelihood ? "covariance = H^-1 (H: Hessian of -log L)"
                                             : "covariance = 2 m H^-1 (H: Hessian of J, m: windows per "
                                               "observed sample)"},
                      {"note", result.hessian_note}};
  json warnings = json::array();
  for (const GreyBoxWarning& w : result.warnings) {
    warnings.push_back({{"constant", w.name},
                        {"kind", grey_box_warning_name(w.kind)},
                        {"message", w.message},
                        {"advice", w.advice}});
    j["constants"][w.name]["poorly_determined"] = true;
  }
  for (const std::string& name : result.names)
    if (!j["constants"][name].contains("poorly_determined"))
      j["constants"][name]["poorly_determined"] = false;
  j["warnings"] = std::move(warnings);
  j["estimator"] = result.estimates.summary.brief_report();
  if (metrics)
    j["metrics"] = {{"mae", finite_or_null(metrics->mae)},
                    {"rmse", finite_or_null(metrics->rmse)},
                    {"mae_states", states_json(metrics->mae_states)}};
  j["settings"] = {{"budget", options.budget},
                   {"seed", options.seed},
                   {"refine", options.refine},
                   {"batch", options.batch},
                   {"threads", options.threads},
                   {"horizon", options.mhe.horizon},
                   {"hessian_step", options.hessian_step}};
  json est = json::object();
  estimator_to_json(options.mhe, est);
  j["estimator_settings"] = std::move(est);
  json h = json::array();
  for (const auto& e : result.history)
    h.push_back({{"iteration", e.iteration},
                 {"theta", to_json(e.theta)},
                 {"value", e.finite ? finite_or_null(e.value) : json(nullptr)},
                 {"refinement", e.refinement}});
  j["history"] = std::move(h);
  j["trajectory"] = trajectory(record, result.estimates.x_hat);
  // A symbolic model's result carries the model at the learned constants (a symbolic model file,
  // estimator settings included), so that `estimate --model result.json` needs nothing else. Its
  // objects keep their order (definitions are evaluated in order): the file is written ordered, the
  // other members in the order they have always had.
  if (const auto sym = std::dynamic_pointer_cast<const SymbolicModel>(result.model)) {
    nlohmann::ordered_json out = nlohmann::ordered_json::parse(j.dump());
    out["model"] = symbolic_model_to_json(*sym, options.mhe);
    return out.dump(1) + "\n";
  }
  return j.dump(1) + "\n";
}

void write_grey_box_result(const std::string& path, const GreyBoxResult& result,
                           const GreyBoxParametrization& param, const GreyBoxOptions& options,
                           const Record& record, const std::optional<GreyBoxMetrics>& metrics,
                           const std::string& version) {
  write_output(path, format_grey_box_result(result, param, options, record, metrics, version));
}

LearnResultFile parse_learn_result(const std::string& text, const std::string& file) {
  const json j = parse_json_text(text, file);
  const JsonFields in(file);
  const json& fmt = in.required(j, "format", "");
  const bool grey = fmt.is_string() && fmt.get<std::string>() == kGreyBoxFormat;
  if (!fmt.is_string() || (fmt.get<std::string>() != kFormat && !grey))
    in.fail("format", std::string("expected \"") + kFormat + "\" or \"" + kGreyBoxFormat +
                          "\" (is this a `bomhe learn` result?)");
  LearnResultFile r;
  r.objective = in.string(in.required(j, "objective", ""), "objective");
  if (grey) {
    r.system = in.string(in.required(j, "system", ""), "system");
    r.constants = grey_box_constants(in, j);
  }
  const json& names = in.required(j, "theta_names", "");
  if (!names.is_array()) in.fail("theta_names", "expected an array of strings");
  for (std::size_t i = 0; i < names.size(); ++i)
    r.theta_names.push_back(in.string(names[i], index_path("theta_names", i)));
  const int d = static_cast<int>(r.theta_names.size());
  const json& bo = in.required(j, "bo", "");
  r.bo_theta = in.vector(in.required(bo, "theta", "bo"), "bo.theta", d);
  r.bo_value = number_or_nan(in, in.required(bo, "value", "bo"), "bo.value");
  const json& fin = in.required(j, "final", "");
  r.theta = in.vector(in.required(fin, "theta", "final"), "final.theta", d);
  r.value = number_or_nan(in, in.required(fin, "value", "final"), "final.value");

  const json& h = in.required(j, "history", "");
  if (!h.is_array()) in.fail("history", "expected an array");
  for (std::size_t i = 0; i < h.size(); ++i) {
    const std::string p = index_path("history", i);
    r.iterations.push_back(static_cast<int>(in.integer(in.required(h[i], "iteration", p), p + ".iteration")));
    r.values.push_back(number_or_nan(in, in.required(h[i], "value", p), p + ".value"));
    const json* ref = in.member(h[i], "refinement", p);
    r.refinement.push_back(ref ? in.boolean(*ref, p + ".refinement") : false);
  }
  // The likelihood objective's values as −log L in the full convention (results written before the
  // constant was recorded are read as they are).
  if (const json* oc = in.member(j, "objective_constant", "")) {
    r.objective_constant = in.number(*oc, "objective_constant");
    r.bo_value += r.objective_constant;
    r.value += r.objective_constant;
    for (double& v : r.values) v += r.objective_constant;
  }

  const json& tr = in.required(j, "trajectory", "");
  r.t = in.vector(in.required(tr, "t", "trajectory"), "trajectory.t");
  const int T1 = static_cast<int>(r.t.size());
  r.x_hat = in.matrix(in.required(tr, "x_hat", "trajectory"), "trajectory.x_hat", -1, T1);
  const int nx = static_cast<int>(r.x_hat.rows());
  if (grey) {
    r.y = in.matrix(in.required(tr, "y", "trajectory"), "trajectory.y", -1, T1, true);
    r.C = Mat::Zero(r.y.rows(), nx);
  } else {
    r.C = in.matrix(in.required(tr, "C", "trajectory"), "trajectory.C", -1, nx);
    r.y =
        in.matrix(in.required(tr, "y", "trajectory"), "trajectory.y", static_cast<int>(r.C.rows()), T1, true);
  }
  if (const json* x = in.member(tr, "x", "trajectory")) r.x = in.matrix(*x, "trajectory.x", nx, T1);

  if (const json* m = in.member(j, "metrics", "")) {
    LearnMetrics lm;
    lm.mae = number_or_nan(in, in.required(*m, "mae", "metrics"), "metrics.mae");
    lm.rmse = number_or_nan(in, in.required(*m, "rmse", "metrics"), "metrics.rmse");
    const double nan = std::numeric_limits<double>::quiet_NaN();
    lm.output_mae =
        grey ? nan : number_or_nan(in, in.required(*m, "output_mae", "metrics"), "metrics.output_mae");
    lm.bo_mae = grey ? nan : number_or_nan(in, in.required(*m, "bo_mae", "metrics"), "metrics.bo_mae");
    const json& st = in.required(*m, "mae_states", "metrics");
    if (!st.is_array()) in.fail("metrics.mae_states", "expected an array");
    for (std::size_t i = 0; i < st.size(); ++i) {
      const long long s = in.integer(st[i], index_path("metrics.mae_states", i));
      if (s < 1 || s > nx) in.fail(index_path("metrics.mae_states", i), "state out of range");
      lm.mae_states.push_back(static_cast<int>(s) - 1);
    }
    r.metrics = lm;
  }
  return r;
}

namespace {

bool has_grey_box_format(const json& j) {
  return j.is_object() && j.contains("format") && j["format"] == kGreyBoxFormat;
}

GreyBoxModelFile grey_box_model_from_json(const json& j, const std::string& text, const std::string& file) {
  const JsonFields in(file);
  GreyBoxModelFile g;
  g.system = in.string(in.required(j, "system", ""), "system");
  ModelFamily family;
  if (const json* jm = in.member(j, "model", "")) {  // a symbolic model's result: the model itself
    if (!is_symbolic_model_json(*jm))
      in.fail("model",
              std::string("expected a symbolic model (\"format\": \"") + kSymbolicModelFormat + "\")");
    const std::string own = nlohmann::ordered_json::parse(text).at("model").dump();
    family = symbolic_model_family(symbolic_model_from_json(*jm, own, file).model, g.system);
  } else {
    family = grey_box_family(in, g.system);
  }
  g.parameter_names = family.parameter_names;
  g.parameters = family.nominal;
  const std::vector<GreyBoxConstant> constants = grey_box_constants(in, j);
  for (std::size_t i = 0; i < family.parameter_names.size(); ++i) {
    const std::string& name = family.parameter_names[i];
    const auto c = std::find_if(constants.begin(), constants.end(),
                                [&](const GreyBoxConstant& k) { return k.name == name; });
    if (c == constants.end())
      in.fail("constants." + name, "missing (every constant of " + g.system + " is recorded)");
    g.parameters[static_cast<Eigen::Index>(i)] = c->value;
  }
  g.model = family.model(g.parameters);
  ModelFile weights;
  estimator_from_json(in.required(j, "estimator_settings", ""), file, "estimator_settings", g.model->nx(),
                      g.model->ny(), true, weights);
  if (weights.P0_diffuse)
    in.fail("estimator_settings.P0", "a grey-box result holds a covariance, not \"diffuse\"");
  g.mhe = weights.mhe;
  return g;
}

}  // namespace

GreyBoxModelFile parse_grey_box_model(const std::string& text, const std::string& file) {
  return grey_box_model_from_json(parse_json_text(text, file), text, file);
}

std::variant<ModelFile, GreyBoxModelFile, SymbolicModelFile> parse_estimate_model(const std::string& text,
                                                                                  const std::string& file) {
  const json j = parse_json_text(text, file);
  if (has_grey_box_format(j)) return grey_box_model_from_json(j, text, file);
  if (is_symbolic_model_json(j)) return symbolic_model_from_json(j, text, file);
  return model_file_from_json(j, file);
}

LearnResultFile read_learn_result(const std::string& path) {
  return parse_learn_result(read_text_file(path), path);
}

}  // namespace bomhe::io
