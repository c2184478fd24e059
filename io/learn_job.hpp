#pragma once
// One `bomhe learn` run as a function: the inputs (record, spec, overrides) in, the result file's
// content and the report out. `bomhe learn` (apps/cmd_learn.cpp) writes the content to -o; a fleet
// row (io/fleet.hpp) writes it to DIR/<name>.json, so both are the same file for the same inputs.
// Linear and grey-box specs ("system": ...) alike; the steps and the checks are `bomhe learn`'s.

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bomhe/engine/bomhe_learner.hpp"
#include "bomhe/engine/grey_box_learner.hpp"
#include "bomhe/solvers/bo/executor.hpp"

namespace bomhe::io {

struct LearnJob {
  std::string record, spec, columns;       // paths as given; columns: the --columns text ("" none)
  int batch = 0, threads = 0, budget = 0;  // 0: the spec's
  std::optional<std::uint64_t> seed;       // empty: the spec's
  std::string checkpoint;                  // "" none
  bool resume = false;
  // Claimed (io/run_files.hpp) after the inputs are read and before the computation; "" none.
  std::string output, output_option = "-o";
  // Where the evaluations run (empty: `threads` threads); with write_checkpoint false the checkpoint
  // is only read (resume) and no output is claimed: the ranks of an SPMD run other than the writer.
  std::shared_ptr<Executor> executor;
  bool write_checkpoint = true;
  std::string version;  // written into the result file
};

// How a job runs its learner and where its notes go; each empty member has a default: learn()
// without progress, notes and warnings on stderr as `bomhe learn` prints them.
struct LearnJobHooks {
  std::function<LearnResult(BomheLearner&, const Record&)> run;
  std::function<GreyBoxResult(GreyBoxLearner&, const Record&)> run_grey_box;
  std::function<void(const std::string& line)> note;  // "identify: ..." and "bomhe: warning: ..."
};

struct LearnJobResult {
  std::string file;       // the result file (JSON), as `bomhe learn -o` writes it
  std::string report;     // what `bomhe learn` prints on stdout before "result -> <file>"
  std::string objective;  // "mhe-cost" or "likelihood"
  double value = 0.0;     // the final objective value (NaN when no evaluation was finite)
  bool grey_box = false;
};

// Throws InvalidInput (naming the file, field or override) on bad input, before any computation.
LearnJobResult run_learn_job(const LearnJob& job, const LearnJobHooks& hooks = {});

}  // namespace bomhe::io
