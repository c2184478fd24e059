#pragma once
// Kalman filter / EKF (filtering form, docs/conventions.md, "Estimation") and the Rauch–Tung–Striebel
// smoother. Convention: the prior (x̂0, P0) is on x_0 before y_0 is used; then for each k
//   update:  K = P⁻Hᵀ(HP⁻Hᵀ + R)⁻¹, x⁺ = x⁻ + K(y − h(x⁻)), P⁺ = (I − KH)P⁻
//   predict: x⁻_{k+1} = f(x⁺_k, u_k), P⁻_{k+1} = F P⁺ Fᵀ + Q with F = ∂f/∂x at x⁺_k.
// Missing components of y_k (NaN) are left out of the update (rows of H, R dropped).
//
// kalman_filter propagates square roots of the covariances (the array or QR form: an orthogonal
// transformation of [R^½ H L; 0 L] and of [F L⁺ Q^½], P = L Lᵀ), so P stays positive semi-definite
// and S = H P⁻ Hᵀ + R is factored without forming it, however small R is against P (nearly
// noise-free, high-order models; docs/data-jobs.md). The Joseph-form pieces below are the moving
// horizon estimator's arrival-cost recursion.

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <vector>

#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/model.hpp"

namespace bomhe {

// Indices of the finite entries of y.
std::vector<int> observed_indices(const Vec& y);

// Joseph-form covariance update with the observed rows `obs` of H and of R (rows and columns).
Mat covariance_update(const Mat& P_pred, const Mat& H, const Mat& R, const std::vector<int>& obs);
// P⁻_{k+1} = F P⁺ Fᵀ + Q, symmetrised.
Mat covariance_predict(const Mat& P_filt, const Mat& F, const Mat& Q);

// Innovation negative log-likelihood ½(eᵀS⁻¹e + log det S) for e = y − h(x⁻), S = H P⁻ Hᵀ + R,
// over the observed components only (0 when none is observed). The constant ½ m log 2π of the full
// Gaussian density is left out (kLog2Pi below adds it where a likelihood is shown).
double innovation_nll(const Vec& y, const Vec& h_pred, const Mat& H, const Mat& P_pred, const Mat& R,
                      const std::vector<int>& obs);

// log 2π: the full Gaussian log-likelihood is −Σ_k (½ m_k log 2π + innovation_nll_k), m_k the observed
// outputs at k (the convention printed everywhere a likelihood is shown, docs/conventions.md, "Identification
// and validation").
inline constexpr double kLog2Pi = 1.8378770664093454836;
// ½ log 2π times the number of observed (finite) entries of y: what turns a negative log-likelihood
// without the constant into the full Gaussian one, log L = −(nll + log_likelihood_constant(y)).
double log_likelihood_constant(const Mat& y);

// The same three steps on caller-owned scratch, for estimators that run them at every sample: once
// the workspace (and `out`) have their sizes nothing is allocated. The functions above are these,
// with a fresh workspace. obs may be ws.obs (only observed_indices_into writes it).
struct KalmanWorkspace {
  std::vector<int> obs;  // observed_indices_into's output, reusable as the obs argument below
  Mat Ho, Ro, S, HP, K, IKH, T1, T2;
  Vec e, z;
  Eigen::LLT<Mat> llt;
};
void observed_indices_into(const Vec& y, std::vector<int>& idx);
// Also leaves the gain K = P⁻H_oᵀS⁻¹ in ws.K and the factor of S in ws.llt. `what` names S in the
// NumericalFailure thrown when it is not positive definite.
void covariance_update_into(KalmanWorkspace& ws, const Mat& P_pred, const Mat& H, const Mat& R,
                            const std::vector<int>& obs, Mat& out,
                            const char* what = "covariance_update: innovation covariance");
void covariance_predict_into(KalmanWorkspace& ws, const Mat& P_filt, const Mat& F, const Mat& Q, Mat& out);
double innovation_nll(KalmanWorkspace& ws, const Vec& y, const Vec& h_pred, const Mat& H, const Mat& P_pred,
                      const Mat& R, const std::vector<int>& obs);

// One step of the square-root filter, on reusable storage. P = L Lᵀ with L square (any square root).
// update: from (x⁻, L⁻) to (x⁺, L⁺) with the observed rows obs of H and R; leaves the factor S^½
// (lower triangular, positive diagonal), the innovation e = y_o − h_o, the whitened innovation
// z = S^−½ e and the gain K = P⁻H_oᵀS⁻¹ of this sample, and returns ½(‖z‖² + log det S) (0 and
// nothing changed when obs is empty). Throws NumericalFailure when S is singular or a value is
// not finite. predict: L⁻ = a square root of F L⁺ (F L⁺)ᵀ + Q from Q^½ (lower Cholesky factor).
class SquareRootKalmanStep {
 public:
  double update(const Vec& y, const Vec& h_pred, const Mat& H, const Mat& R, const std::vector<int>& obs,
                Vec& x, Mat& L);
  void predict(const Mat& F, const Mat& Q_sqrt, Mat& L);

  Mat S_sqrt, K;  // of the last update (m x m, nx x m)
  Vec e, z;

