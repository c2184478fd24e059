// bomhe validate: how well a model file explains a record it was not learned on (docs/conventions.md,
// "Identification and validation"): fit %, simulation and one-step RMS, innovation whiteness,
// input–innovation correlation, log-likelihood.
#include <iostream>
#include <memory>
#include <optional>

#include "bomhe/engine/model_validation.hpp"
#include "commands.hpp"
#include "initial_condition.hpp"
#include "io/atomic_file.hpp"
#include "io/plot.hpp"
#include "io/record_csv.hpp"
#include "io/run_files.hpp"
#include "io/validate_job.hpp"
#include "support.hpp"

namespace bomhe::cli {

namespace {
struct ValidateArgs {
  std::string record, model, json, figures, columns;
  InitialOptions initial;
  int lags = 25;
};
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
        io::ValidateJob job;
        job.record = a->record;
        job.columns = a->columns;
        job.model = a->model;
        job.initial = a->initial;
        job.lags = a->lags;
        std::optional<OutputDirectory> figures;
        const io::ValidateJobResult r = io::run_validate_job(job, [&] {
          if (!a->json.empty()) io::claim_output(a->json, "--json");
          if (!a->figures.empty()) {
            figures.emplace(a->figures, "--figures");
            io::claim_figure(a->figures + "/validation", "--figures");
          }
        });
        const Record& record = r.record;
        const ValidationResult& v = r.validation;
        std::cout << r.report;
        if (!a->json.empty()) {
          io::write_output(a->json, io::validation_file(r));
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
