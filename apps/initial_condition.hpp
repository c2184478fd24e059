#pragma once
// --x0 and --P0 of `estimate` and `validate`: the command-line spelling of the prior of x_0 whose
// meaning and defaults io/initial_condition.hpp decides (for the CLI and Python alike).

#include <CLI/CLI.hpp>

#include "io/initial_condition.hpp"

namespace bomhe::cli {

using io::InitialCondition;
using io::InitialOptions;
using io::resolve_initial_condition;

void add_initial_options(CLI::App* app, InitialOptions& o);

}  // namespace bomhe::cli
