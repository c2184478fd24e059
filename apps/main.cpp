// bomhe: the command-line tool. Exit status 0 ok, 2 bad input (one message on stderr, no partial
// output), 1 a numerical failure on valid input (the reason on stderr), a failure of the machine
// (out of memory, disk full, a file size limit, stdout that cannot be written) or an internal error.
// The whole process is one run of the output rule (io/run_files.hpp), with `-` meaning the data
// alone on stdout.
#include <CLI/CLI.hpp>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <iostream>
#include <new>
#include <vector>

#include "bomhe/models/types.hpp"
#include "commands.hpp"
#include "io/file_error.hpp"
#include "io/run_files.hpp"
#include "ranks.hpp"

namespace {
// Under mpirun a rank that fails must not leave the others waiting on it: the job ends with the
// status (rank 0 prints the message; every rank meets the same bad input, the program being the same).
int failed(const std::string& message, int status) {
  using bomhe::cli::ranks;
  if (ranks().rank() == 0) std::cerr << message << "\n";
  if (ranks().size() > 1) ranks().abort(status);
  return status;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace bomhe::cli;
  RanksScope scope(argc, argv);
  // A file size limit (ulimit -f) makes write(2) fail with EFBIG instead of killing the process, so
  // the temporary is removed and the message says which file.
  std::signal(SIGXFSZ, SIG_IGN);
  const bomhe::io::RunScope run(bomhe::io::Stdout::data);
  CLI::App app{"bomhe: data-driven moving horizon estimation learned by Bayesian optimisation", "bomhe"};
  app.set_version_flag("--version", std::string("bomhe ") + BOMHE_VERSION);
  app.require_subcommand(1);
  std::vector<Command> commands = {add_simulate(app), add_estimate(app), add_learn(app),
                                   add_demo(app),     add_report(app),   add_identify(app),
                                   add_validate(app), add_fleet(app),    add_select(app)};
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help or --version
    std::cerr << "bomhe: " << e.what()
              << " (--help lists the options)\n";  // one line, docs/conventions.md, "Files and errors"
    return 2;
  }
  for (const Command& c : commands) {
    if (!c.app->parsed()) continue;
    const std::string name = "bomhe " + c.app->get_name() + ": ";
    try {
      const int status = c.run();
      // Reports lost to a full or closed stdout are a failure, not a silent success.
      errno = 0;
      std::cout.flush();
      if (std::fflush(stdout) != 0 || std::ferror(stdout) || !std::cout)
        return failed(name + "standard output: cannot write the report" +
                          (errno ? std::string(": ") + std::strerror(errno) : std::string()),
                      1);
      return status;
    } catch (const std::bad_alloc&) {
      return failed(name + "out of memory (the machine's, or a limit such as ulimit -v)", 1);
    } catch (const bomhe::InvalidInput& e) {
      return failed(name + e.what(), 2);
    } catch (const bomhe::NumericalFailure& e) {
      return failed(name + "numerical failure: " + e.what(), 1);
    } catch (const bomhe::io::MachineError& e) {
      return failed(name + e.what(), 1);
    } catch (const std::exception& e) {
      return failed(name + "internal error: " + e.what(), 1);
    }
  }
  return 1;
}
