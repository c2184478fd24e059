// bomhe estimate: MHE (or a Kalman filter) over a CSV record with a model file.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <limits>
#include <memory>
#include <variant>

#include "bomhe/engine/initial_state.hpp"
#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/engine/smoothing.hpp"
#include "bomhe/solvers/filter/kalman.hpp"
#include "cmd_estimate_grey_box.hpp"
#include "cmd_estimate_nonlinear.hpp"
#include "commands.hpp"
#include "initial_condition.hpp"
#include "io/arguments.hpp"
#include "io/atomic_file.hpp"
#include "io/model_json.hpp"
#include "io/record_csv.hpp"
#include "io/result_json.hpp"
#include "io/run_files.hpp"
#include "io/table_csv.hpp"
#include "support.hpp"

namespace bomhe::cli {

namespace {

// True when the RTS smoother for x0 costs enough (about T · n³ flops beyond 1e10, seconds on one
// core) to announce it.
bool slow_initial_state(int nx, int samples) {
  const double n = nx;
  return samples * n * n * n > 1e10;
}

// "bomhe estimate: 120 of 2000 samples (6 s elapsed, about 94 s left)" on stderr, first after 2 s,
// then every 5 s: silence only for passes that end quickly.
class SampleProgress {
 public:
  explicit SampleProgress(int total) : total_(total), start_(Clock::now()) {}
  void done(int k) {
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    if (elapsed < next_ || k >= total_) return;
    next_ = elapsed + 5.0;
    std::fprintf(stderr, "bomhe estimate: %d of %d samples (%.0f s elapsed, about %.0f s left)\n", k, total_,
                 elapsed, elapsed / k * (total_ - k));
  }

