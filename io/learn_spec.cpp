#include "io/learn_spec.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <set>
#include <tuple>

#include "bomhe/engine/canonical_start.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/engine/subspace_start.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "io/atomic_file.hpp"
#include "io/file_error.hpp"
#include "io/json_fields.hpp"
#include "io/model_json.hpp"
#include "io/number_format.hpp"
#include "io/record_checks.hpp"
#include "io/symbolic_model_json.hpp"

namespace bomhe::io {

using nlohmann::json;

namespace {

const std::vector<std::string> kSpecKeys = {"base",
                                            "free",
                                            "bounds",
                                            "free_C",
                                            "offset",
                                            "offset_bounds",
                                            "Q",
                                            "R",
                                            "P0",
                                            "x0",
                                            "horizon",
                                            "budget",
                                            "seed",
                                            "objective",
                                            "refine",
                                            "refine_starts",
                                            "refine_evaluations",
                                            "batch",
                                            "threads",
                                            "initial_points",
                                            "initial_theta",
                                            "xi",
                                            "log_transform",
                                            "bo_strategy",
                                            "mae_states",
                                            "columns",
                                            "refine_method",
                                            "stability_margin",
                                            "allow_unstable",
                                            "learn_noise",
                                            "noise_bounds",
                                            "initial",
                                            "box",
                                            "box_width",
                                            "description"};

std::string directory_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? std::string() : path.substr(0, slash + 1);
}

// [lo, hi] with finite lo <= hi.
std::pair<double, double> interval(const JsonFields& in, const json& j, const std::string& path) {
  if (!j.is_array() || j.size() != 2) in.fail(path, "expected [lo, hi]");
  const double lo = in.number(j[0], index_path(path, 0)), hi = in.number(j[1], index_path(path, 1));
  if (!(lo < hi)) in.fail(path, "needs lo < hi, got [" + j[0].dump() + ", " + j[1].dump() + "]");
  if (!std::isfinite(hi - lo))
    in.fail(path, "the width hi - lo overflows (" + j[0].dump() + ", " + j[1].dump() + ")");
  return {lo, hi};
}

int bounded_int(const JsonFields& in, const json& j, const std::string& path, long long lo, long long hi) {
  const long long v = in.integer(j, path);
  if (v < lo || v > hi)
    in.fail(path,
            "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + std::to_string(v));
  return static_cast<int>(v);
}

// "mae_states": 1-based state numbers, returned 0-based (empty when absent).
std::vector<int> mae_states(const JsonFields& in, const json& j, int nx) {
  std::vector<int> states;
  if (const json* v = in.member(j, "mae_states", "")) {
    if (!v->is_array() || v->empty())
      in.fail("mae_states", "expected a non-empty list of 1-based state numbers");
    for (std::size_t i = 0; i < v->size(); ++i)
      states.push_back(bounded_int(in, (*v)[i], index_path("mae_states", i), 1, nx) - 1);
  }
  return states;
}

// "columns": the record's column names by role (empty map when absent).
ColumnMap column_map(const JsonFields& in, const json& j, const std::string& file) {
  ColumnMap columns;
  if (const json* v = in.member(j, "columns", "")) {
    if (!v->is_object())
      in.fail("columns", "expected an object {\"t\": name, \"u\": [names], \"y\": [names]}");
    in.only_keys(*v, {"t", "u", "y", "x"}, "columns");
    std::string text;
    for (const char* role : {"t", "u", "y", "x"}) {
      const json* r = in.member(*v, role, "columns");
      if (!r) continue;
      const std::string path = join_path("columns", role);
      std::vector<std::string> names;
      if (r->is_string() || std::string(role) == "t") {
        names.push_back(in.string(*r, path));
      } else {
        if (!r->is_array() || r->empty())
          in.fail(path, "expected a column name or a non-empty list of names");
        for (std::size_t i = 0; i < r->size(); ++i) names.push_back(in.string((*r)[i], index_path(path, i)));
      }
      for (const auto& n : names) {
        if (n.empty() || n.find_first_of(",=") != std::string::npos)
          in.fail(path, "column names must be non-empty and contain no ',' or '='");
        text += (text.empty() ? "" : ",") + std::string(role) + "=" + n;
      }
    }
    if (text.empty()) in.fail("columns", "maps no column");
    columns = parse_column_map(text, file + ": field 'columns'");  // InvalidInput naming the field
  }
  return columns;
}

// The search settings both learners share (LearnerBaseOptions): budget, seed, the objective, the
// refinement's starts and budget, batch, threads, the initial design, ξ, the log transform, the BO
// strategy.
void read_search_options(const JsonFields& in, const json& j, LearnerBaseOptions& o) {
  if (const json* v = in.member(j, "budget", "")) o.budget = bounded_int(in, *v, "budget", 1, 100000);
  if (const json* v = in.member(j, "seed", "")) {
    if (!v->is_number_unsigned()) in.fail("seed", "expected a non-negative integer");
    o.seed = v->get<std::uint64_t>();
  }
  if (const json* v = in.member(j, "objective", "")) {
    const std::string s = in.string(*v, "objective");
    if (s == "mhe-cost")
      o.objective = LearnObjective::mhe_cost;
    else if (s == "likelihood")
      o.objective = LearnObjective::likelihood;
    else if (s == "prediction-error")
      o.objective = LearnObjective::prediction_error;
    else if (s == "simulation")
      o.objective = LearnObjective::simulation;
    else
      in.fail(
          "objective",
          "expected \"mhe-cost\", \"likelihood\", \"prediction-error\" or \"simulation\", got \"" + s + "\"");
  }
  if (const json* v = in.member(j, "refine", "")) o.refine = in.boolean(*v, "refine");
  if (const json* v = in.member(j, "refine_starts", ""))
    o.refine_starts = bounded_int(in, *v, "refine_starts", 1, 1000);
  if (const json* v = in.member(j, "refine_evaluations", ""))
    o.refine_evaluations = bounded_int(in, *v, "refine_evaluations", 0, 10000000);
  if (const json* v = in.member(j, "batch", "")) o.batch = bounded_int(in, *v, "batch", 1, kMaxBatch);
  if (const json* v = in.member(j, "threads", "")) o.threads = bounded_int(in, *v, "threads", 1, kMaxThreads);
  if (const json* v = in.member(j, "initial_points", "")) {
    o.initial_points = bounded_int(in, *v, "initial_points", -1, 100000);
    if (o.initial_points == 0) in.fail("initial_points", "must be -1 (automatic) or at least 1");
  }
  if (const json* v = in.member(j, "xi", "")) {
    o.xi = in.number(*v, "xi");
    if (o.xi < 0) in.fail("xi", "must be non-negative");
  }
  if (const json* v = in.member(j, "log_transform", "")) o.log_transform = in.boolean(*v, "log_transform");
  if (const json* v = in.member(j, "bo_strategy", "")) {
    o.bo_strategy = in.string(*v, "bo_strategy");
    const std::vector<std::string> names = bo_strategy_names();
    if (std::find(names.begin(), names.end(), o.bo_strategy) == names.end()) {
      std::string known;
      for (std::size_t i = 0; i < names.size(); ++i)
        known += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + ("\"" + names[i] + "\"");
      in.fail("bo_strategy", "expected " + known + ", got \"" + o.bo_strategy + "\"");
    }
  }
}

}  // namespace

namespace {

// "base" (inline, or a model file relative to the spec) and the estimator's weights: the spec's own,
// else the base's; x0 (default 0) and the horizon.
void read_base(const JsonFields& in, const json& j, const std::string& file, LearnSpec& spec) {
  const json& jb = in.required(j, "base", "");
  ModelFile base;
  if (jb.is_string()) {
    std::string path = jb.get<std::string>();
    if (!path.empty() && path.front() != '/') path = directory_of(file) + path;
    try {
      base = read_model_json(path);
    } catch (const FileError& e) {
      in.fail("base", "cannot read the base model: " + std::string(e.what()));
    }
  } else {
    base = model_from_json(jb, file, "base", false);
  }
  spec.base = base.model;
  const int nx = spec.base->nx(), ny = spec.base->ny();
  MheOptions& mhe = spec.options.mhe;
  mhe = base.mhe;
  auto weight = [&](const char* key, int n, Mat& M) {
    if (const json* jw = in.member(j, key, "")) M = in.covariance(*jw, key, n);
    if (M.size() == 0) in.fail(key, "missing (give it in the spec or in the base model)");
  };
  weight("Q", nx, mhe.Q);
  weight("R", ny, mhe.R);
  weight("P0", nx, mhe.P0);
  if (const json* jx = in.member(j, "x0", "")) mhe.x0 = in.vector(*jx, "x0", nx);
  if (mhe.x0.size() == 0) mhe.x0 = Vec::Zero(nx);
  if (const json* jh = in.member(j, "horizon", "")) mhe.horizon = bounded_int(in, *jh, "horizon", 1, 1000000);
}

// One entry of a "free" list ("free[i]"), 0-based.
FreeEntry read_free_entry(const JsonFields& in, const json& je, const std::string& p, const LearnSpec& spec,
                          bool have_bounds) {
  const int nx = spec.base->nx(), nu = spec.base->nu(), ny = spec.base->ny();
  in.only_keys(je, {"matrix", "row", "col", "lo", "hi"}, p);
  const std::string m = in.string(in.required(je, "matrix", p), p + ".matrix");
  if (m != "A" && m != "B" && m != "C" && m != "c")
    in.fail(p + ".matrix", "expected \"A\", \"B\", \"C\" or \"c\", got \"" + m + "\"");
  const char mat = m[0];
  const int rows = mat == 'C' ? ny : nx;
  const int cols = mat == 'A' || mat == 'C' ? nx : mat == 'B' ? nu : 1;
  if (cols == 0) in.fail(p + ".matrix", "the base model has no input, so B has no entries");
  FreeEntry e;
  e.matrix = mat;
  e.row = bounded_int(in, in.required(je, "row", p), p + ".row", 1, rows) - 1;
  if (mat == 'c') {
    if (const json* jc = in.member(je, "col", p)) e.col = bounded_int(in, *jc, p + ".col", 1, 1) - 1;
  } else {
    e.col = bounded_int(in, in.required(je, "col", p), p + ".col", 1, cols) - 1;
  }
  const json* jl = in.member(je, "lo", p);
  const json* jh = in.member(je, "hi", p);
  if ((!jl || !jh) && !have_bounds) in.fail(p, "needs lo and hi (or a spec-wide \"bounds\")");
  e.lo = jl ? in.number(*jl, p + ".lo") : spec.lo;
  e.hi = jh ? in.number(*jh, p + ".hi") : spec.hi;
  if (!(e.lo < e.hi)) in.fail(p, "needs lo < hi");
  if (!std::isfinite(e.hi - e.lo)) in.fail(p, "the width hi - lo overflows");
  return e;
}

// "bounds", "free_C", "offset", "offset_bounds" and "free": a named set or a list of entries.
void read_free(const JsonFields& in, const json& j, LearnSpec& spec) {
  if (const json* jr = in.member(j, "bounds", "")) std::tie(spec.lo, spec.hi) = interval(in, *jr, "bounds");
  const bool have_bounds = in.member(j, "bounds", "") != nullptr;
  if (const json* jc = in.member(j, "free_C", "")) spec.free_C = in.boolean(*jc, "free_C");
  if (const json* jo = in.member(j, "offset", "")) spec.offset = in.boolean(*jo, "offset");
  if (const json* jo = in.member(j, "offset_bounds", ""))
    std::tie(spec.offset_lo, spec.offset_hi) = interval(in, *jo, "offset_bounds");
  const json& jf = in.required(j, "free", "");
  if (jf.is_string()) {
    const std::string s = jf.get<std::string>();
    if (s == "nonzeros_of_A")
      spec.free_set = FreeSet::nonzeros_of_A;
    else if (s == "all")
      spec.free_set = FreeSet::all;
    else if (s == "observable-canonical")
      spec.free_set = FreeSet::observable_canonical;
    else
      in.fail("free",
              "expected \"nonzeros_of_A\", \"all\", \"observable-canonical\" or a list of entries, got \"" +
                  s + "\"");
    if (spec.free_set == FreeSet::observable_canonical) {
      if (!have_bounds) spec.box_around_initial = true;  // the base's canonical form: after "initial"
    } else if (!have_bounds) {
      in.fail("bounds", "missing (required with \"free\": \"" + s + "\")");
    }
    if (spec.free_C && spec.free_set != FreeSet::all)
      in.fail("free_C", "only meaningful with \"free\": \"all\"");
  } else if (jf.is_array()) {
    if (jf.empty()) in.fail("free", "no free entries");
    std::set<std::tuple<char, int, int>> seen;
    for (std::size_t i = 0; i < jf.size(); ++i) {
      const std::string p = index_path("free", i);
      const FreeEntry e = read_free_entry(in, jf[i], p, spec, have_bounds);
      if (!seen.emplace(e.matrix, e.row, e.col).second) in.fail(p, "entry listed twice");
      if (spec.offset && e.matrix == 'c') in.fail(p, "offset entries are already free with \"offset\": true");
      spec.free.push_back(e);
    }
  } else {
    in.fail("free", "expected \"nonzeros_of_A\", \"all\", \"observable-canonical\" or a list of entries");
  }
}

// "box", "box_width" and "initial".
void read_box_and_initial(const JsonFields& in, const json& j, LearnSpec& spec) {
  if (const json* v = in.member(j, "box", "")) {
    const std::string s = in.string(*v, "box");
    if (s == "around-initial")
      spec.box_around_initial = true;
    else if (s != "given")
      in.fail("box", "expected \"given\" or \"around-initial\", got \"" + s + "\"");
  }
  if (const json* v = in.member(j, "box_width", "")) {
    spec.box_width = in.number(*v, "box_width");
    spec.box_width_given = true;
    if (!(spec.box_width > 0.0)) in.fail("box_width", "must be positive");
  }
  if (const json* v = in.member(j, "initial", "")) {
    const std::string s = in.string(*v, "initial");
    if (s == "base") {
      spec.initial_base = true;
    } else if (s == "subspace") {
      spec.initial_base = spec.initial_subspace = true;
      if (spec.free_set != FreeSet::observable_canonical)
        in.fail("initial",
                "\"subspace\" needs \"free\": \"observable-canonical\" (the identified model's states "
                "have coordinates of their own; the canonical form makes them comparable)");
    } else if (s != "none") {
      in.fail("initial", "expected \"none\", \"base\" or \"subspace\", got \"" + s + "\"");
    }
  }
}

// The run's start in canonical form (engine/canonical_start.hpp) replaces the base.
void use_canonical_start(const CanonicalStart& start, LearnSpec& spec) {
  spec.base = start.base;
  spec.canonical_free_A = start.free_A;
  spec.canonical_indices = start.indices;
}

// The linear learner's own settings: "learn_noise", "noise_bounds", "refine_method",
// "stability_margin", "allow_unstable".
void read_linear_options(const JsonFields& in, const json& j, LearnSpec& spec) {
  if (const json* v = in.member(j, "learn_noise", "")) spec.learn_noise = in.boolean(*v, "learn_noise");
  if (const json* v = in.member(j, "noise_bounds", "")) {
    std::tie(spec.noise_lo, spec.noise_hi) = interval(in, *v, "noise_bounds");
    spec.noise_bounds_given = true;
  }
  LearnerOptions& o = spec.options;
  read_search_options(in, j, o);
  if (const json* v = in.member(j, "refine_method", "")) {
    const std::string s = in.string(*v, "refine_method");
    if (s == "lbfgs")
      o.refine_method = RefineMethod::lbfgs;
    else if (s == "bobyqa")
      o.refine_method = RefineMethod::bobyqa;
    else
      in.fail("refine_method", "expected \"lbfgs\" or \"bobyqa\", got \"" + s + "\"");
  }
  if (const json* v = in.member(j, "stability_margin", "")) {
    o.stability_margin = in.number(*v, "stability_margin");
    if (!(o.stability_margin >= 0.0 && o.stability_margin < 1.0))
      in.fail("stability_margin", "must be in [0, 1)");
  }
  if (const json* v = in.member(j, "allow_unstable", "")) o.allow_unstable = in.boolean(*v, "allow_unstable");
  if (spec.learn_noise && o.objective != LearnObjective::likelihood)
    in.fail("learn_noise", "needs \"objective\": \"likelihood\" (J(θ) only decreases as the variances grow)");
}

// The number of free entries the spec describes (make_parametrization's, before it is built).
int free_count(const LearnSpec& spec) {
  const int nx = spec.base->nx(), nu = spec.base->nu(), ny = spec.base->ny();
  int d = static_cast<int>(spec.free.size());
  if (spec.free_set == FreeSet::nonzeros_of_A) d = static_cast<int>((spec.base->A().array() != 0.0).count());
  if (spec.free_set == FreeSet::all) d = nx * nx + nx * nu + (spec.free_C ? ny * nx : 0);
  if (spec.free_set == FreeSet::observable_canonical) {
    d = static_cast<int>(spec.canonical_free_A.size()) + nx * nu;
    for (int i = 0; i < ny; ++i)
      if (spec.canonical_indices[static_cast<std::size_t>(i)] == 0)
        d += static_cast<int>((spec.base->C().row(i).array() != 0.0).count());
  }
  if (spec.offset) d += nx;
  if (spec.learn_noise) d += nx + ny;
  if (spec.options.objective == LearnObjective::prediction_error) d += nx * ny;  // K
  return d;
}

// "initial_theta": the listed points, one number per free entry.
void read_initial_theta(const JsonFields& in, const json& j, LearnSpec& spec) {
  const json* v = in.member(j, "initial_theta", "");
  if (!v) return;
  if (spec.initial_subspace)
    in.fail("initial_theta",
            "not with \"initial\": \"subspace\" (the identified model is the first point, and its "
            "canonical form, known only after identification, fixes the layout of θ)");
  const Mat T = in.matrix(*v, "initial_theta");
  const int d = free_count(spec);
  if (T.cols() != d)
    in.fail("initial_theta", "each point needs " + std::to_string(d) + " numbers (one per free entry), got " +
                                 std::to_string(T.cols()));
  for (Eigen::Index i = 0; i < T.rows(); ++i) spec.options.initial_theta.push_back(T.row(i).transpose());
}

}  // namespace

LearnSpec parse_learn_spec(const std::string& text, const std::string& file) {
  const json j = parse_json_text(text, file);
  const JsonFields in(file);
  in.only_keys(j, kSpecKeys, "");
  LearnSpec spec;
  read_base(in, j, file, spec);
  read_free(in, j, spec);
  read_box_and_initial(in, j, spec);
  // "observable-canonical": the base in canonical form, Q, P0, x0 with it. With "initial": "subspace"
  // the base gives only the order and the shapes (the identified model replaces it and is put in
  // canonical form, prepare_learn), so it is not converted and need not be observable.
  if (spec.free_set == FreeSet::observable_canonical && !spec.initial_subspace) {
    try {
      use_canonical_start(canonical_start(*spec.base, spec.options.mhe), spec);
    } catch (const InvalidInput& e) {
      in.fail("free", e.what());
    }
  }
  read_linear_options(in, j, spec);
  // The error objectives search by Levenberg–Marquardt under the stability constraints, which bound
  // the model; their default box only keeps it finite.
  const LearnObjective objective = spec.options.objective;
  if (!spec.box_width_given &&
      (objective == LearnObjective::prediction_error || objective == LearnObjective::simulation))
    spec.box_width = 100.0;
  read_initial_theta(in, j, spec);
  spec.mae_states = mae_states(in, j, spec.base->nx());
  spec.columns = column_map(in, j, file);
  return spec;
}

LearnSpec read_learn_spec(const std::string& path) { return parse_learn_spec(read_text_file(path), path); }

namespace {

const std::vector<std::string> kGreyBoxKeys = {"system",
                                               "model",
                                               "solver_options",
                                               "free",
                                               "Q",
                                               "R",
                                               "P0",
                                               "x0",
                                               "horizon",
                                               "state_bounds",
                                               "budget",
                                               "seed",
                                               "refine",
                                               "refine_starts",
                                               "refine_evaluations",
                                               "batch",
                                               "threads",
                                               "initial_points",
                                               "initial_theta",
                                               "xi",
                                               "log_transform",
                                               "bo_strategy",
                                               "hessian_step",
                                               "mae_states",
                                               "columns",
                                               "description",
                                               "objective"};

std::string names_list(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

}  // namespace

ModelFamily grey_box_family(const JsonFields& in, const std::string& system) {
  if (system == "reactor") return reactor_family();
  in.fail("system", "no grey-box (parametrised) form of \"" + system + "\"; known: \"reactor\"");
}

void check_grey_box_learn(const GreyBoxSpec& spec, const Record& record, const std::string& record_file,
                          const std::string& file) {
  const std::shared_ptr<const Model> nominal = spec.family.model(spec.family.nominal);
  check_record_fits(record, record_file, *nominal,
                    file + (spec.symbolic ? " (model " : " (system ") + spec.system + ")");
  if (!record.y.array().isFinite().any())
    throw InvalidInput(record_file + ": no observed output (every y is missing); learn needs measurements");
  check_horizon(spec.options.mhe.horizon, record, file);
  const std::vector<Vec>& initial = spec.options.initial_theta;
  for (std::size_t p = 0; p < initial.size(); ++p)
    for (std::size_t i = 0; i < spec.free.size() && i < static_cast<std::size_t>(initial[p].size()); ++i) {
      const double v = initial[p][static_cast<Eigen::Index>(i)];
      if (!(v >= spec.free[i].lo && v <= spec.free[i].hi))
        throw FileError(file, 0, index_path(index_path("initial_theta", p), i),
                        spec.free[i].name + " = " + format_number(v) + " lies outside its box [" +
                            format_number(spec.free[i].lo) + ", " + format_number(spec.free[i].hi) + "]");
    }
}

GreyBoxParametrization GreyBoxSpec::parametrization() const { return GreyBoxParametrization(family, free); }

bool is_grey_box_spec(const std::string& text) {
  const json j = json::parse(text, nullptr, false);
  return j.is_object() && (j.contains("system") || j.contains("model"));
}

namespace {

// "model": a symbolic model file (a path relative to the spec's directory, or the file's object inline).
SymbolicModelFile grey_box_symbolic_model(const JsonFields& in, const json& j, const std::string& text,
                                          const std::string& file) {
  const json& jm = j.at("model");
  if (jm.is_string()) {
    std::string path = jm.get<std::string>();
    if (!path.empty() && path.front() != '/') path = directory_of(file) + path;
    try {
      return parse_symbolic_model_json(read_text_file(path), path);
    } catch (const FileError& e) {
      in.fail("model", "cannot read the symbolic model: " + std::string(e.what()));
    }
  }
  if (!is_symbolic_model_json(jm))
    in.fail("model", "expected the path of a symbolic model file or its object (\"format\": \"" +
                         std::string(kSymbolicModelFormat) + "\")");
  // The object's own text: the order of its "parameters" and "definitions" is read from it. The
  // spec's estimator settings complete an inline model that has none (a Python SymbolicModel's).
  nlohmann::ordered_json own = nlohmann::ordered_json::parse(text).at("model");
  for (const char* key : {"Q", "R", "P0", "x0", "horizon"})
    if (!own.contains(key) && j.contains(key)) own[key] = nlohmann::ordered_json::parse(j.at(key).dump());
  try {
    return symbolic_model_from_json(json::parse(own.dump()), own.dump(), file);
  } catch (const FileError& e) {
    in.fail("model", e.what());
  }
}

// The family's name for a symbolic model: the file's stem ("plant" for "models/plant.json"), else "model".
std::string model_family_name(const json& j) {
  const json& jm = j.at("model");
  if (!jm.is_string()) return "model";
  std::string name = jm.get<std::string>();
  if (const auto slash = name.find_last_of('/'); slash != std::string::npos) name = name.substr(slash + 1);
  if (name.size() > 5 && name.compare(name.size() - 5, 5, ".json") == 0) name.resize(name.size() - 5);
  return name.empty() ? std::string("model") : name;
}

}  // namespace

GreyBoxSpec parse_grey_box_spec(const std::string& text, const std::string& file) {
  const json j = parse_json_text(text, file);
  const JsonFields in(file);
  in.only_keys(j, kGreyBoxKeys, "");
  GreyBoxSpec spec;
  const bool symbolic = j.contains("model");
  if (symbolic && j.contains("system"))
    in.fail("model",
            "give either \"system\" (a built-in system) or \"model\" (a symbolic model file), not both");
  MheOptions defaults;
  int nx = 0, ny = 0;
  if (symbolic) {
    SymbolicModelFile mf = grey_box_symbolic_model(in, j, text, file);
    spec.system = model_family_name(j);
    spec.symbolic = mf.model;
    spec.family = symbolic_model_family(mf.model, spec.system);
    if (spec.family.parameters() == 0)
      in.fail("model", "the symbolic model has no \"parameters\": nothing to learn");
    defaults = mf.mhe;
    if (mf.P0_diffuse) defaults.P0.resize(0, 0);
    nx = mf.model->nx();
    ny = mf.model->ny();
  } else {
    spec.system = in.string(in.required(j, "system", ""), "system");
    spec.family = grey_box_family(in, spec.system);
    const ReferenceSystem sys = reference_system(spec.system);
    nx = sys.model->nx();
    ny = sys.model->ny();
    defaults = estimator_options(sys);
  }
  const ModelFamily& family = spec.family;
  const std::string what = symbolic ? "the model" : spec.system;

  const json& jf = in.required(j, "free", "");
  if (!jf.is_object() || jf.empty())
    in.fail("free", "expected an object of free constants and their boxes, e.g. {\"" +
                        family.parameter_names[0] +
                        "\": [lo, hi]} (names: " + names_list(family.parameter_names) + ")");
  for (auto it = jf.begin(); it != jf.end(); ++it)
    if (std::find(family.parameter_names.begin(), family.parameter_names.end(), it.key()) ==
        family.parameter_names.end())
      in.fail(join_path("free", it.key()),
              "not a constant of " + what + " (valid names: " + names_list(family.parameter_names) + ")");
  for (const std::string& name : family.parameter_names) {  // θ in the family's order
    const json* box = in.member(jf, name, "free");
    if (!box) continue;
    FreeParameter f;
    f.name = name;
    std::tie(f.lo, f.hi) = interval(in, *box, join_path("free", name));
    spec.free.push_back(f);
  }

  GreyBoxOptions& o = spec.options;
  MheOptions& mhe = o.mhe;
  mhe = defaults;
  if (const json* v = in.member(j, "Q", "")) mhe.Q = in.covariance(*v, "Q", nx);
  if (const json* v = in.member(j, "R", "")) mhe.R = in.covariance(*v, "R", ny);
  if (const json* v = in.member(j, "P0", "")) mhe.P0 = in.covariance(*v, "P0", nx);
  for (const char* key : {"Q", "R", "P0"}) {
    const Mat& M = key[0] == 'Q' ? mhe.Q : key[0] == 'R' ? mhe.R : mhe.P0;
    if (M.size() == 0) in.fail(key, "missing (give it in the spec or in the model file; P0 as a covariance)");
  }
  if (const json* v = in.member(j, "x0", "")) mhe.x0 = in.vector(*v, "x0", nx);
  if (mhe.x0.size() == 0) mhe.x0 = Vec::Zero(nx);
  if (const json* v = in.member(j, "horizon", "")) mhe.horizon = bounded_int(in, *v, "horizon", 1, 1000000);
  if (const json* v = in.member(j, "state_bounds", ""))
    if (!in.boolean(*v, "state_bounds")) mhe.bounds = Bounds();
  if (const json* v = in.member(j, "solver_options", "")) read_solver_options(in, *v, "solver_options", mhe);

  read_search_options(in, j, o);
  if (o.objective == LearnObjective::prediction_error || o.objective == LearnObjective::simulation)
    in.fail("objective", "grey-box learning takes \"mhe-cost\" or \"likelihood\"");
  if (const json* v = in.member(j, "hessian_step", "")) {
    o.hessian_step = in.number(*v, "hessian_step");
    if (!(o.hessian_step > 0.0 && o.hessian_step <= 0.1))
      in.fail("hessian_step", "must be in (0, 0.1] (a fraction of each box width)");
  }
  if (const json* v = in.member(j, "initial_theta", "")) {
    const Mat T = in.matrix(*v, "initial_theta");
    if (T.cols() != static_cast<Eigen::Index>(spec.free.size()))
      in.fail("initial_theta", "each point needs " + std::to_string(spec.free.size()) +
                                   " numbers (the free constants in the order " +
                                   names_list(family.parameter_names) + "), got " + std::to_string(T.cols()));
    for (Eigen::Index i = 0; i < T.rows(); ++i) o.initial_theta.push_back(T.row(i).transpose());
  }
  spec.mae_states = mae_states(in, j, nx);
  spec.columns = column_map(in, j, file);
  return spec;
}

namespace {

// "initial": "subspace": the model identify_learner_start chooses (engine/subspace_start.hpp)
// replaces the base, in observable canonical form, with its Q, R, x0 (estimated for this record, not
// carried over) and steady-state prediction covariance P0 (engine/canonical_start.hpp).
// The predictor gain of the base's Q, R (S = 0): K = A P Cᵀ (C P Cᵀ + R)⁻¹, P the steady-state prediction
// covariance; zero when Q, R are not given or the Riccati recursion does not converge.
Mat steady_state_gain(const LinearModel& base, const MheOptions& mhe) {
  const int nx = base.nx(), ny = base.ny();
  if (mhe.Q.rows() != nx || mhe.R.rows() != ny) return Mat::Zero(nx, ny);
  try {
    const Mat P = steady_state_prediction_covariance(base.A(), base.C(), mhe.Q, mhe.R, Mat::Zero(nx, ny));
    const Mat S = base.C() * P * base.C().transpose() + mhe.R;
    const Mat K = S.ldlt().solve(base.C() * P * base.A().transpose()).transpose();  // S symmetric
    return K.allFinite() ? K : Mat::Zero(nx, ny);
  } catch (const InvalidInput&) {
    return Mat::Zero(nx, ny);
  }
}

std::vector<std::string> start_from_subspace(LearnSpec& spec, const Record& record) {
  SubspaceStart start = identify_learner_start(record, spec.base->nx(), spec.offset, spec.options);
  const CanonicalStart canonical = canonical_start(start.model, spec.options.mhe);
  use_canonical_start(canonical, spec);
  spec.options.gain = canonical.K;  // the identified Kalman gain, S included
  return std::move(start.notes);
}

}  // namespace

LearnSetup prepare_learn(LearnSpec& spec, const Record& record, const std::string& file) {
  std::vector<std::string> notes;
  // Before the options are copied: the identified model brings its own Q, R, P0 and x0.
  if (spec.initial_subspace) notes = start_from_subspace(spec, record);
  if (spec.options.objective == LearnObjective::prediction_error && spec.options.gain.size() == 0)
    spec.options.gain = steady_state_gain(*spec.base, spec.options.mhe);
  LearnerOptions options = spec.options;
  const JsonFields in(file);
  if (spec.free_set == FreeSet::nonzeros_of_A && (spec.base->A().array() != 0.0).count() == 0)
    in.fail("free",
            "\"nonzeros_of_A\" frees nothing: the base model's A has no non-zero entry (list the "
            "entries, or use \"all\")");
  ModelParametrization param = make_parametrization(spec);
  for (std::size_t p = 0; p < options.initial_theta.size(); ++p) {
    const Vec& theta = options.initial_theta[p];
    for (int i = 0; i < param.dimension() && i < theta.size(); ++i)
      if (!(theta[i] >= param.lower()[i] && theta[i] <= param.upper()[i]))
        in.fail(index_path(index_path("initial_theta", p), static_cast<std::size_t>(i)),
                param.describe(i) + " = " + format_number(theta[i]) + " lies outside its box [" +
                    format_number(param.lower()[i]) + ", " + format_number(param.upper()[i]) + "]");
  }
  add_initial_design(spec, param, options);
  return {std::move(param), std::move(options), std::move(notes)};
}

}  // namespace bomhe::io
