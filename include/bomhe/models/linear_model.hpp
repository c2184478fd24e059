#pragma once
// x_{k+1} = A x_k + B u_k + c + w_k,   y_k = C x_k + v_k   (paper eq. 5, with docs/conventions.md,
// "Learning"'s offset c).

#include "bomhe/models/model.hpp"

namespace bomhe {

class LinearModel final : public Model {
 public:
  // B may have zero columns (no input); c empty means zero offset. Throws InvalidInput on
  // inconsistent sizes or non-finite entries.
  LinearModel(Mat A, Mat B, Mat C, Vec c = Vec());

  int nx() const override { return static_cast<int>(A_.rows()); }
  int nu() const override { return static_cast<int>(B_.cols()); }
  int ny() const override { return static_cast<int>(C_.rows()); }

  Vec f(const Vec& x, const Vec& u) const override;
  Vec h(const Vec& x) const override { return C_ * x; }
  Mat f_jacobian(const Vec&, const Vec&) const override { return A_; }
  Mat h_jacobian(const Vec&) const override { return C_; }
  Mat f_hessian(const Vec&, const Vec&, const Vec&) const override { return Mat::Zero(nx(), nx()); }
  Mat h_hessian(const Vec&, const Vec&) const override { return Mat::Zero(nx(), nx()); }
  void f_into(const Vec& x, const Vec& u, Vec& out) const override;
  void h_into(const Vec& x, Vec& out) const override { out.noalias() = C_ * x; }
  void f_jacobian_into(const Vec&, const Vec&, Mat& out) const override { out = A_; }
  void h_jacobian_into(const Vec&, Mat& out) const override { out = C_; }
  const LinearModel* as_linear() const override { return this; }

  const Mat& A() const { return A_; }
  const Mat& B() const { return B_; }
  const Mat& C() const { return C_; }
  const Vec& c() const { return c_; }  // always size nx (zeros when no offset)

  // B u_k + c for input column u (size nu; ignored when nu = 0).
  template <class U>
  Vec drive(const U& u) const {
    Vec d = c_;
    if (nu() > 0) d.noalias() += B_ * u;
    return d;
  }

 private:
  Mat A_, B_, C_;
  Vec c_;
};

// max |λ_i(A)| (0 for an empty A, +inf when the eigenvalue solver fails): the stability test of
// the learners (ρ < 1 − stability_margin).
double spectral_radius(const Mat& A);

}  // namespace bomhe
