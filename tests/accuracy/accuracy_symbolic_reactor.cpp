// The reactor written as a symbolic model file (docs/examples/reactor.json) against the built-in
// reactor (models/reactor.hpp): the same MHE estimates, to 1e-9, on the SQP and the Ipopt paths over
// five record seeds, and the same EKF. The file's f and h are the built-in's to the last bit (same
// arithmetic); its derivatives are symbolic where the built-in's are AutoDiff, so the solvers' iterates
// may differ by rounding only.
#include <gtest/gtest.h>

#include <cstdio>

#include "bomhe/engine/full_information_smoother.hpp"
#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "bomhe/solvers/filter/kalman.hpp"
#include "io/atomic_file.hpp"
#include "io/symbolic_model_json.hpp"

// A namespace of its own: the tests of a folder are compiled in unity batches.
namespace symbolic_reactor_accuracy {
namespace {

using namespace bomhe;

io::SymbolicModelFile reactor_file() {
  const std::string path = std::string(BOMHE_SOURCE_DIR) + "/docs/examples/reactor.json";
  return io::parse_symbolic_model_json(io::read_text_file(path), path);
}

TEST(AccuracySymbolicReactor, TheFileHoldsTheReferenceSettings) {
  const io::SymbolicModelFile file = reactor_file();
  const MheOptions ref = estimator_options(reactor_system());
  EXPECT_EQ(file.mhe.horizon, ref.horizon);
  EXPECT_EQ(file.mhe.Q, ref.Q);
  EXPECT_EQ(file.mhe.R, ref.R);
  EXPECT_EQ(file.mhe.P0, ref.P0);
  EXPECT_EQ(file.mhe.x0, ref.x0);
  EXPECT_EQ(file.mhe.bounds.x_lo, ref.bounds.x_lo);
  EXPECT_EQ(file.mhe.bounds.x_hi, ref.bounds.x_hi);
}

double max_abs_difference(const Mat& a, const Mat& b) { return (a - b).cwiseAbs().maxCoeff(); }

void expect_same_estimates(const std::string& solver, const char* name) {
  const ReferenceSystem sys = reactor_system();
  const io::SymbolicModelFile file = reactor_file();
  double worst = 0.0;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const Record rec = simulate(sys, seed);
    MheOptions o = estimator_options(sys);
    o.solver = solver;
    const MheResult builtin = MovingHorizonEstimator(sys.model, o).run(rec);
    const MheResult symbolic = MovingHorizonEstimator(file.model, o).run(rec);
    ASSERT_EQ(builtin.summary.failed_windows, 0) << "seed " << seed;
    ASSERT_EQ(symbolic.summary.failed_windows, 0) << "seed " << seed;
    const double d = max_abs_difference(symbolic.x_hat, builtin.x_hat);
    std::printf("reactor seed %d, %s: max |x_hat(symbolic) - x_hat(built-in)| = %.3g, J %.12g vs %.12g\n",
                static_cast<int>(seed), name, d, symbolic.total_cost, builtin.total_cost);
    EXPECT_LT(d, 1e-9) << "seed " << seed;
    EXPECT_NEAR(symbolic.total_cost, builtin.total_cost, 1e-9 * builtin.total_cost) << "seed " << seed;
    worst = std::max(worst, d);
  }
  std::printf("reactor, %s, five seeds: max |difference| %.3g\n", name, worst);
}

TEST(AccuracySymbolicReactor, SqpPathGivesTheBuiltInEstimates) { expect_same_estimates("sqp", "SQP"); }

TEST(AccuracySymbolicReactor, IpoptPathGivesTheBuiltInEstimates) { expect_same_estimates("ipopt", "Ipopt"); }

TEST(AccuracySymbolicReactor, EkfAndSmootherGiveTheBuiltInEstimates) {
  const ReferenceSystem sys = reactor_system();
  const io::SymbolicModelFile file = reactor_file();
  const Record rec = simulate(sys, 2);
  const KalmanOptions k{sys.Q, sys.R, sys.P0, sys.x0_prior};
  EXPECT_LT(max_abs_difference(kalman_filter(*file.model, rec.u, rec.y, k).x_filtered,
                               kalman_filter(*sys.model, rec.u, rec.y, k).x_filtered),
            1e-9);
  const MheOptions o = estimator_options(sys);
  const SmootherSolution a = full_information_smoother(*file.model, rec, o);
  const SmootherSolution b = full_information_smoother(*sys.model, rec, o);
  ASSERT_TRUE(a.success && b.success);
  EXPECT_LT(max_abs_difference(a.x, b.x), 1e-9);
}

}  // namespace
}  // namespace symbolic_reactor_accuracy
