// Symbolic models (models/expression*.hpp, models/symbolic_model.hpp): the expression language and its
// errors, the graph's simplifications and printer, the tape's arithmetic, every first and second
// derivative against central finite differences, and the symbolic reactor against the built-in one.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <unordered_map>

#include "bomhe/models/expression.hpp"
#include "bomhe/models/expression_parser.hpp"
#include "bomhe/models/expression_tape.hpp"
#include "bomhe/models/random.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/symbolic_model.hpp"
#include "support/finite_difference.hpp"
#include "support/symbolic_systems.hpp"

// A namespace of its own: the tests of a folder are compiled in unity batches.
namespace symbolic_model_test {
namespace {

using bomhe::InvalidInput;
using bomhe::Mat;
using bomhe::Model;
using bomhe::Rng;
using bomhe::SymbolicModel;
using bomhe::SymbolicModelError;
using bomhe::SymbolicModelText;
using bomhe::Vec;
using bomhe::symbolic::ExpressionError;
using bomhe::symbolic::ExpressionGraph;
using bomhe::symbolic::ExpressionTape;
using bomhe::symbolic::Id;
using bomhe::symbolic::Op;
using bomhe::testing::fd_hessian_from_gradient;
using bomhe::testing::fd_jacobian;
using bomhe::testing::scaled_error;

// Parses `text` over the variables x, y, z and evaluates it at (x, y, z).
double eval(const std::string& text, double x = 0.0, double y = 0.0, double z = 0.0) {
  ExpressionGraph g;
  const std::vector<Id> vars = {g.variable("x"), g.variable("y"), g.variable("z")};
  const Id e = bomhe::symbolic::parse_expression(
      text, g, [&](const std::string& n, std::string&) { return g.find_variable(n); });
  const ExpressionTape tape(g, {e}, {vars}, {});
  const double in[] = {x, y, z};
  const double* blocks[] = {in};
  const std::vector<double> preset = tape.preset({});
  double out = 0.0;
  tape.evaluate(blocks, preset.data(), &out);
  return out;
}

// The error of parsing `text` over x, y, z: its column and problem.
std::pair<int, std::string> parse_error(const std::string& text) {
  try {
    eval(text);
  } catch (const ExpressionError& e) {
    return {e.column(), e.problem()};
  }
  return {0, "no error"};
}

TEST(ExpressionParser, PrecedenceAndAssociativityAreThoseOfPython) {
  EXPECT_EQ(eval("-2^2"), -4.0);
  EXPECT_EQ(eval("2^-1"), 0.5);
  EXPECT_EQ(eval("2^3^2"), 512.0);
  EXPECT_EQ(eval("2**3**2"), 512.0);
  EXPECT_EQ(eval("(2^3)^2"), 64.0);
  EXPECT_EQ(eval("1 - 2 - 3"), -4.0);
  EXPECT_EQ(eval("8/4/2"), 1.0);
  EXPECT_EQ(eval("2*3 + 4*5"), 26.0);
  EXPECT_EQ(eval("(1 + 2)*3"), 9.0);
  EXPECT_EQ(eval("+3 - -2"), 5.0);
  EXPECT_EQ(eval("2*-3"), -6.0);
  EXPECT_EQ(eval("1e-3*1000 + .5 + 5. + 2.5E+1"), 31.5);
  EXPECT_EQ(eval("x*y - z", 2, 3, 4), 2.0);
  EXPECT_EQ(eval("-x^2", 3), -9.0);
  EXPECT_EQ(eval("min(3, x) + max(1, 4) + pow(2, 10) + abs(-3)", 2), 1033.0);
  EXPECT_EQ(eval("sqrt(x) + exp(y) + log(z)", 2, 0.5, 3), std::sqrt(2.0) + std::exp(0.5) + std::log(3.0));
  EXPECT_EQ(eval("sin(x) * cos(y) / tan(z) - tanh(x)", 0.3, 0.4, 0.5),
            std::sin(0.3) * std::cos(0.4) / std::tan(0.5) - std::tanh(0.3));
  EXPECT_EQ(eval(" \t x\n+ 1 ", 1), 2.0);
}

TEST(ExpressionParser, ErrorsNameTheColumnAndTheProblem) {
  EXPECT_EQ(parse_error("x + k3"), std::make_pair(5, std::string("unknown name \"k3\"")));
  EXPECT_EQ(parse_error("x +* y").first, 4);
  EXPECT_EQ(parse_error("x + ").first, 5);
  EXPECT_EQ(parse_error("(x + 1").first, 1);
  EXPECT_NE(parse_error("(x + 1").second.find("not closed"), std::string::npos);
  EXPECT_EQ(parse_error("x)"), std::make_pair(2, std::string("unmatched ')'")));
  EXPECT_EQ(parse_error("2x").first, 1);
  EXPECT_NE(parse_error("2x").second.find("malformed number"), std::string::npos);
  EXPECT_NE(parse_error("1e+").second.find("exponent"), std::string::npos);
  EXPECT_NE(parse_error("1.2.3").second.find("malformed number"), std::string::npos);
  EXPECT_NE(parse_error("1e999").second.find("too large"), std::string::npos);
  EXPECT_EQ(parse_error("x * sqrt").first, 5);
  EXPECT_NE(parse_error("x * sqrt").second.find("is a function"), std::string::npos);
  EXPECT_EQ(parse_error("sqrt(x, y)"), std::make_pair(1, std::string("sqrt takes 1 argument, got 2")));
  EXPECT_EQ(parse_error("min(x)"), std::make_pair(1, std::string("min takes 2 arguments, got 1")));
  EXPECT_NE(parse_error("foo(x)").second.find("unknown function \"foo\""), std::string::npos);
  EXPECT_EQ(parse_error("x(2)"), std::make_pair(1, std::string("\"x\" is not a function")));
  EXPECT_EQ(parse_error("").second, "empty expression");
  EXPECT_EQ(parse_error("   ").second, "empty expression");
  EXPECT_EQ(parse_error("x # y").first, 3);
  EXPECT_EQ(parse_error("x y").first, 3);
  EXPECT_EQ(parse_error("x, y").first, 2);
  EXPECT_EQ(parse_error("sqrt(x").first, 5);
  // Columns count characters, not bytes: "é" is two bytes.
  EXPECT_EQ(parse_error("x + \xc3\xa9").first, 5);
  // Deep nesting is an error, not a stack overflow.
  EXPECT_NE(parse_error(std::string(100000, '(') + "x").second.find("nested"), std::string::npos);
  EXPECT_NE(parse_error(std::string(100000, '-') + "x").second.find("nested"), std::string::npos);
  std::string tower = "x";
  for (int i = 0; i < 100000; ++i) tower += "^x";
  EXPECT_NE(parse_error(tower).second.find("nested"), std::string::npos);
  std::string calls;
  for (int i = 0; i < 100000; ++i) calls += "sin(";
  calls += "x";
  EXPECT_NE(parse_error(calls).second.find("nested"), std::string::npos);
  // 200 levels are allowed, the 201st is not.
  EXPECT_EQ(eval(std::string(200, '(') + "2" + std::string(200, ')')), 2.0);
  EXPECT_EQ(parse_error(std::string(201, '(') + "2" + std::string(201, ')')).first, 201);
}

TEST(ExpressionGraph, SharesCommonSubexpressionsAndSimplifies) {
  ExpressionGraph g;
  const Id x = g.variable("x"), y = g.variable("y");
  EXPECT_EQ(g.variable("x"), x);
  const Id xy = g.mul(x, y);
  EXPECT_EQ(g.mul(x, y), xy);
  EXPECT_NE(g.mul(y, x), xy);  // nothing is reordered
  EXPECT_EQ(g.add(xy, g.constant(0.0)), xy);
  EXPECT_EQ(g.mul(g.constant(1.0), xy), xy);
  EXPECT_EQ(g.mul(xy, g.constant(0.0)), g.constant(0.0));
  EXPECT_EQ(g.neg(g.neg(xy)), xy);
  EXPECT_EQ(g.sub(g.constant(0.0), xy), g.neg(xy));
  EXPECT_EQ(g.make(Op::pow, xy, g.constant(1.0)), xy);
  EXPECT_EQ(g.mul(g.constant(0.1), g.constant(3.0)), g.constant(0.1 * 3.0));
  // A fold that would not be finite stays an operation (evaluated, to inf, at run time).
  EXPECT_EQ(g.node(g.div(g.constant(1.0), g.constant(0.0))).op, Op::div);
  EXPECT_THROW(g.constant(std::numeric_limits<double>::infinity()), InvalidInput);
}

TEST(ExpressionPrinter, PrintsTextThatParsesBackToTheSameNode) {
  // Random trees over every operation: the printed text of each node, parsed into the same graph,
  // is that node (hash-consing makes the comparison exact).
  ExpressionGraph g;
  const std::vector<Id> leaves = {g.variable("x"),  g.variable("y"),  g.constant(2.0),
                                  g.constant(-0.5), g.constant(1e-7), g.constant(3.25e12)};
  const Op unary[] = {Op::neg, Op::sqrt, Op::exp, Op::log, Op::sin, Op::cos, Op::tan, Op::tanh, Op::abs};
  const Op binary[] = {Op::add, Op::sub, Op::mul, Op::div, Op::pow, Op::min, Op::max};
  Rng rng(5);
  std::vector<Id> pool = leaves;
  for (int i = 0; i < 400; ++i) {
    const int size = static_cast<int>(pool.size());
    const Id a = pool[static_cast<std::size_t>(rng.uniform_int(size))];
    const Id b = pool[static_cast<std::size_t>(rng.uniform_int(size))];
    const Id n =
        rng.uniform() < 0.3 ? g.make(unary[rng.uniform_int(9)], a) : g.make(binary[rng.uniform_int(7)], a, b);
    pool.push_back(n);
  }
  const bomhe::symbolic::ExpressionPrinter printer(g, {});
  for (Id n : pool) {
    const std::string text = printer.text(n);
    const Id back = bomhe::symbolic::parse_expression(
        text, g, [&](const std::string& name, std::string&) { return g.find_variable(name); });
    ASSERT_EQ(back, n) << text;
  }
  EXPECT_EQ(printer.text(g.sub(g.variable("x"), g.add(g.variable("y"), g.constant(2.0)))), "x - (y + 2)");
  EXPECT_EQ(printer.text(g.neg(g.make(Op::pow, g.variable("x"), g.constant(2.0)))), "-x^2");
  EXPECT_EQ(printer.text(g.make(Op::pow, g.neg(g.variable("x")), g.constant(2.0))), "(-x)^2");
}

TEST(ExpressionTape, ComputesExactlyTheGraphsArithmetic) {
  // Every operation on ordinary and special values, tape against symbolic::apply (constant folding).
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> values = {0.3, -1.7, 0.0, -0.0, 2.0, 1e300, -inf, inf, nan};
  const Op ops[] = {Op::neg,  Op::sqrt, Op::exp,  Op::log, Op::sin, Op::cos, Op::tan,
                    Op::tanh, Op::abs,  Op::sign, Op::add, Op::sub, Op::mul, Op::div,
                    Op::pow,  Op::min,  Op::max,  Op::le,  Op::gt};
  for (Op op : ops) {
    ExpressionGraph g;
    const Id a = g.variable("a"), b = g.variable("b");
    const Id e = bomhe::symbolic::is_binary(op) ? g.make(op, a, b) : g.make(op, a);
    const ExpressionTape tape(g, {e}, {{a, b}}, {});
    const std::vector<double> preset = tape.preset({});
    for (double va : values)
      for (double vb : values) {
        const double in[] = {va, vb};
        const double* blocks[] = {in};
        double out = 0.0;
        tape.evaluate(blocks, preset.data(), &out);
        const double ref = bomhe::symbolic::apply(op, va, vb);
        EXPECT_TRUE((std::isnan(out) && std::isnan(ref)) || std::memcmp(&out, &ref, sizeof out) == 0)
            << static_cast<int>(op) << " " << va << " " << vb;
      }
  }
}

TEST(ExpressionTape, FusedProductsRoundAsTheGraphDoes) {
  // Random graphs of sums, differences, products and negations (the fused forms a·b ± c, c − a·b,
  // a·b ± c·d, (a·b)·c, −(a·b)) with a few roots, so that interior products are fused: the tape equals
  // evaluating the graph node by node with symbolic::apply, bit for bit.
  Rng rng(6);
  int fused = 0;
  for (int trial = 0; trial < 20; ++trial) {
    ExpressionGraph g;
    const std::vector<Id> vars = {g.variable("a"), g.variable("b"), g.variable("c"), g.variable("d")};
    std::vector<Id> pool = vars;
    pool.push_back(g.constant(0.7));
    const Op ops[] = {Op::add, Op::sub, Op::mul, Op::mul, Op::neg, Op::div, Op::sin};
    for (int i = 0; i < 60; ++i) {
      const int size = static_cast<int>(pool.size());
      const Id x = pool[static_cast<std::size_t>(rng.uniform_int(size))];
      const Id y = pool[static_cast<std::size_t>(rng.uniform_int(size))];
      const Op op = ops[rng.uniform_int(7)];
      pool.push_back(bomhe::symbolic::is_binary(op) ? g.make(op, x, y) : g.make(op, x));
    }
    const std::vector<Id> roots(pool.end() - 3, pool.end());
    const ExpressionTape tape(g, roots, {vars}, {});
    const double in[] = {rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2)};
    std::unordered_map<Id, double> value;
    for (Id n : g.postorder(roots)) {
      const bomhe::symbolic::Node& nd = g.node(n);
      value[n] = nd.op == Op::constant ? nd.value
                 : nd.op == Op::variable
                     ? in[nd.a]
                     : bomhe::symbolic::apply(nd.op, value[nd.a], nd.b >= 0 ? value[nd.b] : 0.0);
    }
    const double* blocks[] = {in};
    const std::vector<double> preset = tape.preset({});
    double out[3];
    tape.evaluate(blocks, preset.data(), out);
    for (int k = 0; k < 3; ++k) {
      const double ref = value[roots[static_cast<std::size_t>(k)]];
      EXPECT_TRUE((std::isnan(out[k]) && std::isnan(ref)) || std::memcmp(&out[k], &ref, sizeof ref) == 0)
          << tape.listing();
    }
    const std::string listing = tape.listing();
    for (const char* form : {"madd", "msub", "nmsub", "dot2", "mul3", "negmul"})
      fused += listing.find(std::string(" = ") + form + " ") != std::string::npos ? 1 : 0;
  }
  EXPECT_GT(fused, 20);  // the fused forms did occur
}

Vec uniform(Rng& rng, int n, double lo, double hi) {
  Vec v(n);
  for (int i = 0; i < n; ++i) v[i] = rng.uniform(lo, hi);
  return v;
}

// Jacobians against central differences of f and h; contracted Hessians against central differences of
// the (already checked) gradients Jᵀλ and Hᵀμ; the _into forms equal the by-value ones.
void expect_derivatives_match_fd(const Model& m, const Vec& x, const Vec& u, const Vec& lambda, const Vec& mu,
                                 double tol) {
  const auto fx = [&](const Vec& z) { return m.f(z, u); };
  const auto hx = [&](const Vec& z) { return m.h(z); };
  EXPECT_LT(scaled_error(m.f_jacobian(x, u), fd_jacobian(fx, x)), tol) << "f_jacobian at " << x.transpose();
  EXPECT_LT(scaled_error(m.h_jacobian(x), fd_jacobian(hx, x)), tol) << "h_jacobian at " << x.transpose();
  const auto gf = [&](const Vec& z) -> Vec { return m.f_jacobian(z, u).transpose() * lambda; };
  const auto gh = [&](const Vec& z) -> Vec { return m.h_jacobian(z).transpose() * mu; };
  const Mat Hf = m.f_hessian(x, u, lambda), Hh = m.h_hessian(x, mu);
  EXPECT_LT(scaled_error(Hf, fd_hessian_from_gradient(gf, x)), tol) << "f_hessian at " << x.transpose();
  EXPECT_LT(scaled_error(Hh, fd_hessian_from_gradient(gh, x)), tol) << "h_hessian at " << x.transpose();
  EXPECT_EQ(Hf, Hf.transpose());
  EXPECT_EQ(Hh, Hh.transpose());
  Vec v;
  Mat M;
  m.f_into(x, u, v);
  EXPECT_EQ(v, m.f(x, u));
  m.h_into(x, v);
  EXPECT_EQ(v, m.h(x));
  m.f_jacobian_into(x, u, M);
  EXPECT_EQ(M, m.f_jacobian(x, u));
  m.h_jacobian_into(x, M);
  EXPECT_EQ(M, m.h_jacobian(x));
  m.f_hessian_into(x, u, lambda, M);
  EXPECT_EQ(M, Hf);
  m.h_hessian_into(x, mu, M);
  EXPECT_EQ(M, Hh);
}

TEST(SymbolicModel, ReactorDerivativesMatchFiniteDifferences) {
  const SymbolicModel m(bomhe::testing::symbolic_reactor_text());
  Rng rng(21);
  for (int trial = 0; trial < 10; ++trial)
    expect_derivatives_match_fd(m, uniform(rng, 3, 0.0, 2.0), Vec(), uniform(rng, 3, -2, 2),
                                uniform(rng, 1, -2, 2), 1e-7);
}

TEST(SymbolicModel, EveryFunctionDifferentiatesCorrectlyThroughTheIntegrator) {
  const SymbolicModel m(bomhe::testing::symbolic_mixed_text());
  Rng rng(22);
  int checked = 0;
  while (checked < 12) {
    const Vec x = uniform(rng, 3, 0.4, 1.5);
    // Away from the kinks of max(a, b) and min(c, 0.5) (the others are never near theirs here).
    if (std::abs(x[0] - x[1]) < 1e-3 || std::abs(x[2] - 0.5) < 1e-3) continue;
    expect_derivatives_match_fd(m, x, uniform(rng, 1, -1, 1), uniform(rng, 3, -2, 2), uniform(rng, 3, -2, 2),
                                1e-6);
    ++checked;
  }
}

TEST(SymbolicModel, DiscreteStepModelWithInputs) {
  const SymbolicModel m(bomhe::testing::symbolic_discrete_text());
  EXPECT_EQ(m.nx(), 4);
  EXPECT_EQ(m.nu(), 2);
  EXPECT_EQ(m.ny(), 2);
  Rng rng(23);
  for (int trial = 0; trial < 10; ++trial)
    expect_derivatives_match_fd(m, uniform(rng, 4, 0.2, 2.0), uniform(rng, 2, -1, 1), uniform(rng, 4, -2, 2),
                                uniform(rng, 2, -2, 2), 1e-7);
  // The values are the expressions' own.
  const Vec x = (Vec(4) << 0.5, 1.2, 0.7, 1.9).finished(), u = (Vec(2) << 0.3, -0.4).finished();
  EXPECT_EQ(m.f(x, u)[0], 0.9 * x[0] + 0.1 * x[1] * u[0]);
  EXPECT_EQ(m.h(x)[1], std::sqrt(std::pow(x[2], 2.0) + std::pow(x[3], 2.0)));
}

TEST(SymbolicModel, ReactorEqualsTheBuiltInReactor) {
  // The same arithmetic as models/reactor.hpp and rk4.hpp: f and h to the last bit; the derivatives
  // (AutoDiff there, symbolic here) to rounding.
  const SymbolicModel m(bomhe::testing::symbolic_reactor_text());
  const auto ref = bomhe::reactor_system().model;
  Rng rng(24);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec x = uniform(rng, 3, 0.0, 3.0), l = uniform(rng, 3, -1, 1), mu = uniform(rng, 1, -1, 1);
    EXPECT_EQ(m.f(x, Vec()), ref->f(x, Vec()));
    EXPECT_EQ(m.h(x), ref->h(x));
    EXPECT_LT(scaled_error(m.f_jacobian(x, Vec()), ref->f_jacobian(x, Vec())), 1e-15);
    EXPECT_LT(scaled_error(m.h_jacobian(x), ref->h_jacobian(x)), 1e-15);
    EXPECT_LT(scaled_error(m.f_hessian(x, Vec(), l), ref->f_hessian(x, Vec(), l)), 1e-14);
    EXPECT_LT(scaled_error(m.h_hessian(x, mu), ref->h_hessian(x, mu)), 1e-14);
  }
}

