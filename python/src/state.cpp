#include "state.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <nlohmann/json.hpp>

namespace bomhe::python {

namespace {

using nlohmann::json;

// ---- values
json put(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return v;
}
json put(int v) { return v; }
json put(bool v) { return v; }
json put(const std::string& v) { return v; }
json put(const Vec& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(put(v[i]));
  return a;
}
json put(const Mat& m) {
  json a = json::array();
  for (Eigen::Index i = 0; i < m.size(); ++i) a.push_back(put(m.data()[i]));
  return json{{"rows", m.rows()}, {"cols", m.cols()}, {"values", std::move(a)}};
}

void get(const json& j, double& v) {
  if (j.is_string()) {
    const std::string s = j.get<std::string>();
    if (s == "nan")
      v = std::numeric_limits<double>::quiet_NaN();
    else if (s == "inf" || s == "-inf")
      v = (s == "inf" ? 1 : -1) * std::numeric_limits<double>::infinity();
    else
      throw std::invalid_argument("not a number: " + s);
    return;
  }
  v = j.get<double>();
}
void get(const json& j, int& v) { v = j.get<int>(); }
void get(const json& j, bool& v) { v = j.get<bool>(); }
void get(const json& j, std::string& v) { v = j.get<std::string>(); }
void get(const json& j, Vec& v) {
  v.resize(static_cast<Eigen::Index>(j.size()));
  for (std::size_t i = 0; i < j.size(); ++i) get(j.at(i), v[static_cast<Eigen::Index>(i)]);
}
void get(const json& j, Mat& m) {
  const auto rows = j.at("rows").get<Eigen::Index>(), cols = j.at("cols").get<Eigen::Index>();
  const json& a = j.at("values");
  if (rows < 0 || cols < 0 ||
      static_cast<double>(rows) * static_cast<double>(cols) != static_cast<double>(a.size()))
    throw std::invalid_argument("a matrix of the wrong size");
  m.resize(rows, cols);
  for (std::size_t i = 0; i < a.size(); ++i) get(a.at(i), m.data()[i]);
}

// ---- structs: one list of fields for both directions
struct Writer {
  json j = json::object();
  template <class T>
  void operator()(const char* key, const T& v);
};
struct Reader {
  const json& j;
  template <class T>
  void operator()(const char* key, T& v);
};

json put(const WindowStats& v);
json put(const SolverTally& v);
json put(const MheSummary& v);
json put(const MheResult& v);
json put(const LearnEvaluation& v);
json put(const FilterSummary& v);
json put(const Estimate& v);
json put(const SubspaceResult& v);
json put(const IdentifiedModel& v);
json put(const ValidationResult& v);
void get(const json& j, WindowStats& v);
void get(const json& j, SolverTally& v);
void get(const json& j, MheSummary& v);
void get(const json& j, MheResult& v);
void get(const json& j, LearnEvaluation& v);
void get(const json& j, FilterSummary& v);
void get(const json& j, Estimate& v);
void get(const json& j, SubspaceResult& v);
void get(const json& j, IdentifiedModel& v);
void get(const json& j, ValidationResult& v);

template <class T>
json put(const std::vector<T>& v) {
  json a = json::array();
  for (const T& x : v) a.push_back(put(x));
  return a;
}
template <class T>
void get(const json& j, std::vector<T>& v) {
  v.assign(j.size(), T());
  for (std::size_t i = 0; i < j.size(); ++i) get(j.at(i), v[i]);
}

template <class T>
void Writer::operator()(const char* key, const T& v) {
  j[key] = put(v);
}
template <class T>
void Reader::operator()(const char* key, T& v) {
  get(j.at(key), v);
}

template <class A>
void fields(A& a, WindowStats& w) {
  a("t", w.t);
  a("solver", w.solver);
  a("success", w.success);
  a("status", w.status);
  a("iterations", w.iterations);
  a("seconds", w.seconds);
  a("fallback", w.fallback);
  a("reason", w.reason);
}

template <class A>
void fields(A& a, SolverTally& t) {
  a("name", t.name);
  a("label", t.label);
  a("windows", t.windows);
  a("iterations", t.iterations);
}

template <class A>
void fields(A& a, MheSummary& s) {
  a("windows", s.windows);
  a("failed_windows", s.failed_windows);
  a("fallback_windows", s.fallback_windows);
  a("rejected_non_finite", s.rejected_non_finite);
  a("solvers", s.solvers);
  a("failures", s.failures);
  a("total_seconds", s.total_seconds);
  a("max_window_seconds", s.max_window_seconds);
}

template <class A>
void fields(A& a, MheResult& r) {
  a("x_hat", r.x_hat);
  a("window_cost", r.window_cost);
  a("y_predicted", r.y_predicted);
  a("P_filtered_diagonal", r.P_filtered_diagonal);
  a("total_cost", r.total_cost);
  a("neg_log_likelihood", r.neg_log_likelihood);
  a("windows", r.windows);
  a("summary", r.summary);
}

template <class A>
void fields(A& a, LearnEvaluation& e) {
  a("iteration", e.iteration);
  a("theta", e.theta);
  a("value", e.value);
  a("finite", e.finite);
  a("fit_seconds", e.fit_seconds);
  a("acquisition_seconds", e.acquisition_seconds);
  a("evaluation_seconds", e.evaluation_seconds);
  a("refit", e.refit);
  a("refinement", e.refinement);
  a("feasible", e.feasible);
  a("resumed", e.resumed);
}

template <class A>
void fields(A& a, FilterSummary& s) {
  a("method", s.method);
  a("samples", s.samples);
  a("neg_log_likelihood", s.neg_log_likelihood);
  a("total_seconds", s.total_seconds);
}

template <class A>
void fields(A& a, Estimate& e) {
  a("method", e.method);
  a("x_hat", e.x_hat);
  a("y_hat", e.y_hat);
  a("x_variance", e.x_variance);
  a("y_pred", e.y_pred);
  a("x_smooth", e.x_smooth);
  a("y_smooth", e.y_smooth);
  a("window_cost", e.window_cost);
  a("total_cost", e.total_cost);
  a("neg_log_likelihood", e.neg_log_likelihood);
  a("log_likelihood", e.log_likelihood);
  a("windows", e.windows);
  a("summary", e.summary);
  a("filter_summary", e.filter_summary);
}

template <class A>
void fields(A& a, SubspaceResult& s) {
  a("A", s.A);
  a("B", s.B);
  a("C", s.C);
  a("K", s.K);
  a("Q", s.Q);
  a("R", s.R);
  a("S", s.S);
  a("x0", s.x0);
  a("singular_values", s.singular_values);
  a("order", s.order);
  a("block_rows", s.block_rows);
  a("order_score", s.order_score);
  a("held_out_from", s.held_out_from);
  a("warnings", s.warnings);
}

template <class A>
void fields(A& a, IdentifiedModel& m) {
  a("subspace", m.subspace);
  a("B", m.B);
  a("c", m.c);
  a("Q", m.Q);
  a("R", m.R);
  a("P0", m.P0);
  a("x0", m.x0);
  a("u_mean", m.u_mean);
  a("y_mean", m.y_mean);
  a("gain_difference", m.gain_difference);
}

template <class A>
void fields(A& a, ValidationResult& v) {
  a("fit_percent", v.fit_percent);
  a("simulation_rms", v.simulation_rms);
  a("one_step_rms", v.one_step_rms);
  a("whiteness_fraction_inside", v.whiteness_fraction_inside);
  a("cross_correlation_fraction_inside", v.cross_correlation_fraction_inside);
  a("log_likelihood", v.log_likelihood);
  a("diffuse_samples", v.diffuse_samples);
  a("parameters", v.parameters);
  a("observations", v.observations);
  a("aic", v.aic);
  a("bic", v.bic);
  a("innovation_samples", v.innovation_samples);
  a("band", v.band);
  a("autocorrelation", v.autocorrelation);
  a("cross_correlation", v.cross_correlation);
  a("x0_simulation", v.x0_simulation);
  a("x0_predictor", v.x0_predictor);
  a("y_simulated", v.y_simulated);
  a("y_one_step", v.y_one_step);
  a("innovations", v.innovations);
}

template <class T>
json put_struct(const T& v) {
  Writer w;
  fields(w, const_cast<T&>(v));  // the writer only reads
  return w.j;
}
template <class T>
void get_struct(const json& j, T& v) {
  Reader r{j};
  fields(r, v);
}

json put(const WindowStats& v) { return put_struct(v); }
json put(const SolverTally& v) { return put_struct(v); }
json put(const MheSummary& v) { return put_struct(v); }
json put(const MheResult& v) { return put_struct(v); }
json put(const LearnEvaluation& v) { return put_struct(v); }
json put(const FilterSummary& v) { return put_struct(v); }
json put(const Estimate& v) { return put_struct(v); }
json put(const SubspaceResult& v) { return put_struct(v); }
json put(const IdentifiedModel& v) { return put_struct(v); }
json put(const ValidationResult& v) { return put_struct(v); }
void get(const json& j, WindowStats& v) { get_struct(j, v); }
void get(const json& j, SolverTally& v) { get_struct(j, v); }
void get(const json& j, MheSummary& v) { get_struct(j, v); }
void get(const json& j, MheResult& v) { get_struct(j, v); }
void get(const json& j, LearnEvaluation& v) { get_struct(j, v); }
void get(const json& j, FilterSummary& v) { get_struct(j, v); }
void get(const json& j, Estimate& v) { get_struct(j, v); }
void get(const json& j, SubspaceResult& v) { get_struct(j, v); }
void get(const json& j, IdentifiedModel& v) { get_struct(j, v); }
void get(const json& j, ValidationResult& v) { get_struct(j, v); }

json put_model(const LinearModel& m) {
  return json{{"A", put(m.A())}, {"B", put(m.B())}, {"C", put(m.C())}, {"c", put(m.c())}};
}
std::shared_ptr<LinearModel> get_model(const json& j) {
  Mat A, B, C;
  Vec c;
  get(j.at("A"), A);
  get(j.at("B"), B);
  get(j.at("C"), C);
  get(j.at("c"), c);
  return std::make_shared<LinearModel>(A, B, C, c);
}

template <class T>
T parse_state(const std::string& text, const char* cls, T (*read)(const json&)) {
  try {
    return read(json::parse(text));
  } catch (const InvalidInput& e) {
    throw InvalidInput(std::string(cls) + ".__setstate__: " + e.what());
  } catch (const std::exception& e) {
    throw InvalidInput(std::string(cls) + ".__setstate__: not the state of a bomhe " + cls + " (" + e.what() +
                       ")");
  }
}

}  // namespace

std::string FilterSummary::brief_report() const {
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "%s: %d samples, innovation negative log-likelihood %.6g, %.3g ms (a filter: no windows)",
                method == "kf" ? "Kalman filter" : "EKF", samples, neg_log_likelihood, 1e3 * total_seconds);
  return buf;
}

