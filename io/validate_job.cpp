#include "io/validate_job.hpp"

#include <sstream>

#include "io/json_fields.hpp"
#include "io/record_checks.hpp"
#include "io/record_csv.hpp"

namespace bomhe::io {

namespace {
nlohmann::json validation_json(const ValidationResult& v, const InitialCondition& ic,
                               const std::string& record, const std::string& model) {
  nlohmann::json j;
  j["format"] = "bomhe-validation";
  j["record"] = record;
  j["model"] = model;
  j["fit_percent"] = to_json(v.fit_percent);
  j["one_step_rms"] = to_json(v.one_step_rms);
  j["simulation_rms"] = to_json(v.simulation_rms);
  j["whiteness_fraction_inside"] = to_json(v.whiteness_fraction_inside);
  j["cross_correlation_fraction_inside"] = to_json(v.cross_correlation_fraction_inside);
  j["log_likelihood"] = v.log_likelihood;
  j["innovation_samples"] = v.innovation_samples;
  j["diffuse_samples"] = v.diffuse_samples;
  j["parameters"] = v.parameters;
  j["observations"] = v.observations;
  j["aic"] = v.aic;
  j["bic"] = v.bic;
  j["band"] = v.band;
  j["lags"] = v.autocorrelation.cols();
  j["autocorrelation"] = to_json(v.autocorrelation);
  j["cross_correlation"] = to_json(v.cross_correlation);
  j["x0_simulation"] = to_json(v.x0_simulation);
  j["x0_predictor"] = to_json(v.x0_predictor);
  j["P0_diffuse"] = ic.P0_diffuse;
  return j;
}
}  // namespace

ValidateJobResult run_validate_job(const ValidateJob& job, const std::function<void()>& before_compute) {
  ValidateJobResult out;
  out.record = read_record(job.record, job.columns);
  const Record& record = out.record;
  const AnyModelFile m = job.model_text.empty() ? read_any_model_json(job.model)
                                                : parse_any_model_json(job.model_text, job.model);
  check_record_fits(record, job.record, *m.model, job.model);
  if (job.lags >= record.samples())
    throw InvalidInput("--lags: " + std::to_string(job.lags) + " is not shorter than the record (" +
                       std::to_string(record.samples()) + " samples)");
  // A nonlinear model's x0 is not estimated: "estimate" (the default) is then the model file's.
  InitialOptions initial = job.initial;
  const bool prior_x0 = !m.linear && initial.x0 == "estimate";
  if (prior_x0) initial.x0 = "model";
  out.initial = resolve_initial_condition(initial, m.model->nx(), m.mhe, m.P0_diffuse, record, job.model);
  if (before_compute) before_compute();
  ValidationOptions opt{m.mhe.Q,        m.mhe.R,  out.initial.P0, out.initial.P0_diffuse,
                        out.initial.x0, job.lags, m.parameters,   m.K};
  out.validation = validate_model(*m.model, record, opt);
  std::string initial_text = out.initial.describe();  // "x0 given, P0 ..."
  if (prior_x0) initial_text.replace(0, 8, "x0 the model file's (a nonlinear model's is not estimated)");
  std::ostringstream report;
  report << "validate " << job.model << " on " << job.record << " (" << record.samples() << " samples; "
         << initial_text << ")\n"
         << out.validation.report();
  out.report = report.str();
  out.json = validation_json(out.validation, out.initial, job.record, job.model);
  return out;
}

std::string validation_file(const ValidateJobResult& result) { return result.json.dump(2) + "\n"; }

}  // namespace bomhe::io
