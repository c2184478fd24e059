#pragma once
// The learner's checkpoint (SPEC §4, §7): one JSON object per line. The first line identifies the
// run (a fingerprint of the record, the parametrization and the options); every later line is one
// finished evaluation, appended and flushed as soon as it finishes, with θ and J at full double
// precision so that a resumed run continues the exact sequence.

#include <string>
#include <vector>

#include "bomhe/solvers/bo/bayesian_optimizer.hpp"

namespace bomhe {

class CheckpointWriter {
 public:
  // Starts a new file (truncating) with the header, or, when `append`, opens an existing one.
  CheckpointWriter(const std::string& path, const std::string& fingerprint, bool append);
  ~CheckpointWriter();
  CheckpointWriter(const CheckpointWriter&) = delete;
  CheckpointWriter& operator=(const CheckpointWriter&) = delete;
  void write(const BayesOptEvaluation& e);

 private:
  std::string path_;
  void* file_ = nullptr;  // FILE*
};

// Reads a checkpoint: throws InvalidInput (naming file and line) when it is unreadable, malformed,
// or was written for a different run (fingerprint mismatch). A truncated last line (a kill during
// the write) is ignored.
std::vector<BayesOptEvaluation> read_checkpoint(const std::string& path, const std::string& fingerprint);

}  // namespace bomhe
