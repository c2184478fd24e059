#include <gtest/gtest.h>

#include <cmath>

#include "bomhe/models/autodiff_model.hpp"
#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/random.hpp"
#include "bomhe/models/rk4.hpp"
#include "support/finite_difference.hpp"

namespace {

using bomhe::InvalidInput;
using bomhe::Mat;
using bomhe::Model;
using bomhe::Rng;
using bomhe::Vec;
using bomhe::VecT;
using bomhe::testing::fd_hessian_from_gradient;
using bomhe::testing::fd_jacobian;
using bomhe::testing::scaled_error;

// Exercises what functor authors write: transcendental functions, division, a double matrix times an
// S vector, double scalars times S vectors, an input, and an output that is constant in x.
struct Mixed {
  int nx = 3, nu = 1, ny = 3;
  Mat A = (Mat(3, 3) << 0.9, 0.1, 0.0, -0.2, 0.8, 0.3, 0.05, 0.0, 0.7).finished();

  template <class S>
  VecT<S> f(const VecT<S>& x, const Vec& u) const {
    using std::exp;
    using std::sin;
    VecT<S> y = A * x + 0.5 * x;
    y[0] += sin(x[0] * x[1]) + u[0];
    y[1] += exp(-x[2]) * x[0] - 1.0 / (1.0 + x[1] * x[1]);
    y[2] = S(2.0) * u[0];  // depends on u only
    return y;
  }
  template <class S>
  VecT<S> h(const VecT<S>& x) const {
    using std::cos;
    VecT<S> y(3);
    y << x[0] * x[0] * x[1], cos(x[2]) + x[0], S(4.0);
    return y;
  }
};

Vec unit_random(Rng& rng, int n, double lo, double hi) {
  Vec v(n);
  for (int i = 0; i < n; ++i) v[i] = rng.uniform(lo, hi);
  return v;
}

// Jacobians against central differences of f and h; contracted Hessians against central differences
// of the (already checked) gradients J^T lambda and H^T mu.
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
}

TEST(AutoDiffModel, ValuesMatchDoubleEvaluation) {
  const bomhe::AutoDiffModel<Mixed> m{Mixed{}};
  const Vec x = (Vec(3) << 0.3, -1.2, 0.7).finished();
  const Vec u = Vec::Constant(1, 0.4);
  const Mat A = Mixed{}.A;
  Vec expected = A * x + 0.5 * x;
  expected[0] += std::sin(x[0] * x[1]) + u[0];
  expected[1] += std::exp(-x[2]) * x[0] - 1.0 / (1.0 + x[1] * x[1]);
  expected[2] = 2.0 * u[0];
  EXPECT_LT((m.f(x, u) - expected).norm(), 1e-15);
  EXPECT_EQ(m.nx(), 3);
  EXPECT_EQ(m.nu(), 1);
  EXPECT_EQ(m.ny(), 3);
  EXPECT_EQ(m.as_linear(), nullptr);
}

TEST(AutoDiffModel, DerivativesMatchClosedForm) {
  // h_0 = x0² x1: gradient (2 x0 x1, x0², 0), Hessian [[2 x1, 2 x0, 0], [2 x0, 0, 0], 0].
  // h_1 = cos x2 + x0: Hessian -cos(x2) e2 e2ᵀ. h_2 = 4: zero row, zero Hessian.
  const bomhe::AutoDiffModel<Mixed> m{Mixed{}};
  const Vec x = (Vec(3) << 0.3, -1.2, 0.7).finished();
  Mat J = Mat::Zero(3, 3);
  J.row(0) << 2 * x[0] * x[1], x[0] * x[0], 0;
  J.row(1) << 1, 0, -std::sin(x[2]);
  EXPECT_LT((m.h_jacobian(x) - J).cwiseAbs().maxCoeff(), 1e-15);
  const Vec mu = (Vec(3) << 2.0, -3.0, 5.0).finished();
  Mat H = Mat::Zero(3, 3);
  H(0, 0) = 2.0 * 2 * x[1];
  H(0, 1) = H(1, 0) = 2.0 * 2 * x[0];
  H(2, 2) = -3.0 * -std::cos(x[2]);
  EXPECT_LT((m.h_hessian(x, mu) - H).cwiseAbs().maxCoeff(), 1e-15);
  // f_2 depends on u only.
  const Vec u = Vec::Constant(1, 0.4);
  EXPECT_EQ(m.f_jacobian(x, u).row(2).norm(), 0.0);
  EXPECT_EQ(m.f_hessian(x, u, Vec::Unit(3, 2)).norm(), 0.0);
}

