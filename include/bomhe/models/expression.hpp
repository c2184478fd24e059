#pragma once
// Expression graphs for symbolic models (docs/design.md, "Symbolic models"): a hash-consed DAG of
// scalar operations on named variables, with exact symbolic derivatives.
//
// Every node is built through one function (ExpressionGraph::make), which simplifies locally (constant
// folding, x + 0, x·1, x·0, −(−x), x^1, x^0) and returns the existing node when an identical one is
// already in the graph, so a common subexpression is one node however often it is written. Nothing is
// reordered (x·y and y·x are two nodes): a node is the operation the user wrote, and evaluating it is
// exactly that IEEE operation on its operands' values, whichever way the graph was built (parsed from a
// model file or traced from Python, docs/python.md). The simplifications preserve values too, up to the
// sign of a zero and 0·inf.
//
// Derivatives are graphs in the same graph: derivative(f, x) is ∂f/∂x by the chain rule applied node by
// node (forward mode, memoised per variable), gradient(f, vars) is ∇f by reverse accumulation (one sweep
// for all variables). Second derivatives are derivatives of derivatives. min/max/abs differentiate
// piecewise (the branch taken at the point; at a tie, min and max take the first argument's).
//
// All traversals are iterative, so deep graphs (an unrolled integrator) cannot overflow the stack.

#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "bomhe/models/types.hpp"

namespace bomhe::symbolic {

enum class Op : std::uint8_t {
  constant,
  variable,
  // unary
  neg,
  sqrt,
  exp,
  log,
  sin,
  cos,
  tan,
  tanh,
  abs,
  sign,  // derivative of abs: −1, 0 or 1 (not a user function)
  // binary
  add,
  sub,
  mul,
  div,
  pow,
  min,
  max,
  le,  // 1 if a <= b else 0 (derivatives of min and max; not a user function)
  gt,  // 1 if a > b else 0
};

bool is_unary(Op op);
bool is_binary(Op op);
// The user-level name of a function node ("sqrt", "min", ...); "" for operators and leaves.
const char* function_name(Op op);

using Id = int;

struct Node {
  Op op = Op::constant;
  Id a = -1, b = -1;   // operands (variable: a is the variable's index)
  double value = 0.0;  // constant nodes
};

// Thrown when a graph would exceed its node limit (a hostile model file must not exhaust the memory).
class GraphTooLarge : public InvalidInput {
 public:
  explicit GraphTooLarge(int limit);
};

class ExpressionGraph {
 public:
  static constexpr int kMaxNodes = 1000000;  // the default limit: a model's graph, derivatives included
  explicit ExpressionGraph(int max_nodes = kMaxNodes) : max_nodes_(max_nodes) {}

  Id constant(double v);
  // The variable named `name` (one node per name).
  Id variable(const std::string& name);
  Id make(Op op, Id a, Id b = -1);  // a node, simplified and hash-consed

  Id add(Id a, Id b) { return make(Op::add, a, b); }
  Id sub(Id a, Id b) { return make(Op::sub, a, b); }
  Id mul(Id a, Id b) { return make(Op::mul, a, b); }
  Id div(Id a, Id b) { return make(Op::div, a, b); }
  Id neg(Id a) { return make(Op::neg, a); }

  const Node& node(Id id) const { return nodes_[static_cast<std::size_t>(id)]; }
  int size() const { return static_cast<int>(nodes_.size()); }
  bool is_constant(Id id, double v) const;
  int variables() const { return static_cast<int>(variable_names_.size()); }
  const std::string& variable_name(int index) const {
    return variable_names_[static_cast<std::size_t>(index)];
  }
  // The variable node of `name`, or -1 when the graph has none.
  Id find_variable(const std::string& name) const;

  // ∂f/∂var (var a variable node).
  Id derivative(Id f, Id var);
  // (∂f/∂v_1, ..., ∂f/∂v_n) by reverse accumulation.
  std::vector<Id> gradient(Id f, const std::vector<Id>& vars);
  // f with the variables in `replace` (variable node -> node) replaced, rebuilt through make().
  std::vector<Id> substitute(const std::vector<Id>& roots, const std::unordered_map<Id, Id>& replace);
  // The nodes `roots` of `other` rebuilt in this graph (variables by name), children before parents
  // in argument order: the same structure gives the same ids whatever the history of `other`.
  std::vector<Id> import(const ExpressionGraph& other, const std::vector<Id>& roots);

  // Nodes reachable from roots, children before parents (operands in order), each once.
  std::vector<Id> postorder(const std::vector<Id>& roots) const;
  // Whether f depends on any variable for which `which(variable index)` is true.
  template <class Pred>
  bool depends_on(Id f, Pred which) const {
    for (Id n : postorder({f}))
      if (node(n).op == Op::variable && which(node(n).a)) return true;
    return false;
  }

 private:
  struct Key {
    Op op;
    Id a, b;
    std::uint64_t bits;
    bool operator==(const Key& o) const { return op == o.op && a == o.a && b == o.b && bits == o.bits; }
  };
  struct KeyHash {
    std::size_t operator()(const Key& k) const;
  };
  Id intern(const Node& n);
  Id simplify(Op op, Id a, Id b);  // -1 when no rule applies
  Id local_derivative(Id n, Id da, Id db);

  int max_nodes_;
  std::vector<Node> nodes_;
  std::unordered_map<Key, Id, KeyHash> index_;
  std::vector<std::string> variable_names_;
  std::unordered_map<std::string, Id> variable_ids_;
  // derivative memo: (variable, node) -> derivative node
  std::unordered_map<std::uint64_t, Id> derivative_memo_;
};

// Evaluates one node's operation (the tape's arithmetic, shared so that folding and evaluation agree).
double apply(Op op, double a, double b);

// Shortest text that reads back to exactly v (std::to_chars), e.g. "0.25", "1e-06", "-3".
std::string format_constant(double v);

// Infix text of nodes of a graph, parseable by parse_expression (expression_parser.hpp) back into the
// same nodes: operators with the grammar's precedence, parentheses only where the tree needs them,
// variables by name, and the nodes in `names` by their name (definitions).
class ExpressionPrinter {
 public:
  ExpressionPrinter(const ExpressionGraph& graph, std::unordered_map<Id, std::string> names)
      : g_(graph), names_(std::move(names)) {}
  // The text of `id`; a named node is printed as its definition (not as its own name) when
  // expand_name is true.
  std::string text(Id id, bool expand_name = false) const;

 private:
  std::string print(Id id, int context, bool expand) const;
  const ExpressionGraph& g_;
  std::unordered_map<Id, std::string> names_;
};

}  // namespace bomhe::symbolic
