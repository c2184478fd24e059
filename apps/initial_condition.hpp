#pragma once
// --x0 and --P0 of `estimate` and `validate` (docs/data-jobs.md); what they mean and how they are
// resolved is io/initial_condition.hpp (a fleet row uses the defaults):
//   --x0 estimate (default) | model | x1,x2,...     the prior mean of x_0
//   --P0 model (default) | diffuse | k | p1,p2,...  the prior covariance: the model file's, the
//                                                    diffuse prior, k·I, or a diagonal

#include <CLI/CLI.hpp>

#include "io/initial_condition.hpp"

namespace bomhe::cli {

using io::InitialCondition;
using io::InitialOptions;
using io::resolve_initial_condition;

void add_initial_options(CLI::App* app, InitialOptions& o);

}  // namespace bomhe::cli
