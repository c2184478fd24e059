// bomhe learn, grey-box form: the free constants of a built-in system or of a symbolic model file by
// BO + BOBYQA over nonlinear MHE passes, with their standard deviations from the curvature of J and a
// warning for each constant the record determines poorly.
#include "cmd_learn_grey_box.hpp"

#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>

#include "bomhe/engine/grey_box_learner.hpp"
#include "io/atomic_file.hpp"
#include "io/file_error.hpp"
#include "io/learn_spec.hpp"
#include "io/number_format.hpp"
#include "io/result_json.hpp"
#include "io/run_files.hpp"
#include "progress.hpp"
#include "support.hpp"

namespace bomhe::cli {

int learn_grey_box(const LearnArgs& a, const std::string& spec_text) {
  io::GreyBoxSpec spec = io::parse_grey_box_spec(spec_text, a.spec);
  const Record record = io::read_record(a.record, a.columns, spec.columns);
  io::check_grey_box_learn(spec, record, a.record, a.spec);
  if (a.resume && a.checkpoint.empty()) throw InvalidInput("--resume needs --checkpoint");
  GreyBoxOptions options = spec.options;
  if (a.batch > 0) options.batch = a.batch;
  if (a.threads > 0) options.threads = a.threads;
  if (a.budget > 0) options.budget = a.budget;
  if (!a.seed.empty()) options.seed = parse_seed(a.seed, "--seed");
  options.checkpoint = a.checkpoint;
  options.resume = a.resume;
  if (!options.checkpoint.empty())
    io::claim_output(options.checkpoint, "--checkpoint", io::OutputKind::appended);
  io::claim_output(a.output, "-o");
  io::warn_extreme_values(record, a.record);

  // Library messages about the settings concern the spec and the options.
  auto with_spec = [&](const InvalidInput& e) {
    const std::string what = e.what();
    return what.rfind("grey-box", 0) == 0
               ? InvalidInput(a.spec + " (or --batch/--threads/--budget/--seed): " + what)
               : e;
  };
  std::unique_ptr<GreyBoxLearner> learner;
  GreyBoxResult result;
  try {
    learner = std::make_unique<GreyBoxLearner>(spec.parametrization(), options);
    result = learn_with_progress(*learner, record, a.quiet);
  } catch (const InvalidInput& e) {
    throw with_spec(e);
  }

  std::optional<io::GreyBoxMetrics> metrics;
  if (record.has_truth() && record.x.rows() == result.model->nx()) {
    io::GreyBoxMetrics m;
    m.mae_states = spec.mae_states;
    m.mae = mean_absolute_error(record.x, result.estimates.x_hat, spec.mae_states);
    m.rmse = root_mean_square_error(record.x, result.estimates.x_hat, spec.mae_states);
    metrics = m;
  }
  io::write_grey_box_result(a.output, result, learner->parametrization(), options, record, metrics,
                            BOMHE_VERSION);
  std::cout << result.full_report();
  for (const GreyBoxWarning& w : result.warnings)
    std::cerr << "warning: " << w.message << "\n  " << w.advice << "\n";
  if (metrics) std::printf("MAE %.6g  RMSE %.6g\n", metrics->mae, metrics->rmse);
  std::cout << "result -> " << a.output << "\n";
  return 0;
}

}  // namespace bomhe::cli
