#pragma once
// The bomhe subcommands: each adds itself to the parent CLI::App and returns what to run once the
// command line is parsed. run() returns the exit status; bad input throws InvalidInput (exit 2).

#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace bomhe::cli {

struct Command {
  CLI::App* app = nullptr;
  std::function<int()> run;
};

Command add_simulate(CLI::App& parent);
Command add_estimate(CLI::App& parent);
Command add_learn(CLI::App& parent);
Command add_demo(CLI::App& parent);
Command add_report(CLI::App& parent);
Command add_identify(CLI::App& parent);
Command add_validate(CLI::App& parent);
Command add_fleet(CLI::App& parent);
Command add_select(CLI::App& parent);

}  // namespace bomhe::cli
