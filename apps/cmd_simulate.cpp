// bomhe simulate: a seeded run of a reference system (SPEC §6) to a CSV record.
#include <iostream>
#include <memory>

#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "commands.hpp"
#include "io/atomic_file.hpp"
#include "io/model_json.hpp"
#include "io/record_csv.hpp"
#include "io/run_files.hpp"
#include "support.hpp"

namespace bomhe::cli {

namespace {
struct SimulateArgs {
  std::string system = "leak";
  std::string seed = "1";
  int steps = -1;
  std::string output, model_output;
};
}  // namespace

Command add_simulate(CLI::App& parent) {
  auto a = std::make_shared<SimulateArgs>();
  CLI::App* app =
      parent.add_subcommand("simulate", "Simulate a reference system to a CSV record (t,u..,y..,x..)");
  app->add_option("--system", a->system, "Reference system")
      ->check(CLI::IsMember(reference_system_names()))
      ->capture_default_str();
  app->add_option("--seed", a->seed, "Seed of the noise, 0..2^64-1 (same seed, same record)")
      ->type_name(kSeedType)
      ->capture_default_str();
  app->add_option("--steps", a->steps, "Number of steps T (default: the system's)")
      ->check(CLI::Range(1, 10000000));
  app->add_option("-o,--output", a->output, "Record file to write")->required();
  app->add_option(
      "--model-out", a->model_output,
      "Also write the true linear model with the estimator's weights (JSON, for `bomhe estimate`)");

  return {app, [a]() {
            const ReferenceSystem sys = reference_system(a->system);
            if (!a->model_output.empty() && !sys.linear)
              throw InvalidInput("--model-out: the " + sys.name +
                                 " system is not linear, so it has no model file");
            io::claim_output(a->output, "-o");
            if (!a->model_output.empty()) io::claim_output(a->model_output, "--model-out");
            const std::uint64_t seed = parse_seed(a->seed, "--seed");
            const Record record = simulate(sys, seed, a->steps);
            const std::string csv = io::format_record_csv(record);
            std::string model_json;
            if (!a->model_output.empty())
              model_json = io::model_to_json(*sys.linear, estimator_options(sys)).dump(2) + "\n";
            io::write_output(a->output, csv);
            if (!model_json.empty()) io::write_output(a->model_output, model_json);
            std::cout << "simulated " << sys.name << " (seed " << seed << "): " << record.samples()
                      << " samples -> " << a->output
                      << (model_json.empty() ? "" : ", model -> " + a->model_output) << "\n";
            return 0;
          }};
}

}  // namespace bomhe::cli
