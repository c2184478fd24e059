// bomhe: the command-line tool. Exit status 0 ok, 2 bad input (one message on stderr, no partial
// output), 1 a numerical failure on valid input (the reason on stderr) or an internal error.
#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>
#include <vector>

#include "bomhe/models/types.hpp"
#include "commands.hpp"
#include "io/file_error.hpp"

int main(int argc, char** argv) {
  using namespace bomhe::cli;
  CLI::App app{"bomhe: data-driven moving horizon estimation learned by Bayesian optimisation", "bomhe"};
  app.set_version_flag("--version", std::string("bomhe ") + BOMHE_VERSION);
  app.require_subcommand(1);
  std::vector<Command> commands = {add_simulate(app), add_estimate(app), add_learn(app),    add_demo(app),
                                   add_report(app),   add_identify(app), add_validate(app), add_select(app)};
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
      std::cerr << "bomhe " << c.app->get_name() << ": " << e.what() << "\n";
      return 2;
    } catch (const bomhe::NumericalFailure& e) {
      std::cerr << "bomhe " << c.app->get_name() << ": numerical failure: " << e.what() << "\n";
      return 1;
    } catch (const bomhe::io::MachineError& e) {
      std::cerr << "bomhe " << c.app->get_name() << ": " << e.what() << "\n";
      return 1;
    } catch (const std::exception& e) {
      std::cerr << "bomhe " << c.app->get_name() << ": internal error: " << e.what() << "\n";
      return 1;
    }
  }
  return 1;
}
