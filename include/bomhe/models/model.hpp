#pragma once
// The system interface:  x_{k+1} = f(x_k, u_k) + w_k,  y_k = h(x_k) + v_k   (docs/conventions.md,
// "Estimation", paper eq. 1).

#include "bomhe/models/types.hpp"

namespace bomhe {

class LinearModel;

class Model {
 public:
  virtual ~Model() = default;

  virtual int nx() const = 0;
  virtual int nu() const = 0;
  virtual int ny() const = 0;

  virtual Vec f(const Vec& x, const Vec& u) const = 0;
  virtual Vec h(const Vec& x) const = 0;
  virtual Mat f_jacobian(const Vec& x, const Vec& u) const = 0;  // ∂f/∂x, nx x nx
  virtual Mat h_jacobian(const Vec& x) const = 0;                // ∂h/∂x, ny x nx

  // Second derivatives contracted with multipliers, as an exact Lagrangian Hessian needs:
  //   Σ_i lambda_i ∇²_xx f_i(x, u)   and   Σ_j mu_j ∇²_xx h_j(x)   (both nx x nx, symmetric).
  virtual Mat f_hessian(const Vec& x, const Vec& u, const Vec& lambda) const = 0;
  virtual Mat h_hessian(const Vec& x, const Vec& mu) const = 0;

  // The same values written into caller-owned storage. Solvers that run every window (the SQP) call
  // these: a model that overrides them (LinearModel; AutoDiffModel whose functor provides f_into /
  // h_into, see autodiff_model.hpp) allocates nothing once `out` has its size. The defaults forward
  // to the functions above. `out` must not alias x or u.
  virtual void f_into(const Vec& x, const Vec& u, Vec& out) const { out = f(x, u); }
  virtual void h_into(const Vec& x, Vec& out) const { out = h(x); }
  virtual void f_jacobian_into(const Vec& x, const Vec& u, Mat& out) const { out = f_jacobian(x, u); }
  virtual void h_jacobian_into(const Vec& x, Mat& out) const { out = h_jacobian(x); }
  virtual void f_hessian_into(const Vec& x, const Vec& u, const Vec& lambda, Mat& out) const {
    out = f_hessian(x, u, lambda);
  }
  virtual void h_hessian_into(const Vec& x, const Vec& mu, Mat& out) const { out = h_hessian(x, mu); }

  // Non-null exactly when f and h are affine; lets the engine take the CHOLMOD path.
  virtual const LinearModel* as_linear() const { return nullptr; }
};

}  // namespace bomhe