TEST(SymbolicModel, OtherParametersShareTheTapes) {
  const SymbolicModel m(bomhe::testing::symbolic_reactor_text());
  const Vec p = (Vec(5) << 0.6, 0.04, 0.25, 0.02, 32.84).finished();
  const auto q = m.with_parameters(p);
  SymbolicModelText t = bomhe::testing::symbolic_reactor_text();
  for (int i = 0; i < 5; ++i) t.parameters[static_cast<std::size_t>(i)].second = p[i];
  const SymbolicModel direct(t);
  const Vec x = (Vec(3) << 0.4, 0.2, 1.1).finished();
  EXPECT_EQ(q->f(x, Vec()), direct.f(x, Vec()));
  EXPECT_EQ(q->tape_listing("f_hessian"), direct.tape_listing("f_hessian"));
  EXPECT_EQ(q->f(x, Vec()), bomhe::reactor_family().model(p.head(4))->f(x, Vec()));
  EXPECT_NE(q->f(x, Vec()), m.f(x, Vec()));
  EXPECT_THROW(m.with_parameters(Vec::Zero(4)), InvalidInput);
  EXPECT_THROW(m.with_parameters(Vec::Constant(5, std::nan(""))), InvalidInput);
}

TEST(SymbolicModel, TextReadsBackToTheSameTapes) {
  for (const SymbolicModelText& t :
       {bomhe::testing::symbolic_reactor_text(), bomhe::testing::symbolic_mixed_text(),
        bomhe::testing::symbolic_discrete_text()}) {
    const SymbolicModel m(t);
    const SymbolicModel back(m.text());
    for (const char* which : {"f", "h", "f_jacobian", "h_jacobian", "f_hessian", "h_hessian"})
      EXPECT_EQ(back.tape_listing(which), m.tape_listing(which)) << which;
  }
  const SymbolicModelText text = SymbolicModel(bomhe::testing::symbolic_reactor_text()).text();
  ASSERT_EQ(text.definitions.size(), 2u);
  EXPECT_EQ(text.definitions[0].second, "k1*cA - km1*cB*cC");
  EXPECT_EQ(text.dynamics[1], "r1 - 2*r2");
  EXPECT_EQ(text.output[0], "RT*(cA + cB + cC)");
}

