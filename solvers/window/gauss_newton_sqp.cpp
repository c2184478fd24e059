#include "bomhe/solvers/window/gauss_newton_sqp.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace bomhe {

const char* sqp_status_name(SqpStatus status) {
  switch (status) {
    case SqpStatus::solved:
      return "solved";
    case SqpStatus::max_iterations:
      return "maximum number of SQP iterations reached";
    case SqpStatus::line_search_failed:
      return "line search failed (no decrease of the merit function)";
    case SqpStatus::qp_failed:
      return "QP subproblem failed";
    case SqpStatus::non_finite_start:
      return "the model returned NaN/inf at the starting point";
    case SqpStatus::real_time:
      return "real-time iterations done";
  }
  return "unknown";
}

namespace {

bool finite(const Vec& v) { return v.allFinite(); }
bool finite(const Mat& m) { return m.allFinite(); }

}  // namespace

struct GaussNewtonSqp::Impl {
  QpInteriorPointSolver qp;
  WindowQp data;
  WindowSolution qp_out;
  Mat X, Xt, P;
  std::vector<Vec> f, ft;  // f(x_j, u_j) at the iterate and at the trial point
  std::vector<Vec> h, ht;
  std::vector<Mat> F, H;
  std::vector<Mat> G;  // second-order terms of the Lagrangian per stage (exact-Hessian steps)
  std::vector<Vec> g;  // G_j X_j
  Mat Hf;              // scratch: the f part of G_j
  // Scratch of one window length (sized on first use; nothing is allocated afterwards).
  Vec xj, uj, rx, ry, tx, ty, ty2;
  SqpStatus last = SqpStatus::solved;
  int qp_iterations = 0;
  int rejected = 0;
  int exact_steps = 0;
  double merit = 0.0, merit_violation = 0.0;  // the window cost and the w-bound violation at X

  explicit Impl(const QpIpmOptions& o) : qp(o) {}

  // x_j and u_j into xj / uj (the Model interface takes vectors, not matrix columns).
  void point(const WindowProblem& p, const Mat& Xs, int j) {
    xj = Xs.col(j);
    if (p.u->rows() > 0)
      uj = p.u->col(p.s + j);
    else
      uj.resize(0);
  }

  // f and h at Xs (values only); false when any is non-finite.
  bool values(const WindowProblem& p, const Mat& Xs, std::vector<Vec>& fv, std::vector<Vec>& hv) {
    const int L = p.length();
    for (int j = 0; j < L; ++j) {
      const std::size_t u = static_cast<std::size_t>(j);
      point(p, Xs, j);
      p.model->h_into(xj, hv[u]);
      if (!finite(hv[u])) return false;
      if (j + 1 < L) {
        p.model->f_into(xj, uj, fv[u]);
        if (!finite(fv[u])) return false;
      }
    }
    return true;
  }

  bool jacobians(const WindowProblem& p) {
    const int L = p.length();
    for (int j = 0; j < L; ++j) {
      const std::size_t u = static_cast<std::size_t>(j);
      point(p, X, j);
      p.model->h_jacobian_into(xj, H[u]);
      if (!finite(H[u])) return false;
      if (j + 1 < L) {
        p.model->f_jacobian_into(xj, uj, F[u]);
        if (!finite(F[u])) return false;
      }
    }
    return true;
  }

  // The window cost and the ℓ1 violation of the w bounds, from stored values.
  double cost(const WindowProblem& p, const Mat& Xs, const std::vector<Vec>& fv, const std::vector<Vec>& hv,
              double& violation) {
    const int L = p.length();
    double c = 0.0;
    violation = 0.0;
    rx = Xs.col(0) - p.x_prior;
    tx.noalias() = p.P_prior_inv * rx;
    c += rx.dot(tx);
    for (int j = 0; j < L; ++j) {
      const std::size_t u = static_cast<std::size_t>(j);
      ry = p.meas->y.col(p.s + j) - hv[u];
      ty.noalias() = p.meas->weight(p.s + j) * ry;
      c += ry.dot(ty);
      if (j + 1 < L) {
        rx = Xs.col(j + 1) - fv[u];
        tx.noalias() = *p.Q_inv * rx;
        c += rx.dot(tx);
        if (p.bounds.w_lo.size() > 0)
          violation += (p.bounds.w_lo - rx).cwiseMax(0.0).sum() + (rx - p.bounds.w_hi).cwiseMax(0.0).sum();
      }
    }
    return c;
  }