std::string state_of(const LinearModel& m) { return put_model(m).dump(); }
std::shared_ptr<LinearModel> linear_model_from_state(const std::string& text) {
  return parse_state<std::shared_ptr<LinearModel>>(text, "LinearModel", get_model);
}

std::string state_of(const Record& r) {
  return json{{"t", put(r.t)}, {"u", put(r.u)}, {"y", put(r.y)}, {"x", put(r.x)}}.dump();
}
std::shared_ptr<Record> record_from_state(const std::string& text) {
  return parse_state<std::shared_ptr<Record>>(text, "Record", [](const json& j) {
    auto r = std::make_shared<Record>();
    get(j.at("t"), r->t);
    get(j.at("u"), r->u);
    get(j.at("y"), r->y);
    get(j.at("x"), r->x);
    r->validate();
    return r;
  });
}

std::string state_of(const Estimate& e) { return put(e).dump(); }
std::shared_ptr<Estimate> estimate_from_state(const std::string& text) {
  return parse_state<std::shared_ptr<Estimate>>(text, "EstimateResult", [](const json& j) {
    auto e = std::make_shared<Estimate>();
    get(j, *e);
    return e;
  });
}

std::string state_of(const Learned& l, const std::string& file) {
  const LearnResult& r = l.result;
  json j;
  j["file"] = file;
  j["theta_names"] = l.theta_names;
  j["mae_states"] = l.mae_states;
  j["estimates_py"] = put(l.estimates);
  j["bo_estimates_py"] = put(l.bo_estimates);
  j["objective"] = static_cast<int>(r.objective);
  j["bo_theta"] = put(r.bo_theta);
  j["bo_value"] = put(r.bo_value);
  j["theta"] = put(r.theta);
  j["value"] = put(r.value);
  j["model"] = put_model(*r.model);
  j["estimates"] = put(r.estimates);
  j["bo_estimates"] = put(r.bo_estimates);
  j["history"] = put(r.history);
  j["bo_seconds"] = put(r.bo_seconds);
  j["refine_seconds"] = put(r.refine_seconds);
  j["bo_infeasible"] = r.bo_infeasible;
  j["refine_infeasible"] = r.refine_infeasible;
  j["spectral_radius"] = put(r.spectral_radius);
  j["projected_gradient"] = put(r.projected_gradient);
  j["refine_method"] = r.refine_method;
  j["similarity_freedom"] = r.similarity_freedom;
  j["Q"] = put(r.Q);
  j["R"] = put(r.R);
  j["fit_seconds"] = put(r.fit_seconds);
  j["acquisition_seconds"] = put(r.acquisition_seconds);
  j["evaluation_seconds"] = put(r.evaluation_seconds);
  j["gp_fits"] = r.gp_fits;
  j["trust_region"] = r.trust_region;
  j["trust_region_restarts"] = r.trust_region_restarts;
  j["log_likelihood"] = put(r.log_likelihood);
  j["parameters"] = r.parameters;
  j["observations"] = r.observations;
  j["aic"] = put(r.aic);
  j["bic"] = put(r.bic);
  j["objective_constant"] = put(r.objective_constant);
  return j.dump();
}

