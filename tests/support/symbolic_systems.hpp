#pragma once
// Symbolic models the tests share: the reactor as docs/examples/reactor.json writes it, and models
// that exercise every function of the expression language.

#include "bomhe/models/symbolic_model.hpp"

namespace bomhe::testing {

// The reactor of the reference systems (models/reactor.hpp) with the same constants and arithmetic.
inline SymbolicModelText symbolic_reactor_text() {
  SymbolicModelText t;
  t.states = {"cA", "cB", "cC"};
  t.outputs = {"P"};
  t.parameters = {{"k1", 0.5}, {"km1", 0.05}, {"k2", 0.2}, {"km2", 0.01}, {"RT", 32.84}};
  t.definitions = {{"r1", "k1*cA - km1*cB*cC"}, {"r2", "k2*cB*cB - km2*cC"}};
  t.dynamics = {"-r1", "r1 - 2*r2", "r1 + r2"};
  t.output = {"RT*(cA + cB + cC)"};
  t.sample_time = 0.25;
  t.integrator_steps = 2;
  return t;
}

// Continuous time with an input and every function of the language, smooth where the tests evaluate
// it (x in [0.2, 1.5]^3, u in [-1, 1]: min/max/abs away from their kinks, logs and roots of positive
// numbers), RK4 with 3 sub-steps.
inline SymbolicModelText symbolic_mixed_text() {
  SymbolicModelText t;
  t.states = {"a", "b", "c"};
  t.inputs = {"u"};
  t.outputs = {"y1", "y2", "y3"};
  t.parameters = {{"k", 0.7}, {"e", 1.5}};
  t.definitions = {{"q", "sqrt(a*b + 1) - exp(-c/2)"}, {"s", "tanh(k*(a - b)) + sin(c)*cos(a)"}};
  t.dynamics = {"-k*a + q*u + min(a, 2*b + 3)", "log(1 + b^2) - b*max(c - 5, 0.1) + s",
                "pow(a, e) - c/(1 + abs(b)) + tan(0.3*c) - u^2"};
  t.output = {"a*b^3", "exp(-a)*cos(c) + pow(b, c)", "max(a, b) * min(c, 0.5) + abs(a - 3)"};
  t.sample_time = 0.2;
  t.integrator_steps = 3;
  return t;
}

// Discrete time (a "step" model), two inputs, nx = 4.
inline SymbolicModelText symbolic_discrete_text() {
  SymbolicModelText t;
  t.continuous = false;
  t.states = {"x1", "x2", "x3", "x4"};
  t.inputs = {"u1", "u2"};
  t.outputs = {"p", "q"};
  t.parameters = {{"g", 0.9}};
  t.dynamics = {"g*x1 + 0.1*x2*u1", "x2 - 0.05*sqrt(x2)*x3 + u2", "0.8*x3 + 0.2*tanh(x4*x1)",
                "x4*exp(-0.1*u1*u1) + x1^2/(4 + x3^2)"};
  t.output = {"x1 + x2*x4", "sqrt(x3^2 + x4^2)"};
  return t;
}

}  // namespace bomhe::testing
