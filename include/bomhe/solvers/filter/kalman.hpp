#pragma once
// Kalman filter / EKF (filtering form, SPEC §2) and the Rauch–Tung–Striebel smoother.
// Convention: the prior (x̂0, P0) is on x_0 before y_0 is used; then for each k
//   update:  K = P⁻Hᵀ(HP⁻Hᵀ + R)⁻¹, x⁺ = x⁻ + K(y − h(x⁻)), P⁺ = (I−KH)P⁻(I−KH)ᵀ + KRKᵀ (Joseph)
//   predict: x⁻_{k+1} = f(x⁺_k, u_k), P⁻_{k+1} = F P⁺ Fᵀ + Q with F = ∂f/∂x at x⁺_k.
// Missing components of y_k (NaN) are left out of the update (rows of H, R dropped).

#include <Eigen/Cholesky>
#include <vector>

#include "bomhe/models/model.hpp"

namespace bomhe {

// Indices of the finite entries of y.
std::vector<int> observed_indices(const Vec& y);

// Joseph-form covariance update with the observed rows `obs` of H and of R (rows and columns).
Mat covariance_update(const Mat& P_pred, const Mat& H, const Mat& R, const std::vector<int>& obs);
// P⁻_{k+1} = F P⁺ Fᵀ + Q, symmetrised.
Mat covariance_predict(const Mat& P_filt, const Mat& F, const Mat& Q);

// Innovation negative log-likelihood ½(eᵀS⁻¹e + log det S) for e = y − h(x⁻), S = H P⁻ Hᵀ + R,
// over the observed components only (0 when none is observed).
double innovation_nll(const Vec& y, const Vec& h_pred, const Mat& H, const Mat& P_pred, const Mat& R,
                      const std::vector<int>& obs);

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
// error thrown when it is not positive definite.
void covariance_update_into(KalmanWorkspace& ws, const Mat& P_pred, const Mat& H, const Mat& R,
                            const std::vector<int>& obs, Mat& out,
                            const char* what = "covariance_update: innovation covariance");
void covariance_predict_into(KalmanWorkspace& ws, const Mat& P_filt, const Mat& F, const Mat& Q, Mat& out);
double innovation_nll(KalmanWorkspace& ws, const Vec& y, const Vec& h_pred, const Mat& H, const Mat& P_pred,
                      const Mat& R, const std::vector<int>& obs);

struct KalmanOptions {
  Mat Q, R, P0;  // covariances (SPD)
  Vec x0;        // prior mean on x_0
};

struct KalmanResult {
  Mat x_filtered;                   // nx x (T+1): x̂_{k|k}
  Mat x_predicted;                  // nx x (T+1): x̂_{k|k-1} (column 0 = x0)
  std::vector<Mat> P_filtered;      // P⁺_k
  std::vector<Mat> P_predicted;     // P⁻_k (P⁻_0 = P0)
  double neg_log_likelihood = 0.0;  // Σ_k innovation_nll
};

// Kalman filter for linear models and EKF for nonlinear ones (Jacobians at the current estimate).
// y: ny x (T+1) with NaN for missing; u: nu x (T+1) (0 rows when no input).
// Throws InvalidInput on bad dimensions or non-SPD covariances.
KalmanResult kalman_filter(const Model& model, const Mat& u, const Mat& y, const KalmanOptions& opt);

struct SmootherResult {
  Mat x_smoothed;  // nx x (T+1): x̂_{k|T}
  std::vector<Mat> P_smoothed;
};

// Rauch–Tung–Striebel smoother on top of kalman_filter (linear models; for nonlinear ones it is the
// extended RTS smoother with the filter's Jacobians).
SmootherResult rts_smoother(const Model& model, const Mat& u, const Mat& y, const KalmanOptions& opt);

}  // namespace bomhe
