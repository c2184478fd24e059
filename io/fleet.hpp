#pragma once
// A fleet: one learn + validate per row of a manifest (docs/scale-out.md). The manifest is a CSV with
// a header naming the columns `name,record,spec` and optionally `columns` (the --columns text, quoted
// when it holds commas) and `validation` (a record to validate on; default the learning record);
// paths are relative to the manifest's folder. For row <name> the output folder DIR receives
//   <name>.json             the learn result, the file `bomhe learn -o` writes
//   <name>.validation.json  the metrics, the file `bomhe validate --json` writes (linear results only)
//   <name>.status.json      status, message, objective, seconds, fit, RMS, warnings, the content hash
//                           of everything the row read, and the files it read: written last, so a
//                           row is complete exactly when it holds "ok" and the hash of today's inputs
// and at the end summary.csv and summary.json (one entry per row, manifest order), and fleet.json
// (the row names), from which `--merge` writes the summary of a fleet run in shards.
//
// A row that fails (bad record or spec, a numerical failure) gets status "failed" and its message;
// the others run on. A second run skips the complete rows, so a killed fleet resumes. Every file is
// replaced atomically (io/atomic_file.hpp).

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace bomhe::io {

struct FleetRow {
  std::string name;
  std::string record, spec, columns, validation;  // paths resolved against the manifest's folder
  int line = 0;                                   // in the manifest
};

struct FleetManifest {
  std::string path;
  std::vector<FleetRow> rows;
};

// InvalidInput naming the manifest and line: missing columns, an empty field, a name that is not a
// file name ([A-Za-z0-9._-], not starting with '.', not "summary" or "fleet") or is repeated.
FleetManifest read_fleet_manifest(const std::string& path);

struct FleetOptions {
  int threads = 0;                    // per row (0: the spec's); never changes a result
  int batch = 0, budget = 0;          // overrides for every row (0: the spec's)
  std::optional<std::uint64_t> seed;  // override for every row
  int shard = 0, shards = 1;          // this run takes rows i with i mod shards == shard
  bool quiet = false;                 // no progress lines
  std::string version;                // bomhe's, written into the results and the hash
};

// What runs the pending rows: `order` on this process or on several, work(i) the row's outcome,
// done(i, outcome) on the process that writes. Empty: one process, in order.
using FleetScheduler =
    std::function<void(const std::vector<int>& order, const std::function<std::string(int)>& work,
                       const std::function<void(int, std::string&&)>& done)>;

struct FleetSummary {
  nlohmann::json rows = nlohmann::json::array();  // summary.json's "rows"
  int ok = 0, failed = 0, missing = 0, skipped = 0;
};

// Runs the fleet (the rows of this shard). `writer` false: a process that only runs rows handed to
// it (a rank of `mpirun` other than 0); it returns an empty summary. The summary files are written
// unless the run is one shard of several.
FleetSummary run_fleet(const std::string& manifest, const std::string& out, const FleetOptions& options,
                       const FleetScheduler& scheduler = {}, bool writer = true);

// summary.csv and summary.json of DIR from its fleet.json and status files (rows never run are
// "missing"); InvalidInput when DIR holds no fleet.json.
FleetSummary merge_fleet(const std::string& out);

// One row, as run_fleet runs it: the outcome as text (the status fields and both files' contents).
// Bad input and numerical failures become status "failed"; nothing is written.
std::string run_fleet_row(const FleetRow& row, const std::string& out, const FleetOptions& options);

}  // namespace bomhe::io
