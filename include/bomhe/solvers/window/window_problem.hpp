#pragma once
// One MHE window as plain data (docs/design.md), shared by every window solver (window_solver.hpp).
//
//   minimise  Σ_{k=s..t} ‖y_k − h(x_k)‖²_{W_k} + Σ_{k=s..t−1} ‖w_k‖²_{Q⁻¹} + ‖x_s − x̄_s‖²_{P_s⁻¹}
//   s.t.      x_{k+1} = f(x_k, u_k) + w_k,   x_lo ≤ x_k ≤ x_hi,   w_lo ≤ w_k ≤ w_hi
//
// W_k = R⁻¹ restricted to the components of y_k that are observed (see MeasurementData).
// The solvers never own the data; the problem points into the record and the estimator.

#include <string>
#include <vector>

#include "bomhe/models/model.hpp"

namespace bomhe {

// The measurements of a record prepared once for the solvers: NaN entries replaced by 0 and
// a weight matrix per sample. For a sample whose observed components are o, the weight is
// E_oᵀ (R_oo)⁻¹ E_o (zero rows/columns for missing components); fully observed samples share R⁻¹.
struct MeasurementData {
  Mat y;                       // ny x (T+1), missing entries set to 0
  std::vector<Mat> weights;    // distinct weight matrices; weights[0] = R⁻¹
  std::vector<int> weight_of;  // per sample k: index into weights
  std::vector<int> observed;   // per sample k: number of observed components

  // Builds the data from raw measurements (NaN = missing) and the measurement covariance R.
  static MeasurementData build(const Mat& y_raw, const Mat& R);
  // Appends one sample (online use); reuses an existing weight when the pattern is known.
  void append(const Vec& y_raw, const Mat& R);
  const Mat& weight(int k) const {
    return weights[static_cast<std::size_t>(weight_of[static_cast<std::size_t>(k)])];
  }

 private:
  void add_sample(const Vec& y_raw, const Mat& R, Eigen::Index k);
};

struct Bounds {
  Vec x_lo, x_hi;  // size nx each, or both empty (no bound); ±infinity allowed per entry
  Vec w_lo, w_hi;  // size nx each, or both empty
  bool any() const { return x_lo.size() > 0 || w_lo.size() > 0; }
};

struct WindowProblem {
  const Model* model = nullptr;
  const MeasurementData* meas = nullptr;  // y and weights, indexed by absolute time
  const Mat* u = nullptr;                 // nu x (T+1) inputs, indexed by absolute time (may be 0 rows)
  int s = 0;                              // first sample of the window
  int t = 0;                              // last sample of the window (t >= s)
  Vec x_prior;                            // x̄_s
  Mat P_prior_inv;                        // P_s⁻¹
  const Mat* Q_inv = nullptr;             // Q⁻¹
  Bounds bounds;

  int length() const { return t - s + 1; }  // number of states x_s..x_t
};

// What one window solve did, the same fields for every solver (window_solver.hpp). A failed solve
// is success = false with the solver's reason; a numerical failure is never an exception.
struct WindowReport {
  bool success = false;
  int status = 0;        // the solver's own code (Ipopt ApplicationReturnStatus, CHOLMOD, QpStatus, ...)
  int iterations = 0;    // solver iterations (1 for a direct solve)
  double seconds = 0.0;  // wall time of the solve call
  std::string reason;    // why the solve failed, in words; "" after a success
  int rejected_non_finite = 0;  // trial points rejected because the model returned NaN/inf
};

// A window's solution carries its report (out.success, out.reason, ...).
struct WindowSolution : WindowReport {
  Mat x;              // nx x length: x_s..x_t
  Mat w;              // nx x (length-1): w_s..w_{t-1}
  double cost = 0.0;  // optimal objective value J'_t, arrival term included
  // Multipliers kept for warm starts (empty for a direct solve): dynamics constraints, bounds.
  Vec lambda, z_lo, z_hi;
};

// The window objective (the formula above) at a given trajectory; the solvers' reference.
double window_cost(const WindowProblem& problem, const Mat& x, const Mat& w);

class LinearModel;
// The checks every solver of linear windows makes: a linear model, measurements and Q⁻¹ present,
// 0 <= s <= t inside the record, inputs for the model's nu, finite x̄_s, P_s⁻¹ and Q⁻¹ of size nx.
// Throws InvalidInput "<who>: <what is wrong>"; returns problem.model->as_linear().
const LinearModel& require_linear_window(const WindowProblem& problem, const char* who);

}  // namespace bomhe
