#include "io/run_files.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <mutex>
#include <string>
#include <vector>

#include "io/atomic_file.hpp"
#include "io/file_error.hpp"

namespace bomhe::io {

namespace {

// A file's identity: (device, inode) when it exists; (device, inode of its directory, base name)
// for a path not created yet, so two spellings of one new path are still one file. `-` is itself
// unless stdout is a regular file.
struct Identity {
  dev_t dev = 0;
  ino_t ino = 0;
  std::string name;  // empty for an existing file
  bool operator==(const Identity& o) const { return dev == o.dev && ino == o.ino && name == o.name; }
};

struct Output {
  Identity id;
  std::string path, option;
  OutputKind kind;
};

}  // namespace

namespace detail {
struct RunState {
  Stdout policy;
  std::mutex mutex;
  std::vector<InputFile> inputs;
  std::vector<Output> outputs;
};
}  // namespace detail

namespace {

thread_local detail::RunState* t_run = nullptr;

// The file descriptor the data of `-` goes to: the original stdout once reports moved to stderr.
std::atomic<int> g_stdout_data{STDOUT_FILENO};
std::once_flag g_stdout_once;

std::string directory_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return path.substr(0, slash);
}

std::string base_name(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

[[noreturn]] void refuse(const std::string& path, const std::string& what, const std::string& problem) {
  throw FileError(path, 0, "", what + problem);
}

// Writes all bytes or returns the errno of the failure (0 on success).
int write_all(int fd, const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return 0;
}

// Rule 4: everything but the data of `-` goes to stderr from now on.
void reserve_stdout_for_data() {
  std::call_once(g_stdout_once, [] {
    std::cout.flush();
    std::fflush(stdout);
    const int data = ::fcntl(STDOUT_FILENO, F_DUPFD_CLOEXEC, 3);
    if (data < 0)
      throw MachineError(std::string("standard output: cannot duplicate: ") + std::strerror(errno));
    if (::dup2(STDERR_FILENO, STDOUT_FILENO) < 0)
      throw MachineError(std::string("standard output: cannot redirect the reports: ") +
                         std::strerror(errno));
    g_stdout_data.store(data);
  });
}

// A report that could not be written (stdout on a full disk) fails the run before any output is
// replaced, so the previous files stay as they were.
void check_reports_written() {
  errno = 0;
  std::cout.flush();
  const bool failed = std::fflush(stdout) != 0 || std::ferror(stdout) || !std::cout;
  if (failed)
    throw MachineError(std::string("standard output: cannot write the report") +
                       (errno ? std::string(": ") + std::strerror(errno) : std::string()));
}

// The identity the output `path` will have; sets `stream` for targets written straight. Refuses
// what can never be an output of `kind`.
Identity output_identity(const std::string& path, const std::string& what, OutputKind kind, bool& stream) {
  stream = false;
  if (path == "-") {
    if (kind == OutputKind::appended)
      refuse(path, what, "standard output cannot be appended to and resumed; give a file name");
    stream = true;
    struct stat st;
    if (::fstat(STDOUT_FILENO, &st) == 0 && S_ISREG(st.st_mode)) return Identity{st.st_dev, st.st_ino, ""};
    return Identity{0, 0, "-"};
  }
  if (path.empty() || path.back() == '/') refuse(path, what, "not a file name");
  const std::string target = resolve_output_path(path);
  struct stat st;
  if (::stat(target.c_str(), &st) == 0) {
    if (S_ISDIR(st.st_mode)) refuse(path, what, "is a directory");
    if (!S_ISREG(st.st_mode)) {
      if (kind == OutputKind::appended)
        refuse(path, what, "not a regular file (this output is appended to, locked and read back)");
      stream = true;
    }
    return Identity{st.st_dev, st.st_ino, ""};
  }
  if (errno != ENOENT) refuse(path, what, std::string("cannot write: ") + std::strerror(errno));
  const std::string dir = directory_of(target);
  struct stat d;
  if (::stat(dir.c_str(), &d) != 0)
    refuse(path, what, "cannot write: directory " + dir + ": " + std::strerror(errno));
  if (!S_ISDIR(d.st_mode)) refuse(path, what, "cannot write: " + dir + " is not a directory");
  return Identity{d.st_dev, d.st_ino, base_name(target)};
}

bool claimed(detail::RunState& run, const std::string& path) {
  std::lock_guard<std::mutex> lock(run.mutex);
  for (const Output& o : run.outputs)
    if (o.path == path) return true;
  return false;
}

// Every write is claimed first (rule 3's last sentence).
void ensure_claimed(const std::string& path) {
  if (t_run && claimed(*t_run, path)) return;
  claim_output(path, "output");
}

void add_input(const struct stat& st, const std::string& path) {
  detail::RunState* run = t_run;
  if (!run) return;
  std::lock_guard<std::mutex> lock(run->mutex);
  const Identity id{st.st_dev, st.st_ino, ""};
  for (const Output& o : run->outputs)
    if (o.id == id)
      throw FileError(
          path, 0, "",
          "is also the output of " + o.option + " (" + o.path + "); refusing to read and overwrite it");
  for (const InputFile& e : run->inputs)
    if (e.dev == st.st_dev && e.ino == st.st_ino) return;
  run->inputs.push_back(InputFile{st.st_dev, st.st_ino, path});
}

std::string temporary_in_tmpdir() {
  const char* d = std::getenv("TMPDIR");
  std::string templ = std::string(d && *d ? d : "/tmp") + "/bomhe-output.XXXXXX";
  const int fd = ::mkstemp(templ.data());
  if (fd < 0) throw MachineError("cannot create a temporary file in " + templ + ": " + std::strerror(errno));
  ::close(fd);
  return templ;
}

// Straight onto `-`, a device or a FIFO (opening a FIFO waits for its reader).
void write_straight(const std::string& path, const std::string& content) {
  const bool out = path == "-";
  const int fd =
      out ? g_stdout_data.load() : ::open(resolve_output_path(path).c_str(), O_WRONLY | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) throw MachineError(path + ": cannot open for writing: " + std::strerror(errno));
  int err = write_all(fd, content.data(), content.size());
  if (!out && ::close(fd) != 0 && err == 0) err = errno;
  if (err != 0)
    throw MachineError((out ? std::string("standard output") : path) +
                       ": cannot write: " + std::strerror(err));
}

}  // namespace

RunScope::RunScope(Stdout policy, const std::vector<InputFile>& inherited)
    : run_(new detail::RunState{policy, {}, inherited, {}}), previous_(t_run) {
  t_run = run_;
}

RunScope::~RunScope() {
  t_run = previous_;
  delete run_;
}

std::vector<InputFile> RunScope::inputs() const {
  std::lock_guard<std::mutex> lock(run_->mutex);
  return run_->inputs;
}

void note_input(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) == 0) add_input(st, path);
}

