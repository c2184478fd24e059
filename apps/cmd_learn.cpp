// bomhe learn: BOMHE (the paper's Algorithm 1) over a record, with progress, checkpoint and resume.
#include <cstdio>
#include <iostream>
#include <memory>

#include "bomhe/engine/bomhe_learner.hpp"
#include "commands.hpp"
#include "io/atomic_file.hpp"
#include "io/learn_spec.hpp"
#include "io/record_csv.hpp"
#include "io/result_json.hpp"
#include "progress.hpp"
#include "support.hpp"

namespace bomhe::cli {

namespace {
struct LearnArgs {
  std::string record, spec, output, checkpoint;
  bool resume = false, quiet = false;
  int threads = 0, budget = 0;
  long long seed = -1;
};
}  // namespace

Command add_learn(CLI::App& parent) {
  auto a = std::make_shared<LearnArgs>();
  CLI::App* app = parent.add_subcommand("learn", "Learn the model by Bayesian optimisation (BOMHE)");
  app->add_option("--record", a->record, "CSV record (t,u1..,y1..[,x1..])")->required();
  app->add_option("--spec", a->spec, "Learn specification (JSON)")->required();
  app->add_option("-o,--output", a->output, "Result file to write (JSON)")->required();
  app->add_option("--checkpoint", a->checkpoint, "Append every evaluation to this JSONL file");
  app->add_flag("--resume", a->resume, "Continue from --checkpoint");
  app->add_option("--threads", a->threads, "Evaluation threads (default: the spec's)")
      ->check(CLI::Range(1, 64));
  app->add_option("--budget", a->budget, "BO evaluations (default: the spec's)")
      ->check(CLI::Range(1, 100000));
  app->add_option("--seed", a->seed, "Seed (default: the spec's)")->check(CLI::NonNegativeNumber);
  app->add_flag("-q,--quiet", a->quiet, "No progress output");

  return {app, [a]() {
            const Record record = io::read_record_csv(a->record);
            io::LearnSpec spec = io::read_learn_spec(a->spec);
            check_record_fits(record, a->record, *spec.base, a->spec + " (base)");
            if (a->resume && a->checkpoint.empty()) throw InvalidInput("--resume needs --checkpoint");
            LearnerOptions options = spec.options;
            check_horizon(options.mhe.horizon, record, a->spec);
            if (a->threads > 0) options.threads = a->threads;
            if (a->budget > 0) options.budget = a->budget;
            if (a->seed >= 0) options.seed = static_cast<std::uint64_t>(a->seed);
            options.checkpoint = a->checkpoint;
            options.resume = a->resume;
            const ModelParametrization param = io::make_parametrization(spec);
            io::check_writable(a->output);

            BomheLearner learner(param, options);
            const LearnResult result = learn_with_progress(learner, record, a->quiet);

            std::vector<std::string> names;
            for (int i = 0; i < param.dimension(); ++i) names.push_back(param.describe(i));
            std::optional<io::LearnMetrics> metrics;
            if (record.has_truth() && record.x.rows() == spec.base->nx()) {
              io::LearnMetrics m;
              m.mae_states = spec.mae_states;
              m.mae = mean_absolute_error(record.x, result.estimates.x_hat, spec.mae_states);
              m.rmse = root_mean_square_error(record.x, result.estimates.x_hat, spec.mae_states);
              m.output_mae = output_mean_absolute_error(result.model->C(), record.x, result.estimates.x_hat);
              m.bo_mae = mean_absolute_error(record.x, result.bo_estimates.x_hat, spec.mae_states);
              metrics = m;
            }
            io::write_learn_result(a->output, result, options, names, record, metrics, BOMHE_VERSION);
            std::cout << result.brief_report() << "\n";
            if (metrics)
              std::printf("MAE %.6g (BO phase %.6g)  RMSE %.6g  output MAE %.6g\n", metrics->mae,
                          metrics->bo_mae, metrics->rmse, metrics->output_mae);
            std::cout << "result -> " << a->output << "\n";
            return 0;
          }};
}

}  // namespace bomhe::cli
