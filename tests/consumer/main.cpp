// Estimates a scalar random walk with the installed library and checks the Kalman identity.
#include <bomhe/engine/moving_horizon_estimator.hpp>
#include <bomhe/models/linear_model.hpp>
#include <bomhe/solvers/filter/kalman.hpp>
#include <cmath>
#include <cstdio>
#include <memory>

int main() {
  using namespace bomhe;
  auto model = std::make_shared<LinearModel>(Mat::Constant(1, 1, 0.9), Mat(), Mat::Identity(1, 1));
  MheOptions opt;
  opt.horizon = 3;
  opt.Q = Mat::Constant(1, 1, 0.5);
  opt.R = Mat::Constant(1, 1, 2.0);
  opt.P0 = Mat::Constant(1, 1, 4.0);
  opt.x0 = Vec::Zero(1);
  Record rec;
  rec.y.resize(1, 20);
  for (int k = 0; k < 20; ++k) rec.y(0, k) = std::sin(0.3 * k);
  MovingHorizonEstimator mhe(model, opt);
  const MheResult r = mhe.run(rec);
  KalmanOptions kf{opt.Q, opt.R, opt.P0, opt.x0};
  const KalmanResult k = kalman_filter(*model, rec.u, rec.y, kf);
  const double diff = (r.x_hat - k.x_filtered).cwiseAbs().maxCoeff();
  std::printf("consumer: J = %.6f, max |MHE - KF| = %.3g\n", r.total_cost, diff);
  return diff < 1e-9 ? 0 : 1;
}
