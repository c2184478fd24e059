#include "bomhe/models/expression.hpp"

#include <charconv>
#include <cmath>
#include <cstring>
#include <utility>

namespace bomhe::symbolic {

bool is_unary(Op op) { return op >= Op::neg && op <= Op::sign; }
bool is_binary(Op op) { return op >= Op::add; }

const char* function_name(Op op) {
  switch (op) {
    case Op::sqrt:
      return "sqrt";
    case Op::exp:
      return "exp";
    case Op::log:
      return "log";
    case Op::sin:
      return "sin";
    case Op::cos:
      return "cos";
    case Op::tan:
      return "tan";
    case Op::tanh:
      return "tanh";
    case Op::abs:
      return "abs";
    case Op::sign:
      return "sign";
    case Op::pow:
      return "pow";
    case Op::min:
      return "min";
    case Op::max:
      return "max";
    case Op::le:
      return "le";
    case Op::gt:
      return "gt";
    default:
      return "";
  }
}

GraphTooLarge::GraphTooLarge(int limit)
    : InvalidInput("the model's expression graph exceeds " + std::to_string(limit) +
                   " nodes (fewer integrator steps or a smaller model)") {}

double apply(Op op, double a, double b) {
  switch (op) {
    case Op::neg:
      return -a;
    case Op::sqrt:
      return std::sqrt(a);
    case Op::exp:
      return std::exp(a);
    case Op::log:
      return std::log(a);
    case Op::sin:
      return std::sin(a);
    case Op::cos:
      return std::cos(a);
    case Op::tan:
      return std::tan(a);
    case Op::tanh:
      return std::tanh(a);
    case Op::abs:
      return std::abs(a);
    case Op::sign:
      return a > 0.0 ? 1.0 : a < 0.0 ? -1.0 : 0.0;
    case Op::add:
      return a + b;
    case Op::sub:
      return a - b;
    case Op::mul:
      return a * b;
    case Op::div:
      return a / b;
    case Op::pow:
      return std::pow(a, b);
    case Op::min:
      return b < a ? b : a;  // a at a tie, as the derivative (le) takes a's branch
    case Op::max:
      return b > a ? b : a;
    case Op::le:
      return a <= b ? 1.0 : 0.0;
    case Op::gt:
      return a > b ? 1.0 : 0.0;
    case Op::constant:
    case Op::variable:
      break;
  }
  return 0.0;
}

std::string format_constant(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::size_t ExpressionGraph::KeyHash::operator()(const Key& k) const {
  std::uint64_t h = static_cast<std::uint64_t>(k.op) * 0x9e3779b97f4a7c15ULL;
  h ^= (static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.a)) + 0x632be59bd9b4e019ULL) + (h << 6) +
       (h >> 2);
  h ^= (static_cast<std::uint64_t>(static_cast<std::uint32_t>(k.b)) + 0x85ebca77c2b2ae63ULL) + (h << 6) +
       (h >> 2);
  h ^= (k.bits + 0xc2b2ae3d27d4eb4fULL) + (h << 6) + (h >> 2);
  return static_cast<std::size_t>(h);
}

Id ExpressionGraph::intern(const Node& n) {
  std::uint64_t bits = 0;
  if (n.op == Op::constant) std::memcpy(&bits, &n.value, sizeof bits);
  const Key key{n.op, n.a, n.b, bits};
  const auto it = index_.find(key);
  if (it != index_.end()) return it->second;
  if (size() >= max_nodes_) throw GraphTooLarge(max_nodes_);
  const Id id = size();
  nodes_.push_back(n);
  index_.emplace(key, id);
  return id;
}

Id ExpressionGraph::constant(double v) {
  if (!std::isfinite(v))
    throw InvalidInput("an expression constant must be finite, got " + std::to_string(v));
  Node n;
  n.op = Op::constant;
  n.value = v;
  return intern(n);
}

Id ExpressionGraph::variable(const std::string& name) {
  const auto it = variable_ids_.find(name);
  if (it != variable_ids_.end()) return it->second;
  Node n;
  n.op = Op::variable;
  n.a = variables();
  const Id id = intern(n);
  variable_names_.push_back(name);
  variable_ids_.emplace(name, id);
  return id;
}

Id ExpressionGraph::find_variable(const std::string& name) const {
  const auto it = variable_ids_.find(name);
  return it == variable_ids_.end() ? -1 : it->second;
}

