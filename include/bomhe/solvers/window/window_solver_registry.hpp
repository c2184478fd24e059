#pragma once
// The window solvers by name (docs/design.md, "Window solvers: one seam"). Every solver the
// estimator, the J(θ) pass, `bomhe estimate --solver` and Python's `solver=` can use is one entry
// here: its name, what it can solve, whether it wants a warm start, what serves a window it fails,
// when the automatic choice gives it a window, and how to make one. The built-in solvers are
// registered in window_solver_registry.cpp (one line each); a program (or a test) adds its own with
// register_window_solver(). A new solver is one file pair and one registration.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bomhe/solvers/window/gauss_newton_sqp.hpp"
#include "bomhe/solvers/window/ipopt_window_solver.hpp"
#include "bomhe/solvers/window/qp_interior_point.hpp"
#include "bomhe/solvers/window/window_solver.hpp"

namespace bomhe {

// What a solver can solve. Every solver solves linear windows without bounds.
struct WindowCapabilities {
  bool bounds = false;     // enforces the state and noise bounds (else: windows without bounds only)
  bool nonlinear = false;  // models that are not affine (else: Model::as_linear() windows only)
};

// The window the automatic choice is made for.
struct WindowTraits {
  bool linear = true;    // the window's model is affine (Model::as_linear())
  bool bounded = false;  // the window has bounds
  int nx = 0;            // state dimension
  int length = 0;        // number of states x_s..x_t
};

// The options the built-in solvers are made with (an estimator's MheOptions carry them).
struct WindowSolverOptions {
  IpoptOptions ipopt;
  QpIpmOptions qp;
  SqpOptions sqp;  // sqp.qp is the QP subproblem's
};

struct WindowSolverInfo {
  std::string name;         // lower case, unique: the command's --solver, Python's solver=
  std::string label;        // the summary's spelling ("CHOLMOD", "QP-IPM", ...)
  std::string description;  // a few words for --help
  WindowCapabilities can;
  bool uses_warm_start = false;  // is given the shifted previous solution (else a null warm start)
  std::string fallback;          // serves a window this solver failed when it was chosen by name ("": none)
  // Whether the automatic choice gives this solver the window; the first registered solver that
  // accepts it serves it. Null: never chosen automatically.
  std::function<bool(const WindowTraits&)> automatic;
  std::function<std::unique_ptr<WindowSolver>(const WindowSolverOptions&)> make;
};

// The solver that serves a window the automatic choice's solver failed: Ipopt, the reference.
constexpr const char* kReferenceWindowSolver = "ipopt";

// Adds a solver. Throws InvalidInput for an empty or taken name ("automatic" and "prediction"
// included), a name with upper case or spaces, a missing `make`, or an unknown fallback. Thread-safe;
// estimators built before the call do not see the new solver.
void register_window_solver(WindowSolverInfo info);

// Snapshot of the registry in registration order (the built-ins first). Index = position.
std::vector<std::shared_ptr<const WindowSolverInfo>> window_solvers();

// "automatic" followed by every registered name: the values of --solver and solver=.
std::vector<std::string> window_solver_choices();
// Throws InvalidInput naming `what` and listing the valid names when `name` is not one of them.
void check_window_solver_choice(const std::string& name, const std::string& what = "solver");
// `--solver`'s help text: every choice with its description.
std::string window_solver_help();

// One instance of each solver of a registry snapshot, made on first use with the given options: what
// an estimator or a pass owns. Not shared between threads (solvers keep per-length workspaces).
class WindowSolverSet {
 public:
  explicit WindowSolverSet(WindowSolverOptions options = {});
  ~WindowSolverSet();
  WindowSolverSet(WindowSolverSet&&) noexcept;
  WindowSolverSet& operator=(WindowSolverSet&&) noexcept;

  int size() const { return static_cast<int>(infos_.size()); }
  const WindowSolverInfo& info(int index) const { return *infos_[static_cast<std::size_t>(index)]; }
  // Index of `name`, or −1.
  int find(const std::string& name) const;
  // The solver the automatic choice gives `window` (−1 when none accepts it).
  int automatic(const WindowTraits& window) const;
  WindowSolver& solver(int index);

 private:
  WindowSolverOptions options_;
  std::vector<std::shared_ptr<const WindowSolverInfo>> infos_;
  std::vector<std::unique_ptr<WindowSolver>> solvers_;
};

}  // namespace bomhe
