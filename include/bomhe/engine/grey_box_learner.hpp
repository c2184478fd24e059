#pragma once
// Grey-box learning (beyond the paper; docs/learning-from-data.md): θ = the free physical constants of a
// parametrised nonlinear model (a ModelFamily, models/parametrized_model.hpp; the others stay at the family's
// nominal values), J(θ) = the summed MHE cost Σ_t J'_t (or −log L, GreyBoxOptions::objective) of a
// nonlinear MHE pass over the record on the estimator's fast path (Gauss–Newton SQP, Ipopt as its
// fallback), minimised by Bayesian optimisation and a BOBYQA refinement inside the box, as
// BomheLearner does for a linear θ, through the same skeleton (docs/design.md, "Algorithm 1").
//
// Uncertainty from the objective's curvature: at the final θ a central-difference Hessian H of the
// objective (step hessian_step × the box width per parameter), cov(θ) ≈ c H⁻¹ (Laplace
// approximation), with c from how the objective relates to −log L:
//   * likelihood (−log L = Σ_k ½(e_kᵀS_k⁻¹e_k + log det S_k) of the pass's innovations): c = 1.
//   * mhe_cost (J): every window cost uses the inverse covariances as weights, and (exactly for a
//     linear-Gaussian model, approximately here) the optimal cost of the window at t is
//     Σ_{k=s..t} e_kᵀ S_k⁻¹ e_k over the window's innovations, so each innovation term enters J once
//     per window that holds its sample (m_k = min(N, T − k) + 1 windows) and without the ½. Hence,
//     neglecting the θ-dependence of log det S_k, J ≈ 2 m̄ (−log L) + const with m̄ the mean of m_k
//     over the observed samples, and c = 2 m̄.
// Either is an approximation (a local quadratic model of the objective; for J also the log-det term
// and the nonlinearity of the window costs neglected) and needs H positive definite: a θ on a bound
// of its box or in a flat valley gets no covariance (reported). On the reactor the MHE cost J gives
// biased constants (20 seeds, k1 and k2 free: mean k1 +13 %, mean k2 −38 %, k2 on its lower bound
// in 9); the likelihood objective does not (mean errors +1.6 % and −0.9 %; docs/results.md).

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bomhe/engine/learner_options.hpp"
#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/models/parametrized_model.hpp"

namespace bomhe {

// One free parameter of a family, by name, with its search box.
struct FreeParameter {
  std::string name;
  double lo = 0.0, hi = 0.0;
};

// θ (the free parameters, in the order given) ↔ the family's full parameter vector p.
class GreyBoxParametrization {
 public:
  // Throws InvalidInput for an unknown name (listing the family's names), a name given twice, no
  // free parameter, or a box that is not finite with lo < hi.
  GreyBoxParametrization(ModelFamily family, std::vector<FreeParameter> free);

  int dimension() const { return static_cast<int>(free_.size()); }
  Vec lower() const;
  Vec upper() const;
  const std::vector<FreeParameter>& free_parameters() const { return free_; }
  const ModelFamily& family() const { return family_; }
  // p with the free entries from θ and the others at the family's nominal values.
  Vec parameters(const Vec& theta) const;
  // θ of the family's nominal p (the free entries of it).
  Vec nominal_theta() const;
  std::shared_ptr<const Model> model(const Vec& theta) const { return family_.model(parameters(theta)); }

