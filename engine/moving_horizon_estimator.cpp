#include "bomhe/engine/moving_horizon_estimator.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "bomhe/models/linearized_model.hpp"
#include "bomhe/models/validation.hpp"
#include "bomhe/solvers/filter/kalman.hpp"
#include "engine/window_arrival.hpp"

namespace bomhe {

namespace {

using Clock = std::chrono::steady_clock;

Mat spd_inverse(const Mat& M) { return M.llt().solve(Mat::Identity(M.rows(), M.cols())); }

template <class T>
void drop_front(std::vector<T>& v, int n) {
  v.erase(v.begin(), v.begin() + n);
}

Mat drop_columns(const Mat& m, int n) { return m.rightCols(m.cols() - n); }

}  // namespace

struct MovingHorizonEstimator::Scratch {
  KalmanWorkspace kalman;
  Vec x_prior, x_filtered, u, hx, fx, y, uk;
  Mat H, F, P_filtered;
  std::vector<Mat> spare;  // P⁻ matrices dropped by compact(), reused by advance_riccati()
};

MovingHorizonEstimator::MovingHorizonEstimator(std::shared_ptr<const Model> model, MheOptions options)
    : model_(std::move(model)), options_(std::move(options)) {
  if (!model_) throw InvalidInput("MovingHorizonEstimator: model is null");
  const int nx = model_->nx();
  if (options_.horizon < 1)
    throw InvalidInput("MHE horizon N must be >= 1, got " + std::to_string(options_.horizon));
  require_spd(options_.Q, "process noise covariance Q", nx);
  require_spd(options_.R, "measurement noise covariance R", model_->ny());
  require_spd(options_.P0, "prior covariance P0", nx);
  require_size(options_.x0, nx, "prior mean x0");
  require_finite(options_.x0, "prior mean x0");
  require_bounds(options_.bounds.x_lo, options_.bounds.x_hi, nx, "state bounds");
  require_bounds(options_.bounds.w_lo, options_.bounds.w_hi, nx, "process noise bounds");
  for (Eigen::Index i = 0; i < options_.bounds.w_lo.size(); ++i)
    if (options_.bounds.w_lo[i] > 0 || options_.bounds.w_hi[i] < 0)
      throw InvalidInput("process noise bounds: bound " + std::to_string(i + 1) +
                         " excludes 0 (the noise-free prediction must be feasible)");
  Q_inv_ = spd_inverse(options_.Q);
  scratch_ = std::make_unique<Scratch>();
  arrival_ = std::make_unique<ArrivalCost>(options_.x0, options_.P0);
  solvers_ = WindowSolverSet(options_.window_solver_options());
  reference_ = solvers_.find(kReferenceWindowSolver);
  if (options_.solver != "automatic") {
    check_window_solver_choice(options_.solver, "MHE solver");
    named_ = solvers_.find(options_.solver);
    const WindowSolverInfo& info = solvers_.info(named_);
    const std::string quoted = "MHE solver '" + info.name + "'";
    if (!info.can.nonlinear && !model_->as_linear() && !options_.linearize)
      throw InvalidInput(quoted + " needs a linear model or linearize (use 'automatic' or 'ipopt')");
    if (!info.can.bounds && options_.bounds.any())
      throw InvalidInput(quoted + " cannot enforce bounds (use 'automatic' or 'ipopt')");
    named_fallback_ = info.fallback.empty() ? -1 : solvers_.find(info.fallback);
  }
  reset();
}

MovingHorizonEstimator::~MovingHorizonEstimator() = default;

void MovingHorizonEstimator::reset() {
  const int nx = model_->nx();
  offset_ = 0;
  t_ = 0;
  meas_ = MeasurementData();
  meas_.y.resize(model_->ny(), 0);
  u_.resize(model_->nu(), 0);
  x_pred_ = options_.x0;
  P_pred_.assign(1, options_.P0);
  previous_valid_ = false;
  previous_s_ = 0;
  x_hat_.resize(nx, 0);
  window_cost_.resize(0);
  y_pred_hist_.resize(model_->ny(), 0);
  var_hist_.resize(nx, 0);
  total_cost_ = 0.0;
  nll_ = 0.0;
  stats_.clear();
  summary_ = MheSummary();
  for (int i = 0; i < solvers_.size(); ++i)
    summary_.solvers.push_back({solvers_.info(i).name, solvers_.info(i).label, 0, 0});
  problem_ = WindowProblem();
  problem_.Q_inv = &Q_inv_;
  problem_.meas = &meas_;
  problem_.u = &u_;
  problem_.bounds = options_.bounds;
}

Vec MovingHorizonEstimator::step(const Vec& y, const Vec& u) {
  const int nu = model_->nu();
  if (y.size() != model_->ny())
    require_size(y, model_->ny(), "measurement y at sample " + std::to_string(t_));
  if (!(u.size() == nu || (u.size() == 0 && nu == 0)))
    throw InvalidInput("input u at sample " + std::to_string(t_) + ": expected size " + std::to_string(nu) +
                       ", got " + std::to_string(u.size()));
  for (Eigen::Index i = 0; i < u.size(); ++i)
    if (!std::isfinite(u[i]))
      throw InvalidInput("input u" + std::to_string(i + 1) + " at sample " + std::to_string(t_) +
                         " is not finite");
  for (Eigen::Index i = 0; i < y.size(); ++i)
    if (std::isinf(y[i]))
      throw InvalidInput("measurement y" + std::to_string(i + 1) + " at sample " + std::to_string(t_) +
                         " is infinite (use NaN for a missing value)");

  meas_.append(y, options_.R);
  u_.conservativeResize(nu, u_.cols() + 1);
  if (nu > 0) u_.col(u_.cols() - 1) = u;
  y_last_raw_ = y;

  if (x_hat_.cols() <= t_) {  // geometric growth of the history
    const Eigen::Index cap = std::max<Eigen::Index>(16, 2 * x_hat_.cols());
    x_hat_.conservativeResize(model_->nx(), cap);
    window_cost_.conservativeResize(cap);
    y_pred_hist_.conservativeResize(model_->ny(), cap);
    var_hist_.conservativeResize(model_->nx(), cap);
  }
  solve_window();
  advance_riccati();
  ++t_;
  compact();
  return x_hat_.col(t_ - 1);
}

void MovingHorizonEstimator::fill_guess(int s) {
  // The previous window's solution shifted onto this window, multipliers included (Ipopt's
  // variable order is x_s, w_s, x_{s+1}, ..., x_t; one constraint block per stage); the new last
  // state is predicted, new multipliers start at zero. Bound multipliers (z) and dynamics
  // multipliers (λ: Ipopt's only) are shifted when the previous solution has them.
  const int nx = model_->nx();
  const int t = t_;
  const int L = t - s + 1;
  const Eigen::Index prev_L = previous_.x.cols();
  const bool lambdas = previous_valid_ && prev_L > 0 && previous_.lambda.size() == nx * (prev_L - 1);
  const bool bounds = previous_valid_ && prev_L > 0 && previous_.z_lo.size() == nx * (2 * prev_L - 1) &&
                      previous_.z_hi.size() == previous_.z_lo.size();
  guess_.x.resize(nx, L);
  guess_.w.setZero(nx, L - 1);
  guess_.lambda.setZero(lambdas && bounds ? nx * (L - 1) : 0);
  guess_.z_lo.setZero(bounds ? nx * (2 * L - 1) : 0);
  guess_.z_hi.setZero(bounds ? nx * (2 * L - 1) : 0);
  for (int j = 0; j < L; ++j) {
    const int k = s + j;
    const int p = k - previous_s_;  // stage in the previous window
    const bool had_x = previous_valid_ && p >= 0 && k <= t - 1;
    const bool had_w = had_x && j < L - 1 && k <= t - 2;
    if (had_x)
      guess_.x.col(j) = previous_.x.col(p);
    else
      guess_.x.col(j) = x_pred_.col(k - offset_);
    if (had_w) guess_.w.col(j) = previous_.w.col(p);
    if (!bounds) continue;
    if (had_x) {
      guess_.z_lo.segment(2 * nx * j, nx) = previous_.z_lo.segment(2 * nx * p, nx);
      guess_.z_hi.segment(2 * nx * j, nx) = previous_.z_hi.segment(2 * nx * p, nx);
    }
    if (had_w) {
      if (guess_.lambda.size() > 0) guess_.lambda.segment(nx * j, nx) = previous_.lambda.segment(nx * p, nx);
      guess_.z_lo.segment(2 * nx * j + nx, nx) = previous_.z_lo.segment(2 * nx * p + nx, nx);
      guess_.z_hi.segment(2 * nx * j + nx, nx) = previous_.z_hi.segment(2 * nx * p + nx, nx);
    }
  }
}

bool MovingHorizonEstimator::set_arrival(int s) {
  // The user's prior while the window starts at 0; then x̄_s by the arrival update, with P_s the
  // Riccati prediction covariance (P0 for the fixed update).
  const int j_s = s - offset_;
  const bool smooth = options_.arrival == ArrivalUpdate::smoothing && previous_valid_ && s > 0;
  const Mat* P = options_.arrival == ArrivalUpdate::fixed ? nullptr : &P_pred_[static_cast<std::size_t>(j_s)];
  if (smooth) return arrival_->set(problem_, s, t_, offset_, previous_.x.col(s - previous_s_), P);
  return arrival_->set(problem_, s, t_, offset_, x_pred_.col(j_s), P);
}

void MovingHorizonEstimator::failed_attempt(WindowStats& st, const std::string& label,
                                            const std::string& why) {
  const std::string line = label + ": " + why;
  st.reason += (st.reason.empty() ? "" : "; ") + line;
  summary_.failures.push_back("t=" + std::to_string(t_) + " " + line);
}

bool MovingHorizonEstimator::attempt(int solver, int s, WindowStats& st) {
  const WindowSolverInfo& info = solvers_.info(solver);
  const WindowSolution* warm = nullptr;
  if (info.uses_warm_start) {
    fill_guess(s);
    warm = &guess_;
  }
  const WindowReport& r = solvers_.solver(solver).solve(problem_, warm, current_);
  summary_.rejected_non_finite += r.rejected_non_finite;
  if (r.success && r.rejected_non_finite > 0)
    summary_.failures.push_back("t=" + std::to_string(t_) + " " + info.label + ": " +
                                std::to_string(r.rejected_non_finite) +
                                " trial point(s) rejected: the model returned NaN/inf");
  if (!r.success) failed_attempt(st, info.label, r.reason);
  return r.success;
}

void MovingHorizonEstimator::solve_window() {
  const int t = t_;
  const int s = window_start(t, options_.horizon);
  WindowStats st;
  st.t = t;
  const auto start = Clock::now();
  const bool prior_finite = set_arrival(s);
  std::unique_ptr<LinearizedModel> linearized;
  problem_.model = model_.get();
  if (options_.linearize && prior_finite) {
    linearized = std::make_unique<LinearizedModel>(*model_, problem_.x_prior);
    problem_.model = linearized.get();
  }
  int served = -1;  // the solver whose estimate is kept
  if (!prior_finite) {
    // The estimate has diverged (e.g. an unstable model): no solver runs, the window fails.
    failed_attempt(st, "prediction", "the prior diverged (non-finite arrival cost)");
    current_.success = false;
    current_.status = -1;
    current_.iterations = 0;
  } else {
    const WindowTraits traits{problem_.model->as_linear() != nullptr, options_.bounds.any(), model_->nx(),
                              t - s + 1};
    const int first = named_ >= 0 ? named_ : solvers_.automatic(traits);
    served = first >= 0 ? first : reference_;
    if (!attempt(served, s, st)) {
      const int fallback = named_ >= 0 ? named_fallback_ : (served != reference_ ? reference_ : -1);
      if (fallback >= 0) {
        st.fallback = true;
        served = fallback;
        attempt(served, s, st);
      }
    }
  }
  // A window whose cost or estimate is not finite (e.g. a record value so large that the cost
  // overflows) has failed too: it is counted and its estimate is the prediction.
  if (current_.success && (!std::isfinite(current_.cost) || !current_.x.allFinite()))
    current_.success = false;
  st.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  st.success = current_.success;
  st.status = current_.status;
  st.iterations = current_.iterations;
  st.rejected_non_finite = current_.rejected_non_finite;
  keep_window(s, current_.success ? served : -1, st);
}

void MovingHorizonEstimator::keep_window(int s, int solver, WindowStats& st) {
  const int t = t_;
  ++summary_.windows;
  summary_.total_seconds += st.seconds;
  summary_.max_window_seconds = std::max(summary_.max_window_seconds, st.seconds);
  if (st.fallback) ++summary_.fallback_windows;
  if (solver >= 0) {
    SolverTally& tally = summary_.solvers[static_cast<std::size_t>(solver)];
    ++tally.windows;
    tally.iterations += current_.iterations;
    st.solver = tally.name;
    x_hat_.col(t) = current_.x.col(current_.x.cols() - 1);
    window_cost_[t] = current_.cost;
    total_cost_ += current_.cost;
    std::swap(previous_, current_);
    previous_valid_ = true;
    previous_s_ = s;
  } else {
    // A failed window never aborts the run: the estimate falls back to the prediction, projected
    // onto the state bounds so that every reported estimate satisfies them.
    ++summary_.failed_windows;
    st.solver = "prediction";
    x_hat_.col(t) = x_pred_.col(t - offset_);
    if (options_.bounds.x_lo.size() > 0)
      x_hat_.col(t) = x_hat_.col(t).cwiseMax(options_.bounds.x_lo).cwiseMin(options_.bounds.x_hi);
    window_cost_[t] = std::numeric_limits<double>::quiet_NaN();
    total_cost_ = std::numeric_limits<double>::quiet_NaN();
    previous_valid_ = false;
  }
  stats_.push_back(std::move(st));
}

void MovingHorizonEstimator::advance_riccati() {
  Scratch& sc = *scratch_;
  const int j = t_ - offset_;
  std::vector<int>& obs = sc.kalman.obs;
  observed_indices_into(y_last_raw_, obs);
  sc.x_prior = x_pred_.col(j);
  sc.x_filtered = x_hat_.col(t_);
  const Mat& P_prior = P_pred_[static_cast<std::size_t>(j)];
  // One-step innovations of this pass, for the likelihood objective (SPEC §5).
  model_->h_into(sc.x_prior, sc.hx);
  model_->h_jacobian_into(sc.x_prior, sc.H);
  nll_ += innovation_nll(sc.kalman, y_last_raw_, sc.hx, sc.H, P_prior, options_.R, obs);
  y_pred_hist_.col(t_) = sc.hx;
  // Riccati recursion at the estimator's own filtered estimate (SPEC §2).
  model_->h_jacobian_into(sc.x_filtered, sc.H);
  covariance_update_into(sc.kalman, P_prior, sc.H, options_.R, obs, sc.P_filtered);
  var_hist_.col(t_) = sc.P_filtered.diagonal();
  if (model_->nu() > 0)
    sc.u = u_.col(j);
  else
    sc.u.resize(0);
  model_->f_jacobian_into(sc.x_filtered, sc.u, sc.F);
  if (sc.spare.empty()) {
    P_pred_.emplace_back();
  } else {
    P_pred_.push_back(std::move(sc.spare.back()));
    sc.spare.pop_back();
  }
  covariance_predict_into(sc.kalman, sc.P_filtered, sc.F, options_.Q, P_pred_.back());
  model_->f_into(sc.x_filtered, sc.u, sc.fx);
  x_pred_.conservativeResize(Eigen::NoChange, x_pred_.cols() + 1);
  x_pred_.col(x_pred_.cols() - 1) = sc.fx;
}

void MovingHorizonEstimator::compact() {
  // The next window starts at t_ − N; older samples can never be used again.
  const int keep_from = std::max(0, t_ - options_.horizon);
  const int drop = keep_from - offset_;
  if (drop <= 2 * (options_.horizon + 2)) return;
  meas_.y = drop_columns(meas_.y, drop);
  drop_front(meas_.weight_of, drop);
  drop_front(meas_.observed, drop);
  u_ = drop_columns(u_, drop);
  x_pred_ = drop_columns(x_pred_, drop);
  for (int i = 0; i < drop; ++i) scratch_->spare.push_back(std::move(P_pred_[static_cast<std::size_t>(i)]));
  drop_front(P_pred_, drop);
  offset_ += drop;
}

MheResult MovingHorizonEstimator::run(const Record& record, const std::function<void(int)>& on_sample) {
  record.validate();
  if (record.ny() != model_->ny())
    throw InvalidInput("record has " + std::to_string(record.ny()) + " outputs, the model " +
                       std::to_string(model_->ny()));
  if (record.nu() != model_->nu())
    throw InvalidInput("record has " + std::to_string(record.nu()) + " inputs, the model " +
                       std::to_string(model_->nu()));
  reset();
  const int n = record.samples();
  x_hat_.resize(model_->nx(), n);
  window_cost_.resize(n);
  y_pred_hist_.resize(model_->ny(), n);
  var_hist_.resize(model_->nx(), n);
  stats_.reserve(static_cast<std::size_t>(n));
  Scratch& sc = *scratch_;
  sc.uk.resize(0);
  for (int k = 0; k < n; ++k) {
    sc.y = record.y.col(k);
    if (model_->nu() > 0) sc.uk = record.u.col(k);
    step(sc.y, sc.uk);
    if (on_sample) on_sample(k + 1);
  }
  return result();
}

MheResult MovingHorizonEstimator::result() const {
  MheResult r;
  r.x_hat = x_hat_.leftCols(t_);
  r.window_cost = window_cost_.head(t_);
  r.y_predicted = y_pred_hist_.leftCols(t_);
  r.P_filtered_diagonal = var_hist_.leftCols(t_);
  r.total_cost = total_cost_;
  r.neg_log_likelihood = nll_;
  r.windows = stats_;
  r.summary = summary_;
  return r;
}

int MheSummary::windows_by(const std::string& name) const {
  for (const SolverTally& t : solvers)
    if (t.name == name) return t.windows;
  return 0;
}

int MheSummary::iterations_by(const std::string& name) const {
  for (const SolverTally& t : solvers)
    if (t.name == name) return t.iterations;
  return 0;
}

std::string MheSummary::brief_report() const {
  // Only the solvers that served a window, in registry order, then the failed ones.
  std::ostringstream os;
  os << "MHE: " << windows << " windows (";
  for (const SolverTally& t : solvers)
    if (t.windows > 0) os << t.windows << " " << t.label << ", ";
  os << failed_windows << " failed";
  if (fallback_windows > 0) os << "; " << fallback_windows << " by a fallback";
  os << "), " << std::setprecision(3) << total_seconds * 1e3 << " ms";
  if (!failures.empty()) os << "; first failure " << failures.front();
  return os.str();
}

std::string MheSummary::full_report() const {
  std::ostringstream os;
  auto row = [&os](const std::string& what) { os << "  " << std::left << std::setw(24) << what; };
  os << "Moving horizon estimation summary\n";
  row("windows");
  os << windows << "\n";
  for (const SolverTally& t : solvers) {
    row("solved by " + t.label);
    os << t.windows << " (" << t.iterations << " iterations)\n";
  }
  row("failed (prediction)");
  os << failed_windows << "\n";
  row("served by a fallback");
  os << fallback_windows << "\n";
  row("NaN/inf trial points");
  os << rejected_non_finite << " (rejected by a line search)\n";
  os << std::setprecision(4);
  row("total solve time");
  os << total_seconds * 1e3 << " ms\n";
  row("mean / max per window");
  os << (windows ? total_seconds / windows * 1e6 : 0.0) << " / " << max_window_seconds * 1e6 << " us\n";
  if (!failures.empty()) {
    row("failed attempts");
    os << failures.size() << "\n";
    for (const std::string& f : failures) os << "    " << f << "\n";
  }
  return os.str();
}

namespace {

std::vector<int> state_list(const std::vector<int>& states, Eigen::Index nx) {
  if (!states.empty()) {
    for (int i : states)
      if (i < 0 || i >= nx)
        throw InvalidInput("error metric: state index " + std::to_string(i) + " out of range");
    return states;
  }
  std::vector<int> all(static_cast<std::size_t>(nx));
  for (int i = 0; i < nx; ++i) all[static_cast<std::size_t>(i)] = i;
  return all;
}

void check_same_shape(const Mat& a, const Mat& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols() || a.cols() < 2)
    throw InvalidInput("error metric: truth and estimate must have the same shape and at least 2 samples");
}

}  // namespace

