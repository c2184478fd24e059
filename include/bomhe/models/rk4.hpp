#pragma once
// Sampled continuous-time systems: classical fourth-order Runge-Kutta with M equal sub-steps over the
// sample time, input held constant over the sample (zero-order hold). The discrete model f *is* this
// integrator, and AutoDiffModel differentiates it exactly, so the estimator's derivatives are those of
// the map it simulates with, not of the ODE (docs/conventions.md, "Reference systems": "the discrete model is
// this integrator, differentiated exactly").
//
// A continuous-time functor provides
//   int nx, nu, ny;
//   template <class S> VecT<S> rhs(const VecT<S>& x, const Vec& u) const;   // dx/dt
//   template <class S> VecT<S> h(const VecT<S>& x) const;                    // y
// with the same rules for S as in autodiff_model.hpp, and optionally the in-place forms
//   template <class S> void rhs_into(const VecT<S>& x, const Vec& u, VecT<S>& out) const;
//   template <class S> void h_into(const VecT<S>& x, VecT<S>& out) const;
// with which the sampled model evaluates without allocating (Rk4Discretisation::f_into).

#include <cmath>
#include <memory>
#include <string>
#include <type_traits>
#include <utility>

#include "bomhe/models/autodiff_model.hpp"

namespace bomhe {

namespace detail {
template <class C, class S, class = void>
struct has_rhs_into : std::false_type {};
template <class C, class S>
struct has_rhs_into<
    C, S,
    std::void_t<decltype(std::declval<const C&>().template rhs_into<S>(
        std::declval<const VecT<S>&>(), std::declval<const Vec&>(), std::declval<VecT<S>&>()))>>
    : std::true_type {};

template <class S, class C>
void rhs_into(const C& system, const VecT<S>& x, const Vec& u, VecT<S>& out) {
  if constexpr (has_rhs_into<C, S>::value)
    system.template rhs_into<S>(x, u, out);
  else
    out = system.template rhs<S>(x, u);
}

// The stages of one integration, kept per thread and scalar type (sized on first use).
template <class S>
struct Rk4Stages {
  VecT<S> k1, k2, k3, k4, point;
};
}  // namespace detail

// x := x(t0 + dt) from x0 by `substeps` RK4 steps of length dt / substeps for dx/dt = system.rhs(x, u).
// With an in-place rhs_into nothing is allocated after the first call on a thread. x may be x0.
template <class S, class C>
void rk4_integrate_into(const C& system, const VecT<S>& x0, const Vec& u, double dt, int substeps,
                        VecT<S>& x) {
  static thread_local detail::Rk4Stages<S> st;
  const double h = dt / substeps;
  x = x0;
  for (int m = 0; m < substeps; ++m) {
    detail::rhs_into<S>(system, x, u, st.k1);
    st.point = x + (0.5 * h) * st.k1;
    detail::rhs_into<S>(system, st.point, u, st.k2);
    st.point = x + (0.5 * h) * st.k2;
    detail::rhs_into<S>(system, st.point, u, st.k3);
    st.point = x + h * st.k3;
    detail::rhs_into<S>(system, st.point, u, st.k4);
    x += (h / 6.0) * (st.k1 + 2.0 * st.k2 + 2.0 * st.k3 + st.k4);
  }
}

// x(t0 + dt), returned.
template <class S, class C>
VecT<S> rk4_integrate(const C& system, const VecT<S>& x0, const Vec& u, double dt, int substeps) {
  VecT<S> x;
  rk4_integrate_into<S>(system, x0, u, dt, substeps, x);
  return x;
}

// The discrete-time functor (for AutoDiffModel) of a continuous-time functor C sampled every dt.
template <class C>
struct Rk4Discretisation {
  // Throws InvalidInput unless dt > 0 is finite and substeps >= 1.
  Rk4Discretisation(C continuous, double sample_time, int sub_steps)
      : system(std::move(continuous)),
        dt(sample_time),
        substeps(sub_steps),
        nx(system.nx),
        nu(system.nu),
        ny(system.ny) {
    if (!(std::isfinite(dt) && dt > 0.0))
      throw InvalidInput("Rk4Discretisation: sample time must be positive and finite, got " +
                         std::to_string(dt));
    if (substeps < 1)
      throw InvalidInput("Rk4Discretisation: sub-steps must be >= 1, got " + std::to_string(substeps));
  }

  template <class S>
  VecT<S> f(const VecT<S>& x, const Vec& u) const {
    return rk4_integrate<S>(system, x, u, dt, substeps);
  }
  template <class S>
  VecT<S> h(const VecT<S>& x) const {
    return system.template h<S>(x);
  }
  template <class S>
  void f_into(const VecT<S>& x, const Vec& u, VecT<S>& out) const {
    rk4_integrate_into<S>(system, x, u, dt, substeps, out);
  }
  template <class S>
  void h_into(const VecT<S>& x, VecT<S>& out) const {
    ad::call_h<S>(system, x, out);
  }

  C system;
  double dt;
  int substeps;
  int nx, nu, ny;
};

template <class C>
std::shared_ptr<const Model> make_rk4_model(C continuous, double dt, int substeps) {
  return make_autodiff_model(Rk4Discretisation<C>(std::move(continuous), dt, substeps));
}

}  // namespace bomhe
