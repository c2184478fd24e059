#include "bomhe/engine/linear_mhe_pass.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>

#include "bomhe/models/validation.hpp"
#include "bomhe/solvers/filter/kalman.hpp"
#include "engine/window_arrival.hpp"

namespace bomhe {

bool PassOutput::finite() const {
  return success && std::isfinite(total_cost) && std::isfinite(neg_log_likelihood);
}

struct LinearMhePass::Workspace {
  Workspace(const MheOptions& o) : options(o), arrival(o.x0, o.P0), solvers(o.window_solver_options()) {}

  // The solver of a window of `length` states: the named one, else the automatic choice (the same
  // as the estimator's for a linear window without bounds).
  WindowSolver& solver_for(int length, int nx) {
    int& i = solver_of_length[static_cast<std::size_t>(length)];
    if (i < 0) i = named >= 0 ? named : solvers.automatic(WindowTraits{true, false, nx, length});
    return solvers.solver(i);
  }

  MheOptions options;
  Mat y_raw, u;
  MeasurementData meas;
  Mat Q_inv;
  ArrivalCost arrival;
  WindowSolverSet solvers;
  int named = -1;                     // the solver options.solver names (−1: automatic)
  std::vector<int> solver_of_length;  // the solver of each window length (−1: not chosen yet)
  WindowProblem problem;
  std::vector<WindowSolution> solutions;  // one per window length: no resizing between windows
  PassOutput out;
  // Riccati recursion buffers: P⁻_k for every k, x̂_{k|k−1}, and scratch of fixed sizes.
  std::vector<Mat> P_pred;
  Mat x_pred;
  Mat info, P_filt, AP, S, K_scratch;
  Vec e, We, b, b_solved, drive;
  Eigen::LLT<Mat> llt_nx;
  std::vector<double> logdet_R;  // log det R_oo of each sample's observed components
};

namespace {

// The checks the workspace's members rely on, before any of them is built.
const MheOptions& checked(const Record& record, const MheOptions& options) {
  record.validate();
  if (options.horizon < 1)
    throw InvalidInput("MHE horizon N must be >= 1, got " + std::to_string(options.horizon));
  const int nx = static_cast<int>(options.Q.rows());
  require_spd(options.Q, "process noise covariance Q");
  require_spd(options.R, "measurement noise covariance R", record.ny());
  require_spd(options.P0, "prior covariance P0", nx);
  require_size(options.x0, nx, "prior mean x0");
  if (options.solver != "automatic") check_window_solver_choice(options.solver, "MHE solver");
  return options;
}

}  // namespace

LinearMhePass::LinearMhePass(const Record& record, const MheOptions& options)
    : ws_(std::make_unique<Workspace>(checked(record, options))) {
  Workspace& w = *ws_;
  const int nx = static_cast<int>(options.Q.rows());
  if (options.solver != "automatic") w.named = w.solvers.find(options.solver);
  w.y_raw = record.y;
  w.u = record.u;
  if (w.u.cols() != record.y.cols()) w.u.resize(0, record.y.cols());
  w.meas = MeasurementData::build(record.y, options.R);
  w.Q_inv = options.Q.llt().solve(Mat::Identity(nx, nx));
  const int n = record.samples();
  w.logdet_R.assign(static_cast<std::size_t>(n), 0.0);
  for (int k = 0; k < n; ++k) {
    // log det R_oo = −log det (R_oo)⁻¹; the weight holds (R_oo)⁻¹ on the observed block.
    const std::vector<int> obs = observed_indices(record.y.col(k));
    if (obs.empty()) continue;
    Mat Roo(obs.size(), obs.size());
    for (std::size_t i = 0; i < obs.size(); ++i)
      for (std::size_t j = 0; j < obs.size(); ++j) Roo(i, j) = options.R(obs[i], obs[j]);
    w.logdet_R[static_cast<std::size_t>(k)] = 2.0 * Roo.llt().matrixLLT().diagonal().array().log().sum();
  }
  w.P_pred.assign(static_cast<std::size_t>(n + 1), Mat::Zero(nx, nx));
  w.x_pred.resize(nx, n + 1);
  w.out.x_hat.resize(nx, n);
  w.out.window_cost.resize(n);
  w.problem.meas = &w.meas;
  w.problem.u = &w.u;
  w.problem.Q_inv = &w.Q_inv;
  w.problem.x_prior.resize(nx);
  w.problem.P_prior_inv.resize(nx, nx);
  w.solutions.resize(static_cast<std::size_t>(std::min(options.horizon + 1, n)));
  w.solver_of_length.assign(w.solutions.size() + 1, -1);
}

LinearMhePass::~LinearMhePass() = default;
LinearMhePass::LinearMhePass(LinearMhePass&&) noexcept = default;
LinearMhePass& LinearMhePass::operator=(LinearMhePass&&) noexcept = default;

const PassOutput& LinearMhePass::evaluate(const LinearModel& model) {
  Workspace& w = *ws_;
  const int nx = model.nx(), ny = model.ny();
  if (nx != w.options.Q.rows() || ny != w.y_raw.rows() || model.nu() != w.u.rows())
    throw InvalidInput("LinearMhePass: the model's sizes (nx=" + std::to_string(nx) +
                       ", nu=" + std::to_string(model.nu()) + ", ny=" + std::to_string(ny) +
                       ") do not match the record and weights");
  const int n = static_cast<int>(w.y_raw.cols());
  const int N = w.options.horizon;
  const Mat& A = model.A();
  const Mat& C = model.C();
  PassOutput& out = w.out;
  out.total_cost = 0.0;
  out.neg_log_likelihood = 0.0;
  out.success = true;
  w.problem.model = &model;
  w.P_pred[0] = w.options.P0;
  w.x_pred.col(0) = w.options.x0;

  auto fail_from = [&](int t) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    out.success = false;
    out.total_cost = nan;
    out.neg_log_likelihood = nan;
    out.window_cost.tail(n - t).setConstant(nan);
    out.x_hat.rightCols(n - t).setConstant(nan);
  };
  for (int t = 0; t < n; ++t) {
    // The arrival cost (engine/window_arrival.hpp, filtering update). A model that makes the pass
    // diverge (an unstable θ) ends it: J is not finite, and the learner records it as such.
    const int s = window_start(t, N);
    if (!w.arrival.set(w.problem, s, t, 0, w.x_pred.col(s), &w.P_pred[static_cast<std::size_t>(s)])) {
      fail_from(t);
      return out;
    }
    WindowSolution& solution = w.solutions[static_cast<std::size_t>(t - s)];
    w.solver_for(t - s + 1, nx).solve(w.problem, nullptr, solution);
    if (!solution.success || !std::isfinite(solution.cost)) {
      fail_from(t);
      return out;
    }
    out.x_hat.col(t) = solution.x.col(solution.x.cols() - 1);
    out.window_cost[t] = solution.cost;
    out.total_cost += solution.cost;

    // Innovation likelihood and Riccati recursion at x̂_{t|t} (linear: Jacobians are A and C), both
    // in information form so that any missing-measurement pattern costs no allocation:
    //   info = P⁻⁻¹ + CᵀWC (W = R⁻¹ on the observed components), P⁺ = info⁻¹,
    //   eᵀS⁻¹e = eᵀWe − bᵀ info⁻¹ b with b = CᵀWe (Woodbury), and
    //   log det S = log det R_oo + log det P⁻ + log det info (determinant lemma).
    const Mat& P = w.P_pred[static_cast<std::size_t>(t)];
    const Mat& W = w.meas.weight(t);
    w.llt_nx.compute(P);
    const double logdet_P = 2.0 * w.llt_nx.matrixLLT().diagonal().array().log().sum();
    w.info.setIdentity(nx, nx);
    w.llt_nx.solveInPlace(w.info);
    w.K_scratch.noalias() = W * C;
    w.info.noalias() += C.transpose() * w.K_scratch;
    w.llt_nx.compute(w.info);
    const double logdet_info = 2.0 * w.llt_nx.matrixLLT().diagonal().array().log().sum();
    w.e = w.meas.y.col(t);
    w.e.noalias() -= C * w.x_pred.col(t);
    w.We.noalias() = W * w.e;
    w.b.noalias() = C.transpose() * w.We;
    w.b_solved = w.b;
    w.llt_nx.solveInPlace(w.b_solved);
    if (w.meas.observed[static_cast<std::size_t>(t)] > 0)
      out.neg_log_likelihood += 0.5 * (w.e.dot(w.We) - w.b.dot(w.b_solved) +
                                       w.logdet_R[static_cast<std::size_t>(t)] + logdet_P + logdet_info);
    w.P_filt.setIdentity(nx, nx);
    w.llt_nx.solveInPlace(w.P_filt);
    w.AP.noalias() = A * w.P_filt;
    Mat& P_next = w.P_pred[static_cast<std::size_t>(t + 1)];
    P_next = w.options.Q;
    P_next.noalias() += w.AP * A.transpose();
    for (int i = 0; i < nx; ++i)  // symmetrise in place
      for (int j = 0; j < i; ++j) P_next(i, j) = P_next(j, i) = 0.5 * (P_next(i, j) + P_next(j, i));
    w.drive = model.c();
    if (model.nu() > 0) w.drive.noalias() += model.B() * w.u.col(t);
    w.x_pred.col(t + 1) = w.drive;
    w.x_pred.col(t + 1).noalias() += A * out.x_hat.col(t);
  }
  return out;
}

}  // namespace bomhe
