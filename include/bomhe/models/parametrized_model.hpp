#pragma once
// Parametrised (grey-box) models: x_{k+1} = f(x_k, u_k; p), y_k = h(x_k; p) with a vector p of
// physical constants (rate constants, gains, ...). The family is stated once, generically in the
// scalar type S, like an AutoDiffModel functor (autodiff_model.hpp, same rules for S) with p added:
//
//   struct MyFamily {
//     int nx, nu, ny, np;  // np: size of p
//     template <class S> bomhe::VecT<S> f(const bomhe::VecT<S>& x, const bomhe::Vec& u,
//                                         const bomhe::Vec& p) const;
//     template <class S> bomhe::VecT<S> h(const bomhe::VecT<S>& x, const bomhe::Vec& p) const;
//   };
//
// make_parametrized_model(family, p) is the Model at one p, with the exact Jacobians and Hessians in
// x of AutoDiffModel. p stays double: nothing differentiates in p (the grey-box learner's objective
// is a full MHE pass, minimised derivative-free). ModelFamily is the type-erased family the engine
// takes: named parameters, nominal values, and p -> Model.

#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "bomhe/models/autodiff_model.hpp"

namespace bomhe {

// A family functor with p bound: the AutoDiffModel functor of one member of the family.
template <class P>
struct WithParameters {
  template <class S, class Q = P>
  static constexpr auto has_family_f_into(int)
      -> decltype(std::declval<const Q&>().template f_into<S>(std::declval<const VecT<S>&>(),
                                                              std::declval<const Vec&>(),
                                                              std::declval<const Vec&>(),
                                                              std::declval<VecT<S>&>()),
                  bool()) {
    return true;
  }
  template <class S>
  static constexpr bool has_family_f_into(long) {
    return false;
  }
  template <class S, class Q = P>
  static constexpr auto has_family_h_into(int)
      -> decltype(std::declval<const Q&>().template h_into<S>(std::declval<const VecT<S>&>(),
                                                              std::declval<const Vec&>(),
                                                              std::declval<VecT<S>&>()),
                  bool()) {
    return true;
  }
  template <class S>
  static constexpr bool has_family_h_into(long) {
    return false;
  }

  WithParameters(P fam, Vec values)
      : family(std::move(fam)), p(std::move(values)), nx(family.nx), nu(family.nu), ny(family.ny) {}

  template <class S>
  VecT<S> f(const VecT<S>& x, const Vec& u) const {
    return family.template f<S>(x, u, p);
  }
  template <class S>
  VecT<S> h(const VecT<S>& x) const {
    return family.template h<S>(x, p);
  }
  // In place when the family provides f_into(x, u, p, out) / h_into(x, p, out) (see autodiff_model.hpp).
  template <class S>
  void f_into(const VecT<S>& x, const Vec& u, VecT<S>& out) const {
    if constexpr (has_family_f_into<S>(0))
      family.template f_into<S>(x, u, p, out);
    else
      out = family.template f<S>(x, u, p);
  }
  template <class S>
  void h_into(const VecT<S>& x, VecT<S>& out) const {
    if constexpr (has_family_h_into<S>(0))
      family.template h_into<S>(x, p, out);
    else
      out = family.template h<S>(x, p);
  }

  P family;
  Vec p;
  int nx, nu, ny;
};

// The model of `family` at p. Throws InvalidInput unless p has family.np finite entries.
template <class P>
std::shared_ptr<const Model> make_parametrized_model(P family, const Vec& p) {
  if (p.size() != family.np)
    throw InvalidInput("parametrised model: p has " + std::to_string(p.size()) + " entries, the family " +
                       std::to_string(family.np));
  if (!p.allFinite()) throw InvalidInput("parametrised model: p holds a non-finite value");
  return make_autodiff_model(WithParameters<P>(std::move(family), p));
}

// A named family of models, type-erased for the engine (the grey-box learner).
struct ModelFamily {
  std::string name;                          // e.g. "reactor"
  std::vector<std::string> parameter_names;  // one per entry of p
  Vec nominal;                               // the default p (fixed parameters keep these values)
  std::function<std::shared_ptr<const Model>(const Vec& p)> make;
  // What else tells two families of one name apart, for a learn run's checkpoint fingerprint: empty
  // for the built-in families (their name says it all), the printed expressions of a symbolic model.
  std::string structure;

  int parameters() const { return static_cast<int>(parameter_names.size()); }
  // Throws InvalidInput when p has the wrong size or a non-finite entry.
  std::shared_ptr<const Model> model(const Vec& p) const { return make(p); }
};

// The ModelFamily of a family functor. Throws InvalidInput unless names and nominal have np entries.
template <class P>
ModelFamily make_model_family(P family, std::string name, std::vector<std::string> names, Vec nominal) {
  if (static_cast<int>(names.size()) != family.np || nominal.size() != family.np)
    throw InvalidInput("model family " + name + ": needs " + std::to_string(family.np) +
                       " parameter names and nominal values");
  ModelFamily m;
  m.name = std::move(name);
  m.parameter_names = std::move(names);
  m.nominal = std::move(nominal);
  m.make = [family = std::move(family)](const Vec& p) { return make_parametrized_model(family, p); };
  return m;
}

}  // namespace bomhe