bool ExpressionGraph::is_constant(Id id, double v) const {
  const Node& n = node(id);
  return n.op == Op::constant && n.value == v;
}

Id ExpressionGraph::simplify(Op op, Id a, Id b) {
  const Node na = node(a);
  const bool ca = na.op == Op::constant;
  const bool cb = b >= 0 && node(b).op == Op::constant;
  if (ca && (b < 0 || cb)) {
    const double v = apply(op, na.value, b >= 0 ? node(b).value : 0.0);
    if (std::isfinite(v)) return constant(v);
  }
  switch (op) {
    case Op::neg:
      if (na.op == Op::neg) return na.a;
      break;
    case Op::add:
      if (is_constant(a, 0.0)) return b;
      if (is_constant(b, 0.0)) return a;
      break;
    case Op::sub:
      if (is_constant(b, 0.0)) return a;
      if (is_constant(a, 0.0)) return make(Op::neg, b);
      break;
    case Op::mul:
      if (is_constant(a, 0.0) || is_constant(b, 0.0)) return constant(0.0);
      if (is_constant(a, 1.0)) return b;
      if (is_constant(b, 1.0)) return a;
      if (is_constant(a, -1.0)) return make(Op::neg, b);
      if (is_constant(b, -1.0)) return make(Op::neg, a);
      break;
    case Op::div:
      if (is_constant(b, 1.0)) return a;
      if (is_constant(b, -1.0)) return make(Op::neg, a);
      if (is_constant(a, 0.0)) return constant(0.0);
      break;
    case Op::pow:
      if (is_constant(b, 1.0)) return a;
      if (is_constant(b, 0.0)) return constant(1.0);
      break;
    default:
      break;
  }
  return -1;
}

Id ExpressionGraph::make(Op op, Id a, Id b) {
  if (op == Op::constant || op == Op::variable)
    throw InvalidInput("ExpressionGraph::make: use constant() or variable() for leaves");
  if (a < 0 || a >= size() || (is_binary(op) ? (b < 0 || b >= size()) : b != -1))
    throw InvalidInput("ExpressionGraph::make: operand out of range");
  const Id s = simplify(op, a, b);
  if (s >= 0) return s;
  Node n;
  n.op = op;
  n.a = a;
  n.b = b;
  return intern(n);
}

std::vector<Id> ExpressionGraph::postorder(const std::vector<Id>& roots) const {
  std::vector<Id> order;
  std::vector<char> seen(nodes_.size(), 0);
  std::vector<std::pair<Id, int>> stack;  // (node, operands pushed so far)
  for (Id r : roots) {
    if (seen[static_cast<std::size_t>(r)]) continue;
    stack.push_back({r, 0});
    seen[static_cast<std::size_t>(r)] = 1;
    while (!stack.empty()) {
      auto& [id, k] = stack.back();
      const Node& n = node(id);
      const int arity = n.op == Op::constant || n.op == Op::variable ? 0 : is_binary(n.op) ? 2 : 1;
      if (k < arity) {
        const Id c = k == 0 ? n.a : n.b;
        ++k;
        if (!seen[static_cast<std::size_t>(c)]) {
          seen[static_cast<std::size_t>(c)] = 1;
          stack.push_back({c, 0});
        }
        continue;
      }
      order.push_back(id);
      stack.pop_back();
    }
  }
  return order;
}

Id ExpressionGraph::local_derivative(Id id, Id da, Id db) {
  const Node n = node(id);
  const Id zero = constant(0.0);
  if (da == zero && (db < 0 || db == zero)) return zero;
  const Id a = n.a, b = n.b;
  switch (n.op) {
    case Op::neg:
      return neg(da);
    case Op::add:
      return add(da, db);
    case Op::sub:
      return sub(da, db);
    case Op::mul:
      return add(mul(da, b), mul(a, db));
    case Op::div:  // (da − q db) / b with q = a / b, the node itself
      return div(sub(da, mul(id, db)), b);
    case Op::pow: {
      const Id t1 = mul(mul(b, make(Op::pow, a, sub(b, constant(1.0)))), da);
      if (db == zero) return t1;
      return add(t1, mul(mul(id, make(Op::log, a)), db));
    }
    case Op::sqrt:
      return div(da, mul(constant(2.0), id));
    case Op::exp:
      return mul(id, da);
    case Op::log:
      return div(da, a);
    case Op::sin:
      return mul(make(Op::cos, a), da);
    case Op::cos:
      return neg(mul(make(Op::sin, a), da));
    case Op::tan:
      return mul(add(constant(1.0), mul(id, id)), da);
    case Op::tanh:
      return mul(sub(constant(1.0), mul(id, id)), da);
    case Op::abs:
      return mul(make(Op::sign, a), da);
    case Op::min:
      return add(mul(make(Op::le, a, b), da), mul(make(Op::gt, a, b), db));
    case Op::max:
      return add(mul(make(Op::le, b, a), da), mul(make(Op::gt, b, a), db));
    default:  // sign, le, gt: piecewise constant
      return zero;
  }
}