  // Directional derivative of the cost at X along P (exact gradient from the Jacobians).
  double slope(const WindowProblem& p) {
    const int L = p.length();
    rx = X.col(0) - p.x_prior;
    tx.noalias() = p.P_prior_inv * P.col(0);
    double s = 2.0 * rx.dot(tx);
    for (int j = 0; j < L; ++j) {
      const std::size_t u = static_cast<std::size_t>(j);
      ry = p.meas->y.col(p.s + j) - h[u];
      ty.noalias() = p.meas->weight(p.s + j) * ry;  // W r
      ty2.noalias() = H[u] * P.col(j);
      s -= 2.0 * ty.dot(ty2);
      if (j + 1 < L) {
        rx = X.col(j + 1) - f[u];
        tx.noalias() = *p.Q_inv * rx;  // Q⁻¹ w
        xj.noalias() = F[u] * P.col(j);
        xj = P.col(j + 1) - xj;
        s += 2.0 * tx.dot(xj);
      }
    }
    return s;
  }

  // The Lagrangian's second-order terms at X (the multipliers of the eliminated dynamics are Q⁻¹w,
  // those of the measurement residuals W r_y): G_j = −∇²h·(W r_y) − ∇²f·(Q⁻¹ r_w), symmetrised,
  // and g_j = G_j X_j, so that the QP's x_jᵀ G_j x_j − 2 g_jᵀ x_j is (x_j − X_j)ᵀ G_j (x_j − X_j)
  // up to a constant. False when any is non-finite.
  bool curvature(const WindowProblem& p) {
    const int L = p.length();
    const std::size_t n = static_cast<std::size_t>(L);
    if (G.size() < n) G.resize(n);
    if (g.size() < n) g.resize(n);
    for (int j = 0; j < L; ++j) {
      const std::size_t u = static_cast<std::size_t>(j);
      point(p, X, j);
      ry = p.meas->y.col(p.s + j) - h[u];
      ty.noalias() = p.meas->weight(p.s + j) * ry;
      Mat& Gj = G[u];
      p.model->h_hessian_into(xj, ty, Gj);
      if (j + 1 < L) {
        rx = X.col(j + 1) - f[u];
        tx.noalias() = *p.Q_inv * rx;
        p.model->f_hessian_into(xj, uj, tx, Hf);
        Gj += Hf;
      }
      for (int r = 0; r < Gj.rows(); ++r) {  // −½ (G + Gᵀ) in place
        Gj(r, r) = -Gj(r, r);
        for (int c = r + 1; c < Gj.cols(); ++c) Gj(r, c) = Gj(c, r) = -0.5 * (Gj(r, c) + Gj(c, r));
      }
      g[u].noalias() = Gj * X.col(j);
      if (!finite(G[u]) || !finite(g[u])) return false;
    }
    return true;
  }

  void build_qp(const WindowProblem& p) {
    const int L = p.length(), nx = p.model->nx();
    data.nx = nx;
    data.ny = p.model->ny();
    data.length = L;
    const std::size_t n = static_cast<std::size_t>(L);
    data.A.resize(n);
    data.d.resize(n);
    data.C.resize(n);
    data.e.resize(n);
    data.W.resize(n);
    for (int j = 0; j < L; ++j) {
      const std::size_t u = static_cast<std::size_t>(j);
      data.C[u] = H[u];
      ty2.noalias() = H[u] * X.col(j);
      data.e[u] = p.meas->y.col(p.s + j) - h[u] + ty2;
      data.W[u] = &p.meas->weight(p.s + j);
      if (j + 1 < L) {
        data.A[u] = F[u];
        rx.noalias() = F[u] * X.col(j);
        data.d[u] = f[u] - rx;
      }
    }
    data.x_prior = p.x_prior;
    data.P_prior_inv = &p.P_prior_inv;
    data.Q_inv = p.Q_inv;
    data.bounds = p.bounds;
    data.G = nullptr;
    data.g = nullptr;
  }

  // Per-stage storage only grows (entries beyond L are kept for longer windows).
  void prepare(int L) {
    const std::size_t n = static_cast<std::size_t>(L);
    for (auto* v : {&f, &ft, &h, &ht})
      if (v->size() < n) v->resize(n);
    for (auto* m : {&F, &H})
      if (m->size() < n) m->resize(n);
    qp_iterations = 0;
    rejected = 0;
    exact_steps = 0;
  }

