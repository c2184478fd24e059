#include "io/learn_job.hpp"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "bomhe/engine/model_validation.hpp"
#include "io/atomic_file.hpp"
#include "io/file_error.hpp"
#include "io/learn_spec.hpp"
#include "io/number_format.hpp"
#include "io/record_checks.hpp"
#include "io/record_csv.hpp"
#include "io/result_json.hpp"
#include "io/run_files.hpp"

namespace bomhe::io {

namespace {

void emit(const LearnJobHooks& hooks, const std::string& line) {
  if (hooks.note)
    hooks.note(line);
  else
    std::cerr << line << "\n";
}

void emit_warnings(const LearnJobHooks& hooks, const Record& record, const std::string& file) {
  std::stringstream lines(extreme_value_warning(record, file));
  for (std::string line; std::getline(lines, line);) emit(hooks, line);
}

// The overrides and the checkpoint settings every learner's options take the same way.
template <class Options>
void apply_overrides(const LearnJob& job, Options& options) {
  if (job.batch > 0) options.batch = job.batch;
  if (job.threads > 0) options.threads = job.threads;
  if (job.budget > 0) options.budget = job.budget;
  if (job.seed) options.seed = *job.seed;
  options.checkpoint = job.checkpoint;
  options.resume = job.resume;
  options.executor = job.executor;
  options.write_checkpoint = job.write_checkpoint;
}

void claim_outputs(const LearnJob& job) {
  if (!job.write_checkpoint) return;
  if (!job.checkpoint.empty()) claim_output(job.checkpoint, "--checkpoint", OutputKind::appended);
  if (!job.output.empty()) claim_output(job.output, job.output_option);
}

std::string format_mae_line(const char* format, double a, double b, double c, double d) {
  char line[256];
  std::snprintf(line, sizeof line, format, a, b, c, d);
  return line;
}

LearnJobResult run_grey_box_job(const LearnJob& job, const std::string& spec_text,
                                const LearnJobHooks& hooks) {
  GreyBoxSpec spec = parse_grey_box_spec(spec_text, job.spec);
  const Record record = read_record(job.record, job.columns, spec.columns);
  check_grey_box_learn(spec, record, job.record, job.spec);
  if (job.resume && job.checkpoint.empty()) throw InvalidInput("--resume needs --checkpoint");
  GreyBoxOptions options = spec.options;
  apply_overrides(job, options);
  claim_outputs(job);
  emit_warnings(hooks, record, job.record);

  // Library messages about the settings concern the spec and the options.
  auto with_spec = [&](const InvalidInput& e) {
    const std::string what = e.what();
    return what.rfind("grey-box", 0) == 0
               ? InvalidInput(job.spec + " (or --batch/--threads/--budget/--seed): " + what)
               : e;
  };
  std::unique_ptr<GreyBoxLearner> learner;
  GreyBoxResult result;
  try {
    learner = std::make_unique<GreyBoxLearner>(spec.parametrization(), options);
    result = hooks.run_grey_box ? hooks.run_grey_box(*learner, record) : learner->learn(record);
  } catch (const InvalidInput& e) {
    throw with_spec(e);
  }

  std::optional<GreyBoxMetrics> metrics;
  if (record.has_truth() && record.x.rows() == result.model->nx()) {
    GreyBoxMetrics m;
    m.mae_states = spec.mae_states;
    m.mae = mean_absolute_error(record.x, result.estimates.x_hat, spec.mae_states);
    m.rmse = root_mean_square_error(record.x, result.estimates.x_hat, spec.mae_states);
    metrics = m;
  }
  LearnJobResult out;
  out.grey_box = true;
  out.objective = options.objective == LearnObjective::likelihood ? "likelihood" : "mhe-cost";
  out.value = result.value;
  out.file =
      format_grey_box_result(result, learner->parametrization(), options, record, metrics, job.version);
  out.report = result.full_report();
  // A constant the record determines poorly: the warning and what would help, on stderr.
  for (const GreyBoxWarning& w : result.warnings) emit(hooks, "warning: " + w.message + "\n  " + w.advice);
  if (metrics) out.report += format_mae_line("MAE %.6g  RMSE %.6g\n", metrics->mae, metrics->rmse, 0, 0);
  return out;
}

}  // namespace

LearnJobResult run_learn_job(const LearnJob& job, const LearnJobHooks& hooks) {
  // A spec naming a built-in "system" is a grey-box spec (named free constants).
  const std::string spec_text = read_text_file(job.spec);
  if (is_grey_box_spec(spec_text)) return run_grey_box_job(job, spec_text, hooks);
  LearnSpec spec = parse_learn_spec(spec_text, job.spec);
  const Record record = read_record(job.record, job.columns, spec.columns);
  check_record_fits(record, job.record, *spec.base, job.spec + " (base)");
  if (!record.y.array().isFinite().any())
    throw InvalidInput(job.record + ": no observed output (every y is missing); learn needs measurements");
  if (job.resume && job.checkpoint.empty()) throw InvalidInput("--resume needs --checkpoint");
  check_horizon(spec.options.mhe.horizon, record, job.spec);
  LearnSetup setup = prepare_learn(spec, record, job.spec);
  for (const std::string& note : setup.notes) emit(hooks, "identify: " + note);
  LearnerOptions& options = setup.options;
  const ModelParametrization& param = setup.param;
  apply_overrides(job, options);
  claim_outputs(job);
  emit_warnings(hooks, record, job.record);

  // Library messages about the settings ("learner: ...") concern the spec and the options.
  auto with_spec = [&](const InvalidInput& e) {
    const std::string what = e.what();
    return what.rfind("learner:", 0) == 0
               ? InvalidInput(job.spec + " (or --batch/--threads/--budget/--seed): " + what)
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
    result = hooks.run ? hooks.run(*learner, record) : learner->learn(record);
  } catch (const InvalidInput& e) {
    throw with_spec(e);
  }

  std::vector<std::string> names;
  for (int i = 0; i < param.dimension(); ++i) names.push_back(param.describe(i));
  std::optional<LearnMetrics> metrics;
  if (record.has_truth() && record.x.rows() == spec.base->nx()) {
    LearnMetrics m;
    m.mae_states = spec.mae_states;
    m.mae = mean_absolute_error(record.x, result.estimates.x_hat, spec.mae_states);
    m.rmse = root_mean_square_error(record.x, result.estimates.x_hat, spec.mae_states);
    m.output_mae = output_mean_absolute_error(result.model->C(), record.x, result.estimates.x_hat);
    m.bo_mae = mean_absolute_error(record.x, result.bo_estimates.x_hat, spec.mae_states);
    metrics = m;
  }
  LearnJobResult out;
  out.objective = options.objective == LearnObjective::likelihood ? "likelihood" : "mhe-cost";
  out.value = result.value;
  out.file = format_learn_result(result, options, names, record, metrics, job.version);
  out.report = result.brief_report() + "\n";
  if (metrics)
    out.report += format_mae_line("MAE %.6g (BO phase %.6g)  RMSE %.6g  output MAE %.6g\n", metrics->mae,
                                  metrics->bo_mae, metrics->rmse, metrics->output_mae);
  return out;
}

}  // namespace bomhe::io
