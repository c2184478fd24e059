#pragma once
// The one rule for every file a bomhe run touches (SPEC §7, issue 10):
//   * inputs are read completely or not at all (read_text_file registers each one here);
//   * no output may be a file the run reads, or another output of the same run — compared by
//     identity (st_dev + st_ino), not by name, so a second path, a symlink, a hard link or `./x`
//     are caught; the refusal is bad input (exit 2) and happens before anything is written;
//   * outputs onto regular files (or new paths) are replaced atomically (temp + rename); anything
//     else — a device, a FIFO, `-` for stdout — is written straight, never replaced.
//
// Use in a subcommand, one line per output, after the inputs are read and before any computation:
//
//   const Record record = io::read_record_csv(a->record);   // registers a->record as an input
//   io::claim_output(a->output, "-o");                       // exit 2 if it is an input (or taken)
//   ...
//   io::write_output(a->output, text);                       // atomic or straight, as the rule says
//
// A file that is both read and appended by design (the learner's checkpoint) is claimed with
// claim_output too, after the inputs: it then may not coincide with the record, the spec, the base
// model or -o, and the checkpoint reader/writer handles it itself. Files read outside
// read_text_file (e.g. by a library) are registered with note_input(path).
// The registry is per process and thread-safe; reset_run_files() clears it (tests only).

#include <string>
#include <vector>

namespace bomhe::io {

// Records `path` as read by this run (no-op when it cannot be stat'ed: the reader reports that).
void note_input(const std::string& path);
// Identity of an open file descriptor, for readers that already hold one.
void note_input_fd(int fd, const std::string& path);

// Checks that `path` may be written by this run and reserves it: FileError (exit 2) naming `path`
// and `option` when it is one of the run's inputs or already claimed by another option, when it is
// a directory, or when it cannot be written (no permission, missing directory).
void claim_output(const std::string& path, const std::string& option);

// Writes `content` to `path` following the rule above ("-" = stdout).
void write_output(const std::string& path, const std::string& content);

// True when `path` names something that is written straight rather than replaced: "-", an existing
// non-regular file (device, FIFO, socket), also through a symlink.
bool is_stream_target(const std::string& path);

void reset_run_files();

// The paths this thread registers as inputs while the object lives (note_input, read_text_file), in
// the order first read: what a fleet row read, for its content hash (io/fleet.hpp). Not nested.
class InputLog {
 public:
  InputLog();
  ~InputLog();
  InputLog(const InputLog&) = delete;
  InputLog& operator=(const InputLog&) = delete;
  const std::vector<std::string>& paths() const { return paths_; }
  void add(const std::string& path);

 private:
  std::vector<std::string> paths_;
};

}  // namespace bomhe::io