Id ExpressionGraph::derivative(Id f, Id var) {
  if (node(var).op != Op::variable) throw InvalidInput("ExpressionGraph::derivative: not a variable");
  auto key = [var](Id n) { return (static_cast<std::uint64_t>(var) << 32) | static_cast<std::uint32_t>(n); };
  if (const auto it = derivative_memo_.find(key(f)); it != derivative_memo_.end()) return it->second;
  const Id zero = constant(0.0), one = constant(1.0);
  for (Id n : postorder({f})) {
    if (derivative_memo_.count(key(n))) continue;
    const Node nd = node(n);
    Id d;
    if (nd.op == Op::constant)
      d = zero;
    else if (nd.op == Op::variable)
      d = n == var ? one : zero;
    else
      d = local_derivative(n, derivative_memo_.at(key(nd.a)),
                           nd.b >= 0 ? derivative_memo_.at(key(nd.b)) : -1);
    derivative_memo_.emplace(key(n), d);
  }
  return derivative_memo_.at(key(f));
}

std::vector<Id> ExpressionGraph::gradient(Id f, const std::vector<Id>& vars) {
  const std::vector<Id> order = postorder({f});
  // Only nodes that depend on one of vars carry adjoints worth propagating.
  std::unordered_map<Id, char> depends;
  for (Id v : vars) depends[v] = 1;
  for (Id n : order) {
    const Node& nd = node(n);
    if (nd.op == Op::constant || nd.op == Op::variable) continue;
    if (depends.count(nd.a) || (nd.b >= 0 && depends.count(nd.b))) depends[n] = 1;
  }
  std::unordered_map<Id, Id> adj;
  auto push = [&](Id c, Id contribution) {
    if (!depends.count(c)) return;
    const auto it = adj.find(c);
    if (it == adj.end())
      adj.emplace(c, contribution);
    else
      it->second = add(it->second, contribution);
  };
  adj.emplace(f, constant(1.0));
  for (auto it = order.rbegin(); it != order.rend(); ++it) {
    const Id n = *it;
    const Node nd = node(n);
    if (nd.op == Op::constant || nd.op == Op::variable || !depends.count(n)) continue;
    const auto found = adj.find(n);
    if (found == adj.end()) continue;
    const Id A = found->second;
    const Id a = nd.a, b = nd.b;
    switch (nd.op) {
      case Op::neg:
        push(a, neg(A));
        break;
      case Op::add:
        push(a, A);
        push(b, A);
        break;
      case Op::sub:
        push(a, A);
        push(b, neg(A));
        break;
      case Op::mul:
        push(a, mul(A, b));
        push(b, mul(A, a));
        break;
      case Op::div:
        push(a, div(A, b));
        push(b, neg(div(mul(A, n), b)));
        break;
      case Op::pow:
        push(a, mul(A, mul(b, make(Op::pow, a, sub(b, constant(1.0))))));
        if (depends.count(b)) push(b, mul(A, mul(n, make(Op::log, a))));
        break;
      case Op::sqrt:
        push(a, div(A, mul(constant(2.0), n)));
        break;
      case Op::exp:
        push(a, mul(A, n));
        break;
      case Op::log:
        push(a, div(A, a));
        break;
      case Op::sin:
        push(a, mul(A, make(Op::cos, a)));
        break;
      case Op::cos:
        push(a, neg(mul(A, make(Op::sin, a))));
        break;
      case Op::tan:
        push(a, mul(A, add(constant(1.0), mul(n, n))));
        break;
      case Op::tanh:
        push(a, mul(A, sub(constant(1.0), mul(n, n))));
        break;
      case Op::abs:
        push(a, mul(A, make(Op::sign, a)));
        break;
      case Op::min:
        push(a, mul(A, make(Op::le, a, b)));
        push(b, mul(A, make(Op::gt, a, b)));
        break;
      case Op::max:
        push(a, mul(A, make(Op::le, b, a)));
        push(b, mul(A, make(Op::gt, b, a)));
        break;
      default:  // sign, le, gt
        break;
    }
  }
  std::vector<Id> g;
  g.reserve(vars.size());
  for (Id v : vars) {
    const auto it = adj.find(v);
    g.push_back(it == adj.end() ? constant(0.0) : it->second);
  }
  return g;
}