TEST(SymbolicModel, LargeSharedSubexpressionsGetNamesWhenWritten) {
  // Without definitions, a large expression used twice is written once, as d1 (the text stays
  // proportional to the graph: a chain of squarings would otherwise double at every step).
  SymbolicModelText t;
  t.states = {"x"};
  t.outputs = {"y"};
  std::string e = "x";
  for (int i = 0; i < 30; ++i) e = "(" + e + ")*(x + " + std::to_string(i) + ")";
  t.dynamics = {e + " + sin(" + e + ")"};
  t.output = {"x"};
  t.continuous = false;
  const SymbolicModel m(t);
  const SymbolicModelText w = m.text();
  ASSERT_EQ(w.definitions.size(), 1u);
  EXPECT_EQ(w.definitions[0].first, "d1");
  EXPECT_EQ(w.dynamics[0], "d1 + sin(d1)");
  EXPECT_EQ(SymbolicModel(w).tape_listing("f_hessian"), m.tape_listing("f_hessian"));
}

SymbolicModelError model_error(const SymbolicModelText& t) {
  try {
    SymbolicModel m(t);
  } catch (const SymbolicModelError& e) {
    return e;
  }
  return SymbolicModelError("", 0, "no error");
}

TEST(SymbolicModel, ModelErrorsNameTheField) {
  using bomhe::testing::symbolic_reactor_text;
  auto with = [](auto change) {
    SymbolicModelText t = symbolic_reactor_text();
    change(t);
    return model_error(t);
  };
  SymbolicModelError e = with([](SymbolicModelText& t) { t.dynamics[1] = "r1 - 2*r2 + k3"; });
  EXPECT_EQ(std::string(e.what()), "ode[1]: column 13: unknown name \"k3\"");
  e = with([](SymbolicModelText& t) { t.output[0] = "RT*(cA + cB +)"; });
  EXPECT_EQ(e.field(), "output[0]");
  EXPECT_EQ(e.column(), 14);
  e = with([](SymbolicModelText& t) { t.definitions[0].second = "k1*cA - r2"; });
  EXPECT_EQ(e.field(), "definitions.r1");
  EXPECT_NE(e.problem().find("defined later"), std::string::npos);
  e = with([](SymbolicModelText& t) { t.parameters.push_back({"cB", 1.0}); });
  EXPECT_EQ(std::string(e.what()), "parameters.cB: duplicate name \"cB\" (also states[1])");
  e = with([](SymbolicModelText& t) { t.states[0] = "2c"; });
  EXPECT_EQ(e.field(), "states[0]");
  EXPECT_NE(e.problem().find("not a valid name"), std::string::npos);
  e = with([](SymbolicModelText& t) { t.states[0] = "exp"; });
  EXPECT_NE(e.problem().find("name of a function"), std::string::npos);
  e = with([](SymbolicModelText& t) { t.dynamics.pop_back(); });
  EXPECT_EQ(std::string(e.what()),
            "ode: 2 expressions for 3 states (one per state, in the order of \"states\")");
  e = with([](SymbolicModelText& t) { t.output.push_back("cA"); });
  EXPECT_EQ(e.field(), "output");
  e = with([](SymbolicModelText& t) { t.parameters[0].second = std::nan(""); });
  EXPECT_EQ(std::string(e.what()), "parameters.k1: not a finite number");
  e = with([](SymbolicModelText& t) { t.sample_time = -1; });
  EXPECT_EQ(e.field(), "sample_time");
  e = with([](SymbolicModelText& t) { t.integrator_steps = 0; });
  EXPECT_EQ(e.field(), "integrator.steps");
  e = with([](SymbolicModelText& t) { t.states.clear(), t.dynamics.clear(); });
  EXPECT_EQ(e.field(), "states");
  e = with([](SymbolicModelText& t) {
    t.inputs = {"u"};
    t.output[0] = "RT*cA + u";
  });
  EXPECT_EQ(std::string(e.what()),
            "output[0]: column 9: \"u\" is an input; outputs depend on the states and parameters only");
  e = with([](SymbolicModelText& t) {
    t.inputs = {"u"};
    t.definitions.push_back({"ru", "r1*u"});
    t.output[0] = "ru";
  });
  EXPECT_EQ(e.column(), 1);
  EXPECT_NE(e.problem().find("depends on an input"), std::string::npos);
  e = with([](SymbolicModelText& t) { t.output[0] = "P + 1"; });
  EXPECT_NE(e.problem().find("output name"), std::string::npos);
}

