#pragma once
// Moving horizon estimation (docs/design.md; the paper's eq. 2 with the noise made explicit).
//
// Window at time t covers k = s..t, s = max(0, t − N). The arrival cost is carried by the
// Kalman/EKF Riccati recursion run at the estimator's own filtered estimates, so for a linear model
// without bounds x̂_{t|t} equals the Kalman filter's estimate. Every window is solved through the
// window-solver registry (window_solver_registry.hpp): MheOptions::solver names one of its solvers,
// or "automatic" (the default), which gives each window the first registered solver that takes it —
// a linear window without bounds the Riccati block recursion (CHOLMOD by name), a
// linear window with bounds the structured QP interior point (whose first step is the unconstrained
// optimum, kept when it satisfies the bounds), a nonlinear window Gauss–Newton SQP — and Ipopt, the
// reference, when that solver fails. A window no solver can serve gets the prediction, projected
// onto the state bounds.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bomhe/models/model.hpp"
#include "bomhe/models/types.hpp"
#include "bomhe/solvers/window/window_problem.hpp"
#include "bomhe/solvers/window/window_solver_registry.hpp"

namespace bomhe {

class ArrivalCost;

enum class ArrivalUpdate {
  filtering,  // x̄_s = f(x̂_{s−1|s−1}, u_{s−1}), P_s = Riccati prediction covariance (default)
  smoothing,  // x̄_s = x̂_{s|t−1} from the previous window, same P_s
  fixed,      // x̄_s as filtering, constant weight P_0 (what many codes do)
};

struct MheOptions {
  int horizon = 10;  // N >= 1
  Mat Q, R, P0;      // covariances (SPD); the costs use their inverses
  Vec x0;            // prior mean on x_0
  Bounds bounds;     // optional bounds on x and w
  ArrivalUpdate arrival = ArrivalUpdate::filtering;
  // "automatic" or a registered window solver's name (window_solver_choices(): the command's
  // --solver, Python's solver=). A named solver must be able to take the model and the bounds
  // (checked when the estimator is built); a window it fails goes to its fallback, if it has one.
  std::string solver = "automatic";
  IpoptOptions ipopt;
  QpIpmOptions qp;
  SqpOptions sqp;  // sqp.qp is ignored: the QP subproblem uses `qp`
  // Linearise the model at each window's prior x̄_s and solve the linearised window (the paper's
  // MHE-TRUE baseline for the heat system). Exact when the model is affine.
  bool linearize = false;

  WindowSolverOptions window_solver_options() const { return {ipopt, qp, sqp}; }
};

// One window: the report of the solve whose estimate was kept (window_solver.hpp), which solver that
// was, and what failed before it.
struct WindowStats : WindowReport {
  int t = 0;
  std::string solver;     // its registry name; "prediction" when no solver served the window
  bool fallback = false;  // a solver failed first (every failed attempt in `reason`, "" when none)
};

// What one registered solver did in a run.
struct SolverTally {
  std::string name, label;  // registry name and the reports' spelling
  int windows = 0;          // windows whose estimate it produced
  int iterations = 0;       // its iterations over those windows
};

// In the spirit of Ceres' Solver::Summary: what happened, readable by a person.
// Each window is counted once, under the solver that produced its estimate (failed = the projected
// prediction), so windows = Σ solvers[i].windows + failed_windows; `fallback_windows` counts windows
// whose first solver failed and `failures` names every failed attempt (time, solver, reason).
struct MheSummary {
  int windows = 0, failed_windows = 0, fallback_windows = 0;
  int rejected_non_finite = 0;       // trial points rejected because the model returned NaN/inf
  std::vector<SolverTally> solvers;  // indexed like the registry (window_solvers()) the run saw
  std::vector<std::string> failures;
  double total_seconds = 0.0, max_window_seconds = 0.0;

