#pragma once
// Running the built `bomhe` binary from a test: a work directory of the test process's own and one
// call that captures the exit status, stdout and stderr. Header-only: the CLI tests use it with
// their own BOMHE_CLI_PATH.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace bomhe::test {

// The built `bomhe` binary (the test target's BOMHE_CLI_PATH), "" when the target has none.
#ifdef BOMHE_CLI_PATH
inline constexpr const char* kCliPath = BOMHE_CLI_PATH;
#else
inline constexpr const char* kCliPath = "";
#endif

struct CliOutcome {
  int status = -1;  // exit status, -1 when the command did not exit normally
  std::string out, err;
};

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

// `parent`/`name`.<pid>, made empty now and removed when the process ends (ctest runs the tests of
// one file in parallel processes, so each needs its own).
inline std::filesystem::path process_work_dir(const std::filesystem::path& parent, const std::string& name) {
  namespace fs = std::filesystem;
  static const fs::path dir = [&] {
    const fs::path d = parent / (name + "." + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
  }();
  static const struct Cleanup {
    ~Cleanup() { fs::remove_all(dir); }
  } cleanup;
  return dir;
}

// Runs `<cli> <args>` in `dir` through the shell; `prefix` is a shell prefix (e.g. a ulimit).
inline CliOutcome run_cli(const std::string& cli, const std::filesystem::path& dir, const std::string& args,
                          const std::string& prefix = "") {
  const std::string cmd =
      "cd '" + dir.string() + "' && " + prefix + " '" + cli + "' " + args + " > stdout.txt 2> stderr.txt";
  const int rc = std::system(cmd.c_str());
  CliOutcome r;
  r.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  r.out = slurp(dir / "stdout.txt");
  r.err = slurp(dir / "stderr.txt");
  return r;
}

}  // namespace bomhe::test
