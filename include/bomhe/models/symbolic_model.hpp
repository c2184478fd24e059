#pragma once
// A Model stated as expressions (docs/user-guide.md, "Symbolic model file"; docs/design.md): states,
// inputs, outputs, named parameters, optional named definitions, and either
//   continuous time: dx/dt = ode(x, u), sampled by classical RK4 with k sub-steps over the sample time
//                    (input held over the sample), or
//   discrete time:   x⁺ = step(x, u),
// with y = output(x). The expressions become one hash-consed graph (expression.hpp); the RK4 sub-steps
// are unrolled into it, so the discrete model *is* the integrator and its derivatives are the
// integrator's, exactly (as rk4.hpp does for the built-in systems). From that graph the model builds
// ∂f/∂x, ∂h/∂x and the multiplier-contracted second derivatives Σλᵢ∇²fᵢ, Σμⱼ∇²hⱼ symbolically
// (forward over reverse), and compiles each map to a flat tape (expression_tape.hpp): evaluation is a
// loop over instructions, allocation-free after the first call on a thread, with no callback.
//
// Two ways in, one graph: SymbolicModelText (the file's strings, parsed here with errors naming the
// field and the column) and SymbolicSystem (nodes of a graph built by the caller, e.g. traced from
// Python by bomhe.sym). The model imports the roots into a graph of its own in a fixed order, so the
// same expressions give the same tapes, bit for bit, whichever way they came.

#include <limits>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "bomhe/models/expression.hpp"
#include "bomhe/models/model.hpp"
#include "bomhe/models/parametrized_model.hpp"

namespace bomhe {

// The model as text, as a symbolic model file holds it.
struct SymbolicModelText {
  std::vector<std::string> states, inputs, outputs;
  std::vector<std::pair<std::string, double>> parameters;         // in the file's order
  std::vector<std::pair<std::string, std::string>> definitions;   // evaluated in order
  bool continuous = true;                                         // "ode" (true) or "step" (false)
  std::vector<std::string> dynamics;                              // one per state
  std::vector<std::string> output;                                // one per output
  double sample_time = std::numeric_limits<double>::quiet_NaN();  // required for "ode"
  int integrator_steps = 1;                                       // RK4 sub-steps per sample
};

// The model as nodes of an expression graph (variables by name).
struct SymbolicSystem {
  std::shared_ptr<const symbolic::ExpressionGraph> graph;
  std::vector<std::string> states, inputs, outputs;
  std::vector<std::string> parameter_names;
  Vec parameter_values;
  std::vector<std::pair<std::string, symbolic::Id>> definitions;  // named nodes (for writing back)
  bool continuous = true;
  std::vector<symbolic::Id> dynamics, output;
  double sample_time = std::numeric_limits<double>::quiet_NaN();
  int integrator_steps = 1;
};

// An error in a symbolic model, naming the field ("ode[1]", "definitions.r1", "states[2]") and, for an
// expression, the 1-based column: what() reads "ode[1]: column 14: unknown name \"k3\"".
class SymbolicModelError : public InvalidInput {
 public:
  SymbolicModelError(std::string field, int column, std::string problem);
  const std::string& field() const { return field_; }
  int column() const { return column_; }  // 0: not about a column
  const std::string& problem() const { return problem_; }

 private:
  std::string field_;
  int column_;
  std::string problem_;
};

// Parses the text into a system. Throws SymbolicModelError for bad names (invalid, a function's name,
// duplicate), wrong counts, a non-finite parameter, a syntax error or an unknown name in an expression,
// an output that depends on an input, a bad sample time or number of sub-steps.
SymbolicSystem parse_symbolic_model(const SymbolicModelText& text);

constexpr int kMaxIntegratorSteps = 1000;

class SymbolicModel final : public Model {
 public:
  // Checks the system (the errors of parse_symbolic_model, as SymbolicModelError) and compiles it.
  explicit SymbolicModel(const SymbolicSystem& system);
  explicit SymbolicModel(const SymbolicModelText& text) : SymbolicModel(parse_symbolic_model(text)) {}

  int nx() const override { return nx_; }
  int nu() const override { return nu_; }
  int ny() const override { return ny_; }

  Vec f(const Vec& x, const Vec& u) const override;
  Vec h(const Vec& x) const override;
  Mat f_jacobian(const Vec& x, const Vec& u) const override;
  Mat h_jacobian(const Vec& x) const override;
  Mat f_hessian(const Vec& x, const Vec& u, const Vec& lambda) const override;
  Mat h_hessian(const Vec& x, const Vec& mu) const override;
  void f_into(const Vec& x, const Vec& u, Vec& out) const override;
  void h_into(const Vec& x, Vec& out) const override;
  void f_jacobian_into(const Vec& x, const Vec& u, Mat& out) const override;
  void h_jacobian_into(const Vec& x, Mat& out) const override;
  void f_hessian_into(const Vec& x, const Vec& u, const Vec& lambda, Mat& out) const override;
  void h_hessian_into(const Vec& x, const Vec& mu, Mat& out) const override;

  // The same model at other parameter values (same names and order; the compiled tapes are shared).
  // Throws InvalidInput unless p has one finite value per parameter.
  std::shared_ptr<const SymbolicModel> with_parameters(const Vec& p) const;

  const std::vector<std::string>& states() const;
  const std::vector<std::string>& inputs() const;
  const std::vector<std::string>& outputs() const;
  const std::vector<std::string>& parameter_names() const;
  const Vec& parameter_values() const { return parameters_; }
  bool continuous() const;
  double sample_time() const;  // NaN for a discrete-time model without one
  int integrator_steps() const;

  // The model as text: every expression printed from the graph, the definitions it was given and a
  // name (d1, d2, ...) for every other large subexpression used more than once, so that reading the
  // text back (parse_symbolic_model) gives this model's tapes exactly.
  SymbolicModelText text() const;

  // The tapes, for tests and for the curious: "f", "h", "f_jacobian", "h_jacobian", "f_hessian",
  // "h_hessian" (listing() of each, with this model's preset values appended).
  std::string tape_listing(const std::string& which) const;
  int tape_instructions(const std::string& which) const;

 private:
  struct Compiled;
  SymbolicModel(std::shared_ptr<const Compiled> compiled, Vec parameters);
  void set_parameters(Vec parameters);  // and the tapes' preset blocks
  void check_x(const Vec& x) const;
  void check_u(const Vec& u) const;

  std::shared_ptr<const Compiled> compiled_;
  Vec parameters_;
  int nx_ = 0, nu_ = 0, ny_ = 0;
  // Preset blocks of the six tapes at parameters_ (expression_tape.hpp).
  std::vector<double> preset_f_, preset_h_, preset_fj_, preset_hj_, preset_fh_, preset_hh_;
};

// The model as a family over its named parameters (what the grey-box learner takes): p ↦
// model.with_parameters(p), the tapes compiled once and shared by every member, only the preset blocks
// of parameter-only values recomputed per p. nominal: the model's own values; structure: its text.
ModelFamily symbolic_model_family(std::shared_ptr<const SymbolicModel> model, std::string name);

}  // namespace bomhe