std::vector<Id> ExpressionGraph::substitute(const std::vector<Id>& roots,
                                            const std::unordered_map<Id, Id>& replace) {
  std::unordered_map<Id, Id> map;
  for (Id n : postorder(roots)) {
    const Node nd = node(n);
    if (nd.op == Op::constant || nd.op == Op::variable) {
      const auto it = replace.find(n);
      map.emplace(n, it == replace.end() ? n : it->second);
    } else {
      map.emplace(n, make(nd.op, map.at(nd.a), nd.b >= 0 ? map.at(nd.b) : -1));
    }
  }
  std::vector<Id> out;
  out.reserve(roots.size());
  for (Id r : roots) out.push_back(map.at(r));
  return out;
}

std::vector<Id> ExpressionGraph::import(const ExpressionGraph& other, const std::vector<Id>& roots) {
  std::unordered_map<Id, Id> map;
  for (Id n : other.postorder(roots)) {
    const Node& nd = other.node(n);
    Id id;
    if (nd.op == Op::constant)
      id = constant(nd.value);
    else if (nd.op == Op::variable)
      id = variable(other.variable_name(nd.a));
    else
      id = make(nd.op, map.at(nd.a), nd.b >= 0 ? map.at(nd.b) : -1);
    map.emplace(n, id);
  }
  std::vector<Id> out;
  out.reserve(roots.size());
  for (Id r : roots) out.push_back(map.at(r));
  return out;
}

// ---- printing ------------------------------------------------------------------------------------

namespace {
// Precedence levels of the grammar (expression_parser.hpp).
constexpr int kAdditive = 1, kMultiplicative = 2, kUnary = 3, kPower = 4, kAtom = 5;
}  // namespace

std::string ExpressionPrinter::text(Id id, bool expand_name) const { return print(id, 0, expand_name); }

std::string ExpressionPrinter::print(Id id, int context, bool expand) const {
  // `context` is the lowest precedence the position takes without parentheses (0: anything, at the
  // start of an expression or a function argument). A unary minus is parenthesised everywhere but
  // there, for the reader.
  if (!expand) {
    const auto it = names_.find(id);
    if (it != names_.end()) return it->second;
  }
  const Node& n = g_.node(id);
  int prec = kAtom;
  std::string s;
  switch (n.op) {
    case Op::constant:
      s = format_constant(n.value);
      prec = std::signbit(n.value) ? kUnary : kAtom;
      break;
    case Op::variable:
      s = g_.variable_name(n.a);
      break;
    case Op::neg:
      s = "-" + print(n.a, kPower, false);
      prec = kUnary;
      break;
    case Op::add:
    case Op::sub:
      s = print(n.a, kAdditive, false) + (n.op == Op::add ? " + " : " - ") +
          print(n.b, kMultiplicative, false);
      prec = kAdditive;
      break;
    case Op::mul:
    case Op::div:
      s = print(n.a, kMultiplicative, false) + (n.op == Op::mul ? "*" : "/") + print(n.b, kPower, false);
      prec = kMultiplicative;
      break;
    case Op::pow:
      s = print(n.a, kAtom, false) + "^" + print(n.b, kAtom, false);
      prec = kPower;
      break;
    default:
      s = std::string(function_name(n.op)) + "(" + print(n.a, 0, false) +
          (is_binary(n.op) ? ", " + print(n.b, 0, false) : std::string()) + ")";
      break;
  }
  const bool parens = context != 0 && (prec < context || prec == kUnary);
  return parens ? "(" + s + ")" : s;
}

}  // namespace bomhe::symbolic
