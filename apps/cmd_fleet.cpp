// bomhe fleet: learn + validate for every row of a manifest (io/fleet.hpp, docs/scale-out.md), with
// resume, per-row failure and a summary. Under `mpirun -n K` the rows are shared over the ranks
// (longest first, each to the next free rank; rank 0 works too and writes every file); --shard i/K
// takes a deterministic share for clusters without an MPI launch, --merge DIR writes their summary.
#include <cstdio>
#include <iostream>
#include <memory>

#include "bomhe/engine/learner_options.hpp"
#include "commands.hpp"
#include "io/fleet.hpp"
#include "ranks.hpp"
#include "support.hpp"

namespace bomhe::cli {

namespace {
struct FleetArgs {
  std::string manifest, out, shard, merge, seed;
  int threads = 0, batch = 0, budget = 0;
  bool quiet = false;
};

void parse_shard(const std::string& text, io::FleetOptions& o) {
  const auto slash = text.find('/');
  int i = 0, k = 0;
  char extra = 0;
  if (slash == std::string::npos || std::sscanf(text.c_str(), "%d/%d%c", &i, &k, &extra) != 2 || k < 1 ||
      i < 1 || i > k)
    throw InvalidInput("--shard: \"" + text + "\" is not i/K with 1 <= i <= K (e.g. 3/8)");
  o.shard = i - 1;
  o.shards = k;
}

int report(const io::FleetSummary& s, const std::string& out, bool summary_written) {
  const int total = s.ok + s.failed + s.missing;
  std::cout << "fleet: " << s.ok << " of " << total << " rows ok";
  if (s.failed) std::cout << ", " << s.failed << " failed";
  if (s.missing) std::cout << ", " << s.missing << " missing";
  if (s.skipped) std::cout << " (" << s.skipped << " complete from an earlier run)";
  std::cout << "\n";
  for (const auto& row : s.rows)
    if (row.value("status", "") != "ok")
      std::cout << "  " << row.value("name", "") << ": " << row.value("status", "") << ": "
                << row.value("message", "") << "\n";
  if (summary_written) std::cout << "summary -> " << out << "/summary.csv, " << out << "/summary.json\n";
  return s.failed || s.missing ? 1 : 0;
}
}  // namespace

Command add_fleet(CLI::App& parent) {
  auto a = std::make_shared<FleetArgs>();
  CLI::App* app = parent.add_subcommand(
      "fleet", "Learn and validate one estimator per manifest row (name,record,spec[,columns][,validation])");
  app->add_option("--manifest", a->manifest, "Manifest (CSV): name,record,spec[,columns][,validation]");
  app->add_option("--out", a->out,
                  "Output directory: <name>.json, <name>.validation.json, summary.csv/.json");
  app->add_option("--shard", a->shard, "Run only share i of K (i/K, 1-based): rows r with r mod K = i-1");
  app->add_option("--merge", a->merge, "Write the summary of DIR (after the shards ran) and nothing else");
  app->add_option("--threads", a->threads, "Evaluations at once within a row (never changes a result)")
      ->check(CLI::Range(1, kMaxThreads));
  app->add_option("--batch", a->batch, "Proposals per BO iteration for every row (default: each spec's)")
      ->check(CLI::Range(1, kMaxBatch));
  app->add_option("--budget", a->budget, "BO evaluations for every row (default: each spec's)")
      ->check(CLI::Range(1, 100000));
  app->add_option("--seed", a->seed, "Seed for every row (default: each spec's)")->type_name(kSeedType);
  app->add_flag("-q,--quiet", a->quiet, "No progress output");

  return {
      app, [a]() {
        Ranks& world = ranks();
        if (!a->merge.empty()) {
          if (!a->manifest.empty() || !a->out.empty() || !a->shard.empty())
            throw InvalidInput("--merge DIR takes no --manifest, --out or --shard");
          if (world.rank() != 0) return 0;
          return report(io::merge_fleet(a->merge), a->merge, true);
        }
        if (a->manifest.empty() || a->out.empty())
          throw InvalidInput("--manifest and --out are required (or --merge DIR)");
        io::FleetOptions o;
        if (!a->shard.empty()) parse_shard(a->shard, o);
        o.threads = a->threads;
        o.batch = a->batch;
        o.budget = a->budget;
        if (!a->seed.empty()) o.seed = parse_seed(a->seed, "--seed");
        o.quiet = a->quiet;
        o.version = BOMHE_VERSION;
        const bool writer = world.rank() == 0;
        const io::FleetSummary s = io::run_fleet(
            a->manifest, a->out, o,
            [&world](const std::vector<int>& order, const std::function<std::string(int)>& work,
                     const std::function<void(int, std::string&&)>& done) { world.share(order, work, done); },
            writer);
        if (!writer) return 0;
        return report(s, a->out, o.shards == 1);
      }};
}

}  // namespace bomhe::cli
