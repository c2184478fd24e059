#include "io/model_json.hpp"

#include <limits>

#include "bomhe/engine/solver_options.hpp"
#include "bomhe/models/validation.hpp"
#include "io/atomic_file.hpp"
#include "io/file_error.hpp"
#include "io/json_fields.hpp"
#include "io/number_format.hpp"
#include "io/run_files.hpp"
#include "io/symbolic_model_json.hpp"

namespace bomhe::io {

using nlohmann::json;

namespace {

const std::vector<std::string> kModelKeys = {"A",
                                             "B",
                                             "C",
                                             "c",
                                             "Q",
                                             "R",
                                             "P0",
                                             "x0",
                                             "horizon",
                                             "x_lo",
                                             "x_hi",
                                             "w_lo",
                                             "w_hi",
                                             "name",
                                             "description",
                                             "K",
                                             "solver_options"};

void read_bounds(const JsonFields& in, const json& j, const std::string& path, const char* lo_key,
                 const char* hi_key, int n, Vec& lo, Vec& hi, bool noise) {
  const json* jl = in.member(j, lo_key, path);
  const json* jh = in.member(j, hi_key, path);
  if (!jl && !jh) return;
  const double inf = std::numeric_limits<double>::infinity();
  lo = jl ? in.bound_vector(*jl, join_path(path, lo_key), n) : Vec::Constant(n, -inf);
  hi = jh ? in.bound_vector(*jh, join_path(path, hi_key), n) : Vec::Constant(n, inf);
  for (int i = 0; i < n; ++i)
    if (lo[i] > hi[i])
      in.fail(index_path(join_path(path, lo_key), static_cast<std::size_t>(i)),
              "lower bound exceeds the upper bound " + std::string(hi_key) + "[" + std::to_string(i) + "]");
  for (int i = 0; i < n; ++i) {
    if (lo[i] == inf)
      in.fail(index_path(join_path(path, lo_key), static_cast<std::size_t>(i)),
              "a lower bound of +inf leaves no feasible value");
    if (hi[i] == -inf)
      in.fail(index_path(join_path(path, hi_key), static_cast<std::size_t>(i)),
              "an upper bound of -inf leaves no feasible value");
    if (noise && (lo[i] > 0 || hi[i] < 0))
      in.fail(index_path(join_path(path, lo[i] > 0 ? lo_key : hi_key), static_cast<std::size_t>(i)),
              "noise bounds must include 0 (the noise-free prediction must be feasible)");
  }
}

}  // namespace

void estimator_from_json(const json& j, const std::string& file, const std::string& path, int nx, int ny,
                         bool weights_required, ModelFile& out) {
  const JsonFields in(file);
  auto weight = [&](const char* key, int n, Mat& M) {
    const json* jw = in.member(j, key, path);
    if (!jw) {
      if (weights_required)
        in.fail(join_path(path, key), "missing (a covariance of size " + std::to_string(n) + ")");
      return;
    }
    M = in.covariance(*jw, join_path(path, key), n);
  };
  weight("Q", nx, out.mhe.Q);
  weight("R", ny, out.mhe.R);
  if (const json* jp = in.member(j, "P0", path); jp && jp->is_string()) {
    // "diffuse": the large-κ prior of engine/initial_state.hpp, sized from the record it meets.
    if (jp->get<std::string>() != "diffuse")
      in.fail(join_path(path, "P0"),
              "expected a covariance or \"diffuse\", got \"" + jp->get<std::string>() + "\"");
    out.P0_diffuse = true;
  } else {
    weight("P0", nx, out.mhe.P0);
  }
  if (const json* jx = in.member(j, "x0", path))
    out.mhe.x0 = in.vector(*jx, join_path(path, "x0"), nx);
  else if (weights_required)
    out.mhe.x0 = Vec::Zero(nx);
  if (const json* jh = in.member(j, "horizon", path)) {
    const long long N = in.integer(*jh, join_path(path, "horizon"));
    if (N < 1 || N > 1000000)
      in.fail(join_path(path, "horizon"), "must be at least 1, got " + std::to_string(N));
    out.mhe.horizon = static_cast<int>(N);
  }
  read_bounds(in, j, path, "x_lo", "x_hi", nx, out.mhe.bounds.x_lo, out.mhe.bounds.x_hi, false);
  read_bounds(in, j, path, "w_lo", "w_hi", nx, out.mhe.bounds.w_lo, out.mhe.bounds.w_hi, true);
  if (const json* js = in.member(j, "solver_options", path))
    read_solver_options(in, *js, join_path(path, "solver_options"), out.mhe);
}

void read_solver_options(const JsonFields& in, const json& j, const std::string& path, MheOptions& mhe) {
  if (!j.is_object())
    in.fail(path, "expected an object of window solver options by name, e.g. {\"sqp.max_iterations\": 200}");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string field = join_path(path, it.key());
    std::string value;
    if (it->is_boolean())
      value = it->get<bool>() ? "true" : "false";
    else if (it->is_number())
      value = format_number(it->get<double>());
    else if (it->is_string())
      value = it->get<std::string>();
    else
      in.fail(field, "expected a number, true/false or a string");
    try {
      set_solver_option(mhe, it.key(), value);
    } catch (const InvalidInput& e) {
      in.fail(field, e.what());
    }
  }
}

