// bomhe demo: the paper's leak-detection study (§5.1, Table 1) end to end on the built-in system.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <limits>
#include <memory>
#include <stdexcept>

#include "bomhe/engine/bomhe_learner.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "commands.hpp"
#include "io/atomic_file.hpp"
#include "io/record_csv.hpp"
#include "io/result_json.hpp"
#include "io/run_files.hpp"
#include "progress.hpp"
#include "support.hpp"

namespace bomhe::cli {

namespace {
struct DemoArgs {
  std::string seed_text = "1";
  std::uint64_t seed = 1;
  std::string out = "bomhe-demo";
  int budget = 200, threads = 1;
  bool no_figures = false, quiet = false;
};

// The paper's Table 1 (MAE on x3 and x5).
constexpr double kPaperMheTrue = 8.513, kPaperBomhe = 8.522;
}  // namespace

Command add_demo(CLI::App& parent) {
  auto a = std::make_shared<DemoArgs>();
  CLI::App* app = parent.add_subcommand(
      "demo", "The leak-detection study: MHE with the true model vs BOMHE (paper Table 1), with figures");
  app->add_option("--seed", a->seed_text, "Seed of the simulation and of the learner, 0..2^64-1")
      ->type_name(kSeedType)
      ->capture_default_str();
  app->add_option("--out", a->out, "Directory for the record, the result and the figures")
      ->capture_default_str();
  app->add_option("--budget", a->budget, "BO evaluations")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app->add_option("--threads", a->threads, "Evaluations at once (never changes the result)")
      ->check(CLI::Range(1, kMaxThreads))
      ->capture_default_str();
  app->add_flag("--no-figures", a->no_figures, "Skip the figures");
  app->add_flag("-q,--quiet", a->quiet, "No progress output");

  return {
      app, [a]() {
        using clock = std::chrono::steady_clock;
        const auto start = clock::now();
        a->seed = parse_seed(a->seed_text, "--seed");
        OutputDirectory out(a->out, "--out");
        const std::string record_file = a->out + "/record.csv", result_file = a->out + "/result.json";
        io::claim_output(record_file, "--out");
        io::claim_output(result_file, "--out");
        if (!a->no_figures)
          for (const std::string& stem : figure_stems(a->out, true, true)) io::claim_figure(stem, "--out");
        out.keep();

        const ReferenceSystem sys = leak_system();
        if (!sys.linear) throw std::logic_error("the leak system has no linear model");
        const Record record = simulate(sys, a->seed);
        const MheOptions mhe = estimator_options(sys);

        // MHE-TRUE: the estimator with the true model.
        MovingHorizonEstimator truth_mhe(sys.model, mhe);
        const MheResult baseline = truth_mhe.run(record);
        const double mae_true = mean_absolute_error(record.x, baseline.x_hat, sys.mae_states);

        // BOMHE: θ = the non-zero entries of A in [theta_lo, theta_hi], C fixed (SPEC §6).
        const ModelParametrization param =
            ModelParametrization::nonzeros_of_A(*sys.linear, sys.theta_lo, sys.theta_hi);
        LearnerOptions options;
        options.mhe = mhe;
        options.mhe.bounds = Bounds();
        options.budget = a->budget;
        options.seed = a->seed;
        options.threads = a->threads;
        // The paper's study has no stability constraint, and 99.995 % of its box [0, 5]^9 is
        // unstable: a short demo budget would find no stable θ at all.
        options.allow_unstable = true;
        // The paper's search, global GP-EI, rather than the learner's default trust region: the demo
        // reproduces the paper's Table 1 (docs/gaussian-process.md: the GP-EI loop stays available as such).
        options.bo_strategy = "global";
        BomheLearner learner(param, options);
        const LearnResult result = learn_with_progress(learner, record, a->quiet);
        const double mae_bomhe = mean_absolute_error(record.x, result.estimates.x_hat, sys.mae_states);
        const double mae_bo = mean_absolute_error(record.x, result.bo_estimates.x_hat, sys.mae_states);

        std::string states;
        for (int s : sys.mae_states) states += (states.empty() ? "x" : ", x") + std::to_string(s + 1);
        std::printf("Leak detection (paper §5.1): seed %llu, T = %d, N = %d, budget %d; MAE on %s\n",
                    static_cast<unsigned long long>(a->seed), record.samples() - 1, mhe.horizon,
                    options.budget, states.c_str());
        std::printf("  %-22s %12s %12s\n", "method", "paper", "this run");
        std::printf("  %-22s %12.3f %12.3f\n", "MHE-TRUE", kPaperMheTrue, mae_true);
        std::printf("  %-22s %12.3f %12.3f\n", "BOMHE", kPaperBomhe, mae_bomhe);
        std::printf("  %-22s %12s %12.3f\n", "BOMHE (BO phase only)", "", mae_bo);
        std::printf("  %-22s %12.3f %12.3f\n", "ratio BOMHE/MHE-TRUE", kPaperBomhe / kPaperMheTrue,
                    mae_bomhe / mae_true);
        std::printf("  J(θ) best: BO %.6g, final %.6g (%zu evaluations)\n", result.bo_value, result.value,
                    result.history.size());
        std::cout << "(the paper's noise realisation is not published; compare the ratio, not the digits)\n";

        std::vector<std::string> names;
        for (int i = 0; i < param.dimension(); ++i) names.push_back(param.describe(i));
        io::LearnMetrics m;
        m.mae_states = sys.mae_states;
        m.mae = mae_bomhe;
        m.bo_mae = mae_bo;
        m.rmse = root_mean_square_error(record.x, result.estimates.x_hat, sys.mae_states);
        m.output_mae = output_mean_absolute_error(result.model->C(), record.x, result.estimates.x_hat);
        io::write_record_csv(record_file, record);
        io::write_learn_result(result_file, result, options, names, record, m, BOMHE_VERSION);
        std::cout << "record -> " << record_file << ", result -> " << result_file << "\n";

        if (!a->no_figures) {
          io::TrajectoryFigure fig;
          fig.title = "Leak detection: estimates vs truth vs measurement";
          fig.t = record.t;
          fig.x_true = record.x;
          fig.y = record.y;
          fig.C = sys.linear->C();
          fig.estimates = {{"MHE-TRUE", baseline.x_hat}, {"BOMHE", result.estimates.x_hat}};
          std::vector<double> values;
          std::vector<bool> refinement;
          for (const auto& e : result.history) {
            values.push_back(e.finite ? e.value : std::numeric_limits<double>::quiet_NaN());
            refinement.push_back(e.refinement);
          }
          write_figures(a->out, fig, values, refinement, false);
        }
        std::printf("done in %.1f s\n", std::chrono::duration<double>(clock::now() - start).count());
        return 0;
      }};
}

}  // namespace bomhe::cli
