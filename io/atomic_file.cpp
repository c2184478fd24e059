#include "io/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <mutex>
#include <sstream>
#include <vector>

#include "io/file_error.hpp"
#include "io/run_files.hpp"

namespace bomhe::io {

namespace {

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

[[noreturn]] void fail(const std::string& path, const std::string& what, int err) {
  throw FileError(path, 0, "", what + ": " + std::strerror(err));
}

// Makes the rename itself durable; failure here does not undo a completed rename, so it is ignored.
void sync_directory(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
}

// Temporaries alive right now, so that SIGINT/SIGTERM/SIGHUP (Ctrl-C during a write) remove them
// before the process dies. Fixed slots: the handler may only use async-signal-safe calls.
constexpr int kSlots = 64;
constexpr std::size_t kPathMax = 4096;
char g_temporary[kSlots][kPathMax];
std::atomic<int> g_slot_state[kSlots];  // 0 free, 1 being written, 2 holds a path

extern "C" void remove_temporaries_and_die(int sig) {
  for (int i = 0; i < kSlots; ++i)
    if (g_slot_state[i].load() == 2) ::unlink(g_temporary[i]);
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

void install_cleanup_handlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    for (int sig : {SIGINT, SIGTERM, SIGHUP}) {
      struct sigaction old;
      if (::sigaction(sig, nullptr, &old) == 0 && old.sa_handler == SIG_DFL)
        std::signal(sig, remove_temporaries_and_die);
    }
  });
}

void track_temporary(const std::string& path) {
  if (path.size() >= kPathMax) return;
  install_cleanup_handlers();
  for (int i = 0; i < kSlots; ++i) {
    int expected = 0;
    if (g_slot_state[i].compare_exchange_strong(expected, 1)) {
      std::memcpy(g_temporary[i], path.c_str(), path.size() + 1);
      g_slot_state[i].store(2);
      return;
    }
  }
}

void untrack_temporary(const std::string& path) {
  for (int i = 0; i < kSlots; ++i)
    if (g_slot_state[i].load() == 2 && path == g_temporary[i]) {
      g_slot_state[i].store(0);
      return;
    }
}

}  // namespace

void remove_temporary(const std::string& path) {
  ::unlink(path.c_str());
  untrack_temporary(path);
}

std::string make_temporary_beside(const std::string& path) {
  if (path.empty() || path.back() == '/') throw FileError(path, 0, "", "not a file name");
  const std::string dir = directory_of(path);
  // `.<name>.tmp.XXXXXX` must itself be a valid name: shorten <name> to the directory's limit.
  const long limit = ::pathconf(dir.c_str(), _PC_NAME_MAX);
  const std::size_t name_max = limit > 0 ? static_cast<std::size_t>(limit) : 255;
  const std::string suffix = ".tmp.XXXXXX";
  std::string name = base_name(path);
  if (1 + name.size() + suffix.size() > name_max) name.resize(name_max - 1 - suffix.size());
  std::string templ = dir + "/." + name + suffix;
  std::vector<char> buf(templ.begin(), templ.end());
  buf.push_back('\0');
  const int fd = ::mkstemp(buf.data());
  if (fd < 0) fail(path, "cannot create a temporary file in " + dir, errno);
  ::close(fd);
  track_temporary(buf.data());
  return std::string(buf.data());
}

void commit_temporary(const std::string& temporary, const std::string& path) {
  const int fd = ::open(temporary.c_str(), O_RDONLY | O_CLOEXEC);
  int err = 0;
  if (fd < 0 || ::fsync(fd) != 0) err = errno;
  if (fd >= 0) ::close(fd);
  if (err == 0) {
    // Keep the permissions of the file being replaced (mkstemp creates 0600).
    struct stat st;
    if (::stat(path.c_str(), &st) == 0) {
      ::chmod(temporary.c_str(), st.st_mode & 07777);
    } else {
      const mode_t mask = ::umask(0);
      ::umask(mask);
      ::chmod(temporary.c_str(), 0666 & ~mask);
    }
    if (::rename(temporary.c_str(), path.c_str()) != 0) err = errno;
  }
  if (err != 0) {
    remove_temporary(temporary);
    throw MachineError(path + ": cannot write: " + std::strerror(err));
  }
  untrack_temporary(temporary);
  sync_directory(directory_of(path));
}

void check_writable(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) throw FileError(path, 0, "", "is a directory");
  remove_temporary(make_temporary_beside(path));
}

void write_file_atomically(const std::string& path, const std::string& content) {
  write_output(path, content);
}

void write_file_atomically(const std::string& path, const std::function<void(std::ostream&)>& produce) {
  std::ostringstream os;
  produce(os);  // an exception here leaves no trace on disk
  write_output(path, os.str());
}

std::string read_text_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) fail(path, "cannot open", errno);
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st;
  if (::fstat(fd, &st) != 0) fail(path, "cannot open", errno);
  if (S_ISDIR(st.st_mode)) throw FileError(path, 0, "", "cannot open: is a directory");
  note_input_fd(fd, path);
  // A regular file is read to exactly its size; anything else (a pipe) to its end. Any shortfall is
  // an error, never a silently shorter input.
  const bool regular = S_ISREG(st.st_mode);
  const auto expected = regular ? static_cast<std::size_t>(st.st_size) : std::size_t{0};
  std::string text;
  try {
    text.resize(regular ? expected : 65536);
    std::size_t have = 0;
    for (;;) {
      if (have == text.size()) {
        if (regular) {
          // One more byte must not exist: the file grew while it was read.
          char extra;
          const ssize_t n = ::read(fd, &extra, 1);
          if (n < 0 && errno == EINTR) continue;
          if (n < 0) throw MachineError(path + ": cannot read: " + std::strerror(errno));
          if (n > 0)
            throw MachineError(path + ": cannot read: the file grew while it was read (" +
                               std::to_string(expected) + " bytes expected)");
          break;
        }
        text.resize(2 * text.size());
      }
      const ssize_t n = ::read(fd, &text[have], text.size() - have);
      if (n < 0) {
        if (errno == EINTR) continue;
        throw MachineError(path + ": cannot read: " + std::strerror(errno));
      }
      if (n == 0) {
        if (regular)
          throw MachineError(path + ": cannot read: got " + std::to_string(have) + " of " +
                             std::to_string(expected) + " bytes (the file shrank while it was read)");
        break;
      }
      have += static_cast<std::size_t>(n);
    }
    text.resize(have);
  } catch (const std::bad_alloc&) {
    throw MachineError(path + ": cannot read: out of memory (the file has " +
                       std::to_string(regular ? expected : text.size()) + " bytes)");
  }
  return text;
}

}  // namespace bomhe::io
