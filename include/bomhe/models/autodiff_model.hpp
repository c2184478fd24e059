#pragma once
// A Model defined by one templated functor, with exact first and second derivatives by forward-mode
// automatic differentiation (Eigen's unsupported AutoDiff module, nested for second derivatives).
//
// The functor states the system once, generically in the scalar type S:
//
//   struct MySystem {
//     int nx, nu, ny;
//     template <class S> bomhe::VecT<S> f(const bomhe::VecT<S>& x, const bomhe::Vec& u) const;
//     template <class S> bomhe::VecT<S> h(const bomhe::VecT<S>& x) const;
//   };
//
// Optionally, for allocation-free evaluation (the SQP calls the model at every stage of every window),
// the functor also provides the same maps written into a caller-owned vector, with the same arithmetic:
//
//     template <class S>
//     void f_into(const bomhe::VecT<S>& x, const bomhe::Vec& u, bomhe::VecT<S>& out) const;
//     template <class S>
//     void h_into(const bomhe::VecT<S>& x, bomhe::VecT<S>& out) const;
//
// With them (and nx <= ad::kBoundedSize), Model::f_into / h_into / f_jacobian_into / h_jacobian_into
// allocate nothing after their first call on a thread; without them they still work, allocating.
//
// S is double (values) or one of the ad:: scalars below (Jacobians, contracted Hessians). Constants may
// be plain doubles, also at matrix level (0.5 * x, A * x with a double matrix A); use unqualified
// sin/exp/... after `using std::sin;` so argument-dependent lookup finds the AutoDiff overloads; make
// an S-valued constant as S(c). Only ∂/∂x is taken; u stays double.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <type_traits>
#include <unsupported/Eigen/AutoDiff>
#include <utility>

#include "bomhe/models/model.hpp"

namespace bomhe {

template <class S>
using VecT = Eigen::Matrix<S, Eigen::Dynamic, 1>;

namespace ad {
// Derivative vectors of at most Max entries (Eigen::Dynamic: unbounded, heap-allocated). Bounded
// vectors live on the stack, which makes small models several times faster to differentiate.
template <int Max>
struct Scalars {
  template <class S>
  using Vector = Eigen::Matrix<S, Eigen::Dynamic, 1, 0, Max, 1>;
  using First = Eigen::AutoDiffScalar<Vector<double>>;  // value and gradient
  // Forward over forward: value().derivatives() is the gradient, derivatives()[j].derivatives() is
  // row j of the Hessian.
  using Second = Eigen::AutoDiffScalar<Vector<First>>;
};
constexpr int kBoundedSize = 8;  // models with nx <= 8 use the stack-allocated scalars
using First = Scalars<Eigen::Dynamic>::First;
using Second = Scalars<Eigen::Dynamic>::Second;
using BoundedFirst = Scalars<kBoundedSize>::First;
using BoundedSecond = Scalars<kBoundedSize>::Second;
}  // namespace ad
}  // namespace bomhe

// Eigen's AutoDiff declares double ∘ First at matrix level but not double ∘ Second (the nested scalar's
// own scalar is First); these make 0.5 * x and A * x work for the nested scalars too.
namespace Eigen {
template <typename Inner, int Max, typename BinOp>
struct ScalarBinaryOpTraits<double, AutoDiffScalar<Matrix<AutoDiffScalar<Inner>, Dynamic, 1, 0, Max, 1>>,
                            BinOp> {
  using ReturnType = AutoDiffScalar<Matrix<AutoDiffScalar<Inner>, Dynamic, 1, 0, Max, 1>>;
};
template <typename Inner, int Max, typename BinOp>
struct ScalarBinaryOpTraits<AutoDiffScalar<Matrix<AutoDiffScalar<Inner>, Dynamic, 1, 0, Max, 1>>, double,
                            BinOp> {
  using ReturnType = AutoDiffScalar<Matrix<AutoDiffScalar<Inner>, Dynamic, 1, 0, Max, 1>>;
};
}  // namespace Eigen

