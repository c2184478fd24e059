#pragma once
// The learner's checkpoint (SPEC §4, §7): one JSON object per line. The first line identifies the
// run (a fingerprint of the record, the parametrization and the options); every later line is one
// finished evaluation, appended as soon as it finishes, with θ and J at full double precision so
// that a resumed run continues the exact sequence.
//
// Format 2 (written since issue 10): every evaluation line ends with "check", the FNV-1a hash of
// the run's fingerprint followed by the line's bytes before `,"check"` (plus the closing `}`), so a
// changed byte is caught. Format 1 lines (no "check") are still read.
//
// Safety (issue 10):
//   * The file is held under an exclusive flock(2) for the whole run; a second run on it fails at
//     once, naming the file and the holder's PID, which a POSIX record lock on the same file
//     publishes (fcntl F_GETLK). Nothing is written beside the checkpoint: no sidecar file.
//   * On resume every line is validated (header and fingerprint; iteration sequence; θ size, finite
//     and inside the box; "finite" agreeing with "value"; sizes of the hyperparameters; the
//     checksum). Any inconsistent line, the last one included, is an InvalidInput naming the file
//     and line. The only line ever dropped is a torn last line: no newline, and a prefix of JSON
//     (what a kill during the write leaves).
//   * Nothing is written before everything is read and validated: start() truncates or appends.

#include <string>
#include <vector>

#include "bomhe/solvers/bo/bayesian_optimizer.hpp"

namespace bomhe {

// What a resumed record must fit: θ of size lo.size() inside [lo, hi].
struct CheckpointBox {
  Vec lo, hi;
};

// The records of a checkpoint's text; throws InvalidInput ("checkpoint <path>:<line>: ...").
// `kept_bytes` receives the length of the text that is kept (the torn tail excluded), `newline`
// whether that text ends in a newline (or is empty). An empty text gives no records.
std::vector<BayesOptEvaluation> parse_checkpoint(const std::string& text, const std::string& path,
                                                 const std::string& fingerprint, const CheckpointBox& box,
                                                 std::size_t* kept_bytes = nullptr, bool* newline = nullptr);

class Checkpoint {
 public:
  // Opens `path` and takes the exclusive lock (see above). `must_exist` (resume): a missing file is
  // an error rather than created. Nothing in the file changes here.
  Checkpoint(const std::string& path, bool must_exist);
  ~Checkpoint();
  Checkpoint(const Checkpoint&) = delete;
  Checkpoint& operator=(const Checkpoint&) = delete;

  // Reads and validates the whole file (resume).
  std::vector<BayesOptEvaluation> read(const std::string& fingerprint, const CheckpointBox& box);
  // Starts writing: a fresh file (truncated, header) unless `append`, which continues after the
  // records read() returned (dropping only a torn tail). Call after all validation.
  void start(const std::string& fingerprint, bool append);
  void write(const BayesOptEvaluation& e);

  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::string fingerprint_;
  int fd_ = -1;
  std::size_t kept_ = 0;
  bool newline_ = true;
  bool read_done_ = false;
};

// Reads a checkpoint file (no lock): parse_checkpoint of its content.
std::vector<BayesOptEvaluation> read_checkpoint(const std::string& path, const std::string& fingerprint,
                                                const CheckpointBox& box);

}  // namespace bomhe
