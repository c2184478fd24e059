#pragma once
// Test systems shared by test_kalman, test_cholmod_window and test_no_allocation_cholmod: a random
// stable system with an input and an offset, and the leak system of docs/conventions.md, "Reference systems",
// simulated with bomhe::Rng, plus an independent dense reference for the linear window problem.

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <cmath>
#include <limits>
#include <vector>

#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/random.hpp"
#include "bomhe/solvers/window/window_problem.hpp"

namespace bomhe::test_systems {

inline Mat random_matrix(Rng& rng, int rows, int cols) {
  Mat M(rows, cols);
  for (int j = 0; j < cols; ++j)
    for (int i = 0; i < rows; ++i) M(i, j) = rng.normal();
  return M;
}

// M Mᵀ + floor·I: SPD with a bounded condition number.
inline Mat random_spd(Rng& rng, int n, double scale, double floor = 0.2) {
  const Mat M = random_matrix(rng, n, n);
  return scale * (M * M.transpose() / n + floor * Mat::Identity(n, n));
}

struct System {
  LinearModel model;
  Mat Q, R, P0;
  Vec x0;
};

// A random system with spectral radius 0.9, input and offset (nx = 4, nu = 2, ny = 3 by default).
inline System random_system(Rng& rng, int nx = 4, int nu = 2, int ny = 3) {
  Mat A = random_matrix(rng, nx, nx);
  const double rho = Eigen::EigenSolver<Mat>(A).eigenvalues().cwiseAbs().maxCoeff();
  A *= 0.9 / rho;
  Vec c = 0.3 * rng.normal(nx);
  return System{LinearModel(A, random_matrix(rng, nx, nu), random_matrix(rng, ny, nx), c),
                random_spd(rng, nx, 0.5), random_spd(rng, ny, 1.0), random_spd(rng, nx, 2.0), rng.normal(nx)};
}

// docs/conventions.md, "Reference systems" leak detection: nx = ny = 5, no input, the estimator's Q, R, P0.
inline System leak_system() {
  Mat A(5, 5);
  A << 0.89168, 0, 0, 0, 1.0,           //
      0.10832, 0.90518, 0, 0.04306, 0,  //
      0, 0.09482, 0.89524, 0, 0,        //
      0, 0, 0.10476, 0.89235, 0,        //
      0, 0, 0, 0, 0;
  Vec q(5), r(5);
  q << 5, 5, 5, 5, 15;
  r << 8, 8, 8, 8, 4;
  return System{LinearModel(A, Mat(5, 0), Mat::Identity(5, 5)), Mat(q.asDiagonal()), Mat(r.asDiagonal()),
                10.0 * Mat::Identity(5, 5), Vec::Zero(5)};
}

struct Data {
  Mat u, y, x;  // inputs, measurements (NaN = missing), true states; T+1 columns each
};

// Simulates T+1 samples with the system's own covariances; then drops each measurement with
// probability p_missing and the whole sample `all_missing` (when in range).
inline Data simulate(const System& sys, Rng& rng, int T, double p_missing = 0.0, int all_missing = -1) {
  const LinearModel& m = sys.model;
  Data d;
  d.u = random_matrix(rng, m.nu(), T + 1);
  d.x.resize(m.nx(), T + 1);
  d.y.resize(m.ny(), T + 1);
  Vec x = sys.x0 + rng.gaussian(sys.P0);
  for (int k = 0; k <= T; ++k) {
    d.x.col(k) = x;
    d.y.col(k) = m.h(x) + rng.gaussian(sys.R);
    x = m.f(x, d.u.col(k)) + rng.gaussian(sys.Q);
  }
  for (int k = 0; k <= T; ++k)
    for (int i = 0; i < m.ny(); ++i)
      if (k == all_missing || rng.uniform() < p_missing) d.y(i, k) = std::numeric_limits<double>::quiet_NaN();
  return d;
}

// Independent dense reference for a linear window: the whitened least-squares problem in
// X = (x_s..x_t) built from the raw measurements (NaN dropped) and covariances, solved by
// column-pivoted Householder QR. Returns X as nx x L; `cost` gets the squared residual norm.
inline Mat dense_window_solution(const LinearModel& m, const Mat& u, const Mat& y_raw, const Mat& R,
                                 const Mat& Q, const Mat& P_prior, const Vec& x_prior, int s, int t,
                                 double* cost = nullptr) {
  const int nx = m.nx(), L = t - s + 1;
  std::vector<std::pair<Mat, Vec>> blocks;  // rows of the Jacobian (over X) and their targets
  const auto whiten = [](const Mat& cov) {
    return Mat(cov.llt().matrixL().solve(Mat::Identity(cov.rows(), cov.cols())));
  };
  Mat J = Mat::Zero(nx, nx * L);
  const Mat Wp = whiten(P_prior);
  J.leftCols(nx) = Wp;
  blocks.emplace_back(J, Wp * x_prior);
  for (int j = 0; j < L; ++j) {
    const int k = s + j;
    std::vector<int> o;
    for (int i = 0; i < m.ny(); ++i)
      if (!std::isnan(y_raw(i, k))) o.push_back(i);
    if (o.empty()) continue;
    const int no = static_cast<int>(o.size());
    Mat Ro(no, no), Co(no, nx);
    Vec yo(no);
    for (int a = 0; a < no; ++a) {
      yo[a] = y_raw(o[a], k);
      Co.row(a) = m.C().row(o[a]);
      for (int b = 0; b < no; ++b) Ro(a, b) = R(o[a], o[b]);
    }
    const Mat Wr = whiten(Ro);
    Mat Jm = Mat::Zero(no, nx * L);
    Jm.middleCols(j * nx, nx) = Wr * Co;
    blocks.emplace_back(Jm, Wr * yo);
  }
  const Mat Wq = whiten(Q);
  for (int j = 0; j + 1 < L; ++j) {
    const int k = s + j;
    Mat Jd = Mat::Zero(nx, nx * L);
    Jd.middleCols(j * nx, nx) = -Wq * m.A();
    Jd.middleCols((j + 1) * nx, nx) = Wq;
    Vec dk = m.c();
    if (m.nu() > 0) dk += m.B() * u.col(k);
    blocks.emplace_back(Jd, Wq * dk);
  }
  Eigen::Index rows = 0;
  for (const auto& b : blocks) rows += b.first.rows();
  Mat Jall(rows, nx * L);
  Vec ball(rows);
  rows = 0;
  for (const auto& b : blocks) {
    Jall.middleRows(rows, b.first.rows()) = b.first;
    ball.segment(rows, b.first.rows()) = b.second;
    rows += b.first.rows();
  }
  const Vec X = Jall.colPivHouseholderQr().solve(ball);
  if (cost) *cost = (Jall * X - ball).squaredNorm();
  return Eigen::Map<const Mat>(X.data(), nx, L);
}

inline double rel_error(const Mat& a, const Mat& b) { return (a - b).norm() / std::max(b.norm(), 1e-300); }

// A linear model seen through the generic interface only (as_linear() is null): the EKF path,
// and a model the CHOLMOD solver must reject.
class OpaqueLinear final : public Model {
 public:
  explicit OpaqueLinear(const LinearModel& m) : m_(m) {}
  int nx() const override { return m_.nx(); }
  int nu() const override { return m_.nu(); }
  int ny() const override { return m_.ny(); }
  Vec f(const Vec& x, const Vec& u) const override { return m_.f(x, u); }
  Vec h(const Vec& x) const override { return m_.h(x); }
  Mat f_jacobian(const Vec& x, const Vec& u) const override { return m_.f_jacobian(x, u); }
  Mat h_jacobian(const Vec& x) const override { return m_.h_jacobian(x); }
  Mat f_hessian(const Vec& x, const Vec& u, const Vec& l) const override { return m_.f_hessian(x, u, l); }
  Mat h_hessian(const Vec& x, const Vec& l) const override { return m_.h_hessian(x, l); }

 private:
  const LinearModel& m_;
};

}  // namespace bomhe::test_systems
