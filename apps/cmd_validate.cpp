// bomhe validate: how well a model file explains a record it was not learned on (SPEC §8): fit %,
// simulation and one-step RMS, innovation whiteness, input–innovation correlation, log-likelihood.
#include <iostream>
#include <memory>
#include <optional>

#include "bomhe/engine/model_validation.hpp"
#include "commands.hpp"
#include "initial_condition.hpp"
#include "io/atomic_file.hpp"
#include "io/json_fields.hpp"
#include "io/model_json.hpp"
#include "io/plot.hpp"
#include "io/record_csv.hpp"
#include "io/run_files.hpp"
#include "support.hpp"

namespace bomhe::cli {

namespace {
struct ValidateArgs {
  std::string record, model, json, figures, columns;
  InitialOptions initial;
  int lags = 25;
};

nlohmann::json validation_json(const ValidationResult& v, const InitialCondition& ic,
                               const std::string& record, const std::string& model) {
  nlohmann::json j;
  j["format"] = "bomhe-validation";
  j["record"] = record;
  j["model"] = model;
  j["fit_percent"] = io::to_json(v.fit_percent);
  j["one_step_rms"] = io::to_json(v.one_step_rms);
  j["simulation_rms"] = io::to_json(v.simulation_rms);
  j["whiteness_fraction_inside"] = io::to_json(v.whiteness_fraction_inside);
  j["cross_correlation_fraction_inside"] = io::to_json(v.cross_correlation_fraction_inside);
  j["log_likelihood"] = v.log_likelihood;
  j["innovation_samples"] = v.innovation_samples;
  j["diffuse_samples"] = v.diffuse_samples;
  j["parameters"] = v.parameters;
  j["observations"] = v.observations;
  j["aic"] = v.aic;
  j["bic"] = v.bic;
  j["band"] = v.band;
  j["lags"] = v.autocorrelation.cols();
  j["autocorrelation"] = io::to_json(v.autocorrelation);
  j["cross_correlation"] = io::to_json(v.cross_correlation);
  j["x0_simulation"] = io::to_json(v.x0_simulation);
  j["x0_predictor"] = io::to_json(v.x0_predictor);
  j["P0_diffuse"] = ic.P0_diffuse;
  return j;
}
}  // namespace

Command add_validate(CLI::App& parent) {
  auto a = std::make_shared<ValidateArgs>();
  CLI::App* app = parent.add_subcommand(
      "validate",
      "Validate a model on a record: fit %, one-step and simulation RMS, whiteness, log-likelihood");
  app->add_option("--record", a->record, "CSV record (t,u1..,y1..)")->required();
  app->add_option("--model", a->model, "Model file (JSON), or a `bomhe learn` result")->required();
  app->add_option("--columns", a->columns,
                  "Record columns by role, e.g. t=t_s,u=u_V,y=y_V (repeat u=, y=, x=)");
  add_initial_options(app, a->initial);
  app->add_option("--lags", a->lags, "Lags of the whiteness and cross-correlation tests")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  app->add_option("--json", a->json, "Also write the metrics as JSON");
  app->add_option("--figures", a->figures, "Directory for the figures (measured / simulated / one-step)");

  return {
      app, [a]() {
        const Record record = io::read_record(a->record, a->columns);
        const io::AnyModelFile m = io::read_any_model_json(a->model);
        io::check_record_fits(record, a->record, *m.model, a->model);
        if (a->lags >= record.samples())
          throw InvalidInput("--lags: " + std::to_string(a->lags) + " is not shorter than the record (" +
                             std::to_string(record.samples()) + " samples)");
        // A nonlinear model's x0 is not estimated: "estimate" (the default) is then the model file's.
        InitialOptions initial = a->initial;
        const bool prior_x0 = !m.linear && initial.x0 == "estimate";
        if (prior_x0) initial.x0 = "model";
        const InitialCondition ic =
            resolve_initial_condition(initial, m.model->nx(), m.mhe, m.P0_diffuse, record, a->model);
        if (!a->json.empty()) io::claim_output(a->json, "--json");
        std::optional<OutputDirectory> figures;
        if (!a->figures.empty()) {
          figures.emplace(a->figures, "--figures");
          io::claim_figure(a->figures + "/validation", "--figures");
        }

        ValidationOptions opt{m.mhe.Q, m.mhe.R, ic.P0, ic.P0_diffuse, ic.x0, a->lags, m.parameters, m.K};
        const ValidationResult v = validate_model(*m.model, record, opt);
        std::string initial_text = ic.describe();  // "x0 given, P0 ..."
        if (prior_x0)
          initial_text.replace(0, 8, "x0 the model file's (a nonlinear model's is not estimated)");
        std::cout << "validate " << a->model << " on " << a->record << " (" << record.samples()
                  << " samples; " << initial_text << ")\n"
                  << v.report();
        if (!a->json.empty()) {
          io::write_output(a->json, validation_json(v, ic, a->record, a->model).dump(2) + "\n");
          std::cout << "metrics -> " << a->json << "\n";
        }
        if (figures) {
          figures->keep();
          io::TrajectoryFigure fig;
          fig.title = "validation: " + a->model + " on " + a->record;
          fig.t = record.times();
          fig.y = record.y;
          fig.C = Mat::Identity(record.ny(), record.ny());
          fig.variable = "y";
          fig.estimates = {{"simulated (free run)", v.y_simulated}, {"one-step prediction", v.y_one_step}};
          try {
            const auto files = io::plot_trajectories(fig, a->figures + "/validation");
            std::cout << "figures:";
            for (const auto& f : files) std::cout << " " << f;
            std::cout << "\n";
          } catch (const io::PlotError& e) {
            std::cerr << "bomhe: warning: no figures: " << e.what() << "\n";
          }
        }
        return 0;
      }};
}

}  // namespace bomhe::cli
