// bomhe learn: BOMHE (the paper's Algorithm 1) over a record, with progress, checkpoint and resume;
// linear and grey-box ("system") specs alike (the run itself is io/learn_job.hpp). Under
// `mpirun -n K` every rank runs the same program and the evaluations are shared over the ranks
// (apps/ranks.hpp); rank 0 alone shows progress and writes the checkpoint and the result.
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "io/atomic_file.hpp"
#include "io/learn_job.hpp"
#include "progress.hpp"
#include "ranks.hpp"
#include "support.hpp"

namespace bomhe::cli {

namespace {
struct LearnArgs {
  std::string record, spec, output, checkpoint, columns;
  bool resume = false, quiet = false;
  int batch = 0, threads = 0, budget = 0;
  std::string seed;
};
}  // namespace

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
                  "Evaluations at once (default: the spec's; never changes the result; under mpirun the "
                  "ranks run them)")
      ->check(CLI::Range(1, kMaxThreads));
  app->add_option("--budget", a->budget, "BO evaluations (default: the spec's)")
      ->check(CLI::Range(1, 100000));
  app->add_option("--seed", a->seed, "Seed, 0..2^64-1 (default: the spec's)")->type_name(kSeedType);
  app->add_flag("-q,--quiet", a->quiet, "No progress output");

  return {app, [a]() {
            Ranks& world = ranks();
            const bool writer = world.rank() == 0;
            io::LearnJob job;
            job.record = a->record;
            job.spec = a->spec;
            job.columns = a->columns;
            job.batch = a->batch;
            job.threads = a->threads;
            job.budget = a->budget;
            if (!a->seed.empty()) job.seed = parse_seed(a->seed, "--seed");
            job.checkpoint = a->checkpoint;
            job.resume = a->resume;
            job.output = a->output;
            job.executor = world.executor();
            job.write_checkpoint = writer;
            job.version = BOMHE_VERSION;
            io::LearnJobHooks hooks;
            const bool quiet = a->quiet || !writer;
            hooks.run = [quiet](BomheLearner& l, const Record& r) {
              return learn_with_progress(l, r, quiet);
            };
            hooks.run_grey_box = [quiet](GreyBoxLearner& l, const Record& r) {
              return learn_with_progress(l, r, quiet);
            };
            if (!writer) hooks.note = [](const std::string&) {};  // rank 0 prints them
            const io::LearnJobResult result = io::run_learn_job(job, hooks);
            if (!writer) return 0;
            io::write_file_atomically(a->output, result.file);
            std::cout << result.report << "result -> " << a->output << "\n";
            return 0;
          }};
}

}  // namespace bomhe::cli