void note_input_fd(int fd, const std::string& path) {
  struct stat st;
  if (::fstat(fd, &st) == 0) add_input(st, path);
}

bool identify_input(const std::string& path, InputFile& out) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) return false;
  out = InputFile{st.st_dev, st.st_ino, path};
  return true;
}

std::string resolve_output_path(const std::string& path) {
  std::string p = path;
  for (int hop = 0; hop < 40; ++hop) {
    struct stat st;
    if (::lstat(p.c_str(), &st) != 0 || !S_ISLNK(st.st_mode)) return p;
    std::string target(static_cast<std::size_t>(st.st_size > 0 ? st.st_size : 255) + 1, '\0');
    const ssize_t n = ::readlink(p.c_str(), target.data(), target.size());
    if (n < 0 || static_cast<std::size_t>(n) >= target.size())
      return p;  // changed under us: leave it to the OS
    target.resize(static_cast<std::size_t>(n));
    p = target.front() == '/' ? target : directory_of(p) + "/" + target;
  }
  throw FileError(path, 0, "", "too many levels of symbolic links");
}

bool is_stream_target(const std::string& path) {
  if (path == "-") return true;
  struct stat st;
  return ::stat(resolve_output_path(path).c_str(), &st) == 0 && !S_ISREG(st.st_mode) && !S_ISDIR(st.st_mode);
}

