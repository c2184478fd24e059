#include "bomhe/engine/solver_options.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <iomanip>
#include <sstream>

namespace bomhe {

namespace {

struct Entry {
  std::string name;
  std::function<void(MheOptions&, const std::string& name, const std::string& value)> set;
  std::function<std::string(const MheOptions&)> get;
};

[[noreturn]] void bad(const std::string& name, const std::string& value, const std::string& expected) {
  throw InvalidInput("solver option " + name + "=" + value + ": expected " + expected);
}

double real(const std::string& name, const std::string& value, bool positive, double lo = 0.0,
            double hi = 0.0) {
  const char* s = value.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s, &end);
  if (value.empty() || end != s + value.size() || errno == ERANGE || !std::isfinite(v))
    bad(name, value, "a finite number");
  if (positive && !(v > 0.0)) bad(name, value, "a positive number");
  if (!positive && !(v > lo && v < hi)) {
    std::ostringstream os;
    os << "a number in (" << lo << ", " << hi << ")";
    bad(name, value, os.str());
  }
  return v;
}

int integer(const std::string& name, const std::string& value, long lo, long hi) {
  const char* s = value.c_str();
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(s, &end, 10);
  if (value.empty() || end != s + value.size() || errno == ERANGE || v < lo || v > hi)
    bad(name, value, "an integer in " + std::to_string(lo) + ".." + std::to_string(hi));
  return static_cast<int>(v);
}

std::string text(double v) {
  std::ostringstream os;
  os << std::setprecision(17) << v;
  return os.str();
}

constexpr long kMaxIterations = 1000000;

const std::vector<Entry>& table() {
  using O = MheOptions;
  using S = const std::string&;
  static const std::vector<Entry> t = {
      {"sqp.tol", [](O& o, S n, S v) { o.sqp.tol = real(n, v, true); },
       [](const O& o) { return text(o.sqp.tol); }},
      {"sqp.max_iterations", [](O& o, S n, S v) { o.sqp.max_iterations = integer(n, v, 1, kMaxIterations); },
       [](const O& o) { return std::to_string(o.sqp.max_iterations); }},
      {"sqp.real_time_iterations",
       [](O& o, S n, S v) { o.sqp.real_time_iterations = integer(n, v, 0, kMaxIterations); },
       [](const O& o) { return std::to_string(o.sqp.real_time_iterations); }},
      {"sqp.exact_hessian_after",
       [](O& o, S n, S v) { o.sqp.exact_hessian_after = integer(n, v, -1, kMaxIterations); },
       [](const O& o) { return std::to_string(o.sqp.exact_hessian_after); }},
      {"qp.tol", [](O& o, S n, S v) { o.qp.tol = real(n, v, true); },
       [](const O& o) { return text(o.qp.tol); }},
      {"qp.max_iterations", [](O& o, S n, S v) { o.qp.max_iterations = integer(n, v, 1, kMaxIterations); },
       [](const O& o) { return std::to_string(o.qp.max_iterations); }},
      {"qp.step_fraction", [](O& o, S n, S v) { o.qp.step_fraction = real(n, v, false, 0.0, 1.0); },
       [](const O& o) { return text(o.qp.step_fraction); }},
      {"ipopt.tol", [](O& o, S n, S v) { o.ipopt.tol = real(n, v, true); },
       [](const O& o) { return text(o.ipopt.tol); }},
      {"ipopt.acceptable_tol", [](O& o, S n, S v) { o.ipopt.acceptable_tol = real(n, v, true); },
       [](const O& o) { return text(o.ipopt.acceptable_tol); }},
      {"ipopt.max_iter", [](O& o, S n, S v) { o.ipopt.max_iter = integer(n, v, 1, kMaxIterations); },
       [](const O& o) { return std::to_string(o.ipopt.max_iter); }},
      {"ipopt.mu_strategy",
       [](O& o, S n, S v) {
         if (v != "adaptive" && v != "monotone") bad(n, v, "adaptive or monotone");
         o.ipopt.mu_strategy = v;
       },
       [](const O& o) { return o.ipopt.mu_strategy; }},
      {"ipopt.print_level", [](O& o, S n, S v) { o.ipopt.print_level = integer(n, v, 0, 12); },
       [](const O& o) { return std::to_string(o.ipopt.print_level); }},
      {"ipopt.warm_start",
       [](O& o, S n, S v) {
         if (v != "true" && v != "false") bad(n, v, "true or false");
         o.ipopt.warm_start = v == "true";
       },
       [](const O& o) { return std::string(o.ipopt.warm_start ? "true" : "false"); }},
      {"ipopt.warm_start_mu_init", [](O& o, S n, S v) { o.ipopt.warm_start_mu_init = real(n, v, true); },
       [](const O& o) { return text(o.ipopt.warm_start_mu_init); }},
  };
  return t;
}

}  // namespace

const std::vector<std::string>& solver_option_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const Entry& e : table()) n.push_back(e.name);
    return n;
  }();
  return names;
}

void set_solver_option(MheOptions& options, const std::string& name, const std::string& value) {
  for (const Entry& e : table())
    if (e.name == name) return e.set(options, name, value);
  std::string valid;
  for (const std::string& n : solver_option_names()) valid += (valid.empty() ? "" : ", ") + n;
  throw InvalidInput("unknown solver option \"" + name + "\" (valid names: " + valid + ")");
}

std::vector<std::pair<std::string, std::string>> changed_solver_options(const MheOptions& options) {
  const MheOptions defaults;
  std::vector<std::pair<std::string, std::string>> out;
  for (const Entry& e : table()) {
    const std::string v = e.get(options);
    if (v != e.get(defaults)) out.emplace_back(e.name, v);
  }
  return out;
}

}  // namespace bomhe
