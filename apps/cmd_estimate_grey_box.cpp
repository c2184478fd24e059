// bomhe estimate --model <grey-box result>: nonlinear MHE with the learned constants.
#include "cmd_estimate_grey_box.hpp"

#include <cstdio>
#include <iostream>

#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "io/atomic_file.hpp"
#include "io/result_json.hpp"
#include "io/run_files.hpp"
#include "io/table_csv.hpp"
#include "support.hpp"

namespace bomhe::cli {

int estimate_grey_box(const EstimateArgs& a, io::GreyBoxModelFile g) {
  // What needs a linear model (Kalman filter, RTS smoother, x0 estimated by it) says so.
  if (a.method != "mhe")
    throw InvalidInput("--method " + a.method + ": " + a.model + " is a grey-box result (nonlinear " +
                       g.system + "); it is estimated with --method mhe");
  if (a.smooth)
    throw InvalidInput("--smooth: the fixed-interval smoother needs a linear model; " + a.model +
                       " is a grey-box result (nonlinear " + g.system + ")");
  const Record record = io::read_record(a.record, a.columns);
  const Model& model = *g.model;
  io::check_record_fits(record, a.record, model, a.model);
  io::claim_output(a.output, "-o");
  if (a.horizon > 0) g.mhe.horizon = a.horizon;
  io::check_horizon(g.mhe.horizon, record, a.horizon > 0 ? "--horizon" : a.model);
  if (!a.bounds.empty())
    parse_state_bounds(a.bounds, model.nx(), "--bounds", g.mhe.bounds.x_lo, g.mhe.bounds.x_hi);
  if (!a.solver.empty()) g.mhe.solver = parse_solver_choice(a.solver, "--solver");
  std::vector<int> states;
  if (!a.mae_states.empty()) states = parse_states(a.mae_states, model.nx(), "--mae-states");
  // x0: "estimate" (the default) needs a linear smoother; a nonlinear model keeps the learn run's
  // prior unless --x0 gives one.
  InitialOptions initial = a.initial;
  const bool prior_x0 = initial.x0 == "estimate";
  if (prior_x0) initial.x0 = "model";
  const InitialCondition ic = resolve_initial_condition(initial, model.nx(), g.mhe, false, record, a.model);
  g.mhe.x0 = ic.x0;
  g.mhe.P0 = ic.P0;
  std::cout << g.system << " with the learned constants:";
  for (std::size_t i = 0; i < g.parameter_names.size(); ++i)
    std::cout << " " << g.parameter_names[i] << " = " << g.parameters[static_cast<Eigen::Index>(i)];
  std::cout << "\n"
            << (prior_x0 ? "x0 the learn run's prior (a nonlinear model's x0 is not estimated; --x0 sets it)"
                         : "x0 given")
            << ", P0 trace " << g.mhe.P0.trace() << "\n";
  io::warn_extreme_values(record, a.record);

  const MheResult r = run_estimate_mhe(a, g.model, g.mhe, record);
  Mat y_hat(model.ny(), record.samples());
  for (int k = 0; k < record.samples(); ++k) y_hat.col(k) = model.h(r.x_hat.col(k));
  const std::vector<io::CsvBlock> table = {{"t", record.times().transpose(), false},
                                           {"xhat", r.x_hat},
                                           {"yhat", y_hat},
                                           {"ypred", r.y_predicted},
                                           {"var_x", r.P_filtered_diagonal},
                                           {"window_cost", r.window_cost.transpose(), false}};
  io::write_output(a.output, io::format_table_csv(table));
  if (record.has_truth() && record.samples() >= 2 && record.x.rows() == model.nx())
    std::printf("MAE %.6g  RMSE %.6g\n", mean_absolute_error(record.x, r.x_hat, states),
                root_mean_square_error(record.x, r.x_hat, states));
  std::cout << "estimates -> " << a.output << "\n";
  return 0;
}

}  // namespace bomhe::cli
