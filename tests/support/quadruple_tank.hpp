#pragma once
// The quadruple tank of docs/examples/quadruple_tank.json in normal operation, for the grey-box tests:
// pump voltages held for 12 samples (one minute) at a level drawn uniformly in 3 ± 0.6 V, the levels
// simulated from the file's x0 with the file's Q and R as the noise actually applied.
#include <string>

#include "bomhe/models/random.hpp"
#include "bomhe/models/simulate.hpp"
#include "io/atomic_file.hpp"
#include "io/symbolic_model_json.hpp"

namespace bomhe::test {

inline std::string quadruple_tank_path() {
  return std::string(BOMHE_SOURCE_DIR) + "/docs/examples/quadruple_tank.json";
}

inline io::SymbolicModelFile quadruple_tank_file() {
  return io::parse_symbolic_model_json(io::read_text_file(quadruple_tank_path()), quadruple_tank_path());
}

// Inputs from Rng(seed), the noise from Rng(seed + 1000): T + 1 samples.
inline Record quadruple_tank_record(std::uint64_t seed, int T = 300) {
  const io::SymbolicModelFile file = quadruple_tank_file();
  Rng rng(seed);
  Mat u(2, T + 1);
  for (int k = 0; k <= T; ++k) {
    if (k % 12 == 0) {
      u(0, k) = rng.uniform(2.4, 3.6);
      u(1, k) = rng.uniform(2.4, 3.6);
    } else {
      u.col(k) = u.col(k - 1);
    }
  }
  return simulate(*file.model, u, file.mhe.x0, file.mhe.Q, file.mhe.R, seed + 1000,
                  file.model->sample_time());
}

}  // namespace bomhe::test