 private:
  ModelFamily family_;
  std::vector<FreeParameter> free_;
  std::vector<int> index_;  // index_[i]: the position of free parameter i in p
};

// The shared block (learner_options.hpp), with this learner's defaults, and its own settings. mhe:
// Q, R, P0, x0, N and the state bounds of the passes (solver: automatic). objective: likelihood (the
// default here): −log L = Σ_k ½(e_kᵀS_k⁻¹e_k + log det S_k) of the pass's one-step innovations
// (cov ≈ H⁻¹ with no scaling); mhe_cost: the paper's J(θ) = Σ_t J'_t, which has no log det S term and
// biases physical constants (docs/learning-from-data.md). The refinement is BOBYQA.
struct GreyBoxOptions : LearnerBaseOptions {
  GreyBoxOptions() {
    objective = LearnObjective::likelihood;
    budget = 40;
    refine_starts = 3;
  }
  double refine_xtol = 1e-6;   // BOBYQA's relative θ tolerance
  double hessian_step = 1e-3;  // central-difference step, relative to each parameter's box width
};

// A learned constant the record determines poorly (docs/user-guide.md, "Grey-box learning"), one of:
//   large_std_dev  its standard deviation exceeds kPoorlyDeterminedFraction (25 %) of |value|;
//   on_bound       it ended within 10⁻³ of its box width of a bound of the box (the minimum may lie
//                  beyond, or the objective is flat there);
//   near_singular  the Hessian of the objective is not positive definite, or its scaled form
//                  D^{-1/2} H D^{-1/2} (D = diag H) has a reciprocal condition number below 10⁻⁶:
//                  a direction of θ the data do not see; the constants named are those with a share
//                  of at least 0.3 in that direction (the eigenvector of the smallest eigenvalue).
// message: one sentence naming the constant and the numbers; advice: what would help (inputs that
// excite the dynamics the constant governs, a longer record with the length the standard deviation
// suggests, widening the box, fixing a constant).
struct GreyBoxWarning {
  enum class Kind { large_std_dev, on_bound, near_singular };
  Kind kind = Kind::large_std_dev;
  std::string name;  // the constant
  std::string message, advice;
};
const char* grey_box_warning_name(GreyBoxWarning::Kind kind);  // "large-std-dev", "on-bound", "near-singular"
inline constexpr double kPoorlyDeterminedFraction = 0.25;

struct GreyBoxResult : LearnerBaseResult {
  GreyBoxResult() { objective = LearnObjective::likelihood; }
  std::vector<std::string> names;      // of the free parameters, θ's order
  Vec parameters;                      // the family's full p at θ
  std::shared_ptr<const Model> model;  // model(θ)
  MheResult estimates;                 // the MHE pass with the final model
  double hessian_seconds = 0.0, total_seconds = 0.0;
  // Curvature at θ (see the header comment): H of J, whether it is positive definite, the mean number
  // of windows per observed sample m̄, cov ≈ 2 m̄ H⁻¹ and the standard deviations √diag(cov) (NaN when
  // H is not positive definite or not finite). `hessian_note` says why when there is no covariance.
  Mat hessian, covariance;
  Vec std_dev;
  bool hessian_spd = false;
  double windows_per_sample = 0.0;
  double covariance_scale = 0.0;  // cov = covariance_scale · H⁻¹: 2 m̄ (mhe_cost) or 1 (likelihood)
  std::string hessian_note;
  // corr(θ)ᵢⱼ = covᵢⱼ / (sdᵢ sdⱼ) (NaN without a covariance).
  Mat correlation;
  // The constants the record does not pin down (see GreyBoxWarning), and what would help.
  std::vector<GreyBoxWarning> warnings;
  std::string brief_report() const;
  std::string full_report() const;
};

class GreyBoxLearner {
 public:
  // Throws InvalidInput on bad options (budget, batch, threads, refine settings, hessian_step, resume
  // without a checkpoint, initial_theta sizes).
  GreyBoxLearner(GreyBoxParametrization parametrization, GreyBoxOptions options);
  void on_progress(std::function<void(const LearnEvaluation&, double best)> callback);
  GreyBoxResult learn(const Record& record);
  const GreyBoxOptions& options() const { return options_; }
  const GreyBoxParametrization& parametrization() const { return param_; }
  int refinement_budget() const;  // an upper bound; 0 without refinement

 private:
  GreyBoxParametrization param_;
  GreyBoxOptions options_;
  std::function<void(const LearnEvaluation&, double)> progress_;
};

// Central-difference Hessian of f at x with per-coordinate steps h (all > 0):
// H_ii = (f(x + h_i e_i) − 2 f(x) + f(x − h_i e_i)) / h_i², H_ij = (f(++) − f(+−) − f(−+) + f(−−)) /
// (4 h_i h_j); 1 + 2d + 2d(d − 1) evaluations. Non-finite entries when f is not finite there.
Mat central_difference_hessian(const std::function<double(const Vec&)>& f, const Vec& x, const Vec& h);

}  // namespace bomhe
