#include "bomhe/models/symbolic_model.hpp"

#include <cmath>
#include <cstdio>
#include <iomanip>
#include <set>
#include <sstream>
#include <unordered_map>
#include <unordered_set>

#include "bomhe/models/expression_parser.hpp"
#include "bomhe/models/expression_tape.hpp"

namespace bomhe {

using symbolic::ExpressionGraph;
using symbolic::ExpressionTape;
using symbolic::Id;
using symbolic::Node;
using symbolic::Op;

SymbolicModelError::SymbolicModelError(std::string field, int column, std::string problem)
    : InvalidInput(field + ": " + (column > 0 ? "column " + std::to_string(column) + ": " : std::string()) +
                   problem),
      field_(std::move(field)),
      column_(column),
      problem_(std::move(problem)) {}

namespace {

std::string indexed(const std::string& field, std::size_t i) { return field + "[" + std::to_string(i) + "]"; }

// Every declared name: valid, not a function, used once across states, inputs, outputs, parameters
// and definitions. Counts and the integrator settings.
void check_declarations(const std::vector<std::string>& states, const std::vector<std::string>& inputs,
                        const std::vector<std::string>& outputs, const std::vector<std::string>& parameters,
                        const std::vector<std::string>& definitions, bool continuous, std::size_t dynamics,
                        std::size_t output, double sample_time, int steps) {
  std::unordered_map<std::string, std::string> seen;  // name -> the field that declared it
  auto declare = [&](const std::string& name, const std::string& field) {
    if (name.empty()) throw SymbolicModelError(field, 0, "empty name");
    if (symbolic::is_function_name(name))
      throw SymbolicModelError(field, 0, "\"" + name + "\" is the name of a function; choose another name");
    if (!symbolic::is_valid_name(name))
      throw SymbolicModelError(
          field, 0,
          "\"" + name + "\" is not a valid name (letters, digits and _, not starting with a digit)");
    const auto [it, fresh] = seen.emplace(name, field);
    if (!fresh)
      throw SymbolicModelError(field, 0, "duplicate name \"" + name + "\" (also " + it->second + ")");
  };
  for (std::size_t i = 0; i < states.size(); ++i) declare(states[i], indexed("states", i));
  for (std::size_t i = 0; i < inputs.size(); ++i) declare(inputs[i], indexed("inputs", i));
  for (std::size_t i = 0; i < outputs.size(); ++i) declare(outputs[i], indexed("outputs", i));
  for (const auto& p : parameters) declare(p, "parameters." + p);
  for (const auto& d : definitions) declare(d, "definitions." + d);
  if (states.empty()) throw SymbolicModelError("states", 0, "at least one state is needed");
  if (outputs.empty()) throw SymbolicModelError("outputs", 0, "at least one output is needed");
  const char* dyn = continuous ? "ode" : "step";
  if (dynamics != states.size())
    throw SymbolicModelError(dyn, 0,
                             std::to_string(dynamics) + " expressions for " + std::to_string(states.size()) +
                                 " states (one per state, in the order of \"states\")");
  if (output != outputs.size())
    throw SymbolicModelError("output", 0,
                             std::to_string(output) + " expressions for " + std::to_string(outputs.size()) +
                                 " outputs (one per name in \"outputs\")");
  if (continuous && !(std::isfinite(sample_time) && sample_time > 0.0))
    throw SymbolicModelError("sample_time", 0,
                             "a continuous-time model (\"ode\") needs a positive finite sample time");
  if (!continuous && !std::isnan(sample_time) && !(std::isfinite(sample_time) && sample_time > 0.0))
    throw SymbolicModelError("sample_time", 0, "must be positive and finite");
  if (steps < 1 || steps > kMaxIntegratorSteps)
    throw SymbolicModelError(
        "integrator.steps", 0,
        "must be in 1.." + std::to_string(kMaxIntegratorSteps) + ", got " + std::to_string(steps));
}

std::string dynamics_field(bool continuous) { return continuous ? "ode" : "step"; }

}  // namespace

SymbolicSystem parse_symbolic_model(const SymbolicModelText& t) {
  std::vector<std::string> pnames, dnames;
  for (const auto& p : t.parameters) pnames.push_back(p.first);
  for (const auto& d : t.definitions) dnames.push_back(d.first);
  check_declarations(t.states, t.inputs, t.outputs, pnames, dnames, t.continuous, t.dynamics.size(),
                     t.output.size(), t.sample_time, t.integrator_steps);
  for (const auto& [name, value] : t.parameters)
    if (!std::isfinite(value)) throw SymbolicModelError("parameters." + name, 0, "not a finite number");

  auto g = std::make_shared<ExpressionGraph>();
  enum class Kind { state, input, output, parameter, definition, later_definition };
  struct Entry {
    Kind kind;
    Id id;
  };
  std::unordered_map<std::string, Entry> scope;
  for (const auto& s : t.states) scope[s] = {Kind::state, g->variable(s)};
  for (const auto& s : t.inputs) scope[s] = {Kind::input, g->variable(s)};
  for (const auto& s : t.outputs) scope[s] = {Kind::output, -1};
  for (const auto& p : t.parameters) scope[p.first] = {Kind::parameter, g->variable(p.first)};
  for (const auto& d : t.definitions) scope[d.first] = {Kind::later_definition, -1};
  std::unordered_set<std::string> input_names(t.inputs.begin(), t.inputs.end());
  auto on_input = [&](Id id) {
    return g->depends_on(id, [&](int var) { return input_names.count(g->variable_name(var)) > 0; });
  };

  auto parse = [&](const std::string& text, const std::string& field, bool output) {
    const symbolic::NameLookup lookup = [&](const std::string& name, std::string& why) -> Id {
      const auto it = scope.find(name);
      if (it == scope.end()) return -1;
      const Entry& e = it->second;
      switch (e.kind) {
        case Kind::output:
          why = "\"" + name +
                "\" is an output name; expressions use states, inputs, parameters and definitions";
          return -1;
        case Kind::later_definition:
          why = "\"" + name + "\" is defined later (definitions are evaluated in order)";
          return -1;
        case Kind::input:
          if (output) {
            why = "\"" + name + "\" is an input; outputs depend on the states and parameters only";
            return -1;
          }
          return e.id;
        case Kind::definition:
          if (output && on_input(e.id)) {
            why = "\"" + name + "\" depends on an input; outputs depend on the states and parameters only";
            return -1;
          }
          return e.id;
        default:
          return e.id;
      }
    };
    try {
      return symbolic::parse_expression(text, *g, lookup);
    } catch (const symbolic::ExpressionError& e) {
      throw SymbolicModelError(field, e.column(), e.problem());
    } catch (const symbolic::GraphTooLarge& e) {
      throw SymbolicModelError(field, 0, e.what());
    }
  };

  SymbolicSystem s;
  s.states = t.states;
  s.inputs = t.inputs;
  s.outputs = t.outputs;
  s.parameter_names = pnames;
  s.parameter_values.resize(static_cast<Eigen::Index>(t.parameters.size()));
  for (std::size_t i = 0; i < t.parameters.size(); ++i)
    s.parameter_values[static_cast<Eigen::Index>(i)] = t.parameters[i].second;
  for (const auto& [name, text] : t.definitions) {
    const Id id = parse(text, "definitions." + name, false);
    scope[name] = {Kind::definition, id};
    s.definitions.push_back({name, id});
  }
  const std::string dyn = dynamics_field(t.continuous);
  for (std::size_t i = 0; i < t.dynamics.size(); ++i)
    s.dynamics.push_back(parse(t.dynamics[i], indexed(dyn, i), false));
  for (std::size_t i = 0; i < t.output.size(); ++i)
    s.output.push_back(parse(t.output[i], indexed("output", i), true));
  s.continuous = t.continuous;
  s.sample_time = t.sample_time;
  s.integrator_steps = t.integrator_steps;
  s.graph = std::move(g);
  return s;
}

// ---- compilation -------------------------------------------------------------------------------

struct SymbolicModel::Compiled {
  SymbolicSystem system;  // in the model's own graph
  std::shared_ptr<ExpressionGraph> graph;
  std::vector<Id> x, u, p, lambda, mu;
  ExpressionTape f, h, fj, hj, fh, hh;
};

namespace {

// The classical RK4 map over one sample, unrolled: the arithmetic of rk4_integrate_into (rk4.hpp)
// operation for operation, so the built-in systems and their symbolic files agree to the last bit.
std::vector<Id> rk4_unrolled(ExpressionGraph& g, const std::vector<Id>& x_vars, const std::vector<Id>& rhs,
                             double dt, int steps) {
  const std::size_t n = x_vars.size();
  const double h = dt / steps;
  const Id half = g.constant(0.5 * h), full = g.constant(h), sixth = g.constant(h / 6.0),
           two = g.constant(2.0);
  auto rhs_at = [&](const std::vector<Id>& point) {
    std::unordered_map<Id, Id> at;
    for (std::size_t i = 0; i < n; ++i) at.emplace(x_vars[i], point[i]);
    return g.substitute(rhs, at);
  };
  auto shifted = [&](const std::vector<Id>& x, Id c, const std::vector<Id>& k) {
    std::vector<Id> p(n);
    for (std::size_t i = 0; i < n; ++i) p[i] = g.add(x[i], g.mul(c, k[i]));
    return p;
  };
  std::vector<Id> x = x_vars;
  for (int m = 0; m < steps; ++m) {
    const std::vector<Id> k1 = rhs_at(x);
    const std::vector<Id> k2 = rhs_at(shifted(x, half, k1));
    const std::vector<Id> k3 = rhs_at(shifted(x, half, k2));
    const std::vector<Id> k4 = rhs_at(shifted(x, full, k3));
    for (std::size_t i = 0; i < n; ++i)
      x[i] =
          g.add(x[i], g.mul(sixth, g.add(g.add(g.add(k1[i], g.mul(two, k2[i])), g.mul(two, k3[i])), k4[i])));
  }
  return x;
}

// Column-major ∂F/∂v (|F| x |v|).
std::vector<Id> jacobian(ExpressionGraph& g, const std::vector<Id>& F, const std::vector<Id>& v) {
  std::vector<Id> J(F.size() * v.size());
  for (std::size_t j = 0; j < v.size(); ++j)
    for (std::size_t i = 0; i < F.size(); ++i) J[i + j * F.size()] = g.derivative(F[i], v[j]);
  return J;
}

// Column-major ∇²(Σ w_i F_i) over v: the gradient by reverse accumulation, then each of its entries
// differentiated forward, for the lower triangle; the upper triangle repeats it.
std::vector<Id> contracted_hessian(ExpressionGraph& g, const std::vector<Id>& F, const std::vector<Id>& w,
                                   const std::vector<Id>& v) {
  Id L = g.constant(0.0);
  for (std::size_t i = 0; i < F.size(); ++i) L = g.add(L, g.mul(w[i], F[i]));
  const std::vector<Id> grad = g.gradient(L, v);
  const std::size_t n = v.size();
  std::vector<Id> H(n * n);
  for (std::size_t r = 0; r < n; ++r)
    for (std::size_t c = 0; c <= r; ++c) H[r + c * n] = H[c + r * n] = g.derivative(grad[r], v[c]);
  return H;
}

void check_system(const SymbolicSystem& s) {
  std::vector<std::string> dnames;
  for (const auto& d : s.definitions) dnames.push_back(d.first);
  check_declarations(s.states, s.inputs, s.outputs, s.parameter_names, dnames, s.continuous,
                     s.dynamics.size(), s.output.size(), s.sample_time, s.integrator_steps);
  if (s.parameter_values.size() != static_cast<Eigen::Index>(s.parameter_names.size()))
    throw SymbolicModelError("parameters", 0, "one value per parameter name is needed");
  for (std::size_t i = 0; i < s.parameter_names.size(); ++i)
    if (!std::isfinite(s.parameter_values[static_cast<Eigen::Index>(i)]))
      throw SymbolicModelError("parameters." + s.parameter_names[i], 0, "not a finite number");
  if (!s.graph) throw SymbolicModelError("graph", 0, "missing");
  const ExpressionGraph& g = *s.graph;
  std::unordered_map<std::string, bool> known;  // name -> is an input
  for (const auto& n : s.states) known[n] = false;
  for (const auto& n : s.inputs) known[n] = true;
  for (const auto& n : s.parameter_names) known[n] = false;
  auto check = [&](Id root, const std::string& field, bool output) {
    if (root < 0 || root >= g.size()) throw SymbolicModelError(field, 0, "not a node of the graph");
    for (Id n : g.postorder({root})) {
      const Node& nd = g.node(n);
      if (nd.op != Op::variable) continue;
      const std::string& name = g.variable_name(nd.a);
      const auto it = known.find(name);
      if (it == known.end()) throw SymbolicModelError(field, 0, "unknown name \"" + name + "\"");
      if (output && it->second)
        throw SymbolicModelError(
            field, 0,
            "depends on the input \"" + name + "\"; outputs depend on the states and parameters only");
    }
  };
  const std::string dyn = dynamics_field(s.continuous);
  for (std::size_t i = 0; i < s.dynamics.size(); ++i) check(s.dynamics[i], indexed(dyn, i), false);
  for (std::size_t i = 0; i < s.output.size(); ++i) check(s.output[i], indexed("output", i), true);
  for (const auto& [name, id] : s.definitions) check(id, "definitions." + name, false);
}

}  // namespace

SymbolicModel::SymbolicModel(const SymbolicSystem& system) {
  check_system(system);
  auto c = std::make_shared<Compiled>();
  auto g = std::make_shared<ExpressionGraph>();
  const int nx = static_cast<int>(system.states.size()), ny = static_cast<int>(system.outputs.size());
  try {
    for (const auto& n : system.states) c->x.push_back(g->variable(n));
    for (const auto& n : system.inputs) c->u.push_back(g->variable(n));
    for (const auto& n : system.parameter_names) c->p.push_back(g->variable(n));
    for (int i = 0; i < nx; ++i) c->lambda.push_back(g->variable("#lambda[" + std::to_string(i) + "]"));
    for (int j = 0; j < ny; ++j) c->mu.push_back(g->variable("#mu[" + std::to_string(j) + "]"));

    std::vector<Id> roots = system.dynamics;
    roots.insert(roots.end(), system.output.begin(), system.output.end());
    for (const auto& d : system.definitions) roots.push_back(d.second);
    const std::vector<Id> imported = g->import(*system.graph, roots);
    const std::vector<Id> dyn(imported.begin(), imported.begin() + nx);
    const std::vector<Id> out(imported.begin() + nx, imported.begin() + nx + ny);

    c->system = system;
    c->system.dynamics = dyn;
    c->system.output = out;
    for (std::size_t i = 0; i < system.definitions.size(); ++i)
      c->system.definitions[i].second = imported[static_cast<std::size_t>(nx + ny) + i];

    const std::vector<Id> f =
        system.continuous ? rk4_unrolled(*g, c->x, dyn, system.sample_time, system.integrator_steps) : dyn;
    const std::vector<Id> Jf = jacobian(*g, f, c->x), Jh = jacobian(*g, out, c->x);
    const std::vector<Id> Hf = contracted_hessian(*g, f, c->lambda, c->x);
    const std::vector<Id> Hh = contracted_hessian(*g, out, c->mu, c->x);
    c->f = ExpressionTape(*g, f, {c->x, c->u}, c->p);
    c->h = ExpressionTape(*g, out, {c->x}, c->p);
    c->fj = ExpressionTape(*g, Jf, {c->x, c->u}, c->p);
    c->hj = ExpressionTape(*g, Jh, {c->x}, c->p);
    c->fh = ExpressionTape(*g, Hf, {c->x, c->u, c->lambda}, c->p);
    c->hh = ExpressionTape(*g, Hh, {c->x, c->mu}, c->p);
  } catch (const symbolic::GraphTooLarge& e) {
    throw SymbolicModelError(system.continuous ? "integrator" : "step", 0, e.what());
  }
  c->graph = g;
  c->system.graph = g;
  compiled_ = c;
  set_parameters(system.parameter_values);
}

SymbolicModel::SymbolicModel(std::shared_ptr<const Compiled> compiled, Vec parameters)
    : compiled_(std::move(compiled)) {
  set_parameters(std::move(parameters));
}

void SymbolicModel::set_parameters(Vec parameters) {
  parameters_ = std::move(parameters);
  const Compiled& c = *compiled_;
  nx_ = static_cast<int>(c.x.size());
  nu_ = static_cast<int>(c.u.size());
  ny_ = static_cast<int>(c.mu.size());
  const std::vector<double> p(parameters_.data(), parameters_.data() + parameters_.size());
  preset_f_ = c.f.preset(p);
  preset_h_ = c.h.preset(p);
  preset_fj_ = c.fj.preset(p);
  preset_hj_ = c.hj.preset(p);
  preset_fh_ = c.fh.preset(p);
  preset_hh_ = c.hh.preset(p);
}

std::shared_ptr<const SymbolicModel> SymbolicModel::with_parameters(const Vec& p) const {
  const auto& names = compiled_->system.parameter_names;
  if (p.size() != static_cast<Eigen::Index>(names.size()))
    throw InvalidInput("SymbolicModel::with_parameters: " + std::to_string(p.size()) + " values for " +
                       std::to_string(names.size()) + " parameters");
  for (Eigen::Index i = 0; i < p.size(); ++i)
    if (!std::isfinite(p[i]))
      throw InvalidInput("SymbolicModel::with_parameters: " + names[static_cast<std::size_t>(i)] +
                         " is not finite");
  return std::shared_ptr<const SymbolicModel>(new SymbolicModel(compiled_, p));
}

ModelFamily symbolic_model_family(std::shared_ptr<const SymbolicModel> model, std::string name) {
  if (!model) throw InvalidInput("symbolic_model_family: no model");
  ModelFamily family;
  family.name = std::move(name);
  family.parameter_names = model->parameter_names();
  family.nominal = model->parameter_values();
  const SymbolicModelText t = model->text();
  std::string& s = family.structure;
  for (const auto* list : {&t.states, &t.inputs, &t.outputs}) {
    for (const std::string& n : *list) s += n + ",";
    s += ";";
  }
  for (const auto& [n, e] : t.definitions) s += n + "=" + e + ";";
  s += t.continuous ? "ode:" : "step:";
  for (const std::string& e : t.dynamics) s += e + ";";
  for (const std::string& e : t.output) s += e + ";";
  if (t.continuous) {
    std::ostringstream os;
    os << std::setprecision(17) << t.sample_time << "/" << t.integrator_steps;
    s += os.str();
  }
  family.make = [model = std::move(model)](const Vec& p) -> std::shared_ptr<const Model> {
    return model->with_parameters(p);
  };
  return family;
}

// ---- evaluation ---------------------------------------------------------------------------------

void SymbolicModel::check_x(const Vec& x) const {
  if (x.size() != nx_)
    throw InvalidInput("SymbolicModel: state x has size " + std::to_string(x.size()) + ", expected " +
                       std::to_string(nx_));
}
void SymbolicModel::check_u(const Vec& u) const {
  if (u.size() != nu_)
    throw InvalidInput("SymbolicModel: input u has size " + std::to_string(u.size()) + ", expected " +
                       std::to_string(nu_));
}

void SymbolicModel::f_into(const Vec& x, const Vec& u, Vec& out) const {
  check_x(x);
  check_u(u);
  out.resize(nx_);
  const double* blocks[] = {x.data(), u.data()};
  compiled_->f.evaluate(blocks, preset_f_.data(), out.data());
}
void SymbolicModel::h_into(const Vec& x, Vec& out) const {
  check_x(x);
  out.resize(ny_);
  const double* blocks[] = {x.data()};
  compiled_->h.evaluate(blocks, preset_h_.data(), out.data());
}
void SymbolicModel::f_jacobian_into(const Vec& x, const Vec& u, Mat& out) const {
  check_x(x);
  check_u(u);
  out.resize(nx_, nx_);
  const double* blocks[] = {x.data(), u.data()};
  compiled_->fj.evaluate(blocks, preset_fj_.data(), out.data());
}
void SymbolicModel::h_jacobian_into(const Vec& x, Mat& out) const {
  check_x(x);
  out.resize(ny_, nx_);
  const double* blocks[] = {x.data()};
  compiled_->hj.evaluate(blocks, preset_hj_.data(), out.data());
}
void SymbolicModel::f_hessian_into(const Vec& x, const Vec& u, const Vec& lambda, Mat& out) const {
  check_x(x);
  check_u(u);
  if (lambda.size() != nx_)
    throw InvalidInput("SymbolicModel: f_hessian: lambda has size " + std::to_string(lambda.size()) +
                       ", expected " + std::to_string(nx_));
  out.resize(nx_, nx_);
  const double* blocks[] = {x.data(), u.data(), lambda.data()};
  compiled_->fh.evaluate(blocks, preset_fh_.data(), out.data());
}
void SymbolicModel::h_hessian_into(const Vec& x, const Vec& mu, Mat& out) const {
  check_x(x);
  if (mu.size() != ny_)
    throw InvalidInput("SymbolicModel: h_hessian: mu has size " + std::to_string(mu.size()) + ", expected " +
                       std::to_string(ny_));
  out.resize(nx_, nx_);
  const double* blocks[] = {x.data(), mu.data()};
  compiled_->hh.evaluate(blocks, preset_hh_.data(), out.data());
}

Vec SymbolicModel::f(const Vec& x, const Vec& u) const {
  Vec out;
  f_into(x, u, out);
  return out;
}
Vec SymbolicModel::h(const Vec& x) const {
  Vec out;
  h_into(x, out);
  return out;
}
Mat SymbolicModel::f_jacobian(const Vec& x, const Vec& u) const {
  Mat out;
  f_jacobian_into(x, u, out);
  return out;
}
Mat SymbolicModel::h_jacobian(const Vec& x) const {
  Mat out;
  h_jacobian_into(x, out);
  return out;
}
Mat SymbolicModel::f_hessian(const Vec& x, const Vec& u, const Vec& lambda) const {
  Mat out;
  f_hessian_into(x, u, lambda, out);
  return out;
}
Mat SymbolicModel::h_hessian(const Vec& x, const Vec& mu) const {
  Mat out;
  h_hessian_into(x, mu, out);
  return out;
}

// ---- description -------------------------------------------------------------------------------

const std::vector<std::string>& SymbolicModel::states() const { return compiled_->system.states; }
const std::vector<std::string>& SymbolicModel::inputs() const { return compiled_->system.inputs; }
const std::vector<std::string>& SymbolicModel::outputs() const { return compiled_->system.outputs; }
const std::vector<std::string>& SymbolicModel::parameter_names() const {
  return compiled_->system.parameter_names;
}
bool SymbolicModel::continuous() const { return compiled_->system.continuous; }
double SymbolicModel::sample_time() const { return compiled_->system.sample_time; }
int SymbolicModel::integrator_steps() const { return compiled_->system.integrator_steps; }

SymbolicModelText SymbolicModel::text() const {
  const SymbolicSystem& s = compiled_->system;
  const ExpressionGraph& g = *compiled_->graph;
  auto leaf = [&](Id id) { return g.node(id).op == Op::constant || g.node(id).op == Op::variable; };

  std::set<std::string> used(s.states.begin(), s.states.end());
  used.insert(s.inputs.begin(), s.inputs.end());
  used.insert(s.outputs.begin(), s.outputs.end());
  used.insert(s.parameter_names.begin(), s.parameter_names.end());
  std::unordered_map<Id, std::string> names;  // node -> its (first) definition's name
  for (const auto& [name, id] : s.definitions) {
    used.insert(name);
    if (!leaf(id)) names.emplace(id, name);
  }

  std::vector<Id> roots;
  for (const auto& d : s.definitions) roots.push_back(d.second);
  roots.insert(roots.end(), s.dynamics.begin(), s.dynamics.end());
  roots.insert(roots.end(), s.output.begin(), s.output.end());
  const std::vector<Id> order = g.postorder(roots);

  // A subexpression used more than once whose text would repeat at least this many nodes gets a name
  // of its own, so that the text stays proportional to the graph.
  constexpr int kNameFrom = 10;
  std::unordered_map<Id, int> uses, printed;
  for (Id n : order) {
    const Node& nd = g.node(n);
    if (leaf(n)) continue;
    ++uses[nd.a];
    if (nd.b >= 0) ++uses[nd.b];
  }
  for (Id r : roots) ++uses[r];
  int counter = 0;
  for (Id n : order) {
    const Node& nd = g.node(n);
    if (leaf(n)) {
      printed[n] = 1;
      continue;
    }
    auto size_of = [&](Id c) { return names.count(c) ? 1 : printed.at(c); };
    printed[n] = 1 + size_of(nd.a) + (nd.b >= 0 ? size_of(nd.b) : 0);
    if (!names.count(n) && uses[n] >= 2 && printed[n] >= kNameFrom) {
      std::string name;
      do name = "d" + std::to_string(++counter);
      while (used.count(name));
      used.insert(name);
      names.emplace(n, name);
    }
  }

  const symbolic::ExpressionPrinter printer(g, names);
  SymbolicModelText t;
  t.states = s.states;
  t.inputs = s.inputs;
  t.outputs = s.outputs;
  for (std::size_t i = 0; i < s.parameter_names.size(); ++i)
    t.parameters.push_back({s.parameter_names[i], parameters_[static_cast<Eigen::Index>(i)]});
  // Definitions in dependency order: leaves first (they need nothing), then every named node as the
  // post-order reaches it, each followed by the user's other names for the same node.
  for (const auto& [name, id] : s.definitions)
    if (leaf(id)) t.definitions.push_back({name, printer.text(id)});
  for (Id n : order) {
    const auto it = names.find(n);
    if (it == names.end()) continue;
    t.definitions.push_back({it->second, printer.text(n, true)});
    for (const auto& [name, id] : s.definitions)
      if (id == n && name != it->second) t.definitions.push_back({name, it->second});
  }
  t.continuous = s.continuous;
  for (Id r : s.dynamics) t.dynamics.push_back(printer.text(r));
  for (Id r : s.output) t.output.push_back(printer.text(r));
  t.sample_time = s.sample_time;
  t.integrator_steps = s.integrator_steps;
  return t;
}

namespace {
std::string hex(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%a", v);
  return buf;
}
}  // namespace

std::string SymbolicModel::tape_listing(const std::string& which) const {
  const Compiled& c = *compiled_;
  const ExpressionTape* tape = nullptr;
  const std::vector<double>* preset = nullptr;
  if (which == "f") tape = &c.f, preset = &preset_f_;
  if (which == "h") tape = &c.h, preset = &preset_h_;
  if (which == "f_jacobian") tape = &c.fj, preset = &preset_fj_;
  if (which == "h_jacobian") tape = &c.hj, preset = &preset_hj_;
  if (which == "f_hessian") tape = &c.fh, preset = &preset_fh_;
  if (which == "h_hessian") tape = &c.hh, preset = &preset_hh_;
  if (!tape)
    throw InvalidInput(
        "tape: expected \"f\", \"h\", \"f_jacobian\", \"h_jacobian\", \"f_hessian\" or "
        "\"h_hessian\", got \"" +
        which + "\"");
  std::string s = tape->listing() + "preset values";
  for (double v : *preset) s += " " + hex(v);
  return s + "\n";
}

int SymbolicModel::tape_instructions(const std::string& which) const {
  const Compiled& c = *compiled_;
  if (which == "f") return c.f.instructions();
  if (which == "h") return c.h.instructions();
  if (which == "f_jacobian") return c.fj.instructions();
  if (which == "h_jacobian") return c.hj.instructions();
  if (which == "f_hessian") return c.fh.instructions();
  if (which == "h_hessian") return c.hh.instructions();
  throw InvalidInput("tape: unknown tape \"" + which + "\"");
}

}  // namespace bomhe
