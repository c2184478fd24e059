// bomhe: the command-line tool. Exit status 0 ok, 2 bad input (one message on stderr, no partial
// output), 1 internal error.
#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "bomhe/models/types.hpp"
#include "commands.hpp"
#include "io/file_error.hpp"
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
  CLI::App app{"bomhe: data-driven moving horizon estimation learned by Bayesian optimisation", "bomhe"};
  app.set_version_flag("--version", std::string("bomhe ") + BOMHE_VERSION);
  app.require_subcommand(1);
  std::vector<Command> commands = {add_simulate(app), add_estimate(app), add_learn(app),    add_demo(app),
                                   add_report(app),   add_identify(app), add_validate(app), add_fleet(app)};
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);                         // --help or --version
    std::cerr << "bomhe: " << e.what() << " (--help lists the options)\n";  // one line, SPEC §7
    return 2;
  }
  for (const Command& c : commands) {
    if (!c.app->parsed()) continue;
    try {
      return c.run();
    } catch (const bomhe::InvalidInput& e) {
      return failed("bomhe " + c.app->get_name() + ": " + e.what(), 2);
    } catch (const bomhe::io::MachineError& e) {
      return failed("bomhe " + c.app->get_name() + ": " + e.what(), 1);
    } catch (const std::exception& e) {
      return failed("bomhe " + c.app->get_name() + ": internal error: " + e.what(), 1);
    }
  }
  return 1;
}
