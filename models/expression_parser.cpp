#include "bomhe/models/expression_parser.hpp"

#include <cctype>
#include <charconv>
#include <cmath>
#include <system_error>
#include <utility>

namespace bomhe::symbolic {

ExpressionError::ExpressionError(int column, const std::string& problem)
    : InvalidInput("column " + std::to_string(column) + ": " + problem), column_(column), problem_(problem) {}

namespace {

struct Function {
  const char* name;
  Op op;
  int arity;
};
constexpr Function kFunctions[] = {
    {"sqrt", Op::sqrt, 1}, {"exp", Op::exp, 1}, {"log", Op::log, 1},   {"sin", Op::sin, 1},
    {"cos", Op::cos, 1},   {"tan", Op::tan, 1}, {"tanh", Op::tanh, 1}, {"abs", Op::abs, 1},
    {"min", Op::min, 2},   {"max", Op::max, 2}, {"pow", Op::pow, 2},
};

const Function* find_function(const std::string& name) {
  for (const Function& f : kFunctions)
    if (name == f.name) return &f;
  return nullptr;
}

bool name_start(char c) { return std::isalpha(static_cast<unsigned char>(c)) || c == '_'; }
bool name_char(char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; }

class Parser {
 public:
  Parser(const std::string& text, ExpressionGraph& g, const NameLookup& lookup)
      : text_(text), g_(g), lookup_(lookup) {}

  Id parse() {
    skip_space();
    if (pos_ >= text_.size()) fail(pos_, "empty expression");
    const Id e = expression();
    skip_space();
    if (pos_ < text_.size()) {
      if (text_[pos_] == ')') fail(pos_, "unmatched ')'");
      fail(pos_, "unexpected " + describe_here() + " (an operator is missing?)");
    }
    return e;
  }

 private:
  [[noreturn]] void fail(std::size_t at, const std::string& problem) const {
    // Columns count characters: UTF-8 continuation bytes do not start one.
    int column = 1;
    for (std::size_t i = 0; i < at && i < text_.size(); ++i)
      if ((static_cast<unsigned char>(text_[i]) & 0xc0) != 0x80) ++column;
    throw ExpressionError(column, problem);
  }

  std::string describe_here() const {
    if (pos_ >= text_.size()) return "end of the expression";
    const char c = text_[pos_];
    if (name_start(c)) {
      std::size_t e = pos_;
      while (e < text_.size() && name_char(text_[e])) ++e;
      return "name \"" + text_.substr(pos_, e - pos_) + "\"";
    }
    if (std::isdigit(static_cast<unsigned char>(c)) || c == '.') return "number";
    const unsigned char u = static_cast<unsigned char>(c);
    if (u < 0x20 || u >= 0x7f) return "character";
    return std::string("'") + c + "'";
  }

  void skip_space() {
    while (pos_ < text_.size() &&
           (text_[pos_] == ' ' || text_[pos_] == '\t' || text_[pos_] == '\n' || text_[pos_] == '\r'))
      ++pos_;
  }
  bool peek(char c) {
    skip_space();
    return pos_ < text_.size() && text_[pos_] == c;
  }
  bool peek_power() {
    skip_space();
    if (pos_ < text_.size() && text_[pos_] == '^') return true;
    return pos_ + 1 < text_.size() && text_[pos_] == '*' && text_[pos_ + 1] == '*';
  }

  // One more nested construct, which starts at `at`.
  struct Depth {
    Depth(Parser& p, std::size_t at) : p_(p) {
      if (++p_.depth_ > kMaxExpressionDepth)
        p_.fail(at, "nested more than " + std::to_string(kMaxExpressionDepth) + " levels deep");
    }
    ~Depth() { --p_.depth_; }
    Parser& p_;
  };

  // Depth counts nested constructs: parentheses and function arguments, signs, exponents (each
  // recurses; kMaxExpressionDepth of them bound the stack).
  Id expression() {
    Id left = term();
    while (true) {
      if (peek('+')) {
        ++pos_;
        left = g_.add(left, term());
      } else if (peek('-')) {
        ++pos_;
        left = g_.sub(left, term());
      } else {
        return left;
      }
    }
  }

  Id term() {
    Id left = unary();
    while (true) {
      skip_space();
      if (pos_ < text_.size() && text_[pos_] == '*' && !(pos_ + 1 < text_.size() && text_[pos_ + 1] == '*')) {
        ++pos_;
        left = g_.mul(left, unary());
      } else if (peek('/')) {
        ++pos_;
        left = g_.div(left, unary());
      } else {
        return left;
      }
    }
  }

  Id unary() {
    if (peek('-') || peek('+')) {
      const Depth d(*this, pos_);
      const bool minus = text_[pos_++] == '-';
      const Id operand = unary();
      return minus ? g_.neg(operand) : operand;
    }
    return power();
  }

  Id power() {
    const Id base = primary();
    if (peek_power()) {
      const Depth d(*this, pos_);
      pos_ += text_[pos_] == '^' ? 1 : 2;
      return g_.make(Op::pow, base, unary());
    }
    return base;
  }

