#pragma once
// The 24-parameter case of an earlier review: a 2-input, 2-output, 4-state plant (eigenvalues 0.9 ± 0.2i,
// 0.7, 0.5 in a fixed non-modal basis), T = 200, record seed 3; every entry of A and B free in
// [−1.5, 1.5] with C known. Shared by tests/accuracy/accuracy_plant24.cpp and bench/bench_bo.cpp.
#include <Eigen/LU>
#include <cmath>
#include <memory>

#include "bomhe/engine/model_parametrization.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"

namespace bomhe::test {

struct Plant24 {
  ReferenceSystem sys;
  Record record;
  ModelParametrization param = ModelParametrization::general(4, 2, Mat::Identity(2, 4), -1.5, 1.5);
  Plant24() {
    Mat Am(4, 4);
    Am << 0.9, -0.2, 0, 0,  //
        0.2, 0.9, 0, 0,     //
        0, 0, 0.7, 0,       //
        0, 0, 0, 0.5;
    Mat T(4, 4);
    T << 1, 0.3, 0, 0.2,  //
        0, 1, 0.4, 0,     //
        0.1, 0, 1, 0.3,   //
        0, 0.2, 0, 1;
    const Mat A = T * Am * T.inverse();
    Mat B(4, 2);
    B << 0.5, 0, 0, 0.4, 0.3, 0.2, 0, 0.6;
    Mat C(2, 4);
    C << 1, 0, 0.5, 0, 0, 1, 0, 0.5;
    auto lin = std::make_shared<LinearModel>(A, B, C);
    sys.name = "plant24";
    sys.model = lin;
    sys.linear = lin;
    sys.steps = 200;
    sys.x0 = Vec::Zero(4);
    sys.process_noise = 0.01 * Mat::Identity(4, 4);
    sys.measurement_noise = 0.04 * Mat::Identity(2, 2);
    sys.input_law = [](int k) {
      return (Vec(2) << std::sin(0.07 * k) + (k / 25 % 2 ? 0.5 : -0.5), std::cos(0.13 * k)).finished();
    };
    sys.Q = 0.01 * Mat::Identity(4, 4);
    sys.R = 0.04 * Mat::Identity(2, 2);
    sys.P0 = Mat::Identity(4, 4);
    sys.x0_prior = Vec::Zero(4);
    sys.horizon = 10;
    sys.mae_states = {0, 1, 2, 3};
    sys.theta_lo = -1.5;
    sys.theta_hi = 1.5;
    sys.inputs = tabulate_inputs(sys, sys.steps);
    record = simulate(sys, 3);
    param = ModelParametrization(LinearModel(Mat::Zero(4, 4), Mat::Zero(4, 2), C), param.free_entries());
  }
};

}  // namespace bomhe::test
