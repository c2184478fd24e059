#include "bomhe/solvers/window/gauss_newton_sqp.hpp"

#include <algorithm>
#include <chrono>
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

void GaussNewtonSqp::solve(const WindowProblem& p, const WindowSolution* guess, WindowSolution& out) {
  if (!p.model || !p.meas || !p.Q_inv || !p.u)
    throw InvalidInput("GaussNewtonSqp: needs a model, measurements, inputs and Q⁻¹");
  if (p.s < 0 || p.t < p.s || p.t >= p.meas->y.cols())
    throw InvalidInput("GaussNewtonSqp: window indices outside the record");
  const int nx = p.model->nx(), L = p.length();
  if (p.x_prior.size() != nx || p.P_prior_inv.rows() != nx || p.Q_inv->rows() != nx)
    throw InvalidInput("GaussNewtonSqp: prior or weights of the wrong size");
  const auto start = std::chrono::steady_clock::now();
  Impl& im = *impl_;
  // Per-stage storage only grows (entries beyond L are kept for longer windows).
  const std::size_t n = static_cast<std::size_t>(L);
  for (auto* v : {&im.f, &im.ft, &im.h, &im.ht})
    if (v->size() < n) v->resize(n);
  for (auto* m : {&im.F, &im.H})
    if (m->size() < n) m->resize(n);
  im.qp_iterations = 0;
  im.rejected = 0;
  im.exact_steps = 0;

  // Start: the guess, or the prior propagated through f; projected onto the x bounds.
  Mat& X = im.X;
  if (guess && guess->x.rows() == nx && guess->x.cols() == L) {
    X = guess->x;
  } else {
    X.resize(nx, L);
    X.col(0) = p.x_prior;
    for (int j = 0; j + 1 < L; ++j) {
      im.point(p, X, j);
      p.model->f_into(im.xj, im.uj, im.rx);
      X.col(j + 1) = im.rx;
    }
  }
  const bool xb = p.bounds.x_lo.size() > 0;
  if (xb)
    for (int j = 0; j < L; ++j) X.col(j) = X.col(j).cwiseMax(p.bounds.x_lo).cwiseMin(p.bounds.x_hi);

  SqpStatus status = SqpStatus::max_iterations;
  int iterations = 0;
  double violation = 0.0, nu = 0.0;
  bool ok = X.allFinite() && im.values(p, X, im.f, im.h) && im.jacobians(p);
  double merit_cost = ok ? im.cost(p, X, im.f, im.h, violation) : 0.0;
  if (!ok || !std::isfinite(merit_cost)) {
    status = SqpStatus::non_finite_start;
  } else {
    const int max_it =
        options_.real_time_iterations > 0 ? options_.real_time_iterations : options_.max_iterations;
    for (int it = 0; it < max_it; ++it) {
      im.build_qp(p);
      const bool exact = options_.exact_hessian_after >= 0 && it >= options_.exact_hessian_after &&
                         options_.real_time_iterations == 0 && im.curvature(p);
      if (exact) {
        im.data.G = &im.G;
        im.data.g = &im.g;
      }
      im.qp.solve(im.data, im.qp_out);
      im.qp_iterations += im.qp_out.iterations;
      if (exact && !im.qp_out.success) {  // indefinite: the Gauss–Newton step instead
        im.data.G = nullptr;
        im.data.g = nullptr;
        im.qp.solve(im.data, im.qp_out);
        im.qp_iterations += im.qp_out.iterations;
      } else if (exact) {
        ++im.exact_steps;
      }
      if (!im.qp_out.success) {
        status = SqpStatus::qp_failed;
        break;
      }
      ++iterations;
      im.P = im.qp_out.x - X;
      // Penalty parameter above the largest w-bound multiplier (ℓ1 merit exactness).
      if (p.bounds.w_lo.size() > 0) {
        double zmax = 0.0;
        for (int j = 0; j + 1 < L; ++j)
          zmax = std::max({zmax, im.qp_out.z_lo.segment(2 * nx * j + nx, nx).cwiseAbs().maxCoeff(),
                           im.qp_out.z_hi.segment(2 * nx * j + nx, nx).cwiseAbs().maxCoeff()});
        nu = std::max(nu, 1.1 * zmax + 1e-8);
      }
      const double step_norm = im.P.cwiseAbs().maxCoeff();
      const double x_norm = X.cwiseAbs().maxCoeff();
      const bool tiny = step_norm <= options_.tol * (1.0 + x_norm);
      const double phi0 = merit_cost + nu * violation;
      const double D = im.slope(p) - nu * violation;
      double alpha = 1.0;
      bool accepted = false;
      for (int ls = 0; ls < 60; ++ls) {
        im.Xt = X + alpha * im.P;
        if (xb)  // rounding only: X and X_qp satisfy the bounds
          for (int j = 0; j < L; ++j)
            im.Xt.col(j) = im.Xt.col(j).cwiseMax(p.bounds.x_lo).cwiseMin(p.bounds.x_hi);
        if (!im.values(p, im.Xt, im.ft, im.ht)) {
          ++im.rejected;
          alpha *= 0.5;
          continue;
        }
        double vt = 0.0;
        const double ct = im.cost(p, im.Xt, im.ft, im.ht, vt);
        if (!std::isfinite(ct)) {
          ++im.rejected;
          alpha *= 0.5;
          continue;
        }
        const double phit = ct + nu * vt;
        // Armijo on the merit; near the solution rounding decides, so a tiny step is taken as is.
        if (tiny || options_.real_time_iterations > 0 ||
            phit <= phi0 + 1e-4 * alpha * std::min(D, 0.0) + 1e-14 * std::abs(phi0)) {
          accepted = true;
          merit_cost = ct;
          violation = vt;
          break;
        }
        alpha *= 0.5;
      }
      if (!accepted) {
        status = SqpStatus::line_search_failed;
        break;
      }
      X.swap(im.Xt);
      std::swap(im.f, im.ft);
      std::swap(im.h, im.ht);
      if (!im.jacobians(p)) {  // values were finite, derivatives not: cannot continue
        status = SqpStatus::non_finite_start;
        break;
      }
      if (options_.real_time_iterations > 0) {
        status = SqpStatus::real_time;
        continue;
      }
      // Converged: a negligible step, or a full step that no longer changes the merit (rounding
      // level) while being small — the QP's own accuracy limits the step there.
      const bool stalled = alpha == 1.0 && step_norm <= 1e-6 * (1.0 + x_norm) &&
                           std::abs(merit_cost + nu * violation - phi0) <= 1e-13 * std::abs(phi0);
      if (tiny || stalled) {
        status = SqpStatus::solved;
        break;
      }
    }
  }

  im.last = status;
  out.x = X;
  out.w.resize(nx, L - 1);
  for (int j = 0; j + 1 < L; ++j) {
    const Vec& fj = im.f[static_cast<std::size_t>(j)];
    if (fj.size() == nx)
      out.w.col(j) = X.col(j + 1) - fj;
    else  // the start was not evaluated completely
      out.w.col(j).setConstant(std::numeric_limits<double>::quiet_NaN());
  }
  out.cost = merit_cost;
  out.z_lo = im.qp_out.z_lo;
  out.z_hi = im.qp_out.z_hi;
  out.lambda.resize(0);
  out.success = (status == SqpStatus::solved || status == SqpStatus::real_time) && X.allFinite() &&
                std::isfinite(merit_cost) && violation <= 1e-9 * (1.0 + X.cwiseAbs().maxCoeff());
  out.status = static_cast<int>(status);
  out.iterations = iterations;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace bomhe