TEST(AutoDiffModel, DerivativesMatchFiniteDifferencesAtRandomPoints) {
  const bomhe::AutoDiffModel<Mixed> m{Mixed{}};
  Rng rng(11);
  for (int trial = 0; trial < 8; ++trial) {
    const Vec x = unit_random(rng, 3, -2.0, 2.0);
    const Vec u = unit_random(rng, 1, -1.0, 1.0);
    expect_derivatives_match_fd(m, x, u, unit_random(rng, 3, -2.0, 2.0), unit_random(rng, 3, -2.0, 2.0),
                                1e-7);
  }
}

// nx = 10 exceeds ad::kBoundedSize, so this runs the heap-allocated scalars.
struct Chain {
  int nx = 10, nu = 0, ny = 2;
  template <class S>
  VecT<S> f(const VecT<S>& x, const Vec&) const {
    using std::tanh;
    VecT<S> y(10);
    for (int i = 0; i < 10; ++i) y[i] = 0.9 * x[i] + 0.2 * tanh(x[(i + 1) % 10] * x[(i + 3) % 10]);
    return y;
  }
  template <class S>
  VecT<S> h(const VecT<S>& x) const {
    VecT<S> y(2);
    y << x.head(5).sum(), x[7] * x[8] * x[9];
    return y;
  }
};

TEST(AutoDiffModel, LargeModelsUseUnboundedScalars) {
  static_assert(bomhe::ad::kBoundedSize < 10, "Chain must exceed the bounded size");
  const bomhe::AutoDiffModel<Chain> m{Chain{}};
  Rng rng(12);
  for (int trial = 0; trial < 3; ++trial)
    expect_derivatives_match_fd(m, unit_random(rng, 10, -1.5, 1.5), Vec(), unit_random(rng, 10, -1.0, 1.0),
                                unit_random(rng, 2, -1.0, 1.0), 1e-7);
}

TEST(AutoDiffModel, RejectsWrongSizes) {
  const bomhe::AutoDiffModel<Mixed> m{Mixed{}};
  const Vec x = Vec::Zero(3), u = Vec::Zero(1);
  EXPECT_THROW(m.f(Vec::Zero(2), u), InvalidInput);
  EXPECT_THROW(m.f(x, Vec::Zero(2)), InvalidInput);
  EXPECT_THROW(m.h_jacobian(Vec::Zero(4)), InvalidInput);
  EXPECT_THROW(m.f_hessian(x, u, Vec::Zero(2)), InvalidInput);
  EXPECT_THROW(m.h_hessian(x, Vec::Zero(1)), InvalidInput);
  try {
    m.f(x, Vec());
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("input u"), std::string::npos) << e.what();
  }
  Mixed bad;
  bad.ny = 0;
  EXPECT_THROW(bomhe::AutoDiffModel<Mixed>{bad}, InvalidInput);
  Mixed lying;  // declares ny = 2 but h returns 3 values
  lying.ny = 2;
  const bomhe::AutoDiffModel<Mixed> wrong{lying};
  EXPECT_THROW(wrong.h(x), InvalidInput);
  EXPECT_THROW(wrong.h_hessian(x, Vec::Zero(2)), InvalidInput);
}

// dx/dt = a x, and a pendulum with damping for a nonlinear RK4 map.
struct Decay {
  int nx = 1, nu = 0, ny = 1;
  double a = -0.7;
  template <class S>
  VecT<S> rhs(const VecT<S>& x, const Vec&) const {
    return a * x;
  }
  template <class S>
  VecT<S> h(const VecT<S>& x) const {
    return x;
  }
};

struct Pendulum {
  int nx = 2, nu = 1, ny = 1;
  template <class S>
  VecT<S> rhs(const VecT<S>& x, const Vec& u) const {
    using std::sin;
    VecT<S> d(2);
    d << x[1], -9.81 * sin(x[0]) - 0.3 * x[1] + u[0];
    return d;
  }
  template <class S>
  VecT<S> h(const VecT<S>& x) const {
    using std::sin;
    VecT<S> y(1);
    y[0] = sin(x[0]);
    return y;
  }
};

