#pragma once
// Shared by tests/test_ipopt_window_*.cpp: seeded window problems (linear and a nonlinear damped
// pendulum with hand-written exact derivatives) and an independent dense least-squares solve of a
// linear window.

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <memory>

#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/random.hpp"
#include "bomhe/solvers/window/window_problem.hpp"

namespace bomhe::testing {

inline Mat random_matrix(Rng& rng, int rows, int cols, double scale = 1.0) {
  Mat M(rows, cols);
  for (int j = 0; j < cols; ++j)
    for (int i = 0; i < rows; ++i) M(i, j) = scale * rng.normal();
  return M;
}

// G Gᵀ/n + floor·I: symmetric positive definite with a controlled smallest eigenvalue.
inline Mat random_spd(Rng& rng, int n, double floor = 0.5) {
  const Mat G = random_matrix(rng, n, n);
  return G * G.transpose() / n + floor * Mat::Identity(n, n);
}

// Damped pendulum, explicit Euler:  x1⁺ = x1 + dt x2,  x2⁺ = x2 + dt (−a sin x1 − c x2 + u)
// Outputs:  y1 = sin x1 + x2²,  y2 = x1 x2.
class Pendulum final : public Model {
 public:
  static constexpr double dt = 0.1, a = 9.81, c = 0.3;
  int nx() const override { return 2; }
  int nu() const override { return 1; }
  int ny() const override { return 2; }
  Vec f(const Vec& x, const Vec& u) const override {
    Vec r(2);
    r << x[0] + dt * x[1], x[1] + dt * (-a * std::sin(x[0]) - c * x[1] + u[0]);
    return r;
  }
  Vec h(const Vec& x) const override {
    Vec r(2);
    r << std::sin(x[0]) + x[1] * x[1], x[0] * x[1];
    return r;
  }
  Mat f_jacobian(const Vec& x, const Vec&) const override {
    Mat F(2, 2);
    F << 1.0, dt, -dt * a * std::cos(x[0]), 1.0 - dt * c;
    return F;
  }
  Mat h_jacobian(const Vec& x) const override {
    Mat H(2, 2);
    H << std::cos(x[0]), 2.0 * x[1], x[1], x[0];
    return H;
  }
  Mat f_hessian(const Vec& x, const Vec&, const Vec& lambda) const override {
    Mat M = Mat::Zero(2, 2);
    M(0, 0) = lambda[1] * dt * a * std::sin(x[0]);
    return M;
  }
  Mat h_hessian(const Vec& x, const Vec& mu) const override {
    Mat M(2, 2);
    M << -mu[0] * std::sin(x[0]), mu[1], mu[1], 2.0 * mu[0];
    return M;
  }
};

// Owns everything a WindowProblem points into (so it is handed around by pointer).
struct WindowCase {
  std::unique_ptr<Model> model;
  MeasurementData meas;
  Mat u;
  Mat Q_inv;
  WindowProblem problem;
};

// Simulates `samples` steps of the model from a random state with noise of covariance Q and R,
// blanks measurement entries with probability `missing`, and sets up window s..t with a
// random prior around the true x_s.
inline std::unique_ptr<WindowCase> make_case(std::unique_ptr<Model> model, Rng& rng, int samples, int s,
                                             int t, double missing, double noise = 0.1) {
  auto wc = std::make_unique<WindowCase>();
  const int nx = model->nx(), nu = model->nu(), ny = model->ny();
  const Mat Q = noise * noise * random_spd(rng, nx);
  const Mat R = noise * noise * random_spd(rng, ny);
  wc->u = random_matrix(rng, nu, samples, 0.5);
  Mat x(nx, samples), y(ny, samples);
  x.col(0) = random_matrix(rng, nx, 1, 0.5);
  for (int k = 0; k < samples; ++k) {
    if (k > 0) x.col(k) = model->f(x.col(k - 1), wc->u.col(k - 1)) + rng.gaussian(Q);
    y.col(k) = model->h(x.col(k)) + rng.gaussian(R);
    for (int i = 0; i < ny; ++i)
      if (rng.uniform() < missing) y(i, k) = std::numeric_limits<double>::quiet_NaN();
  }
  wc->meas = MeasurementData::build(y, R);
  wc->Q_inv = Q.inverse();
  const Mat P = noise * noise * random_spd(rng, nx);
  WindowProblem& p = wc->problem;
  p.model = model.get();
  p.meas = &wc->meas;
  p.u = &wc->u;
  p.s = s;
  p.t = t;
  p.x_prior = x.col(s) + rng.gaussian(P);
  p.P_prior_inv = P.inverse();
  p.Q_inv = &wc->Q_inv;
  wc->model = std::move(model);
  return wc;
}

inline std::unique_ptr<Model> random_linear_model(Rng& rng, int nx, int nu, int ny) {
  Mat A = random_matrix(rng, nx, nx, 1.0 / std::sqrt(nx));
  A *= 0.9 / std::max(1.0, A.eigenvalues().cwiseAbs().maxCoeff());
  // One draw after another: as function arguments their order would be the compiler's (GCC takes
  // them right to left, clang left to right), and the two would test different windows. The order
  // is GCC's, the one the tests were written against.
  const Vec c = random_matrix(rng, nx, 1, 0.1).col(0);
  const Mat C = random_matrix(rng, ny, nx);
  const Mat B = random_matrix(rng, nx, nu);
  return std::make_unique<LinearModel>(A, B, C, c);
}

inline std::unique_ptr<WindowCase> linear_case(std::uint64_t seed, int nx, int nu, int ny, int samples, int s,
                                               int t, double missing = 0.0) {
  Rng rng(seed);
  auto model = random_linear_model(rng, nx, nu, ny);
  return make_case(std::move(model), rng, samples, s, t, missing);
}

inline std::unique_ptr<WindowCase> pendulum_case(std::uint64_t seed, int samples, int s, int t,
                                                 double missing = 0.0) {
  Rng rng(seed);
  return make_case(std::make_unique<Pendulum>(), rng, samples, s, t, missing, 0.05);
}

// Independent reference for a linear window without bounds: eliminate w_j = x_{j+1} − A x_j − B u − c,
// assemble the normal equations M X = b of the weighted least-squares problem in X = (x_s..x_t)
// densely and solve them with LDLᵀ. M and b are kept for optimality checks with bounds
// (the reduced gradient is 2 (M X − b)).
struct DenseSolution {
  Mat x, w;
  double cost = 0.0;
  Mat M;
  Vec b;
};

inline DenseSolution dense_linear_solution(const WindowProblem& p) {
  const LinearModel& lm = *p.model->as_linear();
  const int nx = lm.nx(), L = p.length(), N = nx * L;
  DenseSolution d;
  d.M = Mat::Zero(N, N);
  d.b = Vec::Zero(N);
  auto add = [&](const Mat& G, const Vec& r, const Mat& W) {  // term ‖r − G X‖²_W
    const Mat Ws = 0.5 * (W + W.transpose());
    d.M += G.transpose() * Ws * G;
    d.b += G.transpose() * Ws * r;
  };
  Mat G = Mat::Zero(nx, N);
  G.leftCols(nx).setIdentity();
  add(G, p.x_prior, p.P_prior_inv);
  for (int j = 0; j < L; ++j) {
    Mat Gm = Mat::Zero(lm.ny(), N);
    Gm.middleCols(j * nx, nx) = lm.C();
    add(Gm, p.meas->y.col(p.s + j), p.meas->weight(p.s + j));
  }
  for (int j = 0; j + 1 < L; ++j) {
    Mat Gw = Mat::Zero(nx, N);
    Gw.middleCols(j * nx, nx) = -lm.A();
    Gw.middleCols((j + 1) * nx, nx).setIdentity();
    add(Gw, lm.drive(p.u->col(p.s + j)), *p.Q_inv);
  }
  const Vec X = d.M.ldlt().solve(d.b);
  d.x = Eigen::Map<const Mat>(X.data(), nx, L);
  d.w.resize(nx, L - 1);
  for (int j = 0; j + 1 < L; ++j)
    d.w.col(j) = d.x.col(j + 1) - lm.A() * d.x.col(j) - lm.drive(p.u->col(p.s + j));
  d.cost = window_cost(p, d.x, d.w);
  return d;
}

inline double rel_diff(const Mat& a, const Mat& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return std::numeric_limits<double>::infinity();
  if (b.size() == 0) return 0.0;
  return (a - b).cwiseAbs().maxCoeff() / std::max(1.0, b.cwiseAbs().maxCoeff());
}

}  // namespace bomhe::testing
