// bomhe learn: BOMHE (the paper's Algorithm 1) over a record, with progress, checkpoint and resume;
// a spec with "system" goes to the grey-box form (cmd_learn_grey_box.cpp).
#include <cstdio>
#include <iostream>
#include <memory>

#include "bomhe/engine/bomhe_learner.hpp"
#include "cmd_learn_grey_box.hpp"
#include "commands.hpp"
#include "io/atomic_file.hpp"
#include "io/learn_spec.hpp"
#include "io/record_csv.hpp"
#include "io/result_json.hpp"
#include "io/run_files.hpp"
#include "progress.hpp"
#include "support.hpp"

namespace bomhe::cli {

Command add_learn(CLI::App& parent) {
  auto a = std::make_shared<LearnArgs>();
  CLI::App* app = parent.add_subcommand("learn", "Learn the model by Bayesian optimisation (BOMHE)");
  app->add_option("--record", a->record, "CSV record (t,u1..,y1..[,x1..]) or MATLAB .mat file")->required();
  app->add_option("--columns", a->columns,
                  "Record columns (CSV) or variables (.mat) by role, e.g. t=t_s,u=u_V,y=y_V (repeat u=, y=, "
                  "x=; overrides the spec's)");
  app->add_option("--spec", a->spec, "Learn specification (JSON)")->required();
  app->add_option("-o,--output", a->output, "Result file to write (JSON)")->required();
  app->add_option("--checkpoint", a->checkpoint, "Append every evaluation to this JSONL file");
  app->add_flag("--resume", a->resume, "Continue from --checkpoint");
  app->add_option("--batch", a->batch, "Proposals per BO iteration (default: the spec's; fixes the result)")
      ->check(CLI::Range(1, kMaxBatch));
  app->add_option("--threads", a->threads,
                  "Evaluations at once (default: the spec's; never changes the result)")
      ->check(CLI::Range(1, kMaxThreads));
  app->add_option("--budget", a->budget, "BO evaluations (default: the spec's)")
      ->check(CLI::Range(1, 100000));
  app->add_option("--seed", a->seed, "Seed, 0..2^64-1 (default: the spec's)")->type_name(kSeedType);
  app->add_flag("-q,--quiet", a->quiet, "No progress output");

  return {app, [a]() {
            // A spec naming a built-in "system" is a grey-box spec (named free constants).
            const std::string spec_text = io::read_text_file(a->spec);
            if (io::is_grey_box_spec(spec_text)) return learn_grey_box(*a, spec_text);
            io::LearnSpec spec = io::parse_learn_spec(spec_text, a->spec);
            const Record record = io::read_record(a->record, a->columns, spec.columns);
            io::check_record_fits(record, a->record, *spec.base, a->spec + " (base)");
            if (!record.y.array().isFinite().any())
              throw InvalidInput(a->record +
                                 ": no observed output (every y is missing); learn needs measurements");
            if (a->resume && a->checkpoint.empty()) throw InvalidInput("--resume needs --checkpoint");
            io::check_horizon(spec.options.mhe.horizon, record, a->spec);
            io::LearnSetup setup = io::prepare_learn(spec, record, a->spec);
            for (const std::string& note : setup.notes) std::fprintf(stderr, "identify: %s\n", note.c_str());
            LearnerOptions& options = setup.options;
            const ModelParametrization& param = setup.param;
            if (a->batch > 0) options.batch = a->batch;
            if (a->threads > 0) options.threads = a->threads;
            if (a->budget > 0) options.budget = a->budget;
            if (!a->seed.empty()) options.seed = parse_seed(a->seed, "--seed");
            options.checkpoint = a->checkpoint;
            options.resume = a->resume;
            if (!options.checkpoint.empty())
              io::claim_output(options.checkpoint, "--checkpoint", io::OutputKind::appended);
            io::claim_output(a->output, "-o");

            io::warn_extreme_values(record, a->record);
            // Library messages about the settings ("learner: ...") concern the spec and the options.
            auto with_spec = [&](const InvalidInput& e) {
              const std::string what = e.what();
              return what.rfind("learner:", 0) == 0
                         ? InvalidInput(a->spec + " (or --batch/--threads/--budget/--seed): " + what)
                         : e;
            };
            std::unique_ptr<BomheLearner> learner;
            try {
              learner = std::make_unique<BomheLearner>(param, options);
            } catch (const InvalidInput& e) {
              throw with_spec(e);
            }
            LearnResult result;
            try {
              result = learn_with_progress(*learner, record, a->quiet);
            } catch (const InvalidInput& e) {
              throw with_spec(e);
            }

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