double mean_absolute_error(const Mat& x_true, const Mat& x_hat, const std::vector<int>& states) {
  check_same_shape(x_true, x_hat);
  const auto idx = state_list(states, x_true.rows());
  double sum = 0.0;
  for (Eigen::Index k = 1; k < x_true.cols(); ++k)
    for (int i : idx) sum += std::abs(x_true(i, k) - x_hat(i, k));
  return sum / (static_cast<double>(x_true.cols() - 1) * static_cast<double>(idx.size()));
}

double root_mean_square_error(const Mat& x_true, const Mat& x_hat, const std::vector<int>& states) {
  check_same_shape(x_true, x_hat);
  const auto idx = state_list(states, x_true.rows());
  double sum = 0.0;
  for (Eigen::Index k = 1; k < x_true.cols(); ++k)
    for (int i : idx) sum += (x_true(i, k) - x_hat(i, k)) * (x_true(i, k) - x_hat(i, k));
  return std::sqrt(sum / (static_cast<double>(x_true.cols() - 1) * static_cast<double>(idx.size())));
}

double output_mean_absolute_error(const Mat& C, const Mat& x_true, const Mat& x_hat) {
  check_same_shape(x_true, x_hat);
  if (C.cols() != x_true.rows()) throw InvalidInput("output error: C has the wrong number of columns");
  const Mat e = C * (x_true - x_hat).rightCols(x_true.cols() - 1);
  return e.cwiseAbs().mean();
}

double output_mean_absolute_error(const Model& model, const Mat& x_true, const Mat& x_hat) {
  check_same_shape(x_true, x_hat);
  if (model.nx() != x_true.rows()) throw InvalidInput("output error: the model has another number of states");
  double sum = 0.0;
  Vec a, b;
  for (Eigen::Index t = 1; t < x_true.cols(); ++t) {
    model.h_into(x_true.col(t), a);
    model.h_into(x_hat.col(t), b);
    sum += (a - b).cwiseAbs().sum();
  }
  return sum / (static_cast<double>(model.ny()) * static_cast<double>(x_true.cols() - 1));
}

}  // namespace bomhe
