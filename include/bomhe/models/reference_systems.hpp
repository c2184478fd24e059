#pragma once
// The three reference systems of docs/conventions.md, "Reference systems", with exactly the reference values
//: the true model, the noise actually applied in simulation, and
// the estimator's and learner's default settings.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/model.hpp"
#include "bomhe/models/parametrized_model.hpp"

namespace bomhe {

struct ReferenceSystem {
  std::string name;                           // "leak", "heat", "reactor"
  std::shared_ptr<const Model> model;         // true discrete-time model
  std::shared_ptr<const LinearModel> linear;  // exact affine model when the system is affine, else null
  double dt = 1.0;                            // sample time
  int steps = 0;                              // T (a record has T + 1 samples)
  Vec x0;                                     // true initial state
  Mat process_noise;                          // covariance of w_k added to x each step (nx x nx)
  Mat measurement_noise;                      // covariance of v_k (ny x ny)
  std::function<Vec(int)> input_law;          // u_k for any k >= 0 (size nu)
  Mat inputs;                                 // input_law at k = 0..T, nu x (T + 1) (0 rows when nu = 0)

  // Estimator settings (covariances, docs/conventions.md, "Estimation").
  Mat Q, R, P0;
  Vec x0_prior;
  int horizon = 10;  // N
  Vec x_lo, x_hi;    // state bounds for the estimator, both empty when none

  std::vector<int> mae_states;  // 0-based state indices the MAE is taken over

  // Learner defaults: every entry of θ lies in [theta_lo, theta_hi]. NaN for the reactor, which is
  // not a BOMHE study.
  double theta_lo = 0.0, theta_hi = 0.0;
};

// Paper §5.1 (after Rao & Rawlings 2002): 5 tanks, no input.
ReferenceSystem leak_system();
// Paper §5.2 with this project's constants (docs/conventions.md, "Reference systems"), sampled by RK4 with 10
// sub-steps.
ReferenceSystem heat_system();
// Rawlings & Mayne Example 4.27: A <-> B + C, 2B <-> C, sampled by RK4 with 2 sub-steps.
ReferenceSystem reactor_system();

// The reactor as a family in its rate constants p = (k1, k−1, k2, k−2) (models/reactor.hpp): names
// {"k1", "km1", "k2", "km2"}, the reference values as the
// nominal p. reactor_family().model( reactor_rate_constants()) is reactor_system().model, evaluation for
// evaluation.
std::vector<std::string> reactor_rate_constant_names();
Vec reactor_rate_constants();
ModelFamily reactor_family();

std::vector<std::string> reference_system_names();  // {"leak", "heat", "reactor"}
// Throws InvalidInput naming the unknown system and listing the valid names.
ReferenceSystem reference_system(const std::string& name);

// sys.input_law at k = 0..steps as an nu x (steps + 1) matrix. Throws InvalidInput when steps < 0 or
// the law returns the wrong size.
Mat tabulate_inputs(const ReferenceSystem& sys, int steps);

}  // namespace bomhe
