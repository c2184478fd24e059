// bomhe estimate with a nonlinear model (a symbolic model file, a grey-box result): MHE or the EKF.
#include "cmd_estimate_nonlinear.hpp"

#include <cstdio>
#include <iostream>

#include "bomhe/engine/full_information_smoother.hpp"
#include "bomhe/solvers/filter/kalman.hpp"
#include "io/arguments.hpp"
#include "io/atomic_file.hpp"
#include "io/number_format.hpp"
#include "io/run_files.hpp"
#include "io/table_csv.hpp"
#include "support.hpp"

namespace bomhe::cli {

namespace {
Mat outputs_of(const Model& model, const Mat& x) {
  Mat y(model.ny(), x.cols());
  Vec yk;
  for (Eigen::Index k = 0; k < x.cols(); ++k) {
    model.h_into(x.col(k), yk);
    y.col(k) = yk;
  }
  return y;
}
}  // namespace

int estimate_nonlinear(const EstimateArgs& a, NonlinearModelRun m) {
  if (a.method == "kf")
    throw InvalidInput("--method kf: " + a.model + " is a nonlinear model; use --method ekf");
  const Record record = io::read_record(a.record, a.columns);
  const Model& model = *m.model;
  io::check_record_fits(record, a.record, model, a.model);
  if (a.horizon > 0) m.mhe.horizon = a.horizon;
  if (a.method == "mhe") io::check_horizon(m.mhe.horizon, record, a.horizon > 0 ? "--horizon" : a.model);
  if (!a.bounds.empty()) {
    if (a.method != "mhe") throw InvalidInput("--bounds: state bounds apply to --method mhe only");
    parse_state_bounds(a.bounds, model.nx(), "--bounds", m.mhe.bounds.x_lo, m.mhe.bounds.x_hi);
  }
  if (!a.solver.empty()) {
    if (a.method != "mhe") throw InvalidInput("--solver: the window solver applies to --method mhe only");
    check_window_solver_choice(a.solver, "--solver");
    m.mhe.solver = a.solver;
  }
  if (!a.solver_options.empty()) {
    if (a.method != "mhe")
      throw InvalidInput("--solver-option: the window solver applies to --method mhe only");
    io::apply_solver_options(a.solver_options, m.mhe, "--solver-option");
  }
  std::vector<int> states;
  if (!a.mae_states.empty()) states = parse_states(a.mae_states, model.nx(), "--mae-states");
  // x0: "estimate" (the default) is a linear smoother's; a nonlinear model starts from the file's
  // x0 unless --x0 gives one.
  InitialOptions initial = a.initial;
  const bool prior_x0 = initial.x0 == "estimate";
  if (prior_x0) initial.x0 = "model";
  const InitialCondition ic =
      resolve_initial_condition(initial, model.nx(), m.mhe, m.P0_diffuse, record, a.model);
  m.mhe.x0 = ic.x0;
  m.mhe.P0 = ic.P0;
  io::claim_output(a.output, "-o");
  std::cout << m.header << "\n"
            << (prior_x0 ? "x0 " + m.x0_from + " (a nonlinear model's x0 is not estimated; --x0 sets it)"
                         : std::string("x0 given"))
            << ", P0 " << (ic.P0_diffuse ? "diffuse" : "trace " + io::format_number(ic.P0.trace())) << "\n";

  Mat x_hat, y_pred, var_x, x_smooth;
  Vec extra;
  if (a.method == "mhe") {
    io::warn_extreme_values(record, a.record);
    const MheResult r = run_estimate_mhe(a, m.model, m.mhe, record);
    x_hat = r.x_hat;
    y_pred = r.y_predicted;
    var_x = r.P_filtered_diagonal;
    extra = r.window_cost;
    if (a.smooth) {
      const SmootherSolution s = full_information_smoother(model, record, m.mhe, x_hat);
      if (!s.success)
        throw std::runtime_error("--smooth: the full-information problem was not solved (" + s.reason + ")");
      x_smooth = s.x;
      std::cout << "full-information smoother (" << s.solver << "): cost " << s.cost << "\n";
    }
  } else {
    const KalmanOptions k{m.mhe.Q, m.mhe.R, m.mhe.P0, m.mhe.x0};
    KalmanResult r;
    try {
      r = kalman_filter(model, record.u, record.y, k);
    } catch (const InvalidInput& e) {
      throw InvalidInput(a.model + ": " + e.what());
    }
    x_hat = r.x_filtered;
    y_pred = outputs_of(model, r.x_predicted);
    var_x.resize(model.nx(), record.samples());
    for (int j = 0; j < record.samples(); ++j)
      var_x.col(j) = r.P_filtered[static_cast<std::size_t>(j)].diagonal();
    if (a.smooth) x_smooth = rts_smoother(model, record.u, record.y, k).x_smoothed;
    std::cout << "EKF, " << record.samples()
              << " samples: innovation negative log-likelihood = " << r.neg_log_likelihood << "\n";
  }
  std::vector<io::CsvBlock> table = {{"t", record.times().transpose(), false},
                                     {"xhat", x_hat},
                                     {"yhat", outputs_of(model, x_hat)},
                                     {"ypred", y_pred},
                                     {"var_x", var_x}};
  if (a.smooth) table.push_back({"xsmooth", x_smooth});
  if (extra.size()) table.push_back({"window_cost", extra.transpose(), false});
  io::write_output(a.output, io::format_table_csv(table));

  if (record.has_truth()) {
    if (record.samples() < 2) {
      std::cout << "one sample: no state errors\n";
    } else if (record.x.rows() != model.nx()) {
      std::cout << "truth has " << record.x.rows() << " states, the model " << model.nx()
                << ": no state errors\n";
    } else {
      std::printf("MAE %.6g  RMSE %.6g  output MAE %.6g\n", mean_absolute_error(record.x, x_hat, states),
                  root_mean_square_error(record.x, x_hat, states),
                  output_mean_absolute_error(model, record.x, x_hat));
    }
  }
  std::cout << "estimates -> " << a.output << "\n";
  return 0;
}

int estimate_symbolic(const EstimateArgs& a, io::SymbolicModelFile f) {
  const SymbolicModel& s = *f.model;
  NonlinearModelRun run;
  run.header =
      "symbolic model, " + std::to_string(s.nx()) + " states, " + std::to_string(s.nu()) + " inputs, " +
      std::to_string(s.ny()) + " outputs" +
      (s.continuous() ? ", RK4 with " + std::to_string(s.integrator_steps()) + " sub-steps per sample"
                      : std::string(", discrete time"));
  run.x0_from = "the model file's";
  run.model = std::move(f.model);
  run.mhe = std::move(f.mhe);
  run.P0_diffuse = f.P0_diffuse;
  return estimate_nonlinear(a, std::move(run));
}

}  // namespace bomhe::cli
