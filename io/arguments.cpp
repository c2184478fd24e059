#include "io/arguments.hpp"

#include <charconv>
#include <limits>

#include "bomhe/engine/solver_options.hpp"
#include "bomhe/models/types.hpp"

namespace bomhe::io {

long long require_in_range(long long value, long long lo, long long hi, const std::string& option) {
  if (value < lo || value > hi)
    throw InvalidInput(option + ": " + std::to_string(value) + " not in range " + std::to_string(lo) +
                       " to " + std::to_string(hi));
  return value;
}

std::uint64_t parse_seed(const std::string& text, const std::string& option) {
  std::uint64_t v = 0;
  const char* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, v);
  if (text.empty() || text.front() == '-' || text.front() == '+' || r.ec != std::errc() || r.ptr != end)
    throw InvalidInput(option + ": \"" + text + "\" is not a seed (an integer in 0.." +
                       std::to_string(std::numeric_limits<std::uint64_t>::max()) + ")");
  return v;
}

void apply_solver_options(const std::vector<std::string>& assignments, MheOptions& mhe,
                          const std::string& option) {
  for (const std::string& a : assignments) {
    const auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0)
      throw InvalidInput(option + " " + a + ": expected name=value, e.g. sqp.max_iterations=200");
    try {
      set_solver_option(mhe, a.substr(0, eq), a.substr(eq + 1));
    } catch (const InvalidInput& e) {
      throw InvalidInput(option + ": " + e.what());
    }
  }
}

}  // namespace bomhe::io