  // The start: the guess, or the prior propagated through f; projected onto the x bounds.
  void start(const WindowProblem& p, const WindowSolution* guess) {
    const int nx = p.model->nx(), L = p.length();
    if (guess && guess->x.rows() == nx && guess->x.cols() == L) {
      X = guess->x;
    } else {
      X.resize(nx, L);
      X.col(0) = p.x_prior;
      for (int j = 0; j + 1 < L; ++j) {
        point(p, X, j);
        p.model->f_into(xj, uj, rx);
        X.col(j + 1) = rx;
      }
    }
    if (p.bounds.x_lo.size() > 0)
      for (int j = 0; j < L; ++j) X.col(j) = X.col(j).cwiseMax(p.bounds.x_lo).cwiseMin(p.bounds.x_hi);
  }

  // The QP of iteration `it` at X into qp_out (with the exact Hessian from exact_hessian_after on,
  // the Gauss–Newton one when that QP fails); false when the QP failed.
  bool qp_step(const WindowProblem& p, const SqpOptions& o, int it) {
    build_qp(p);
    const bool exact = o.exact_hessian_after >= 0 && it >= o.exact_hessian_after &&
                       o.real_time_iterations == 0 && curvature(p);
    if (exact) {
      data.G = &G;
      data.g = &g;
    }
    qp.solve_qp(data, qp_out);
    qp_iterations += qp_out.iterations;
    if (exact && !qp_out.success) {  // indefinite: the Gauss–Newton step instead
      data.G = nullptr;
      data.g = nullptr;
      qp.solve_qp(data, qp_out);
      qp_iterations += qp_out.iterations;
    } else if (exact) {
      ++exact_steps;
    }
    return qp_out.success;
  }

  // Backtracking along P = X_qp − X on the ℓ1 merit cost + ν·violation (phi0 at X, D its slope);
  // on success Xt, ft, ht hold the accepted point and merit_cost, violation its values.
  bool line_search(const WindowProblem& p, const SqpOptions& o, bool tiny, double phi0, double D, double nu,
                   double& alpha, double& merit_cost, double& violation) {
    const int L = p.length();
    const bool xb = p.bounds.x_lo.size() > 0;
    alpha = 1.0;
    for (int ls = 0; ls < 60; ++ls) {
      Xt = X + alpha * P;
      if (xb)  // rounding only: X and X_qp satisfy the bounds
        for (int j = 0; j < L; ++j) Xt.col(j) = Xt.col(j).cwiseMax(p.bounds.x_lo).cwiseMin(p.bounds.x_hi);
      if (!values(p, Xt, ft, ht)) {
        ++rejected;
        alpha *= 0.5;
        continue;
      }
      double vt = 0.0;
      const double ct = cost(p, Xt, ft, ht, vt);
      if (!std::isfinite(ct)) {
        ++rejected;
        alpha *= 0.5;
        continue;
      }
      const double phit = ct + nu * vt;
      // Armijo on the merit; near the solution rounding decides, so a tiny step is taken as is.
      if (tiny || o.real_time_iterations > 0 ||
          phit <= phi0 + 1e-4 * alpha * std::min(D, 0.0) + 1e-14 * std::abs(phi0)) {
        merit_cost = ct;
        violation = vt;
        return true;
      }
      alpha *= 0.5;
    }
    return false;
  }

  // Penalty parameter above the largest w-bound multiplier of the last QP (ℓ1 merit exactness).
  double penalty(const WindowProblem& p, double nu) const {
    if (p.bounds.w_lo.size() == 0) return nu;
    const int nx = p.model->nx(), L = p.length();
    double zmax = 0.0;
    for (int j = 0; j + 1 < L; ++j)
      zmax = std::max({zmax, qp_out.z_lo.segment(2 * nx * j + nx, nx).cwiseAbs().maxCoeff(),
                       qp_out.z_hi.segment(2 * nx * j + nx, nx).cwiseAbs().maxCoeff()});
    return std::max(nu, 1.1 * zmax + 1e-8);
  }