namespace bomhe {
namespace ad {

// x as first-order variables: x_i carries the unit gradient e_i.
template <class First>
VecT<First> seed_first(const Vec& x) {
  const int n = static_cast<int>(x.size());
  VecT<First> s(n);
  for (int i = 0; i < n; ++i) s[i] = First(x[i], n, i);
  return s;
}

// x as second-order variables: unit first derivatives at both levels, zero second derivatives.
// seed_first into existing storage (no allocation once s has n entries and First is bounded).
template <class First>
void seed_first_into(const Vec& x, VecT<First>& s) {
  const int n = static_cast<int>(x.size());
  s.resize(n);
  for (int i = 0; i < n; ++i) s[i] = First(x[i], n, i);
}

// Jacobian (m x n) of first-order outputs, into J. An output that does not depend on x carries an
// empty derivative vector, which is a zero row here.
template <class First>
void jacobian_into(const VecT<First>& y, int n, Mat& J) {
  J.setZero(y.size(), n);
  for (Eigen::Index i = 0; i < y.size(); ++i)
    if (y[i].derivatives().size() == n) J.row(i) = y[i].derivatives().transpose();
}
template <class First>
Mat jacobian(const VecT<First>& y, int n) {
  Mat J;
  jacobian_into(y, n, J);
  return J;
}

// Whether a functor provides the in-place forms (see the top of this file).
template <class F, class S, class = void>
struct has_f_into : std::false_type {};
template <class F, class S>
struct has_f_into<F, S,
                  std::void_t<decltype(std::declval<const F&>().template f_into<S>(
                      std::declval<const VecT<S>&>(), std::declval<const Vec&>(), std::declval<VecT<S>&>()))>>
    : std::true_type {};
template <class F, class S, class = void>
struct has_h_into : std::false_type {};
template <class F, class S>
struct has_h_into<F, S,
                  std::void_t<decltype(std::declval<const F&>().template h_into<S>(
                      std::declval<const VecT<S>&>(), std::declval<VecT<S>&>()))>> : std::true_type {};

// out = fn.f(x, u) / fn.h(x), in place when the functor can.
template <class S, class F>
void call_f(const F& fn, const VecT<S>& x, const Vec& u, VecT<S>& out) {
  if constexpr (has_f_into<F, S>::value)
    fn.template f_into<S>(x, u, out);
  else
    out = fn.template f<S>(x, u);
}
template <class S, class F>
void call_h(const F& fn, const VecT<S>& x, VecT<S>& out) {
  if constexpr (has_h_into<F, S>::value)
    fn.template h_into<S>(x, out);
  else
    out = fn.template h<S>(x);
}

// Σ_i w_i ∇²y_i (n x n) into H, symmetrised (the two orders of differentiation agree up to
// rounding); nothing is allocated once H has its size.
template <class Second>
void contracted_hessian_into(const VecT<Second>& y, const Vec& w, int n, Mat& H) {
  H.setZero(n, n);
  for (Eigen::Index i = 0; i < y.size(); ++i) {
    if (w[i] == 0.0 || y[i].derivatives().size() != n) continue;
    for (int j = 0; j < n; ++j) {
      const auto& row = y[i].derivatives()[j].derivatives();
      if (row.size() == n) H.row(j) += w[i] * row.transpose();
    }
  }
  for (int r = 0; r < n; ++r)
    for (int c = r + 1; c < n; ++c) H(r, c) = H(c, r) = 0.5 * (H(r, c) + H(c, r));
}

// Seeds for second derivatives (value x_i, gradient e_i, Hessian 0) into s; with bounded scalars
// nothing is allocated once s has its size.
template <class Second>
void seed_second_into(const Vec& x, VecT<Second>& s) {
  using First = typename Second::Scalar;
  const int n = static_cast<int>(x.size());
  s.resize(n);
  for (int i = 0; i < n; ++i) {
    s[i].value() = First(x[i], n, i);
    s[i].derivatives().resize(n);
    for (int j = 0; j < n; ++j) {
      s[i].derivatives()[j].value() = i == j ? 1.0 : 0.0;
      s[i].derivatives()[j].derivatives().setZero(n);
    }
  }
}
}  // namespace ad

template <class F>
class AutoDiffModel final : public Model {
 public:
  // Throws InvalidInput unless nx >= 1, nu >= 0, ny >= 1.
  explicit AutoDiffModel(F functor) : fn_(std::move(functor)) {
    if (fn_.nx < 1 || fn_.nu < 0 || fn_.ny < 1)
      throw InvalidInput("AutoDiffModel: need nx >= 1, nu >= 0, ny >= 1 (got nx=" + std::to_string(fn_.nx) +
                         ", nu=" + std::to_string(fn_.nu) + ", ny=" + std::to_string(fn_.ny) + ")");
  }

  int nx() const override { return fn_.nx; }
  int nu() const override { return fn_.nu; }
  int ny() const override { return fn_.ny; }

