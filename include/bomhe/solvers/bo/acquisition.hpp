#pragma once
// Expected improvement for minimisation (docs/conventions.md, "Bayesian optimisation"; the paper's eq. 15 is
// written for maximisation):
//   EI(θ) = (J⁺ − μ − ξ) Φ(z) + σ φ(z),  z = (J⁺ − μ − ξ)/σ,  EI = 0 where σ = 0,
// with μ, σ² the GP posterior (standardised units), J⁺ the best standardised target and ξ ≥ 0.
// Writing EI = σ h(z) with h(z) = z Φ(z) + φ(z), log EI = log σ + log h(z) is evaluated stably for
// very negative z (erfcx-based, then an asymptotic series), so it stays finite and smooth where EI
// underflows; that is what the maximiser works on.

#include "bomhe/models/types.hpp"
#include "bomhe/solvers/bo/gaussian_process.hpp"

namespace bomhe {

double normal_pdf(double z);
double normal_cdf(double z);

// log h(z) = log(z Φ(z) + φ(z)), finite for every finite z; `derivative` (optional) = d log h/dz = Φ(z)/h(z).
double log_ei_factor(double z, double* derivative = nullptr);

// Closed-form EI and log EI from a posterior mean and standard deviation (EI = 0, log EI = −inf at sd = 0).
double expected_improvement(double mean, double sd, double best, double xi);
double log_expected_improvement(double mean, double sd, double best, double xi);

class ExpectedImprovement {
 public:
  // J⁺ = gp.best_standardised_target(); the GP must outlive this object.
  explicit ExpectedImprovement(const GaussianProcess& gp, double xi = 0.01);
  ExpectedImprovement(const GaussianProcess& gp, double best, double xi);

  const GaussianProcess& gp() const { return gp_; }
  int dim() const { return gp_.dim(); }
  double best() const { return best_; }
  double xi() const { return xi_; }

  // EI at x (unit cube) and, when gradient != nullptr, ∂EI/∂x = φ(z) ∂σ/∂x − Φ(z) ∂μ/∂x.
  double value(const Vec& x, Vec* gradient = nullptr) const;
  // log EI at x and, when gradient != nullptr, ∂ log EI/∂x = ∂σ/∂x / σ + (Φ/h)(z) ∂z/∂x.
  // −inf (gradient 0) where σ = 0.
  double log_value(const Vec& x, Vec* gradient = nullptr) const;

 private:
  const GaussianProcess& gp_;
  double best_;
  double xi_;
};

}  // namespace bomhe
