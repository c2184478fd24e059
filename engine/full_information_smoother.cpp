#include "bomhe/engine/full_information_smoother.hpp"

#include <Eigen/Cholesky>

#include "bomhe/models/validation.hpp"
#include "bomhe/solvers/window/full_information.hpp"
#include "bomhe/solvers/window/gauss_newton_sqp.hpp"
#include "bomhe/solvers/window/ipopt_window_solver.hpp"

namespace bomhe {

SmootherSolution full_information_smoother(const Model& model, const Record& record,
                                           const MheOptions& options, const Mat& guess) {
  record.validate();
  const int nx = model.nx();
  if (record.ny() != model.ny() || record.nu() != model.nu())
    throw InvalidInput("full_information_smoother: the record has " + std::to_string(record.nu()) +
                       " inputs and " + std::to_string(record.ny()) + " outputs, the model " +
                       std::to_string(model.nu()) + " and " + std::to_string(model.ny()));
  require_spd(options.Q, "full_information_smoother: process covariance Q", nx);
  require_spd(options.R, "full_information_smoother: measurement covariance R", model.ny());
  require_spd(options.P0, "full_information_smoother: prior covariance P0", nx);
  require_size(options.x0, nx, "full_information_smoother: prior mean x0");
  require_bounds(options.bounds.x_lo, options.bounds.x_hi, nx, "full_information_smoother: x bounds");
  require_bounds(options.bounds.w_lo, options.bounds.w_hi, nx, "full_information_smoother: w bounds");
  const MeasurementData meas = MeasurementData::build(record.y, options.R);
  const Mat u = model.nu() > 0 ? record.u : Mat(0, record.samples());
  SmootherSolution out;
  if (model.as_linear() && !options.bounds.any()) {
    const WindowSolution s = solve_full_information(model, meas, u, options.x0, options.P0, options.Q);
    out.x = s.x;
    out.w = s.w;
    out.cost = s.cost;
    out.success = s.success;
    out.solver = "cholmod";
    if (!s.success) out.reason = "CHOLMOD could not factorise the batch problem";
    return out;
  }
  const Mat I = Mat::Identity(nx, nx);
  const Mat P0_inv = options.P0.llt().solve(I), Q_inv = options.Q.llt().solve(I);
  WindowProblem pb = full_information_problem(model, meas, u, options.x0, P0_inv, Q_inv);
  pb.bounds = options.bounds;
  WindowSolution start;
  if (guess.rows() == nx && guess.cols() == record.samples()) start.x = guess;
  SqpOptions sqp = options.sqp;
  sqp.qp = options.qp;
  GaussNewtonSqp solver(sqp);
  WindowSolution s;
  solver.solve(pb, start.x.size() ? &start : nullptr, s);
  out.solver = "sqp";
  if (!s.success) {
    out.reason = std::string("SQP: ") + sqp_status_name(solver.last_status());
    IpoptWindowSolver ipopt(options.ipopt);
    WindowSolution from = s;
    ipopt.solve(pb, s.x.size() ? &from : nullptr, s);
    out.solver = "ipopt";
    if (!s.success) out.reason += "; Ipopt: status " + std::to_string(s.status);
  }
  out.x = s.x;
  out.w = s.w;
  out.cost = s.cost;
  out.success = s.success;
  return out;
}

}  // namespace bomhe
