#include "bomhe/solvers/window/window_solver_registry.hpp"

#include <algorithm>
#include <cctype>
#include <mutex>

#include "bomhe/models/types.hpp"
#include "bomhe/solvers/window/cholmod_window_solver.hpp"
#include "bomhe/solvers/window/riccati_window_solver.hpp"

namespace bomhe {

namespace {

// The built-in solvers, one registration each, in the order the automatic choice tries them. A linear
// window without bounds goes to the Riccati recursion at every length: it was 1.9–2.5× faster than
// CHOLMOD from 11 to 2001 states (the whole record) and for nx = 3, 5 and 13 (bench_mhe's
// crossover/ benchmarks, docs/performance.md), so CHOLMOD serves windows by name only and stays the
// full-information batch and smoother (full_information.hpp).
std::vector<std::shared_ptr<const WindowSolverInfo>> built_in() {
  std::vector<std::shared_ptr<const WindowSolverInfo>> v;
  auto add = [&v](const char* name, const char* label, const char* description, WindowCapabilities can,
                  bool warm, const char* fallback, std::function<bool(const WindowTraits&)> automatic,
                  std::function<std::unique_ptr<WindowSolver>(const WindowSolverOptions&)> make) {
    v.push_back(std::make_shared<const WindowSolverInfo>(WindowSolverInfo{
        name, label, description, can, warm, fallback, std::move(automatic), std::move(make)}));
  };
  const WindowCapabilities linear_only{false, false}, bounds{true, false}, everything{true, true};
  add(
      "riccati", "Riccati", "block-tridiagonal Cholesky on fixed-size blocks; linear, no bounds", linear_only,
      false, "", [](const WindowTraits& w) { return w.linear && !w.bounded; },
      [](const WindowSolverOptions&) { return std::make_unique<RiccatiWindowSolver>(); });
  add("cholmod", "CHOLMOD", "sparse LDL^T (SuiteSparse); linear, no bounds", linear_only, false, "", nullptr,
      [](const WindowSolverOptions&) { return std::make_unique<CholmodWindowSolver>(); });
  add(
      "qp", "QP-IPM", "structured QP interior point; linear, bounds", bounds, true, "ipopt",
      [](const WindowTraits& w) { return w.linear; },
      [](const WindowSolverOptions& o) { return std::make_unique<QpInteriorPointSolver>(o.qp); });
  add(
      "sqp", "SQP", "Gauss-Newton SQP; nonlinear, bounds", everything, true, "ipopt",
      [](const WindowTraits&) { return true; },
      [](const WindowSolverOptions& o) {
        SqpOptions s = o.sqp;
        s.qp = o.qp;
        return std::make_unique<GaussNewtonSqp>(s);
      });
  add("ipopt", "Ipopt", "the reference NLP solver; nonlinear, bounds", everything, true, "", nullptr,
      [](const WindowSolverOptions& o) { return std::make_unique<IpoptWindowSolver>(o.ipopt); });
  return v;
}

struct Registry {
  std::mutex mutex;
  std::vector<std::shared_ptr<const WindowSolverInfo>> infos = built_in();
};

Registry& registry() {
  static Registry r;
  return r;
}

}  // namespace

void register_window_solver(WindowSolverInfo info) {
  const std::string& n = info.name;
  const bool well_formed = !n.empty() && std::all_of(n.begin(), n.end(), [](unsigned char c) {
    return std::islower(c) || std::isdigit(c) || c == '_' || c == '-';
  });
  if (!well_formed)
    throw InvalidInput("register_window_solver: name \"" + n +
                       "\" must be non-empty lower case letters, digits, '_' or '-'");
  if (n == "automatic" || n == "prediction")
    throw InvalidInput("register_window_solver: \"" + n + "\" is reserved");
  if (!info.make) throw InvalidInput("register_window_solver: \"" + n + "\" has no make function");
  if (info.label.empty()) info.label = n;
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  auto named = [&r](const std::string& name) {
    return std::any_of(r.infos.begin(), r.infos.end(), [&](const auto& i) { return i->name == name; });
  };
  if (named(n)) throw InvalidInput("register_window_solver: \"" + n + "\" is already registered");
  if (!info.fallback.empty() && !named(info.fallback))
    throw InvalidInput("register_window_solver: \"" + n + "\" falls back to \"" + info.fallback +
                       "\", which is not registered");
  r.infos.push_back(std::make_shared<const WindowSolverInfo>(std::move(info)));
}

std::vector<std::shared_ptr<const WindowSolverInfo>> window_solvers() {
  Registry& r = registry();
  std::lock_guard<std::mutex> lock(r.mutex);
  return r.infos;
}

std::vector<std::string> window_solver_choices() {
  std::vector<std::string> names = {"automatic"};
  for (const auto& i : window_solvers()) names.push_back(i->name);
  return names;
}

void check_window_solver_choice(const std::string& name, const std::string& what) {
  const std::vector<std::string> names = window_solver_choices();
  if (std::find(names.begin(), names.end(), name) != names.end()) return;
  std::string valid;
  for (std::size_t i = 0; i < names.size(); ++i) valid += (i ? ", \"" : "\"") + names[i] + "\"";
  throw InvalidInput(what + ": expected " + valid + ", got \"" + name + "\"");
}

std::string window_solver_help() {
  std::string text =
      "MHE window solver: automatic (the first of these that takes the window; Ipopt if it fails)";
  for (const auto& i : window_solvers()) text += ", " + i->name + " (" + i->description + ")";
  return text;
}

WindowSolverSet::WindowSolverSet(WindowSolverOptions options)
    : options_(std::move(options)), infos_(window_solvers()), solvers_(infos_.size()) {}
WindowSolverSet::~WindowSolverSet() = default;
WindowSolverSet::WindowSolverSet(WindowSolverSet&&) noexcept = default;
WindowSolverSet& WindowSolverSet::operator=(WindowSolverSet&&) noexcept = default;

int WindowSolverSet::find(const std::string& name) const {
  for (std::size_t i = 0; i < infos_.size(); ++i)
    if (infos_[i]->name == name) return static_cast<int>(i);
  return -1;
}

int WindowSolverSet::automatic(const WindowTraits& window) const {
  for (std::size_t i = 0; i < infos_.size(); ++i) {
    const WindowSolverInfo& info = *infos_[i];
    if (!info.automatic || !info.automatic(window)) continue;
    if ((window.bounded && !info.can.bounds) || (!window.linear && !info.can.nonlinear)) continue;
    return static_cast<int>(i);
  }
  return -1;
}

WindowSolver& WindowSolverSet::solver(int index) {
  std::unique_ptr<WindowSolver>& s = solvers_.at(static_cast<std::size_t>(index));
  if (!s) {
    s = infos_[static_cast<std::size_t>(index)]->make(options_);
    if (!s)
      throw InvalidInput("window solver \"" + infos_[static_cast<std::size_t>(index)]->name +
                         "\": its make function returned nothing");
  }
  return *s;
}

}  // namespace bomhe