TEST(Rk4, OneStepIsTheDegreeFourTaylorPolynomial) {
  const Decay ode;
  const double dt = 0.4, z = ode.a * dt;
  const Vec x0 = Vec::Constant(1, 1.3);
  const Vec x1 = bomhe::rk4_integrate<double>(ode, x0, Vec(), dt, 1);
  EXPECT_NEAR(x1[0], 1.3 * (1 + z + z * z / 2 + z * z * z / 6 + z * z * z * z / 24), 1e-15);
  // M sub-steps compose: (step polynomial at z/M)^M.
  const double zm = z / 5;
  const double p = 1 + zm + zm * zm / 2 + zm * zm * zm / 6 + zm * zm * zm * zm / 24;
  EXPECT_NEAR(bomhe::rk4_integrate<double>(ode, x0, Vec(), dt, 5)[0], 1.3 * std::pow(p, 5), 1e-15);
}

TEST(Rk4, FourthOrderConvergenceOnANonlinearSystem) {
  const Pendulum ode;
  const Vec x0 = (Vec(2) << 1.0, 0.0).finished(), u = Vec::Constant(1, 0.2);
  const Vec ref = bomhe::rk4_integrate<double>(ode, x0, u, 1.0, 4000);
  const double e1 = (bomhe::rk4_integrate<double>(ode, x0, u, 1.0, 20) - ref).norm();
  const double e2 = (bomhe::rk4_integrate<double>(ode, x0, u, 1.0, 40) - ref).norm();
  EXPECT_GT(e1 / e2, 13.0);  // 2^4 = 16 for a fourth-order method
  EXPECT_LT(e1 / e2, 19.0);
}

TEST(Rk4, DiscreteModelDerivativesMatchFiniteDifferences) {
  const auto m = bomhe::make_rk4_model(Pendulum{}, 0.2, 3);
  EXPECT_EQ(m->nx(), 2);
  EXPECT_EQ(m->nu(), 1);
  const Vec u = Vec::Constant(1, 0.5);
  const Vec x0 = Vec::Constant(2, 0.3);
  EXPECT_EQ(m->f(x0, u), bomhe::rk4_integrate<double>(Pendulum{}, x0, u, 0.2, 3));
  Rng rng(5);
  for (int trial = 0; trial < 6; ++trial) {
    const Vec x = unit_random(rng, 2, -2.0, 2.0);
    expect_derivatives_match_fd(*m, x, unit_random(rng, 1, -1.0, 1.0), unit_random(rng, 2, -1.0, 1.0),
                                unit_random(rng, 1, -1.0, 1.0), 1e-7);
  }
}

TEST(Rk4, RejectsBadSampling) {
  EXPECT_THROW(bomhe::make_rk4_model(Decay{}, 0.0, 2), InvalidInput);
  EXPECT_THROW(bomhe::make_rk4_model(Decay{}, NAN, 2), InvalidInput);
  EXPECT_THROW(bomhe::make_rk4_model(Decay{}, 0.1, 0), InvalidInput);
}

TEST(LinearModel, DerivativesMatchFiniteDifferences) {
  Rng rng(3);
  Mat A(3, 3), B(3, 2), C(2, 3);
  for (int i = 0; i < A.size(); ++i) A.data()[i] = rng.uniform(-1, 1);
  for (int i = 0; i < B.size(); ++i) B.data()[i] = rng.uniform(-1, 1);
  for (int i = 0; i < C.size(); ++i) C.data()[i] = rng.uniform(-1, 1);
  const Vec c = unit_random(rng, 3, -1, 1);
  const bomhe::LinearModel m(A, B, C, c);
  EXPECT_EQ(m.as_linear(), &m);
  for (int trial = 0; trial < 4; ++trial) {
    const Vec x = unit_random(rng, 3, -5, 5), u = unit_random(rng, 2, -5, 5);
    EXPECT_LT((m.f(x, u) - (A * x + B * u + c)).norm(), 1e-14);
    expect_derivatives_match_fd(m, x, u, unit_random(rng, 3, -1, 1), unit_random(rng, 2, -1, 1), 1e-8);
    EXPECT_EQ(m.f_hessian(x, u, Vec::Ones(3)).norm(), 0.0);
    EXPECT_EQ(m.h_hessian(x, Vec::Ones(2)).norm(), 0.0);
  }
}

}  // namespace
