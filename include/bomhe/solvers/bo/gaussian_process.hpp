#pragma once
// Gaussian-process regression for Bayesian optimisation (docs/conventions.md, "Bayesian optimisation").
//  - Inputs live in the unit cube (the optimiser scales the box); targets are standardised inside
//    (mean 0, sd 1) and the prior mean is zero on the standardised values — or, with
//    GpTargetOptions::fixed_mean, used as given minus a fixed prior mean (no scaling).
//  - Kernel: squared-exponential ARD (kernel.hpp, the paper's eq. 10) plus σ_n² on the diagonal.
//  - Posterior mean and variance (the paper's eq. 13) through a Cholesky factor of K + σ_n² I, never an
//    explicit inverse; when the factorisation fails, jitter is added (×10 per retry up to a limit) and
//    GpFactorizationError is thrown when even that fails.
//  - Hyperparameters (log σ², log ℓ_i, log σ_n²) by maximising the log marginal likelihood with its
//    analytic gradient (NLopt LD_LBFGS), multi-start, inside log-space bounds.
// Prediction and likelihood methods reuse internal workspaces: one object must not be used from two
// threads at once.
//
// The same model in scikit-learn's terms (docs/gaussian-process.md; tests/test_gp_sklearn.cpp
// reproduces sklearn's values to 1e−8): with GpTargetOptions{fixed_mean, m}, inputs u ∈ [0,1]^d and
// log-parameters p = (log σ², log ℓ_1..ℓ_d, log σ_n²), this GP is
//   GaussianProcessRegressor(kernel=ConstantKernel(σ²) * RBF(length_scale=[ℓ_1..ℓ_d])
//                                   + WhiteKernel(σ_n²), normalize_y=False, optimizer=None, alpha=0)
// fitted to (u, y − m): σ² = ConstantKernel.constant_value, ℓ_i = RBF.length_scale[i] (in unit-cube
// units: a length ℓ_i on u is ℓ_i·(hi_i − lo_i) on θ), σ_n² = WhiteKernel.noise_level. sklearn's
// log_marginal_likelihood(theta) takes theta = log of those values in the order (σ², ℓ_1..ℓ_d, σ_n²),
// the order of p, so the gradients agree entry by entry. Jitter is 0 unless the factorisation fails.

#include <memory>
#include <stdexcept>
#include <string>

#include "bomhe/models/random.hpp"
#include "bomhe/models/types.hpp"
#include "bomhe/solvers/bo/kernel.hpp"

namespace bomhe {

// The Cholesky factorisation failed even with the largest allowed jitter.
class GpFactorizationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Posterior of the latent function at one input, in standardised target units.
struct GpPrediction {
  double mean = 0.0;
  double variance = 0.0;  // latent variance (noise excluded), clamped at 0 against rounding
  Vec mean_gradient;      // ∂mean/∂x (empty unless requested)
  Vec variance_gradient;  // ∂variance/∂x (empty unless requested)
};

// How targets enter the GP. standardise: y → (y − mean(y)) / sd(y) (sd 1 for a constant record), the
// default for BO. fixed_mean: y → y − mean, no scaling (sklearn's normalize_y=False with mean 0).
struct GpTargetOptions {
  enum class Mode { standardise, fixed_mean } mode = Mode::standardise;
  double mean = 0.0;  // the prior mean in fixed_mean mode
};

struct GpFitOptions {
  int random_starts = 3;     // seeded random starts in addition to the warm (or default) start
  int max_evaluations = 60;  // likelihood evaluations per LBFGS start
  // Log-space bounds on the unit cube with standardised targets; ℓ bounds are scaled by √d.
  double min_signal_variance = 1e-2, max_signal_variance = 1e2;
  double min_length_scale = 1e-2, max_length_scale = 1e1;  // × √d
  double min_noise_variance = 1e-8, max_noise_variance = 1.0;
};

struct GpFitResult {
  Vec log_parameters;              // the maximiser found, (log σ², log ℓ_1..ℓ_d, log σ_n²)
  double log_marginal_likelihood;  // at log_parameters
  int evaluations = 0;             // likelihood (+gradient) evaluations over all starts
  int starts = 0;
};

class GaussianProcess {
 public:
  explicit GaussianProcess(int dim, GpTargetOptions targets = {});
  ~GaussianProcess();
  GaussianProcess(const GaussianProcess&);
  GaussianProcess& operator=(const GaussianProcess&);
  GaussianProcess(GaussianProcess&&) noexcept;
  GaussianProcess& operator=(GaussianProcess&&) noexcept;

