#pragma once
// The window solvers' options by their C++ names (docs/user-guide.md, "Window solver options"), for the
// CLI's `--solver-option name=value`, Python's `solver_options={...}` and the model and spec files'
// "solver_options": each name is the member's path in MheOptions:
//
//   sqp.tol, sqp.max_iterations, sqp.real_time_iterations, sqp.exact_hessian_after   (SqpOptions)
//   qp.tol, qp.max_iterations, qp.step_fraction                                      (QpIpmOptions)
//   ipopt.tol, ipopt.acceptable_tol, ipopt.max_iter, ipopt.mu_strategy, ipopt.print_level,
//   ipopt.warm_start, ipopt.warm_start_mu_init                                       (IpoptOptions)
//
// Values are text: a number for the numeric ones (an integer where the member is one), true/false for
// ipopt.warm_start, adaptive/monotone for ipopt.mu_strategy. Ranges: tolerances > 0, iteration limits
// ≥ 1, real_time_iterations ≥ 0 (0: off), exact_hessian_after ≥ −1 (−1: Gauss–Newton only),
// step_fraction in (0, 1), print_level 0..12, warm_start_mu_init > 0.

#include <string>
#include <utility>
#include <vector>

#include "bomhe/engine/moving_horizon_estimator.hpp"

namespace bomhe {

// Every name above, in that order.
const std::vector<std::string>& solver_option_names();

// Sets one option. Throws InvalidInput naming the option for an unknown name (listing the valid ones)
// or a value of the wrong kind or out of range.
void set_solver_option(MheOptions& options, const std::string& name, const std::string& value);

// The options whose values differ from MheOptions' defaults, as (name, value text) pairs in the order
// of solver_option_names(): what a file written with these options records.
std::vector<std::pair<std::string, std::string>> changed_solver_options(const MheOptions& options);

}  // namespace bomhe
