#pragma once
// The output rule: one piece of code for every file a bomhe run writes, used alike by the bomhe
// command, the Python module and any future command (docs/design.md, "The output rule").
//
//   1. Inputs are read completely or not at all (read_text_file, the .mat readers) and registered
//      with the run: note_input / note_input_fd.
//   2. Every output is claimed before the work starts: claim_output (claim_figure in io/plot.hpp for
//      the .svg and .png a figure writes). A claim is refused (FileError, exit 2) when the target is
//      one of the run's inputs or another output of the run — compared by identity (device and
//      inode, through symlinks and hard links; a path that does not exist yet by its directory's
//      identity and its name), when it is a directory, or when it cannot be written. The refusal
//      happens before anything is written. An input read after an output was claimed is checked
//      the same way, so the order of the two does not matter.
//   3. Writing (write_output; commit_output for content another program wrote into
//      output_temporary): a regular file or a new path is replaced atomically (a temporary beside
//      it, fsync, rename; its permissions kept); a symlink is followed to the file it names —
//      created when it does not exist yet (a dangling link) — and the link is kept; a device, a
//      FIFO or `-` (stdout) is written straight, never replaced. Temporary names fit the file
//      system's name limit. A failure while writing (disk full, file size limit, an I/O error) is
//      MachineError (exit 1) and leaves the previous file as it was. A path written that was not
//      claimed is claimed first, so no writer can bypass the checks.
//   4. `-` is the data alone on stdout. In a run opened with Stdout::data (the bomhe command),
//      claiming `-` moves everything else the process prints to stdout — reports, progress, a
//      library's banner — to stderr, and the data is written to the original stdout. With
//      Stdout::refuse (the Python module) `-` is bad input. When stdout itself is a regular file,
//      `-` has that file's identity, so `bomhe ... -o - >> record.csv` is refused like -o record.csv.
//
// A run is a RunScope on the calling thread: the bomhe command opens one for the whole process
// (apps/main.cpp), each Python function one per call. Without a scope no input is remembered and a
// write checks only its own target. Files that are appended in place by design (the learner's
// checkpoint) are claimed with OutputKind::appended: a regular file or a new path, never `-`, a
// device or a FIFO.
//
//   const Record record = io::read_record(a->record, a->columns);  // registers the record
//   io::claim_output(a->output, "-o");                              // exit 2 if it is an input
//   ...                                                             // the computation
//   io::write_output(a->output, text);                              // atomic, or straight

#include <sys/types.h>

#include <string>
#include <vector>

namespace bomhe::io {

// What `-` means in a run (rule 4).
enum class Stdout { refuse, data };

// How an output is written: replaced as a whole (rule 3), or opened and appended to in place.
enum class OutputKind { replaced, appended };

// A file read by a run, by identity.
struct InputFile {
  dev_t dev = 0;
  ino_t ino = 0;
  std::string path;  // as it was named, for messages
};

namespace detail {
struct RunState;
}

// One run's inputs and outputs, current on the constructing thread until destroyed (scopes nest:
// the inner one is current). `inherited`: inputs of an earlier run that still count (a Python
// result saved after the run that read its inputs).
class RunScope {
 public:
  explicit RunScope(Stdout policy = Stdout::refuse, const std::vector<InputFile>& inherited = {});
  ~RunScope();
  RunScope(const RunScope&) = delete;
  RunScope& operator=(const RunScope&) = delete;

  std::vector<InputFile> inputs() const;

 private:
  detail::RunState* run_;
  detail::RunState* previous_;
};

// Records `path` as read by the current run (no-op without a run, or when it cannot be stat'ed:
// the reader reports that). FileError when it is already an output of the run.
void note_input(const std::string& path);
void note_input_fd(int fd, const std::string& path);
// The identity of an existing file (false when it cannot be stat'ed).
bool identify_input(const std::string& path, InputFile& out);

// Rule 2. `option` names the output in messages ("-o", "--checkpoint", "path").
void claim_output(const std::string& path, const std::string& option, OutputKind kind = OutputKind::replaced);

// Rule 3: writes `content` to `path` ("-" = stdout).
void write_output(const std::string& path, const std::string& content);

// For writers that are programs of their own (gnuplot's `set output`): an empty temporary file
// for `path`'s content — beside the file it will replace, or in $TMPDIR for a stream target — and
// its commit by rule 3 (renamed over the target, or copied into the stream target). On failure the
// temporary is removed and the target is left as it was.
std::string output_temporary(const std::string& path);
void commit_output(const std::string& temporary, const std::string& path);

// True when `path` names something that is written straight rather than replaced: "-", an existing
// non-regular file (device, FIFO, socket), also through a symlink.
bool is_stream_target(const std::string& path);

// The file a write to `path` lands on: `path` itself, or the end of its chain of symlinks (which
// need not exist yet).
std::string resolve_output_path(const std::string& path);

// Forgets the current run's files (tests).
void reset_run_files();

}  // namespace bomhe::io