TEST(SymbolicModel, SystemsBuiltFromGraphsAreChecked) {
  // The Python path: a graph and its nodes. An undeclared variable or an output that depends on an
  // input is named by field.
  auto g = std::make_shared<ExpressionGraph>();
  bomhe::SymbolicSystem s;
  s.states = {"x"};
  s.inputs = {"u"};
  s.outputs = {"y"};
  s.continuous = false;
  s.dynamics = {g->add(g->variable("x"), g->variable("k"))};
  s.output = {g->variable("x")};
  s.graph = g;
  try {
    SymbolicModel m(s);
    ADD_FAILURE() << "an undeclared name was accepted";
  } catch (const SymbolicModelError& e) {
    EXPECT_EQ(std::string(e.what()), "step[0]: unknown name \"k\"");
  }
  s.dynamics = {g->variable("x")};
  s.output = {g->mul(g->variable("x"), g->variable("u"))};
  try {
    SymbolicModel m(s);
    ADD_FAILURE() << "an output depending on an input was accepted";
  } catch (const SymbolicModelError& e) {
    EXPECT_EQ(e.field(), "output[0]");
  }
}

TEST(SymbolicModel, HugeIntegratorsAreRefusedNotExhaustingMemory) {
  SymbolicModelText t = bomhe::testing::symbolic_mixed_text();
  t.integrator_steps = bomhe::kMaxIntegratorSteps + 1;
  EXPECT_EQ(model_error(t).field(), "integrator.steps");
  // Within the step limit, a graph that would pass ExpressionGraph::kMaxNodes is refused (in about a
  // second) rather than built.
  SymbolicModelText big;
  big.states = {"x", "y"};
  big.outputs = {"o"};
  std::string e = "0";
  for (int i = 0; i < 60; ++i) e += " + sin(x*" + std::to_string(i) + " + y)";
  big.dynamics = {e, "x - y"};
  big.output = {"x"};
  big.sample_time = 1.0;
  big.integrator_steps = bomhe::kMaxIntegratorSteps;
  const SymbolicModelError error = model_error(big);
  EXPECT_EQ(error.field(), "integrator");
  EXPECT_NE(error.problem().find("exceeds"), std::string::npos);
}

TEST(SymbolicModel, WrongSizesThrow) {
  const SymbolicModel m(bomhe::testing::symbolic_discrete_text());
  EXPECT_THROW(m.f(Vec::Zero(3), Vec::Zero(2)), InvalidInput);
  EXPECT_THROW(m.f(Vec::Zero(4), Vec::Zero(1)), InvalidInput);
  EXPECT_THROW(m.h(Vec::Zero(5)), InvalidInput);
  EXPECT_THROW(m.f_hessian(Vec::Zero(4), Vec::Zero(2), Vec::Zero(2)), InvalidInput);
  EXPECT_THROW(m.h_hessian(Vec::Zero(4), Vec::Zero(3)), InvalidInput);
  EXPECT_THROW(m.tape_listing("g"), InvalidInput);
}

}  // namespace
}  // namespace symbolic_model_test