std::shared_ptr<Learned> learned_from_state(const std::string& text) {
  return parse_state<std::shared_ptr<Learned>>(text, "LearnResult", [](const json& j) {
    auto l = std::make_shared<Learned>();
    LearnResult& r = l->result;
    get(j.at("file"), l->file);
    l->theta_names = j.at("theta_names").get<std::vector<std::string>>();
    l->mae_states = j.at("mae_states").get<std::vector<int>>();
    get(j.at("estimates_py"), l->estimates);
    get(j.at("bo_estimates_py"), l->bo_estimates);
    r.objective = static_cast<LearnObjective>(j.at("objective").get<int>());
    get(j.at("bo_theta"), r.bo_theta);
    get(j.at("bo_value"), r.bo_value);
    get(j.at("theta"), r.theta);
    get(j.at("value"), r.value);
    r.model = get_model(j.at("model"));
    get(j.at("estimates"), r.estimates);
    get(j.at("bo_estimates"), r.bo_estimates);
    get(j.at("history"), r.history);
    get(j.at("bo_seconds"), r.bo_seconds);
    get(j.at("refine_seconds"), r.refine_seconds);
    get(j.at("bo_infeasible"), r.bo_infeasible);
    get(j.at("refine_infeasible"), r.refine_infeasible);
    get(j.at("spectral_radius"), r.spectral_radius);
    get(j.at("projected_gradient"), r.projected_gradient);
    get(j.at("refine_method"), r.refine_method);
    get(j.at("similarity_freedom"), r.similarity_freedom);
    get(j.at("Q"), r.Q);
    get(j.at("R"), r.R);
    get(j.at("fit_seconds"), r.fit_seconds);
    get(j.at("acquisition_seconds"), r.acquisition_seconds);
    get(j.at("evaluation_seconds"), r.evaluation_seconds);
    get(j.at("gp_fits"), r.gp_fits);
    get(j.at("trust_region"), r.trust_region);
    get(j.at("trust_region_restarts"), r.trust_region_restarts);
    get(j.at("log_likelihood"), r.log_likelihood);
    get(j.at("parameters"), r.parameters);
    get(j.at("observations"), r.observations);
    get(j.at("aic"), r.aic);
    get(j.at("bic"), r.bic);
    get(j.at("objective_constant"), r.objective_constant);
    return l;
  });
}

std::string state_of(const Identified& i) { return json{{"im", put(i.im)}, {"method", i.method}}.dump(); }
std::shared_ptr<Identified> identified_from_state(const std::string& text) {
  return parse_state<std::shared_ptr<Identified>>(text, "IdentifyResult", [](const json& j) {
    auto i = std::make_shared<Identified>();
    get(j.at("im"), i->im);
    get(j.at("method"), i->method);
    i->model = std::make_shared<LinearModel>(i->im.model());
    return i;
  });
}

std::string state_of(const Validated& v) {
  return json{{"v", put(v.v)}, {"P0", put(v.P0)}, {"P0_diffuse", v.P0_diffuse}}.dump();
}
std::shared_ptr<Validated> validated_from_state(const std::string& text) {
  return parse_state<std::shared_ptr<Validated>>(text, "ValidationResult", [](const json& j) {
    auto v = std::make_shared<Validated>();
    get(j.at("v"), v->v);
    get(j.at("P0"), v->P0);
    get(j.at("P0_diffuse"), v->P0_diffuse);
    return v;
  });
}

}  // namespace bomhe::python