  Id primary() {
    skip_space();
    if (pos_ >= text_.size()) fail(pos_, "expected a number, a name or '(' at the end of the expression");
    const char c = text_[pos_];
    if (c == '(') {
      const Depth d(*this, pos_);
      const std::size_t open = pos_++;
      const Id e = expression();
      if (!peek(')')) {
        if (pos_ >= text_.size()) fail(open, "'(' is not closed");
        fail(pos_, "expected ')' or an operator, got " + describe_here());
      }
      ++pos_;
      return e;
    }
    if (std::isdigit(static_cast<unsigned char>(c)) || c == '.') return number();
    if (name_start(c)) return name();
    if (c == ')') fail(pos_, "expected a number, a name or '(' before ')'");
    if (c == ',') fail(pos_, "',' outside a function's arguments");
    if (c == '*' || c == '/' || c == '^') fail(pos_, "'" + std::string(1, c) + "' needs a left operand");
    fail(pos_, "unexpected " + describe_here());
  }

  Id number() {
    const std::size_t start = pos_;
    std::size_t e = pos_;
    bool digits = false;
    while (e < text_.size() && std::isdigit(static_cast<unsigned char>(text_[e]))) ++e, digits = true;
    if (e < text_.size() && text_[e] == '.') {
      ++e;
      while (e < text_.size() && std::isdigit(static_cast<unsigned char>(text_[e]))) ++e, digits = true;
    }
    if (!digits) fail(start, "malformed number");
    if (e < text_.size() && (text_[e] == 'e' || text_[e] == 'E')) {
      std::size_t k = e + 1;
      if (k < text_.size() && (text_[k] == '+' || text_[k] == '-')) ++k;
      if (k >= text_.size() || !std::isdigit(static_cast<unsigned char>(text_[k])))
        fail(start, "malformed number \"" + text_.substr(start, k - start) + "\" (an exponent needs digits)");
      while (k < text_.size() && std::isdigit(static_cast<unsigned char>(text_[k]))) ++k;
      e = k;
    }
    if (e < text_.size() && (name_char(text_[e]) || text_[e] == '.')) {
      std::size_t k = e;
      while (k < text_.size() && (name_char(text_[k]) || text_[k] == '.')) ++k;
      fail(start, "malformed number \"" + text_.substr(start, k - start) + "\"");
    }
    double v = 0.0;
    const auto r = std::from_chars(text_.data() + start, text_.data() + e, v);
    if (r.ec == std::errc::result_out_of_range) {
      // from_chars reports underflow as out of range too: a number too small for a double is 0.
      const double d = std::strtod(text_.substr(start, e - start).c_str(), nullptr);
      if (std::isinf(d) || d != 0.0)
        fail(start, "number \"" + text_.substr(start, e - start) + "\" is too large");
      v = 0.0;
    } else if (r.ec != std::errc() || r.ptr != text_.data() + e) {
      fail(start, "malformed number \"" + text_.substr(start, e - start) + "\"");
    }
    pos_ = e;
    return g_.constant(v);
  }

  Id name() {
    const std::size_t start = pos_;
    while (pos_ < text_.size() && name_char(text_[pos_])) ++pos_;
    const std::string n = text_.substr(start, pos_ - start);
    const Function* fn = find_function(n);
    if (peek('(')) {
      if (!fn) {
        std::string why;
        if (lookup_(n, why) >= 0) fail(start, "\"" + n + "\" is not a function");
        fail(start,
             "unknown function \"" + n + "\" (functions: sqrt exp log sin cos tan tanh abs min max pow)");
      }
      const Depth d(*this, start);
      const std::size_t open = pos_++;
      std::vector<Id> args;
      while (true) {
        args.push_back(expression());
        if (peek(',')) {
          ++pos_;
          continue;
        }
        if (peek(')')) {
          ++pos_;
          break;
        }
        if (pos_ >= text_.size()) fail(open, "'(' of " + n + " is not closed");
        fail(pos_, "expected ',' or ')' in the arguments of " + n + ", got " + describe_here());
      }
      if (static_cast<int>(args.size()) != fn->arity)
        fail(start, n + " takes " + std::to_string(fn->arity) +
                        (fn->arity == 1 ? " argument" : " arguments") + ", got " +
                        std::to_string(args.size()));
      return fn->arity == 1 ? g_.make(fn->op, args[0]) : g_.make(fn->op, args[0], args[1]);
    }
    if (fn) fail(start, "\"" + n + "\" is a function: write " + n + (fn->arity == 1 ? "(x)" : "(x, y)"));
    std::string why;
    const Id id = lookup_(n, why);
    if (id < 0) fail(start, why.empty() ? "unknown name \"" + n + "\"" : why);
    return id;
  }

  const std::string& text_;
  ExpressionGraph& g_;
  const NameLookup& lookup_;
  std::size_t pos_ = 0;
  int depth_ = 0;
};

}  // namespace

Id parse_expression(const std::string& text, ExpressionGraph& graph, const NameLookup& lookup) {
  return Parser(text, graph, lookup).parse();
}

bool is_function_name(const std::string& name) { return find_function(name) != nullptr; }

bool is_valid_name(const std::string& name) {
  if (name.empty() || !name_start(name[0])) return false;
  for (char c : name)
    if (!name_char(c)) return false;
  return !is_function_name(name);
}

}  // namespace bomhe::symbolic
