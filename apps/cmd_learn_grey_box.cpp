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
  const std::shared_ptr<const Model> nominal = spec.family.model(spec.family.nominal);
  io::check_record_fits(record, a.record, *nominal,
                        a.spec + (spec.symbolic ? " (model " : " (system ") + spec.system + ")");
  if (!record.y.array().isFinite().any())
    throw InvalidInput(a.record + ": no observed output (every y is missing); learn needs measurements");
  if (a.resume && a.checkpoint.empty()) throw InvalidInput("--resume needs --checkpoint");
  GreyBoxOptions options = spec.options;
  io::check_horizon(options.mhe.horizon, record, a.spec);
  for (std::size_t p = 0; p < options.initial_theta.size(); ++p)
    for (std::size_t i = 0;
         i < spec.free.size() && i < static_cast<std::size_t>(options.initial_theta[p].size()); ++i) {
      const double v = options.initial_theta[p][static_cast<Eigen::Index>(i)];
      if (!(v >= spec.free[i].lo && v <= spec.free[i].hi))
        throw io::FileError(a.spec, 0, "initial_theta[" + std::to_string(p) + "][" + std::to_string(i) + "]",
                            spec.free[i].name + " = " + io::format_number(v) + " lies outside its box [" +
                                io::format_number(spec.free[i].lo) + ", " +
                                io::format_number(spec.free[i].hi) + "]");
    }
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
  if (record.has_truth() && record.x.rows() == nominal->nx()) {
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