  Vec f(const Vec& x, const Vec& u) const override {
    check_xu(x, u);
    return checked(fn_.template f<double>(x, u), fn_.nx, "f");
  }
  Vec h(const Vec& x) const override {
    check_x(x);
    return checked(fn_.template h<double>(x), fn_.ny, "h");
  }
  Mat f_jacobian(const Vec& x, const Vec& u) const override {
    Mat J;
    f_jacobian_into(x, u, J);
    return J;
  }
  Mat h_jacobian(const Vec& x) const override {
    Mat J;
    h_jacobian_into(x, J);
    return J;
  }
  Mat f_hessian(const Vec& x, const Vec& u, const Vec& lambda) const override {
    Mat H;
    f_hessian_into(x, u, lambda, H);
    return H;
  }
  Mat h_hessian(const Vec& x, const Vec& mu) const override {
    Mat H;
    h_hessian_into(x, mu, H);
    return H;
  }
  void f_hessian_into(const Vec& x, const Vec& u, const Vec& lambda, Mat& out) const override {
    check_xu(x, u);
    check_size(lambda, fn_.nx, "f_hessian: lambda");
    auto f = [&](const auto& seeds, auto& y) {
      ad::call_f<typename std::decay_t<decltype(y)>::Scalar>(fn_, seeds, u, y);
    };
    if (bounded())
      hessian_as<ad::BoundedSecond>(x, f, lambda, fn_.nx, "f", out);
    else
      hessian_as<ad::Second>(x, f, lambda, fn_.nx, "f", out);
  }
  void h_hessian_into(const Vec& x, const Vec& mu, Mat& out) const override {
    check_x(x);
    check_size(mu, fn_.ny, "h_hessian: mu");
    auto h = [&](const auto& seeds, auto& y) {
      ad::call_h<typename std::decay_t<decltype(y)>::Scalar>(fn_, seeds, y);
    };
    if (bounded())
      hessian_as<ad::BoundedSecond>(x, h, mu, fn_.ny, "h", out);
    else
      hessian_as<ad::Second>(x, h, mu, fn_.ny, "h", out);
  }

  void f_into(const Vec& x, const Vec& u, Vec& out) const override {
    check_xu(x, u);
    ad::call_f<double>(fn_, x, u, out);
    check_result(out.size(), fn_.nx, "f");
  }
  void h_into(const Vec& x, Vec& out) const override {
    check_x(x);
    ad::call_h<double>(fn_, x, out);
    check_result(out.size(), fn_.ny, "h");
  }
  void f_jacobian_into(const Vec& x, const Vec& u, Mat& out) const override {
    check_xu(x, u);
    auto f = [&](const auto& seeds, auto& y) {
      ad::call_f<typename std::decay_t<decltype(y)>::Scalar>(fn_, seeds, u, y);
    };
    if (bounded())
      jacobian_as<ad::BoundedFirst>(x, f, fn_.nx, "f", out);
    else
      jacobian_as<ad::First>(x, f, fn_.nx, "f", out);
  }
  void h_jacobian_into(const Vec& x, Mat& out) const override {
    check_x(x);
    auto h = [&](const auto& seeds, auto& y) {
      ad::call_h<typename std::decay_t<decltype(y)>::Scalar>(fn_, seeds, y);
    };
    if (bounded())
      jacobian_as<ad::BoundedFirst>(x, h, fn_.ny, "h", out);
    else
      jacobian_as<ad::First>(x, h, fn_.ny, "h", out);
  }

  const F& functor() const { return fn_; }

 private:
  bool bounded() const { return fn_.nx <= ad::kBoundedSize; }

  // Jacobian (m x nx) of eval: seeds -> outputs, on per-thread buffers (the model is shared by
  // estimators on several threads; with bounded scalars nothing is allocated after the first call).
  template <class First, class Eval>
  void jacobian_as(const Vec& x, const Eval& eval, int m, const char* which, Mat& out) const {
    static thread_local VecT<First> seeds, y;
    ad::seed_first_into(x, seeds);
    eval(seeds, y);
    check_result(y.size(), m, which);
    ad::jacobian_into(y, fn_.nx, out);
  }
  // Σ_i w_i ∇²(eval)_i (nx x nx) on per-thread buffers, as jacobian_as.
  template <class Second, class Eval>
  void hessian_as(const Vec& x, const Eval& eval, const Vec& w, int m, const char* which, Mat& out) const {
    static thread_local VecT<Second> seeds, y;
    ad::seed_second_into(x, seeds);
    eval(seeds, y);
    check_result(y.size(), m, which);
    ad::contracted_hessian_into(y, w, fn_.nx, out);
  }

  static void check_size(const Vec& v, int n, const char* what) {
    if (v.size() != n)
      throw InvalidInput(std::string("AutoDiffModel: ") + what + " has size " + std::to_string(v.size()) +
                         ", expected " + std::to_string(n));
  }
  void check_x(const Vec& x) const { check_size(x, fn_.nx, "state x"); }
  void check_xu(const Vec& x, const Vec& u) const {
    check_x(x);
    check_size(u, fn_.nu, "input u");
  }
  static void check_result(Eigen::Index size, int n, const char* which) {
    if (size != n)
      throw InvalidInput(std::string("AutoDiffModel: functor ") + which + " returned size " +
                         std::to_string(size) + ", expected " + std::to_string(n));
  }
  template <class V>
  static V checked(V y, int n, const char* which) {
    check_result(y.size(), n, which);
    return y;
  }

  F fn_;
};

template <class F>
std::shared_ptr<const Model> make_autodiff_model(F functor) {
  return std::make_shared<const AutoDiffModel<F>>(std::move(functor));
}

}  // namespace bomhe
