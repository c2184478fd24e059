// The window TNLP's derivatives against central finite differences (docs/conventions.md, "Window solvers":
// exact Jacobian and exact Lagrangian Hessian), for a linear model with input and a nonlinear pendulum.

#include <gtest/gtest.h>

#include <set>
#include <utility>

#include "solvers/window/window_nlp.hpp"
#include "support/finite_difference.hpp"
#include "support/ipopt_window_fixtures.hpp"

namespace bomhe {
namespace {

using detail::WindowNlp;
using detail::WindowStructure;
using testing::fd_gradient;
using testing::fd_hessian_from_gradient;
using testing::fd_jacobian;
using testing::scaled_error;

// Evaluates the TNLP callbacks into dense Eigen objects.
struct Evaluator {
  Ipopt::SmartPtr<WindowNlp> nlp = new WindowNlp();
  WindowStructure st;
  Evaluator(const WindowProblem& p) : st(WindowStructure::build(p.length(), p.model->nx())) {
    nlp->bind(p, st);
  }

  double f(const Vec& z) {
    double v = 0.0;
    EXPECT_TRUE(nlp->eval_f(st.n, z.data(), true, v));
    return v;
  }
  Vec grad(const Vec& z) {
    Vec g(st.n);
    EXPECT_TRUE(nlp->eval_grad_f(st.n, z.data(), true, g.data()));
    return g;
  }
  Vec g(const Vec& z) {
    Vec c(st.m);
    EXPECT_TRUE(nlp->eval_g(st.n, z.data(), true, st.m, c.data()));
    return c;
  }
  Mat jac(const Vec& z) {
    const Ipopt::Index nnz = static_cast<Ipopt::Index>(st.jac_row.size());
    std::vector<Ipopt::Index> r(nnz), c(nnz);
    std::vector<double> v(nnz);
    EXPECT_TRUE(nlp->eval_jac_g(st.n, nullptr, true, st.m, nnz, r.data(), c.data(), nullptr));
    EXPECT_TRUE(nlp->eval_jac_g(st.n, z.data(), true, st.m, nnz, nullptr, nullptr, v.data()));
    Mat J = Mat::Zero(st.m, st.n);
    for (Ipopt::Index i = 0; i < nnz; ++i) J(r[i], c[i]) += v[i];
    return J;
  }
  Mat hess(const Vec& z, double sigma, const Vec& lambda) {
    const Ipopt::Index nnz = static_cast<Ipopt::Index>(st.hess_row.size());
    std::vector<Ipopt::Index> r(nnz), c(nnz);
    std::vector<double> v(nnz);
    EXPECT_TRUE(
        nlp->eval_h(st.n, nullptr, true, sigma, st.m, nullptr, true, nnz, r.data(), c.data(), nullptr));
    EXPECT_TRUE(
        nlp->eval_h(st.n, z.data(), true, sigma, st.m, lambda.data(), true, nnz, nullptr, nullptr, v.data()));
    Mat H = Mat::Zero(st.n, st.n);
    for (Ipopt::Index i = 0; i < nnz; ++i) {
      EXPECT_GE(r[i], c[i]) << "Hessian entries must be in the lower triangle";
      H(r[i], c[i]) += v[i];
      if (r[i] != c[i]) H(c[i], r[i]) += v[i];
    }
    return H;
  }
  // ∇_z of the Lagrangian σ J + λᵀ g from the analytic first derivatives.
  Vec lagrangian_grad(const Vec& z, double sigma, const Vec& lambda) {
    return sigma * grad(z) + jac(z).transpose() * lambda;
  }
};

void check_derivatives(const WindowProblem& p, Rng& rng) {
  Evaluator e(p);
  const Vec z = testing::random_matrix(rng, e.st.n, 1, 0.7).col(0);
  const Vec lambda = testing::random_matrix(rng, e.st.m, 1, 2.0).col(0);
  const double sigma = rng.uniform(0.5, 2.0);

  // The objective is the WindowProblem formula (window_cost is the project's reference).
  Mat x, w;
  detail::unpack_window(e.st, z, x, w);
  EXPECT_NEAR(e.f(z), window_cost(p, x, w), 1e-12 * std::max(1.0, e.f(z)));
  EXPECT_NEAR(e.nlp->objective(z), e.f(z), 0.0);

  const Vec g_fd = fd_gradient([&](const Vec& v) { return e.f(v); }, z);
  EXPECT_LT(scaled_error(e.grad(z), g_fd), 1e-7);

  if (e.st.m > 0) {
    // Dynamics residual against the model directly.
    for (int j = 0; j + 1 < p.length(); ++j) {
      const Vec expect = x.col(j + 1) - p.model->f(x.col(j), p.u->col(p.s + j)) - w.col(j);
      EXPECT_LT(scaled_error(e.g(z).segment(j * e.st.nx, e.st.nx), expect), 1e-14);
    }
    const Mat J_fd = fd_jacobian([&](const Vec& v) { return e.g(v); }, z);
    EXPECT_LT(scaled_error(e.jac(z), J_fd), 1e-8);
  }

  const Mat H_fd =
      fd_hessian_from_gradient([&](const Vec& v) { return e.lagrangian_grad(v, sigma, lambda); }, z);
  EXPECT_LT(scaled_error(e.hess(z, sigma, lambda), H_fd), 1e-6);
  // obj_factor = 0 (Ipopt's restoration phase) leaves only the constraint curvature.
  const Mat H0_fd =
      fd_hessian_from_gradient([&](const Vec& v) { return e.lagrangian_grad(v, 0.0, lambda); }, z);
  EXPECT_LT(scaled_error(e.hess(z, 0.0, lambda), H0_fd), 1e-6);
}

TEST(WindowStructure, PatternIsBandedLowerTriangularAndDuplicateFree) {
  for (int L : {1, 2, 5}) {
    for (int nx : {1, 3}) {
      const WindowStructure s = WindowStructure::build(L, nx);
      EXPECT_EQ(s.n, (2 * L - 1) * nx);
      EXPECT_EQ(s.m, (L - 1) * nx);
      EXPECT_EQ(s.jac_row.size(), static_cast<std::size_t>((L - 1) * nx * (nx + 2)));
      EXPECT_EQ(s.hess_row.size(), static_cast<std::size_t>((2 * L - 1) * nx * (nx + 1) / 2));
      std::set<std::pair<int, int>> jac, hess;
      for (std::size_t i = 0; i < s.jac_row.size(); ++i) {
        ASSERT_TRUE(s.jac_row[i] >= 0 && s.jac_row[i] < s.m && s.jac_col[i] >= 0 && s.jac_col[i] < s.n);
        // Constraint row of stage j touches only x_j, w_j, x_{j+1}: columns within 3·nx of 2·nx·j.
        const int stage = s.jac_row[i] / nx;
        EXPECT_GE(s.jac_col[i], s.x_offset(stage));
        EXPECT_LT(s.jac_col[i], s.x_offset(stage + 1) + nx);
        EXPECT_TRUE(jac.insert({s.jac_row[i], s.jac_col[i]}).second);
      }
      for (std::size_t i = 0; i < s.hess_row.size(); ++i) {
        ASSERT_TRUE(s.hess_row[i] < s.n && s.hess_col[i] >= 0);
        EXPECT_GE(s.hess_row[i], s.hess_col[i]);
        EXPECT_LT(s.hess_row[i] - s.hess_col[i], nx);
        EXPECT_TRUE(hess.insert({s.hess_row[i], s.hess_col[i]}).second);
      }
    }
  }
  EXPECT_THROW(WindowStructure::build(0, 2), InvalidInput);
  EXPECT_THROW(WindowStructure::build(3, 0), InvalidInput);
}

TEST(WindowStructure, PackUnpackRoundTrip) {
  Rng rng(3);
  const WindowStructure s = WindowStructure::build(4, 3);
  const Mat x = testing::random_matrix(rng, 3, 4), w = testing::random_matrix(rng, 3, 3);
  Vec z;
  detail::pack_window(s, x, w, z);
  EXPECT_EQ(z.segment(s.x_offset(2), 3), x.col(2));
  EXPECT_EQ(z.segment(s.w_offset(1), 3), w.col(1));
  Mat x2, w2;
  detail::unpack_window(s, z, x2, w2);
  EXPECT_EQ(x2, x);
  EXPECT_EQ(w2, w);
}

TEST(PendulumModel, DerivativesMatchFiniteDifferences) {
  testing::Pendulum m;
  Rng rng(11);
  for (int trial = 0; trial < 5; ++trial) {
    const Vec x = testing::random_matrix(rng, 2, 1, 1.5).col(0);
    const Vec u = testing::random_matrix(rng, 1, 1).col(0);
    const Vec lam = testing::random_matrix(rng, 2, 1).col(0);
    EXPECT_LT(scaled_error(m.f_jacobian(x, u), fd_jacobian([&](const Vec& v) { return m.f(v, u); }, x)),
              1e-8);
    EXPECT_LT(scaled_error(m.h_jacobian(x), fd_jacobian([&](const Vec& v) { return m.h(v); }, x)), 1e-8);
    const Mat Hf =
        fd_hessian_from_gradient([&](const Vec& v) { return Vec(m.f_jacobian(v, u).transpose() * lam); }, x);
    const Mat Hh =
        fd_hessian_from_gradient([&](const Vec& v) { return Vec(m.h_jacobian(v).transpose() * lam); }, x);
    EXPECT_LT(scaled_error(m.f_hessian(x, u, lam), Hf), 1e-7);
    EXPECT_LT(scaled_error(m.h_hessian(x, lam), Hh), 1e-7);
  }
}

TEST(WindowNlp, LinearModelWithInputDerivativesMatchFiniteDifferences) {
  for (std::uint64_t seed : {1u, 2u, 3u, 4u}) {
    SCOPED_TRACE(seed);
    auto wc = testing::linear_case(seed, 3, 2, 2, 12, 2, 8, 0.2);
    Rng rng(100 + seed);
    check_derivatives(wc->problem, rng);
  }
}

TEST(WindowNlp, PendulumDerivativesMatchFiniteDifferences) {
  for (std::uint64_t seed : {5u, 6u, 7u, 8u}) {
    SCOPED_TRACE(seed);
    auto wc = testing::pendulum_case(seed, 12, 1, 7, 0.2);
    Rng rng(200 + seed);
    check_derivatives(wc->problem, rng);
  }
}

TEST(WindowNlp, SingleSampleWindowHasNoConstraints) {
  auto wc = testing::pendulum_case(9, 5, 3, 3);
  Rng rng(9);
  Evaluator e(wc->problem);
  EXPECT_EQ(e.st.m, 0);
  check_derivatives(wc->problem, rng);
}

TEST(WindowNlp, BoundsMapInfinityToIpoptsNoBound) {
  auto wc = testing::linear_case(10, 2, 1, 1, 6, 0, 2);
  const double inf = std::numeric_limits<double>::infinity();
  wc->problem.bounds.x_lo = Vec::Constant(2, -inf);
  wc->problem.bounds.x_hi = (Vec(2) << 1.5, inf).finished();
  wc->problem.bounds.w_lo = Vec::Zero(2);
  wc->problem.bounds.w_hi = Vec::Constant(2, inf);
  Evaluator e(wc->problem);
  Vec xl(e.st.n), xu(e.st.n), gl(e.st.m), gu(e.st.m);
  ASSERT_TRUE(e.nlp->get_bounds_info(e.st.n, xl.data(), xu.data(), e.st.m, gl.data(), gu.data()));
  for (int j = 0; j < 3; ++j) {
    EXPECT_EQ(xl[e.st.x_offset(j)], -detail::kIpoptInfinity);
    EXPECT_EQ(xu[e.st.x_offset(j)], 1.5);
    EXPECT_EQ(xu[e.st.x_offset(j) + 1], detail::kIpoptInfinity);
    if (j < 2) {
      EXPECT_EQ(xl[e.st.w_offset(j)], 0.0);
      EXPECT_EQ(xu[e.st.w_offset(j)], detail::kIpoptInfinity);
    }
  }
  EXPECT_EQ(gl, Vec::Zero(e.st.m));
  EXPECT_EQ(gu, Vec::Zero(e.st.m));
}

// A model that throws from f: the callbacks report an evaluation error instead of unwinding
// through Ipopt.
class ThrowingModel final : public Model {
 public:
  int nx() const override { return 1; }
  int nu() const override { return 0; }
  int ny() const override { return 1; }
  Vec f(const Vec&, const Vec&) const override { throw std::runtime_error("f failed"); }
  Vec h(const Vec& x) const override { return x; }
  Mat f_jacobian(const Vec&, const Vec&) const override { throw std::runtime_error("F failed"); }
  Mat h_jacobian(const Vec&) const override { return Mat::Identity(1, 1); }
  Mat f_hessian(const Vec&, const Vec&, const Vec&) const override { return Mat::Zero(1, 1); }
  Mat h_hessian(const Vec&, const Vec&) const override { return Mat::Zero(1, 1); }
};

TEST(WindowNlp, ModelExceptionsBecomeEvaluationErrors) {
  ThrowingModel model;
  const MeasurementData meas = MeasurementData::build(Mat::Zero(1, 3), Mat::Identity(1, 1));
  const Mat Q = Mat::Identity(1, 1);
  WindowProblem p;
  p.model = &model;
  p.meas = &meas;
  p.s = 0;
  p.t = 2;
  p.x_prior = Vec::Zero(1);
  p.P_prior_inv = Mat::Identity(1, 1);
  p.Q_inv = &Q;
  const WindowStructure st = WindowStructure::build(3, 1);
  Ipopt::SmartPtr<WindowNlp> nlp = new WindowNlp();
  nlp->bind(p, st);
  const Vec z = Vec::Zero(st.n);
  Vec g(st.m);
  // g (and ∇f) report a failure as NaN with a true return: Ipopt 3.11 takes Nrm2 of the unwritten
  // vector after a false return and crashes (python/tests/test_nonlinear.py runs that case in Ipopt).
  EXPECT_TRUE(nlp->eval_g(st.n, z.data(), true, st.m, g.data()));
  EXPECT_TRUE(g.array().isNaN().all());
  std::vector<double> v(st.jac_row.size());
  EXPECT_FALSE(nlp->eval_jac_g(st.n, z.data(), true, st.m, static_cast<Ipopt::Index>(v.size()), nullptr,
                               nullptr, v.data()));
  double f = 0;
  EXPECT_TRUE(nlp->eval_f(st.n, z.data(), true, f));
}

}  // namespace
}  // namespace bomhe
