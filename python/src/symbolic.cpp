// bomhe.sym (python/bomhe/sym.py): symbolic expressions traced from Python into the graph of
// models/expression.hpp, and SymbolicModel (models/symbolic_model.hpp). Every operator on an Expr
// calls the graph's builder, the one the model file's parser calls, so a model traced from Python and
// the same model read from its file have the same graph and the same tapes, bit for bit. Evaluation is
// the C++ tapes': no Python call per evaluation. No numerics here.
#include "symbolic.hpp"

#include <pybind11/stl.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "bomhe/models/expression.hpp"
#include "bomhe/models/expression_parser.hpp"
#include "bomhe/models/symbolic_model.hpp"
#include "convert.hpp"

namespace py = pybind11;
using namespace pybind11::literals;

namespace bomhe::python {

namespace {

using symbolic::ExpressionGraph;
using symbolic::Id;
using symbolic::Op;

// The session's graph: every Expr of this process lives in it. Hash-consing keeps it as large as the
// distinct expressions built (building the same model again adds nothing); a model copies what it
// needs into a graph of its own, whose size is limited as a file's. Only used with the GIL held.
const std::shared_ptr<ExpressionGraph>& session_graph() {
  static const auto g = std::make_shared<ExpressionGraph>(100000000);
  return g;
}

struct Expr {
  Id id;
};

// An Expr, or a real number as a constant; std::nullopt for anything else (operators then return
// NotImplemented, as Python's own numbers do).
std::optional<Id> as_node(const py::handle& h) {
  if (py::isinstance<Expr>(h)) return h.cast<const Expr&>().id;
  if (py::isinstance<py::bool_>(h)) return std::nullopt;
  if (py::isinstance<py::int_>(h) || py::isinstance<py::float_>(h) || PyNumber_Check(h.ptr())) {
    if (PyComplex_Check(h.ptr())) return std::nullopt;
    double v;
    try {
      v = py::float_(py::reinterpret_borrow<py::object>(h)).cast<double>();
    } catch (const py::error_already_set&) {
      return std::nullopt;
    }
    if (!std::isfinite(v))
      throw InvalidInput("a constant in an expression must be finite, got " + std::to_string(v));
    return session_graph()->constant(v);
  }
  return std::nullopt;
}

Id node_of(const py::handle& h, const std::string& what) {
  const auto id = as_node(h);
  if (!id)
    throw InvalidInput(what + ": expected a bomhe.sym expression or a number, got " +
                       std::string(py::str(h.get_type().attr("__name__"))));
  return *id;
}

py::object binary(Op op, const py::handle& a, const py::handle& b) {
  const auto x = as_node(a), y = as_node(b);
  if (!x || !y) return py::reinterpret_borrow<py::object>(Py_NotImplemented);
  return py::cast(Expr{session_graph()->make(op, *x, *y)});
}

std::string text_of(Id id) { return symbolic::ExpressionPrinter(*session_graph(), {}).text(id); }

// The nodes of an expression list (Exprs or numbers), named for errors "field[i]".
std::vector<Id> nodes(const py::sequence& items, const std::string& field) {
  std::vector<Id> out;
  for (std::size_t i = 0; i < items.size(); ++i)
    out.push_back(node_of(items[i], field + "[" + std::to_string(i) + "]"));
  return out;
}

std::shared_ptr<SymbolicModel> make_model(const std::vector<std::string>& states,
                                          const std::vector<std::string>& inputs,
                                          const std::vector<std::string>& outputs,
                                          const std::vector<std::pair<std::string, double>>& parameters,
                                          const std::vector<std::pair<std::string, py::object>>& definitions,
                                          bool continuous, const py::sequence& dynamics,
                                          const py::sequence& output, const py::object& sample_time,
                                          int integrator_steps) {
  SymbolicSystem s;
  s.graph = session_graph();
  s.states = states;
  s.inputs = inputs;
  s.outputs = outputs;
  s.parameter_values.resize(static_cast<Eigen::Index>(parameters.size()));
  for (std::size_t i = 0; i < parameters.size(); ++i) {
    s.parameter_names.push_back(parameters[i].first);
    s.parameter_values[static_cast<Eigen::Index>(i)] = parameters[i].second;
  }
  for (const auto& [name, e] : definitions)
    s.definitions.push_back({name, node_of(e, "definitions." + name)});
  s.continuous = continuous;
  s.dynamics = nodes(dynamics, continuous ? "ode" : "step");
  s.output = nodes(output, "output");
  if (!sample_time.is_none()) s.sample_time = sample_time.cast<double>();
  s.integrator_steps = integrator_steps;
  auto m = std::make_shared<SymbolicModel>(s);
  return m;
}

}  // namespace

void bind_symbolic(py::module_& mod) {
  py::class_<Expr>(
      mod, "Expr",
      "A symbolic expression (bomhe.sym): build it with +, -, *, /, ** and bomhe.sym's functions")
      .def("__add__", [](const py::object& a, const py::object& b) { return binary(Op::add, a, b); })
      .def("__radd__", [](const py::object& a, const py::object& b) { return binary(Op::add, b, a); })
      .def("__sub__", [](const py::object& a, const py::object& b) { return binary(Op::sub, a, b); })
      .def("__rsub__", [](const py::object& a, const py::object& b) { return binary(Op::sub, b, a); })
      .def("__mul__", [](const py::object& a, const py::object& b) { return binary(Op::mul, a, b); })
      .def("__rmul__", [](const py::object& a, const py::object& b) { return binary(Op::mul, b, a); })
      .def("__truediv__", [](const py::object& a, const py::object& b) { return binary(Op::div, a, b); })
      .def("__rtruediv__", [](const py::object& a, const py::object& b) { return binary(Op::div, b, a); })
      .def("__pow__", [](const py::object& a, const py::object& b) { return binary(Op::pow, a, b); })
      .def("__rpow__", [](const py::object& a, const py::object& b) { return binary(Op::pow, b, a); })
      .def("__neg__", [](const Expr& a) { return Expr{session_graph()->neg(a.id)}; })
      .def("__pos__", [](const Expr& a) { return a; })
      .def("__abs__", [](const Expr& a) { return Expr{session_graph()->make(Op::abs, a.id)}; })
      .def("__bool__",
           [](const Expr&) -> bool {
             throw py::type_error(
                 "a symbolic expression has no truth value (it is traced once, not evaluated): write "
                 "bomhe.sym.min, max or abs instead of a comparison");
           })
      .def("__float__",
           [](const Expr& a) {
             const symbolic::Node& n = session_graph()->node(a.id);
             if (n.op != Op::constant)
               throw py::type_error("float(): the expression " + text_of(a.id) + " is not a constant");
             return n.value;
           })
      // What NumPy calls for np.sqrt(x), np.exp(x), ... on objects.
      .def("sqrt", [](const Expr& a) { return Expr{session_graph()->make(Op::sqrt, a.id)}; })
      .def("exp", [](const Expr& a) { return Expr{session_graph()->make(Op::exp, a.id)}; })
      .def("log", [](const Expr& a) { return Expr{session_graph()->make(Op::log, a.id)}; })
      .def("sin", [](const Expr& a) { return Expr{session_graph()->make(Op::sin, a.id)}; })
      .def("cos", [](const Expr& a) { return Expr{session_graph()->make(Op::cos, a.id)}; })
      .def("tan", [](const Expr& a) { return Expr{session_graph()->make(Op::tan, a.id)}; })
      .def("tanh", [](const Expr& a) { return Expr{session_graph()->make(Op::tanh, a.id)}; })
      .def("__str__", [](const Expr& a) { return text_of(a.id); })
      .def("__repr__", [](const Expr& a) { return "Expr(" + text_of(a.id) + ")"; });
  // Comparisons would silently give Python booleans of object identity; they are errors instead.
  for (const char* op : {"__lt__", "__le__", "__gt__", "__ge__"})
    mod.attr("Expr").attr(op) = py::cpp_function(
        [](const py::object&, const py::object&) -> py::object {
          throw py::type_error(
              "symbolic expressions cannot be compared (the model is traced once, not evaluated): use "
              "bomhe.sym.min, max or abs");
        },
        py::is_method(mod.attr("Expr")));

  mod.def(
      "_sym_symbol",
      [](const std::string& name) {
        if (!symbolic::is_valid_name(name))
          throw InvalidInput("symbol: \"" + name +
                             "\" is not a valid name (letters, digits and _, not starting with " +
                             "a digit, and not a function's name)");
        return Expr{session_graph()->variable(name)};
      },
      "name"_a);
  mod.def(
      "_sym_function",
      [](const std::string& name, const py::args& args) {
        static const std::pair<const char*, Op> table[] = {
            {"sqrt", Op::sqrt}, {"exp", Op::exp}, {"log", Op::log},   {"sin", Op::sin},
            {"cos", Op::cos},   {"tan", Op::tan}, {"tanh", Op::tanh}, {"abs", Op::abs},
            {"min", Op::min},   {"max", Op::max}, {"pow", Op::pow}};
        for (const auto& [n, op] : table) {
          if (name != n) continue;
          const std::size_t arity = symbolic::is_binary(op) ? 2 : 1;
          if (args.size() != arity)
            throw InvalidInput(name + " takes " + std::to_string(arity) +
                               (arity == 1 ? " argument" : " arguments") + ", got " +
                               std::to_string(args.size()));
          const Id a = node_of(args[0], name);
          return Expr{arity == 1 ? session_graph()->make(op, a)
                                 : session_graph()->make(op, a, node_of(args[1], name))};
        }
        throw InvalidInput("unknown function \"" + name + "\"");
      },
      "name"_a);

  py::class_<SymbolicModel, Model, std::shared_ptr<SymbolicModel>>(
      mod, "SymbolicModel",
      "A model stated as expressions, evaluated in C++ with exact derivatives (bomhe.sym.model)")
      .def(py::init(&make_model), "states"_a, "inputs"_a, "outputs"_a, "parameters"_a, "definitions"_a,
           "continuous"_a, "dynamics"_a, "output"_a, "sample_time"_a, "integrator_steps"_a)
      .def_property_readonly("states", &SymbolicModel::states)
      .def_property_readonly("inputs", &SymbolicModel::inputs)
      .def_property_readonly("outputs", &SymbolicModel::outputs)
      .def_property_readonly("parameters",
                             [](const SymbolicModel& m) {
                               py::dict d;
                               for (std::size_t i = 0; i < m.parameter_names().size(); ++i)
                                 d[py::str(m.parameter_names()[i])] =
                                     m.parameter_values()[static_cast<Eigen::Index>(i)];
                               return d;
                             })
      .def_property_readonly("continuous", &SymbolicModel::continuous)
      .def_property_readonly("sample_time",
                             [](const SymbolicModel& m) -> py::object {
                               if (std::isnan(m.sample_time())) return py::none();
                               return py::float_(m.sample_time());
                             })
      .def_property_readonly("integrator_steps", &SymbolicModel::integrator_steps)
      .def(
          "text",
          [](const SymbolicModel& m) {
            const SymbolicModelText t = m.text();
            py::dict defs;
            for (const auto& [name, text] : t.definitions) defs[py::str(name)] = text;
            return py::dict("definitions"_a = defs, (m.continuous() ? "ode"_a : "step"_a) = t.dynamics,
                            "output"_a = t.output);
          },
          "The expressions as the model file writes them: definitions, ode (or step), output")
      .def("tape", &SymbolicModel::tape_listing, "which"_a = "f",
           "The compiled tape of f, h, f_jacobian, h_jacobian, f_hessian or h_hessian, as text (equal text: "
           "equal tapes)")
      .def(
          "with_parameters",
          [](const SymbolicModel& m, const py::object& values) {
            Vec p = m.parameter_values();
            if (py::isinstance<py::dict>(values)) {
              for (const auto& item : values.cast<py::dict>()) {
                const std::string name = py::str(item.first);
                const auto& names = m.parameter_names();
                const auto it = std::find(names.begin(), names.end(), name);
                if (it == names.end())
                  throw InvalidInput("with_parameters: unknown parameter \"" + name + "\"");
                p[it - names.begin()] = item.second.cast<double>();
              }
            } else {
              p = vector(values, "with_parameters", static_cast<int>(p.size()));
            }
            return std::const_pointer_cast<SymbolicModel>(m.with_parameters(p));
          },
          "values"_a, "The same model at other parameter values (a dict of some, or all in order)")
      .def("__repr__", [](const SymbolicModel& m) {
        return "SymbolicModel(nx=" + std::to_string(m.nx()) + ", nu=" + std::to_string(m.nu()) +
               ", ny=" + std::to_string(m.ny()) + ", " + (m.continuous() ? "ode" : "step") + ")";
      });
}

}  // namespace bomhe::python
