#include "initial_condition.hpp"

namespace bomhe::cli {

void add_initial_options(CLI::App* app, InitialOptions& o) {
  app->add_option("--x0", o.x0,
                  "Prior mean of x_0: 'estimate' (for this record), 'model' (the model file's), or x1,x2,...")
      ->capture_default_str();
  app->add_option(
         "--P0", o.P0,
         "Prior covariance of x_0: 'model' (the model file's), 'diffuse', k (k*I), or a diagonal p1,p2,...")
      ->capture_default_str();
}

}  // namespace bomhe::cli
