#include "io/run_files.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <mutex>
#include <string>
#include <vector>

#include "io/atomic_file.hpp"
#include "io/file_error.hpp"

namespace bomhe::io {

namespace {

// A file's identity: (device, inode) when it exists; (device, inode of its directory, base name)
// for a path not created yet, so two spellings of one new path are still one file.
struct Identity {
  dev_t dev = 0;
  ino_t ino = 0;
  std::string name;  // empty for an existing file
  bool operator==(const Identity& o) const { return dev == o.dev && ino == o.ino && name == o.name; }
};

struct Entry {
  Identity id;
  std::string path, option;  // option empty for an input
};

std::mutex g_mutex;
std::vector<Entry> g_inputs, g_outputs;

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

thread_local InputLog* t_log = nullptr;

void add_input(const struct stat& st, const std::string& path) {
  if (t_log) t_log->add(path);
  std::lock_guard<std::mutex> lock(g_mutex);
  const Identity id{st.st_dev, st.st_ino, ""};
  for (const auto& e : g_inputs)
    if (e.id == id) return;
  g_inputs.push_back({id, path, ""});
}

}  // namespace

void note_input(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) == 0) add_input(st, path);
}

void note_input_fd(int fd, const std::string& path) {
  struct stat st;
  if (::fstat(fd, &st) == 0) add_input(st, path);
}

bool is_stream_target(const std::string& path) {
  if (path == "-") return true;
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode) && !S_ISDIR(st.st_mode);
}

void claim_output(const std::string& path, const std::string& option) {
  const std::string what = option + ": ";
  Identity id;
  if (path == "-") {
    id.name = "-";
  } else {
    if (path.empty() || path.back() == '/') throw FileError(path, 0, "", what + "not a file name");
    struct stat st;
    if (::stat(path.c_str(), &st) == 0) {
      if (S_ISDIR(st.st_mode)) throw FileError(path, 0, "", what + "is a directory");
      id = Identity{st.st_dev, st.st_ino, ""};
    } else if (errno == ENOENT) {
      struct stat dir;
      const std::string d = directory_of(path);
      if (::stat(d.c_str(), &dir) != 0)
        throw FileError(path, 0, "", what + "cannot write: directory " + d + ": " + std::strerror(errno));
      id = Identity{dir.st_dev, dir.st_ino, base_name(path)};
    } else {
      throw FileError(path, 0, "", what + "cannot write: " + std::strerror(errno));
    }
  }
  {
    std::lock_guard<std::mutex> lock(g_mutex);
    for (const auto& e : g_inputs)
      if (e.id == id)
        throw FileError(
            path, 0, "",
            what + "is also an input of this run (read as " + e.path + "); refusing to overwrite it");
    for (const auto& e : g_outputs)
      if (e.id == id)
        throw FileError(path, 0, "", what + "is already the output of " + e.option + " (" + e.path + ")");
  }
  // Writable? A regular file or new path needs a temporary beside it; a stream target needs write
  // permission (it is not opened here: opening a FIFO would wait for its reader).
  if (path != "-") {
    if (is_stream_target(path)) {
      if (::access(path.c_str(), W_OK) != 0)
        throw FileError(path, 0, "", what + "cannot write: " + std::strerror(errno));
    } else {
      try {
        check_writable(path);
      } catch (const FileError& e) {
        throw FileError(path, 0, "", what + e.problem());
      }
    }
  }
  std::lock_guard<std::mutex> lock(g_mutex);
  g_outputs.push_back({id, path, option});
}

void write_output(const std::string& path, const std::string& content) {
  write_file_atomically(path, content);
}

InputLog::InputLog() { t_log = this; }
InputLog::~InputLog() { t_log = nullptr; }
void InputLog::add(const std::string& path) {
  for (const std::string& p : paths_)
    if (p == path) return;
  paths_.push_back(path);
}

void reset_run_files() {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_inputs.clear();
  g_outputs.clear();
}

}  // namespace bomhe::io