  // The SQP iterations from X (see the header for the stopping rules); X, f, h end at the last iterate.
  SqpStatus iterate(const WindowProblem& p, const SqpOptions& o, int& iterations) {
    double violation = 0.0, nu = 0.0;
    const bool ok = X.allFinite() && values(p, X, f, h) && jacobians(p);
    merit = ok ? cost(p, X, f, h, violation) : 0.0;
    if (!ok || !std::isfinite(merit)) return SqpStatus::non_finite_start;
    merit_violation = violation;
    const int max_it = o.real_time_iterations > 0 ? o.real_time_iterations : o.max_iterations;
    SqpStatus status = SqpStatus::max_iterations;
    for (int it = 0; it < max_it; ++it) {
      if (!qp_step(p, o, it)) return SqpStatus::qp_failed;
      ++iterations;
      P = qp_out.x - X;
      nu = penalty(p, nu);
      const double step_norm = P.cwiseAbs().maxCoeff();
      const double x_norm = X.cwiseAbs().maxCoeff();
      const bool tiny = step_norm <= o.tol * (1.0 + x_norm);
      const double phi0 = merit + nu * violation;
      const double D = slope(p) - nu * violation;
      double alpha = 1.0;
      if (!line_search(p, o, tiny, phi0, D, nu, alpha, merit, violation))
        return SqpStatus::line_search_failed;
      merit_violation = violation;
      X.swap(Xt);
      std::swap(f, ft);
      std::swap(h, ht);
      if (!jacobians(p)) return SqpStatus::non_finite_start;  // values finite, derivatives not
      if (o.real_time_iterations > 0) {
        status = SqpStatus::real_time;
        continue;
      }
      // Converged: a negligible step, or a full step that no longer changes the merit (rounding
      // level) while being small — the QP's own accuracy limits the step there.
      const bool stalled = alpha == 1.0 && step_norm <= 1e-6 * (1.0 + x_norm) &&
                           std::abs(merit + nu * violation - phi0) <= 1e-13 * std::abs(phi0);
      if (tiny || stalled) return SqpStatus::solved;
    }
    return status;
  }

  void write(const WindowProblem& p, SqpStatus status, int iterations, WindowSolution& out) const {
    const int nx = p.model->nx(), L = p.length();
    out.x = X;
    out.w.resize(nx, L - 1);
    for (int j = 0; j + 1 < L; ++j) {
      const Vec& fj = f[static_cast<std::size_t>(j)];
      if (fj.size() == nx)
        out.w.col(j) = X.col(j + 1) - fj;
      else  // the start was not evaluated completely
        out.w.col(j).setConstant(std::numeric_limits<double>::quiet_NaN());
    }
    out.cost = merit;
    out.z_lo = qp_out.z_lo;
    out.z_hi = qp_out.z_hi;
    out.lambda.resize(0);
    out.success = (status == SqpStatus::solved || status == SqpStatus::real_time) && X.allFinite() &&
                  std::isfinite(merit) && merit_violation <= 1e-9 * (1.0 + X.cwiseAbs().maxCoeff());
    out.status = static_cast<int>(status);
    out.iterations = iterations;
    out.rejected_non_finite = rejected;
    if (!out.success) out.reason = sqp_status_name(status);
  }
};

GaussNewtonSqp::GaussNewtonSqp(SqpOptions options)
    : options_(options), impl_(std::make_unique<Impl>(options.qp)) {
  if (!(options_.tol > 0.0) || options_.max_iterations < 1 || options_.real_time_iterations < 0 ||
      options_.exact_hessian_after < -1)
    throw InvalidInput(
        "SqpOptions: tol > 0, max_iterations >= 1, real_time_iterations >= 0 and exact_hessian_after >= -1 "
        "required");
}
GaussNewtonSqp::~GaussNewtonSqp() = default;

SqpStatus GaussNewtonSqp::last_status() const { return impl_->last; }
int GaussNewtonSqp::last_qp_iterations() const { return impl_->qp_iterations; }
int GaussNewtonSqp::last_rejected_non_finite() const { return impl_->rejected; }
int GaussNewtonSqp::last_exact_hessian_steps() const { return impl_->exact_steps; }

void GaussNewtonSqp::solve_window(const WindowProblem& p, const WindowSolution* guess, WindowSolution& out) {
  if (!p.model || !p.meas || !p.Q_inv || !p.u)
    throw InvalidInput("GaussNewtonSqp: needs a model, measurements, inputs and Q⁻¹");
  if (p.s < 0 || p.t < p.s || p.t >= p.meas->y.cols())
    throw InvalidInput("GaussNewtonSqp: window indices outside the record");
  const int nx = p.model->nx();
  if (p.x_prior.size() != nx || p.P_prior_inv.rows() != nx || p.Q_inv->rows() != nx)
    throw InvalidInput("GaussNewtonSqp: prior or weights of the wrong size");
  Impl& im = *impl_;
  im.prepare(p.length());
  im.start(p, guess);
  int iterations = 0;
  const SqpStatus status = im.iterate(p, options_, iterations);
  im.last = status;
  im.write(p, status, iterations, out);
}

}  // namespace bomhe
