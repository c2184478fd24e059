// bomhe simulate: a seeded run of a reference system (SPEC §6) to a CSV record, or of a model file on
// the inputs of a given record (--model --record).
#include <iostream>
#include <memory>

#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "commands.hpp"
#include "io/atomic_file.hpp"
#include "io/model_json.hpp"
#include "io/record_csv.hpp"
#include "support.hpp"

namespace bomhe::cli {

namespace {
struct SimulateArgs {
  std::string system = "leak";
  std::uint64_t seed = 1;
  int steps = -1;
  std::string output, model_output;
  std::string model, record;  // a model file on a record's inputs
  bool noise = false;
};

// The model file on the record's inputs from the model file's x0: noise-free, or with w ~ N(0, Q) and
// v ~ N(0, R) drawn from Rng(seed) in simulate()'s documented order.
int simulate_model_file(const SimulateArgs& a) {
  const io::ModelFile m = io::read_model_json(a.model);
  const Record inputs = io::read_record_csv(a.record);
  if (inputs.nu() != m.model->nu())
    throw InvalidInput(a.record + " has " + std::to_string(inputs.nu()) + " input columns (u1..), but " +
                       a.model + " has " + std::to_string(m.model->nu()) + " inputs (columns of B)");
  io::check_writable(a.output);
  const int nx = m.model->nx(), ny = m.model->ny();
  const Mat Q = a.noise ? m.mhe.Q : Mat::Zero(nx, nx), R = a.noise ? m.mhe.R : Mat::Zero(ny, ny);
  const Mat u = m.model->nu() > 0 ? inputs.u : Mat(0, inputs.samples());
  Record out = simulate(*m.model, u, m.mhe.x0.size() ? m.mhe.x0 : Vec::Zero(nx), Q, R, a.seed);
  out.t = inputs.t;
  io::write_file_atomically(a.output, io::format_record_csv(out));
  std::cout << "simulated " << a.model << " on the inputs of " << a.record << " ("
            << (a.noise ? "noise from Q, R, seed " + std::to_string(a.seed) : std::string("no noise"))
            << "): " << out.samples() << " samples -> " << a.output << "\n";
  return 0;
}
}  // namespace

Command add_simulate(CLI::App& parent) {
  auto a = std::make_shared<SimulateArgs>();
  CLI::App* app =
      parent.add_subcommand("simulate", "Simulate a reference system to a CSV record (t,u..,y..,x..)");
  CLI::Option* system = app->add_option("--system", a->system, "Reference system")
                            ->check(CLI::IsMember(reference_system_names()))
                            ->capture_default_str();
  CLI::Option* model =
      app->add_option("--model", a->model, "Model file to simulate on the inputs of --record");
  CLI::Option* record = app->add_option("--record", a->record, "Record whose t and u columns drive --model");
  CLI::Option* noise = app->add_flag("--noise", a->noise, "With --model: add noise drawn from its Q and R");
  model->needs(record)->excludes(system);
  record->needs(model);
  noise->needs(model);
  app->add_option("--seed", a->seed, "Seed of the noise (same seed, same record)")->capture_default_str();
  app->add_option("--steps", a->steps, "Number of steps T (default: the system's)")
      ->check(CLI::Range(1, 10000000));
  app->add_option("-o,--output", a->output, "Record file to write")->required();
  app->add_option(
      "--model-out", a->model_output,
      "Also write the true linear model with the estimator's weights (JSON, for `bomhe estimate`)");

  return {app, [a]() {
            if (!a->model.empty()) {
              if (!a->model_output.empty()) throw InvalidInput("--model-out: only with --system");
              if (a->steps >= 0) throw InvalidInput("--steps: with --model the record sets the length");
              return simulate_model_file(*a);
            }
            const ReferenceSystem sys = reference_system(a->system);
            if (!a->model_output.empty() && !sys.linear)
              throw InvalidInput("--model-out: the " + sys.name +
                                 " system is not linear, so it has no model file");
            io::check_writable(a->output);
            if (!a->model_output.empty()) io::check_writable(a->model_output);
            const Record record = simulate(sys, a->seed, a->steps);
            const std::string csv = io::format_record_csv(record);
            std::string model_json;
            if (!a->model_output.empty())
              model_json = io::model_to_json(*sys.linear, estimator_options(sys)).dump(2) + "\n";
            io::write_file_atomically(a->output, csv);
            if (!model_json.empty()) io::write_file_atomically(a->model_output, model_json);
            std::cout << "simulated " << sys.name << " (seed " << a->seed << "): " << record.samples()
                      << " samples -> " << a->output
                      << (model_json.empty() ? "" : ", model -> " + a->model_output) << "\n";
            return 0;
          }};
}

}  // namespace bomhe::cli