  // The tally of `name` (windows, iterations); 0 for a solver that served nothing or is not known.
  int windows_by(const std::string& name) const;
  int iterations_by(const std::string& name) const;
  std::string brief_report() const;
  std::string full_report() const;
};

struct MheResult {
  Mat x_hat;                        // nx x (T+1): x̂_{t|t}
  Vec window_cost;                  // J'_t (NaN for a failed window)
  Mat y_predicted;                  // ny x (T+1): one-step prediction h(x̂_{t|t−1}) (column 0: h(x0))
  Mat P_filtered_diagonal;          // nx x (T+1): diagonal of the Riccati P⁺_t at x̂_{t|t}
  double total_cost = 0.0;          // J = Σ_t J'_t (NaN when a window failed)
  double neg_log_likelihood = 0.0;  // Σ_k ½(eᵀS⁻¹e + log det S), e = y_k − h(x̂_{k|k−1})
  std::vector<WindowStats> windows;
  MheSummary summary;
};

class MovingHorizonEstimator {
 public:
  // Validates the options against the model (sizes, SPD covariances, N >= 1, bounds lo <= hi);
  // throws InvalidInput naming what is wrong.
  MovingHorizonEstimator(std::shared_ptr<const Model> model, MheOptions options);
  ~MovingHorizonEstimator();
  MovingHorizonEstimator(const MovingHorizonEstimator&) = delete;
  MovingHorizonEstimator& operator=(const MovingHorizonEstimator&) = delete;

  // Online use: y_t (NaN entries = missing) and u_t, the input applied from t to t+1 (empty when
  // the model has no input). Returns x̂_{t|t}.
  Vec step(const Vec& y, const Vec& u = Vec());
  void reset();
  int time() const { return t_; }  // number of samples processed

  // The whole record, from a fresh start: x̂_{t|t}, J'_t, J and statistics. on_sample (optional) is
  // called after each sample with the number processed (progress display of a long pass).
  MheResult run(const Record& record, const std::function<void(int)>& on_sample = {});

  // Result so far (online use): the same fields run() returns, for the samples processed.
  MheResult result() const;
  const Model& model() const { return *model_; }
  const MheOptions& options() const { return options_; }

 private:
  void solve_window();
  void advance_riccati();  // from x̂_{t|t} = x_hat_.col(t_)
  void compact();
  void fill_guess(int s);

  bool set_arrival(int s);  // window s..t_'s arrival term into problem_ (false: not finite)
  bool attempt(int solver, int s, WindowStats& st);
  void failed_attempt(WindowStats& st, const std::string& label, const std::string& why);
  void keep_window(int s, int solver, WindowStats& st);

  std::shared_ptr<const Model> model_;
  MheOptions options_;
  Mat Q_inv_;
  WindowSolverSet solvers_;
  int named_ = -1;           // the solver options_.solver names (−1: automatic)
  int named_fallback_ = -1;  // its fallback (−1: none)
  int reference_ = -1;       // Ipopt: the automatic choice's fallback
  std::unique_ptr<ArrivalCost> arrival_;

  // Sliding data buffers: column j holds absolute sample offset_ + j. Old columns are dropped
  // once they can no longer enter a window, so memory stays O(N) in online use.
  int offset_ = 0;
  int t_ = 0;  // samples received
  MeasurementData meas_;
  Mat u_;                    // nu x buffered
  Mat x_pred_;               // x̂_{k|k−1}, one column per buffered sample, plus one for k = t_
  std::vector<Mat> P_pred_;  // P⁻_k likewise
  Vec y_last_raw_;

  WindowProblem problem_;
  WindowSolution previous_, current_, guess_;
  bool previous_valid_ = false;
  int previous_s_ = 0;

  // History of the run (grows geometrically).
  Mat x_hat_;
  Vec window_cost_;
  Mat y_pred_hist_, var_hist_;  // y_predicted and P_filtered_diagonal
  double total_cost_ = 0.0, nll_ = 0.0;
  std::vector<WindowStats> stats_;
  MheSummary summary_;
  // Per-sample scratch (Riccati step, arrival weight, model evaluations): sized once, reused, so
  // that a step allocates next to nothing (moving_horizon_estimator.cpp).
  struct Scratch;
  std::unique_ptr<Scratch> scratch_;
};

// Mean absolute error over t = 1..T and the selected states (SPEC §2; empty = all states).
double mean_absolute_error(const Mat& x_true, const Mat& x_hat, const std::vector<int>& states = {});
double root_mean_square_error(const Mat& x_true, const Mat& x_hat, const std::vector<int>& states = {});
// Output-space error mean |C x_t − C x̂_t| over t = 1..T and all outputs.
double output_mean_absolute_error(const Mat& C, const Mat& x_true, const Mat& x_hat);
// The same for any model: mean |h(x_t) − h(x̂_t)| over t = 1..T and all outputs.
double output_mean_absolute_error(const Model& model, const Mat& x_true, const Mat& x_hat);

}  // namespace bomhe
