// bomhe simulate: a seeded run of a reference system (SPEC §6) to a CSV record, or of a model file on
// the inputs of a given record (--model --record).
#include <algorithm>
#include <iostream>
#include <memory>

#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "commands.hpp"
#include "io/atomic_file.hpp"
#include "io/model_json.hpp"
#include "io/record_csv.hpp"
#include "io/record_mat.hpp"
#include "io/run_files.hpp"
#include "support.hpp"

namespace bomhe::cli {

namespace {
struct SimulateArgs {
  std::string system = "leak";
  std::string seed = "1";
  int steps = -1;
  std::string output, model_output;
  std::string model, record;  // a model file on a record's inputs
  std::string columns;        // --columns for --record
  bool noise = false;
};

// The inputs of a record for --model: the record (or the --columns map) may have no output column
// at all (only t and u); the reader's checks and messages are those of any record.
Record read_inputs(const std::string& path, const std::string& columns) {
  const io::ColumnMap map =
      columns.empty() ? io::ColumnMap() : io::parse_column_map(columns, "--columns", io::Outputs::optional);
  Record r = io::read_record_file(path, map, io::Outputs::optional);  // CSV or MATLAB .mat
  r.y = Mat(0, r.samples());  // the model's outputs are simulated; measured ones are ignored
  const std::string warning = io::irregular_time_warning(r, path);
  if (!warning.empty()) std::cerr << warning << "\n";
  return r;
}

// The model file on the record's inputs from the model file's x0: noise-free, or with w ~ N(0, Q) and
// v ~ N(0, R) drawn from Rng(seed) in simulate()'s documented order.
int simulate_model_file(const SimulateArgs& a) {
  const io::AnyModelFile m = io::read_any_model_json(a.model);
  const Record inputs = read_inputs(a.record, a.columns);
  if (inputs.nu() != m.model->nu())
    throw InvalidInput(a.record + " has " + std::to_string(inputs.nu()) + " input columns (u1..), but " +
                       a.model + " has " + std::to_string(m.model->nu()) +
                       (m.linear ? " inputs (columns of B)" : " inputs"));
  io::claim_output(a.output, "-o");
  const std::uint64_t seed = parse_seed(a.seed, "--seed");
  const int nx = m.model->nx(), ny = m.model->ny();
  const Mat Q = a.noise ? m.mhe.Q : Mat::Zero(nx, nx), R = a.noise ? m.mhe.R : Mat::Zero(ny, ny);
  const Mat u = m.model->nu() > 0 ? inputs.u : Mat(0, inputs.samples());
  Record out = simulate(*m.model, u, m.mhe.x0.size() ? m.mhe.x0 : Vec::Zero(nx), Q, R, seed);
  out.t = inputs.t;
  io::write_output(a.output, io::format_record_csv(out));
  std::cout << "simulated " << a.model << " on the inputs of " << a.record << " ("
            << (a.noise ? "noise from Q, R, seed " + std::to_string(seed) : std::string("no noise"))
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
  CLI::Option* record =
      app->add_option("--record", a->record, "Record (CSV or MATLAB .mat) whose t and u drive --model");
  CLI::Option* columns = app->add_option(
      "--columns", a->columns, "With --record: its columns by role, e.g. t=t_s,u=u_V (y not needed)");
  columns->needs(record);
  CLI::Option* noise = app->add_flag("--noise", a->noise, "With --model: add noise drawn from its Q and R");
  model->needs(record)->excludes(system);
  record->needs(model);
  noise->needs(model);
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
            if (!a->model.empty()) {
              if (!a->model_output.empty()) throw InvalidInput("--model-out: only with --system");
              if (a->steps >= 0) throw InvalidInput("--steps: with --model the record sets the length");
              return simulate_model_file(*a);
            }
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