 private:
  Mat pre_, Ro_, Kbar_;
  Eigen::HouseholderQR<Mat> qr_;
};

// A lower Cholesky factor of a symmetric positive semi-definite M (eigenvalues below zero, from
// rounding, are taken as zero); what names M in the NumericalFailure thrown when M is not finite.
Mat psd_square_root(const Mat& M, const char* what);

// The prior on x_0:
// - given: N(x0, P0), P0 symmetric positive definite;
// - known_state: x_0 = x0 exactly (P0 = 0; ignored);
// - diffuse: the exact diffuse prior P0 = κ P∞, κ → ∞, P∞ = I (Koopman & Durbin 2000, "Fast
//   filtering and smoothing for multivariate state space models"; Durbin & Koopman, "Time Series
//   Analysis by State Space Methods", §5.2 and §6.4): the observations are processed one at a time
//   (after a unit-lower-triangular decorrelation when R is not diagonal), P⁻ = κ P∞ + P* is carried
//   as the pair (P∞ = W Wᵀ with W a shrinking basis, P*), and each component whose
//   F∞ = z P∞ zᵀ exceeds 1e-20 ‖z‖² ‖W‖²_F (rounding level) is a diffuse update that removes one
//   direction of W and adds −½ (log 2π + log F∞) to the log-likelihood (the diffuse log-likelihood of
//   Durbin & Koopman eq. 7.4, statsmodels' with its exact diffuse initialisation). The diffuse phase
//   ends when W is empty, or when nx samples in a row bring no diffuse update (what is left of W
//   never reaches y: unobservable); the filter then continues in the square-root form with P = P*.
//   x0 is the prior mean of the directions never observed (0 when empty). Linear models only.
enum class KalmanPrior { given, known_state, diffuse };

struct KalmanOptions {
  Mat Q, R, P0;  // covariances (SPD; P0 only for the given prior)
  Vec x0;        // prior mean on x_0
  KalmanPrior prior = KalmanPrior::given;
};

struct KalmanResult {
  Mat x_filtered;                   // nx x (T+1): x̂_{k|k}
  Mat x_predicted;                  // nx x (T+1): x̂_{k|k-1} (column 0 = x0)
  std::vector<Mat> P_filtered;      // P⁺_k (the finite part P* in the diffuse phase)
  std::vector<Mat> P_predicted;     // P⁻_k (P⁻_0 = P0; the finite part P* in the diffuse phase)
  double neg_log_likelihood = 0.0;  // Σ_k innovation_nll (diffuse components: ½ log F∞)
  // Full Gaussian log-likelihood of each sample, ½ log 2π per observed output included (0 for a sample
  // with nothing observed), and its sum: −(neg_log_likelihood + ½ Σ_k m_k log 2π).
  Vec sample_log_likelihood;
  double log_likelihood = 0.0;
  // Exact diffuse prior: the number of diffuse updates in each sample (all zero otherwise), the
  // samples with at least one (the diffuse samples, Durbin & Koopman's d when they are the first d),
  // and P∞ of the filtered estimate for k < diffuse_phase (the samples the diffuse phase covered).
  std::vector<int> diffuse_updates;
  int diffuse_samples = 0;
  int diffuse_phase = 0;
  std::vector<Mat> P_filtered_diffuse;
};

// Kalman filter for linear models and EKF for nonlinear ones (Jacobians at the current estimate).
// y: ny x (T+1) with NaN for missing; u: nu x (T+1) (0 rows when no input).
// Throws InvalidInput on bad dimensions or non-SPD covariances (or the diffuse prior with a
// nonlinear model), NumericalFailure when the filter breaks down (e.g. a covariance that overflows).
KalmanResult kalman_filter(const Model& model, const Mat& u, const Mat& y, const KalmanOptions& opt);

struct SmootherResult {
  Mat x_smoothed;  // nx x (T+1): x̂_{k|T}
  std::vector<Mat> P_smoothed;
};

// Rauch–Tung–Striebel smoother on top of kalman_filter (linear models; for nonlinear ones it is the
// extended RTS smoother with the filter's Jacobians). With the diffuse prior (linear models) the
// smoothed means are exact: x̂_{k|T} is the smoother from the known state x_0 = x̂_{0|T}
// (diffuse_initial_state), because the smoothed mean given x_0 is affine in x_0 and x̂_{0|T} is its
// posterior mean; the covariances are those of that smoother (x_0 taken as known).
SmootherResult rts_smoother(const Model& model, const Mat& u, const Mat& y, const KalmanOptions& opt);

// x̂_{0|T} of a linear model under the exact diffuse prior on x_0: de Jong's augmented filter (1991,
// "The diffuse Kalman filter", Ann. Statist. 19). The square-root filter from the known state x_0 = 0
// gives whitened innovations z_k; those of x_0 = b are z_k − X_k b with X_k = S_k^−½ C_o Ψ_k,
// Ψ_0 = I, Ψ_{k+1} = A (I − K_k C_o) Ψ_k. The estimate is the least-squares b of the stacked rows
// (generalised least squares), by a rank-revealing QR of the column-scaled regressor with a relative
// threshold of 1e-10: directions of x_0 that the record does not determine get 0 (least norm), as
// under a large finite κ. u: nu x (T+1), y: ny x (T+1) with NaN for missing. Throws InvalidInput on
// sizes or covariances, NumericalFailure when the filter or the regressor is not finite.
Vec diffuse_initial_state(const LinearModel& model, const Mat& u, const Mat& y, const Mat& Q, const Mat& R);

}  // namespace bomhe
