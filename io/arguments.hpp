#pragma once
// The rules of the options the bomhe command and the Python functions share: one range and one
// message for each, so that `bomhe.learn(seed=-5)` is refused as `bomhe learn --seed -5` is.

#include <cstdint>
#include <string>
#include <vector>

#include "bomhe/engine/moving_horizon_estimator.hpp"

namespace bomhe::io {

// Ranges of the shared options (the CLI's CLI::Range checks use the same numbers).
inline constexpr long long kMaxBudget = 100000;    // --budget
inline constexpr long long kMaxHorizon = 1000000;  // --horizon
inline constexpr long long kMaxSteps = 10000000;   // simulate --steps

// `value` when lo <= value <= hi; InvalidInput "<option>: <value> not in range <lo> to <hi>" else.
long long require_in_range(long long value, long long lo, long long hi, const std::string& option);

// A seed: a decimal integer in 0..2^64-1, nothing else (no sign, no clamping); InvalidInput naming
// `option` otherwise.
std::uint64_t parse_seed(const std::string& text, const std::string& option);

// `--solver-option name=value` (repeated): each assignment applied by set_solver_option
// (engine/solver_options.hpp); InvalidInput "<option> <assignment>: ..." for a missing '=', an unknown
// name (the valid ones listed) or a bad value.
void apply_solver_options(const std::vector<std::string>& assignments, MheOptions& mhe,
                          const std::string& option);

}  // namespace bomhe::io