  int dim() const { return kernel_.dim(); }
  int size() const { return static_cast<int>(X_.cols()); }

  // Sets (log σ², log ℓ_1..ℓ_d, log σ_n²) and refactorises when data are present. σ_n² is raised to
  // 1e-8 at least (docs/conventions.md, "Bayesian optimisation").
  void set_log_parameters(const Vec& p);
  const Vec& log_parameters() const { return kernel_.log_parameters(); }
  const SquaredExponentialArd& kernel() const { return kernel_; }

  // X: d x n inputs (columns, finite), y: n finite raw targets; standardises y and factorises.
  void set_data(const Mat& X, const Vec& y);
  // Appends one observation. With unchanged hyperparameters the Cholesky factor is extended by one
  // row (O(n²)) instead of refactorised; targets are re-standardised.
  void add_point(const Vec& x, double y);
  // Replaces every target (inputs and factor unchanged): re-standardises and re-solves, O(n²).
  void set_targets(const Vec& y);
  // (y_std − μ(x)) / √(σ²(x) + σ_n²): the standardised predictive residual of a raw target y at x
  // under the current posterior (before x is added). Its square is −2× the predictive log-likelihood
  // up to a constant; the BO refits the hyperparameters when it is large.
  double standardised_residual(const Vec& x, double y) const;
  // Lower Cholesky factor of K + (σ_n² + jitter) I.
  const Mat& cholesky_factor() const { return L_; }
  const GpTargetOptions& target_options() const { return targets_; }

  const Mat& inputs() const { return X_; }
  const Vec& targets() const { return y_raw_; }
  const Vec& standardised_targets() const { return y_std_; }
  double target_mean() const { return y_mean_; }
  double target_scale() const { return y_scale_; }
  double best_standardised_target() const;   // min of standardised_targets()
  double jitter() const { return jitter_; }  // extra diagonal added to make the factorisation succeed

  // Posterior (eq. 13) at x in standardised units, with input gradients when `gradients` is true.
  GpPrediction predict(const Vec& x, bool gradients = false) const;
  // Posterior mean in raw target units.
  double predict_raw_mean(const Vec& x) const;

  // Log marginal likelihood of the standardised targets at the current hyperparameters.
  double log_marginal_likelihood() const { return lml_; }
  // Log marginal likelihood at log-parameters p (state unchanged); gradient ∂/∂p when requested.
  // Returns −inf when the factorisation fails even with jitter.
  double log_marginal_likelihood(const Vec& p, Vec* gradient) const;

  // Maximises the log marginal likelihood from `warm_start` (or a default start when empty) plus
  // options.random_starts starts drawn from rng, then sets the best parameters found.
  GpFitResult fit(const GpFitOptions& options, const Vec& warm_start, Rng& rng);
  // The log-space box the fit searches.
  static void parameter_bounds(int dim, const GpFitOptions& options, Vec& lo, Vec& hi);
  static Vec default_log_parameters(int dim);

 private:
  struct Workspace;
  void standardise();
  void factorise();
  void solve_targets();  // α, lml from L_ and y_std_
  void ensure_squared_differences() const;

  SquaredExponentialArd kernel_;
  GpTargetOptions targets_;
  Mat X_;
  Mat Xt_;  // X_ transposed (n x d): the kernel vector k(x, X) is then vectorised over the n points
  Vec y_raw_, y_std_;
  double y_mean_ = 0.0, y_scale_ = 1.0;
  Mat L_;      // lower Cholesky factor of K + (σ_n² + jitter) I
  Vec alpha_;  // (K + σ_n² I)⁻¹ y_std
  double jitter_ = 0.0;
  double lml_ = 0.0;
  std::unique_ptr<Workspace> ws_;
};

// One joint sample of the GP posterior (the latent function, standardised units) at the columns of
// `points` (d x m), by pathwise conditioning (Wilson et al., ICML 2020): a prior sample f from
// `features` random Fourier features of the SE-ARD kernel (frequencies ω ~ N(0, diag ℓ⁻²), phases
// U(0, 2π), weights N(0, 1), all drawn from rng), then f*(x) = f(x) + k(x, X)(K + σ_n² I)⁻¹(y − f(X) − ε)
// with ε ~ N(0, σ_n² I). Its mean and covariance over the draws are the posterior's (eq. 13) exactly;
// the features only make the prior non-Gaussian. O(m·(features + n)·d).
Vec posterior_sample(const GaussianProcess& gp, const Mat& points, Rng& rng, int features = 256);

}  // namespace bomhe
