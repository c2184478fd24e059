#pragma once
// The reactor of docs/conventions.md, "Reference systems" (Rawlings & Mayne Example 4.27: A <-> B + C, 2B <->
// C) with its four rate constants as parameters: p = (k1, k−1, k2, k−2), named "k1", "km1", "k2", "km2".
// reactor_system() (reference_systems.hpp) is this family at the reference values (docs/conventions.md,
// "Reference systems"); reactor_family() is the ModelFamily the grey-box learner takes.

#include "bomhe/models/parametrized_model.hpp"
#include "bomhe/models/rk4.hpp"

namespace bomhe {

namespace reactor {
// the reference values: rates r1 = k1 cA − k−1 cB cC, r2 = k2
// cB² − k−2 cC; y = RT (cA + cB + cC).
inline constexpr double kK1 = 0.5, kKm1 = 0.05, kK2 = 0.2, kKm2 = 0.01;
inline constexpr double kRT = 32.84;
inline constexpr double kDt = 0.25;  // sample time, RK4 with kSubsteps sub-steps
inline constexpr int kSubsteps = 2;
}  // namespace reactor

// The continuous-time reactor (an Rk4Discretisation functor) with given rate constants.
struct ReactorOde {
  int nx = 3, nu = 0, ny = 1;
  double k1 = reactor::kK1, km1 = reactor::kKm1, k2 = reactor::kK2, km2 = reactor::kKm2;

  template <class S>
  void rhs_into(const VecT<S>& c, const Vec&, VecT<S>& d) const {
    const S r1 = k1 * c[0] - km1 * c[1] * c[2];
    const S r2 = k2 * c[1] * c[1] - km2 * c[2];
    d.resize(3);
    d << -r1, r1 - 2.0 * r2, r1 + r2;
  }
  template <class S>
  void h_into(const VecT<S>& c, VecT<S>& y) const {
    y.resize(1);
    y[0] = reactor::kRT * (c[0] + c[1] + c[2]);
  }
  template <class S>
  VecT<S> rhs(const VecT<S>& c, const Vec& u) const {
    VecT<S> d;
    rhs_into<S>(c, u, d);
    return d;
  }
  template <class S>
  VecT<S> h(const VecT<S>& c) const {
    VecT<S> y;
    h_into<S>(c, y);
    return y;
  }
};

// The sampled reactor as a family in p = (k1, k−1, k2, k−2) (parametrized_model.hpp).
struct ReactorFamily {
  int nx = 3, nu = 0, ny = 1, np = 4;

  static ReactorOde ode(const Vec& p) {
    ReactorOde o;
    o.k1 = p[0];
    o.km1 = p[1];
    o.k2 = p[2];
    o.km2 = p[3];
    return o;
  }
  template <class S>
  VecT<S> f(const VecT<S>& x, const Vec& u, const Vec& p) const {
    return rk4_integrate<S>(ode(p), x, u, reactor::kDt, reactor::kSubsteps);
  }
  template <class S>
  VecT<S> h(const VecT<S>& x, const Vec& p) const {
    return ode(p).template h<S>(x);
  }
  template <class S>
  void f_into(const VecT<S>& x, const Vec& u, const Vec& p, VecT<S>& out) const {
    rk4_integrate_into<S>(ode(p), x, u, reactor::kDt, reactor::kSubsteps, out);
  }
  template <class S>
  void h_into(const VecT<S>& x, const Vec& p, VecT<S>& out) const {
    ode(p).template h_into<S>(x, out);
  }
};

}  // namespace bomhe