 private:
  using Clock = std::chrono::steady_clock;
  int total_;
  Clock::time_point start_;
  double next_ = 2.0;
};

// The diagonal of P_{t|t}; +inf for the states a diffuse direction still reaches (the exact diffuse
// prior: P = κ P∞ + P*, κ → ∞).
Mat filtered_variances(const KalmanResult& r) {
  const auto n = static_cast<Eigen::Index>(r.P_filtered.size());
  Mat var(r.x_filtered.rows(), n);
  for (Eigen::Index j = 0; j < n; ++j) {
    var.col(j) = r.P_filtered[static_cast<std::size_t>(j)].diagonal();
    if (j >= static_cast<Eigen::Index>(r.P_filtered_diffuse.size())) continue;
    const Mat& P_inf = r.P_filtered_diffuse[static_cast<std::size_t>(j)];
    for (Eigen::Index i = 0; i < var.rows(); ++i)
      if (P_inf(i, i) > 1e-12 * P_inf.trace()) var(i, j) = std::numeric_limits<double>::infinity();
  }
  return var;
}

}  // namespace

MheResult run_estimate_mhe(const EstimateArgs& a, const std::shared_ptr<const Model>& model,
                           const MheOptions& options, const Record& record) {
  MheResult r;
  try {
    SampleProgress progress(record.samples());
    r = MovingHorizonEstimator(model, options).run(record, [&](int k) { progress.done(k); });
  } catch (const InvalidInput& e) {
    // The library's messages (e.g. a weight the window solver cannot use) concern the model file and
    // the options that changed it.
    throw InvalidInput(a.model + (a.bounds.empty() ? "" : " with --bounds") +
                       (a.horizon > 0 ? " with --horizon" : "") +
                       (a.solver.empty() ? "" : " with --solver " + a.solver) + ": " + e.what());
  } catch (const NumericalFailure& e) {
    // The arrival cost's Riccati recursion (covariance form) broke down: a numerical failure, exit 1.
    throw NumericalFailure(a.model + ": " + e.what() +
                           " (in the MHE's arrival-cost recursion; --method kf runs the square-root Kalman "
                           "filter, with the exact diffuse prior for --P0 diffuse)");
  }
  std::cout << "MHE, N = " << options.horizon << ", " << record.samples() << " samples: J = " << r.total_cost
            << "\n"
            << r.summary.brief_report() << "\n";
  if (r.summary.failed_windows > 0)
    std::cerr << "bomhe estimate: warning: " << r.summary.failed_windows << " of " << r.summary.windows
              << " windows failed (diverged, or a cost that is not finite); their estimates are the "
              << "prediction and J is nan\n";
  return r;
}

Command add_estimate(CLI::App& parent) {
  auto a = std::make_shared<EstimateArgs>();
  CLI::App* app = parent.add_subcommand("estimate", "Estimate the state over a record (MHE, KF or EKF)");
  app->add_option("--record", a->record, "CSV record (t,u1..,y1..[,x1..]) or MATLAB .mat file")->required();
  app->add_option(
      "--columns", a->columns,
      "Record columns (CSV) or variables (.mat) by role, e.g. t=t_s,u=u_V,y=y_V (repeat u=, y=, x=)");
  app->add_option("--model", a->model, "Model file (JSON), or a `bomhe learn` result")->required();
  app->add_option("--horizon", a->horizon, "MHE horizon N (default: the model file's)")
      ->check(CLI::Range(1, 1000000));
  app->add_option("--method", a->method, "mhe, kf, or ekf (kf and ekf coincide for a linear model file)")
      ->check(CLI::IsMember({"mhe", "kf", "ekf"}))
      ->capture_default_str();
  app->add_option("--bounds", a->bounds,
                  "State bounds for MHE: lo,hi for every state, or lo1,hi1,lo2,hi2,... (inf allowed)");
  app->add_option("--solver", a->solver, window_solver_help())->check(CLI::IsMember(window_solver_choices()));
  app->add_option(
         "--solver-option", a->solver_options,
         "A window solver option by its C++ name, name=value, repeated (e.g. sqp.max_iterations=200, "
         "sqp.exact_hessian_after=0, sqp.real_time_iterations=2, ipopt.tol=1e-8); see the user guide")
      ->take_all()
      ->allow_extra_args(false);
  app->add_option("--mae-states", a->mae_states,
                  "States (1-based, e.g. 3,5) of the reported MAE/RMSE (default all)");
  add_initial_options(app, a->initial);
  app->add_flag("--smooth", a->smooth,
                "Also write the fixed-interval smoother x̂_{t|T} (xsmooth1..) and its outputs C x̂_{t|T} "
                "(ysmooth1..): the full-information batch for mhe, RTS for kf/ekf");
  app->add_option(
         "-o,--output", a->output,
         "Estimate file to write (t,xhat1..,yhat1..,ypred1..,var_x1..[,xsmooth1..,ysmooth1..][,window_cost])")
      ->required();

  return {app, [a]() {
            // A grey-box learn result names a built-in nonlinear system: MHE with its learned constants.
            auto file = io::parse_estimate_model(io::read_text_file(a->model), a->model);
            if (auto* g = std::get_if<io::GreyBoxModelFile>(&file))
              return estimate_grey_box(*a, std::move(*g));
            if (auto* s = std::get_if<io::SymbolicModelFile>(&file))
              return estimate_symbolic(*a, std::move(*s));
            const Record record = io::read_record(a->record, a->columns);
            io::ModelFile& m = std::get<io::ModelFile>(file);
            const LinearModel& model = *m.model;
            io::check_record_fits(record, a->record, model, a->model);
            io::claim_output(a->output, "-o");
            if (a->horizon > 0) m.mhe.horizon = a->horizon;
            // The horizon is MHE's; the Kalman filter runs on any record, one sample included.
            if (a->method == "mhe")
              io::check_horizon(m.mhe.horizon, record, a->horizon > 0 ? "--horizon" : a->model);
            if (!a->bounds.empty()) {
              if (a->method != "mhe") throw InvalidInput("--bounds: state bounds apply to --method mhe only");
              parse_state_bounds(a->bounds, model.nx(), "--bounds", m.mhe.bounds.x_lo, m.mhe.bounds.x_hi);
            }
            if (!a->solver.empty()) {
              if (a->method != "mhe")
                throw InvalidInput("--solver: the window solver applies to --method mhe only");
              check_window_solver_choice(a->solver, "--solver");
              m.mhe.solver = a->solver;
            }
            if (!a->solver_options.empty()) {
              if (a->method != "mhe")
                throw InvalidInput("--solver-option: the window solver applies to --method mhe only");
              io::apply_solver_options(a->solver_options, m.mhe, "--solver-option");
            }
            std::vector<int> states;
            if (!a->mae_states.empty()) states = parse_states(a->mae_states, model.nx(), "--mae-states");
            if (a->smooth && a->method == "mhe" && m.mhe.bounds.any())
              throw InvalidInput("--smooth: the full-information smoother of --method mhe takes no bounds");
            const InitialCondition ic = resolve_initial_condition(a->initial, m, record, a->model);
            m.mhe.P0 = ic.P0;
            if (ic.x0.size() == 0 && slow_initial_state(model.nx(), record.samples()))
              std::cerr << "bomhe estimate: estimating x0 for the record (RTS smoother, n = " << model.nx()
                        << ", " << record.samples()
                        << " samples); this takes a while (--x0 model skips it)\n";
            m.mhe.x0 = io::resolved_x0(ic, model, record, m.mhe.Q, m.mhe.R);
            std::cout << ic.describe() << "\n";

            Mat x_hat, y_pred, var_x;
            SmoothedRecord smoothed;
            Vec extra;
            if (a->method == "mhe") {
              io::warn_extreme_values(record, a->record);
              const MheResult r = run_estimate_mhe(*a, m.model, m.mhe, record);
              x_hat = r.x_hat;
              y_pred = r.y_predicted;
              var_x = r.P_filtered_diagonal;
              extra = r.window_cost;
              if (a->smooth) smoothed = smooth_record(model, record, m.mhe, SmootherKind::full_information);
            } else {
              // The square-root filter; with a diffuse P0 its exact diffuse initialisation.
              KalmanOptions k{m.mhe.Q, m.mhe.R, m.mhe.P0, m.mhe.x0};
              if (ic.P0_diffuse) k.prior = KalmanPrior::diffuse;
              KalmanResult r;
              try {
                r = kalman_filter(model, record.u, record.y, k);
              } catch (const InvalidInput& e) {
                throw InvalidInput(a->model + ": " + e.what());
              }
              x_hat = r.x_filtered;
              y_pred = model.C() * r.x_predicted;
              var_x = filtered_variances(r);
              if (a->smooth) smoothed = smooth_record(model, record, m.mhe, SmootherKind::rts, ic.P0_diffuse);
              std::cout << (a->method == "kf" ? "Kalman filter" : "EKF") << ", " << record.samples()
                        << " samples: log-likelihood = " << r.log_likelihood << " (full Gaussian";
              if (r.diffuse_samples)
                std::cout << ", exact diffuse: " << r.diffuse_samples << " diffuse samples";
              std::cout << ")\n";
            }
            std::vector<io::CsvBlock> table = {{"t", record.times().transpose(), false},
                                               {"xhat", x_hat},
                                               {"yhat", model.C() * x_hat},
                                               {"ypred", y_pred},
                                               {"var_x", var_x}};
            if (a->smooth) {
              table.push_back({"xsmooth", smoothed.x});
              table.push_back({"ysmooth", smoothed.y});  // C x̂_{t|T}
            }
            if (extra.size()) table.push_back({"window_cost", extra.transpose(), false});
            io::write_output(a->output, io::format_table_csv(table));

            if (record.has_truth()) {
              if (record.samples() < 2) {
                std::cout << "one sample: no state errors\n";
              } else if (record.x.rows() != model.nx()) {
                std::cout << "truth has " << record.x.rows() << " states, the model " << model.nx()
                          << ": no state errors\n";
              } else {
                std::printf("MAE %.6g  RMSE %.6g  output MAE %.6g\n",
                            mean_absolute_error(record.x, x_hat, states),
                            root_mean_square_error(record.x, x_hat, states),
                            output_mean_absolute_error(model.C(), record.x, x_hat));
              }
            }
            std::cout << "estimates -> " << a->output << "\n";
            return 0;
          }};
}

}  // namespace bomhe::cli