ModelFile model_from_json(const json& j, const std::string& file, const std::string& path,
                          bool weights_required) {
  const JsonFields in(file);
  in.only_keys(j, kModelKeys, path);

  const Mat A = in.matrix(in.required(j, "A", path), join_path(path, "A"));
  const int nx = static_cast<int>(A.rows());
  if (nx == 0) in.fail(join_path(path, "A"), "must have at least one row");
  if (A.cols() != nx)
    in.fail(join_path(path, "A"),
            "must be square, got " + std::to_string(A.rows()) + "x" + std::to_string(A.cols()));

  Mat B(nx, 0);
  if (const json* jb = in.member(j, "B", path); jb && !(jb->is_array() && jb->empty()))
    B = in.matrix(*jb, join_path(path, "B"), nx);
  const Mat C = in.matrix(in.required(j, "C", path), join_path(path, "C"));
  if (C.rows() == 0) in.fail(join_path(path, "C"), "must have at least one row");
  if (C.cols() != nx)
    in.fail(join_path(path, "C"),
            "expected " + std::to_string(nx) + " columns (the size of A), got " + std::to_string(C.cols()));
  const int ny = static_cast<int>(C.rows());
  Vec c;
  if (const json* jc = in.member(j, "c", path)) c = in.vector(*jc, join_path(path, "c"), nx);

  ModelFile out;
  out.model = std::make_shared<const LinearModel>(A, B, C, c);
  estimator_from_json(j, file, path, nx, ny, weights_required, out);
  if (const json* jk = in.member(j, "K", path)) {
    out.K = in.matrix(*jk, join_path(path, "K"), nx);
    if (out.K.cols() != ny)
      in.fail(join_path(path, "K"), "expected " + std::to_string(ny) + " columns (the outputs of C), got " +
                                        std::to_string(out.K.cols()));
  }
  return out;
}

ModelFile parse_model_json(const std::string& text, const std::string& file) {
  return model_file_from_json(parse_json_text(text, file), file);
}

ModelFile model_file_from_json(const json& j, const std::string& file) {
  // A learn-result file carries the learned model under "model".
  if (j.is_object() && !j.contains("A") && j.contains("model")) {
    ModelFile out = model_from_json(j["model"], file, "model");
    // Its free parameters are the learned θ entries (AIC/BIC of bomhe validate).
    const auto names = j.find("theta_names");
    if (names != j.end() && names->is_array()) out.parameters = static_cast<int>(names->size());
    return out;
  }
  return model_from_json(j, file, "");
}

ModelFile read_model_json(const std::string& path) { return parse_model_json(read_text_file(path), path); }

void estimator_to_json(const MheOptions& mhe, json& j) {
  if (mhe.Q.size()) j["Q"] = to_json(mhe.Q);
  if (mhe.R.size()) j["R"] = to_json(mhe.R);
  if (mhe.P0.size()) j["P0"] = to_json(mhe.P0);
  if (mhe.x0.size()) j["x0"] = to_json(mhe.x0);
  j["horizon"] = mhe.horizon;
  if (mhe.bounds.x_lo.size()) {
    j["x_lo"] = bound_to_json(mhe.bounds.x_lo);
    j["x_hi"] = bound_to_json(mhe.bounds.x_hi);
  }
  if (mhe.bounds.w_lo.size()) {
    j["w_lo"] = bound_to_json(mhe.bounds.w_lo);
    j["w_hi"] = bound_to_json(mhe.bounds.w_hi);
  }
  // Only the options set away from their defaults (a file without any reads as before).
  const auto changed = changed_solver_options(mhe);
  if (!changed.empty()) {
    json o = json::object();
    for (const auto& [name, value] : changed) {
      if (value == "true" || value == "false")
        o[name] = value == "true";
      else if (name == "ipopt.mu_strategy")
        o[name] = value;
      else
        o[name] = std::stod(value);
    }
    j["solver_options"] = std::move(o);
  }
}

json model_to_json(const LinearModel& model, const MheOptions& mhe, const Mat& K) {
  json j;
  j["A"] = to_json(model.A());
  if (model.nu() > 0) j["B"] = to_json(model.B());
  j["C"] = to_json(model.C());
  if (!model.c().isZero(0.0)) j["c"] = to_json(model.c());
  if (K.size()) j["K"] = to_json(K);
  estimator_to_json(mhe, j);
  return j;
}

void write_model_json(const std::string& path, const LinearModel& model, const MheOptions& mhe) {
  write_output(path, model_to_json(model, mhe).dump(2) + "\n");
}

AnyModelFile any_model_file_from_json(const json& j, const std::string& text, const std::string& file) {
  AnyModelFile out;
  if (is_symbolic_model_json(j)) {
    SymbolicModelFile s = symbolic_model_from_json(j, text, file);
    out.symbolic = s.model;
    out.model = s.model;
    out.mhe = std::move(s.mhe);
    out.P0_diffuse = s.P0_diffuse;
    return out;
  }
  ModelFile m = model_file_from_json(j, file);
  out.linear = m.model;
  out.model = m.model;
  out.mhe = std::move(m.mhe);
  out.P0_diffuse = m.P0_diffuse;
  out.parameters = m.parameters;
  out.K = m.K;
  return out;
}

AnyModelFile parse_any_model_json(const std::string& text, const std::string& file) {
  return any_model_file_from_json(parse_json_text(text, file), text, file);
}

AnyModelFile read_any_model_json(const std::string& path) {
  return parse_any_model_json(read_text_file(path), path);
}

}  // namespace bomhe::io