void claim_output(const std::string& path, const std::string& option, OutputKind kind) {
  const std::string what = option + ": ";
  detail::RunState* run = t_run;
  if (path == "-" && run && run->policy == Stdout::refuse)
    refuse(path, what, "'-' (standard output) is for the bomhe command; give a file name");
  bool stream = false;
  const Identity id = output_identity(path, what, kind, stream);
  if (run) {
    std::lock_guard<std::mutex> lock(run->mutex);
    if (id.name.empty())
      for (const InputFile& e : run->inputs)
        if (e.dev == id.dev && e.ino == id.ino)
          refuse(path, what,
                 "is also an input of this run (read as " + e.path + "); refusing to overwrite it");
    for (const Output& o : run->outputs)
      if (o.id == id) refuse(path, what, "is already the output of " + o.option + " (" + o.path + ")");
  }
  // Writable? A regular file or new path needs a temporary beside it (an appended file: read and
  // write access); a stream target needs write permission (it is not opened here: opening a FIFO
  // would wait for its reader).
  if (path != "-") {
    const std::string target = resolve_output_path(path);
    if (stream || (kind == OutputKind::appended && id.name.empty())) {
      if (::access(target.c_str(), kind == OutputKind::appended ? R_OK | W_OK : W_OK) != 0)
        refuse(path, what, std::string("cannot write: ") + std::strerror(errno));
    } else {
      try {
        check_writable(target);
      } catch (const FileError& e) {
        refuse(path, what, e.problem());
      }
    }
  }
  if (!run) return;
  {
    std::lock_guard<std::mutex> lock(run->mutex);
    run->outputs.push_back(Output{id, path, option, kind});
  }
  if (path == "-" && run->policy == Stdout::data) reserve_stdout_for_data();
}

void write_output(const std::string& path, const std::string& content) {
  ensure_claimed(path);
  if (t_run && t_run->policy == Stdout::data) check_reports_written();
  if (is_stream_target(path)) return write_straight(path, content);
  const std::string target = resolve_output_path(path);
  std::string tmp;
  try {
    tmp = make_temporary_beside(target);
  } catch (const FileError& e) {
    throw MachineError(e.what());  // it could be created when the output was claimed
  }
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_TRUNC | O_CLOEXEC);
  int err = fd < 0 ? errno : write_all(fd, content.data(), content.size());
  if (fd >= 0 && ::close(fd) != 0 && err == 0) err = errno;
  if (err != 0) {
    remove_temporary(tmp);
    throw MachineError(path + ": cannot write: " + std::strerror(err));
  }
  commit_temporary(tmp, target);
}

std::string output_temporary(const std::string& path) {
  ensure_claimed(path);
  if (is_stream_target(path)) return temporary_in_tmpdir();
  try {
    return make_temporary_beside(resolve_output_path(path));
  } catch (const FileError& e) {
    throw MachineError(e.what());
  }
}

void commit_output(const std::string& temporary, const std::string& path) {
  if (t_run && t_run->policy == Stdout::data) {
    try {
      check_reports_written();
    } catch (...) {
      remove_temporary(temporary);
      throw;
    }
  }
  if (!is_stream_target(path)) return commit_temporary(temporary, resolve_output_path(path));
  std::string content;
  bool ok = false;
  if (std::FILE* f = std::fopen(temporary.c_str(), "rb")) {
    char buf[65536];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) content.append(buf, n);
    ok = std::ferror(f) == 0;
    std::fclose(f);
  }
  remove_temporary(temporary);
  if (!ok) throw MachineError(path + ": cannot read back the temporary file " + temporary);
  write_straight(path, content);
}

void reset_run_files() {
  detail::RunState* run = t_run;
  if (!run) return;
  std::lock_guard<std::mutex> lock(run->mutex);
  run->inputs.clear();
  run->outputs.clear();
}

}  // namespace bomhe::io
