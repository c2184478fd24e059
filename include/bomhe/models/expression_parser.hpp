#pragma once
// The expression language of symbolic model files (docs/user-guide.md, "Symbolic model file"):
//
//   expression := term (("+" | "-") term)*
//   term       := unary (("*" | "/") unary)*
//   unary      := ("-" | "+") unary | power
//   power      := primary (("^" | "**") unary)?          right-associative: a^b^c = a^(b^c)
//   primary    := number | name | function "(" expression ("," expression)* ")" | "(" expression ")"
//
// as in Python (so that -x^2 = -(x^2) and 2^-1 = 0.5, and an expression traced from Python with
// bomhe.sym builds the same graph as its text). Numbers: 12, 1.5, .5, 5., 1e-3, 2.5E+4. Names:
// [A-Za-z_][A-Za-z0-9_]*. Functions: sqrt exp log sin cos tan tanh abs (one argument), min max pow
// (two). Whitespace is ignored.

#include <functional>
#include <string>

#include "bomhe/models/expression.hpp"

namespace bomhe::symbolic {

// A syntax error or an unknown name at a 1-based column (characters, not bytes) of the text.
// what() reads "column <c>: <problem>".
class ExpressionError : public InvalidInput {
 public:
  ExpressionError(int column, const std::string& problem);
  int column() const { return column_; }
  const std::string& problem() const { return problem_; }

 private:
  int column_;
  std::string problem_;
};

// Resolves a name to its node; returns -1 and sets `why` (e.g. `unknown name "k3"`) when the name
// cannot be used here.
using NameLookup = std::function<Id(const std::string& name, std::string& why)>;

// Parses `text` into nodes of `graph`. Throws ExpressionError. Nesting deeper than kMaxDepth
// parentheses or operators is an error (not a stack overflow).
constexpr int kMaxExpressionDepth = 200;
Id parse_expression(const std::string& text, ExpressionGraph& graph, const NameLookup& lookup);

// Whether `name` is a function of the language ("sqrt", ..., "pow"), and its number of arguments.
bool is_function_name(const std::string& name);
// A valid name of the language that is not a function name.
bool is_valid_name(const std::string& name);

}  // namespace bomhe::symbolic
