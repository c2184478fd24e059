#include "bomhe/models/reference_systems.hpp"

#include <cmath>
#include <limits>

#include "bomhe/models/reactor.hpp"
#include "bomhe/models/rk4.hpp"

namespace bomhe {

namespace {

// Heat transfer (docs/conventions.md, "Reference systems"): the paper prints the equations but no constants;
// these are the project's.
constexpr double kHeatK1 = 0.3, kHeatK2 = 0.1, kHeatK3 = 0.2, kHeatKu = 2.0, kHeatTenv = 25.0;
constexpr double kHeatDt = 0.5;
constexpr int kHeatSubsteps = 10;

struct HeatOde {
  int nx = 3, nu = 1, ny = 2;

  template <class S>
  VecT<S> rhs(const VecT<S>& x, const Vec& u) const {
    VecT<S> d(3);
    d[0] = -kHeatK1 * (x[0] - kHeatTenv) + kHeatK2 * x[2] + kHeatKu * u[0];
    d[1] = S(1.0);
    d[2] = -kHeatK3 * (x[0] - kHeatTenv);
    return d;
  }
  template <class S>
  VecT<S> h(const VecT<S>& x) const {
    VecT<S> y(2);
    y << x[0], x[2];
    return y;
  }
};

// The M-step RK4 map of the affine ODE dx/dt = A x + B u + e in closed form. One step of length h is
// x+ = Φ x + Γ (B u + e) with Z = hA, Φ = I + Z + Z²/2 + Z³/6 + Z⁴/24, Γ = h (I + Z/2 + Z²/6 + Z³/24);
// M steps give Ad = Φ^M and the input/offset gain S = Σ_{i<M} Φ^i Γ.
std::shared_ptr<const LinearModel> rk4_affine_map(const Mat& A, const Mat& B, const Vec& e, const Mat& C,
                                                  double dt, int substeps) {
  const int n = static_cast<int>(A.rows());
  const double h = dt / substeps;
  const Mat I = Mat::Identity(n, n);
  const Mat Z = h * A;
  const Mat Z2 = Z * Z, Z3 = Z2 * Z, Z4 = Z3 * Z;
  const Mat Phi = I + Z + Z2 / 2.0 + Z3 / 6.0 + Z4 / 24.0;
  const Mat Gamma = h * (I + Z / 2.0 + Z2 / 6.0 + Z3 / 24.0);
  Mat Ad = I, S = Mat::Zero(n, n);
  for (int i = 0; i < substeps; ++i) {
    S += Ad * Gamma;
    Ad = Phi * Ad;
  }
  return std::make_shared<const LinearModel>(Ad, S * B, C, S * e);
}

Vec no_input(int) { return Vec(); }

}  // namespace

ReferenceSystem leak_system() {
  ReferenceSystem s;
  s.name = "leak";
  Mat A(5, 5);
  A << 0.89168, 0, 0, 0, 1.0,           //
      0.10832, 0.90518, 0, 0.04306, 0,  //
      0, 0.09482, 0.89524, 0, 0,        //
      0, 0, 0.10476, 0.89235, 0,        //
      0, 0, 0, 0, 0;
  s.linear = std::make_shared<const LinearModel>(A, Mat(5, 0), Mat::Identity(5, 5));
  s.model = s.linear;
  s.dt = 1.0;
  s.steps = 90;
  s.x0 = Vec::Zero(5);
  // Process noise G w with G = diag(-1,-1,-1,-1,1), w ~ N(0, diag(0,0,5,0,15)): covariance G W Gᵀ.
  const Vec G = (Vec(5) << -1, -1, -1, -1, 1).finished();
  const Vec W = (Vec(5) << 0, 0, 5, 0, 15).finished();
  s.process_noise = G.asDiagonal() * Mat(W.asDiagonal()) * G.asDiagonal();
  s.measurement_noise = Vec((Vec(5) << 8, 8, 8, 8, 4).finished()).asDiagonal();
  s.input_law = no_input;
  s.inputs = tabulate_inputs(s, s.steps);
  s.Q = Vec((Vec(5) << 5, 5, 5, 5, 15).finished()).asDiagonal();
  s.R = s.measurement_noise;
  s.P0 = 10.0 * Mat::Identity(5, 5);
  s.x0_prior = Vec::Zero(5);
  s.horizon = 10;
  s.mae_states = {2, 4};
  s.theta_lo = 0.0;
  s.theta_hi = 5.0;
  return s;
}

ReferenceSystem heat_system() {
  ReferenceSystem s;
  s.name = "heat";
  s.model = make_rk4_model(HeatOde{}, kHeatDt, kHeatSubsteps);
  // The printed system is affine, so its RK4 map is exactly affine too.
  Mat A(3, 3);
  A << -kHeatK1, 0, kHeatK2,  //
      0, 0, 0,                //
      -kHeatK3, 0, 0;
  const Mat B = (Mat(3, 1) << kHeatKu, 0, 0).finished();
  const Vec e = (Vec(3) << kHeatK1 * kHeatTenv, 1.0, kHeatK3 * kHeatTenv).finished();
  const Mat C = (Mat(2, 3) << 1, 0, 0, 0, 0, 1).finished();
  s.linear = rk4_affine_map(A, B, e, C, kHeatDt, kHeatSubsteps);
  s.dt = kHeatDt;
  s.steps = 100;
  s.x0 = (Vec(3) << 50, 0, 100).finished();
  // w on x1 with variance 1 per unit time, sampled as one N(0, dt) increment of x1 added after each
  // step. This neglects the O(dt²) part that the dynamics would spread into x3 within the sample.
  s.process_noise = Mat::Zero(3, 3);
  s.process_noise(0, 0) = kHeatDt * 1.0;
  s.measurement_noise = 5.0 * Mat::Identity(2, 2);
  s.input_law = [](int k) { return Vec::Constant(1, 1.0 + std::sin(0.1 * k)); };
  s.Q = Mat::Identity(3, 3);
  s.R = 5.0 * Mat::Identity(2, 2);
  s.P0 = 10.0 * Mat::Identity(3, 3);
  // The reference system's definition gives no prior mean for this system; the true initial state is used (P0
  // = 10 I expresses the confidence in it).
  s.x0_prior = s.x0;
  s.horizon = 10;
  s.mae_states = {0, 2};
  s.theta_lo = -2.0;
  s.theta_hi = 2.0;
  s.inputs = tabulate_inputs(s, s.steps);
  return s;
}

ReferenceSystem reactor_system() {
  ReferenceSystem s;
  s.name = "reactor";
  s.model = make_rk4_model(ReactorOde{}, reactor::kDt, reactor::kSubsteps);
  s.dt = reactor::kDt;
  s.steps = 120;
  s.x0 = (Vec(3) << 0.5, 0.05, 0.0).finished();
  s.Q = 1e-6 * Mat::Identity(3, 3);   // 0.001²
  s.R = Mat::Constant(1, 1, 0.0625);  // 0.25²
  // The applied noise equals the estimator's weights. The simulated state is not clipped at 0: with
  // this noise level it stays positive after k = 0 (c_A settles near 0.012, about six noise standard
  // deviations above 0; checked over 30 seeds in the tests), and clipping would change the model.
  s.process_noise = s.Q;
  s.measurement_noise = s.R;
  s.input_law = no_input;
  s.inputs = tabulate_inputs(s, s.steps);
  s.P0 = 0.25 * Mat::Identity(3, 3);  // 0.5²
  s.x0_prior = (Vec(3) << 1.0, 0.0, 4.0).finished();
  s.horizon = 10;
  s.x_lo = Vec::Zero(3);
  s.x_hi = Vec::Constant(3, std::numeric_limits<double>::infinity());
  s.mae_states = {0, 1, 2};
  s.theta_lo = std::numeric_limits<double>::quiet_NaN();
  s.theta_hi = std::numeric_limits<double>::quiet_NaN();
  return s;
}

std::vector<std::string> reactor_rate_constant_names() { return {"k1", "km1", "k2", "km2"}; }

Vec reactor_rate_constants() {
  return (Vec(4) << reactor::kK1, reactor::kKm1, reactor::kK2, reactor::kKm2).finished();
}

ModelFamily reactor_family() {
  return make_model_family(ReactorFamily{}, "reactor", reactor_rate_constant_names(),
                           reactor_rate_constants());
}

std::vector<std::string> reference_system_names() { return {"leak", "heat", "reactor"}; }

ReferenceSystem reference_system(const std::string& name) {
  if (name == "leak") return leak_system();
  if (name == "heat") return heat_system();
  if (name == "reactor") return reactor_system();
  std::string valid;
  for (const auto& n : reference_system_names()) valid += (valid.empty() ? "" : ", ") + n;
  throw InvalidInput("unknown reference system '" + name + "' (valid names: " + valid + ")");
}

Mat tabulate_inputs(const ReferenceSystem& sys, int steps) {
  if (steps < 0) throw InvalidInput("tabulate_inputs: steps must be >= 0, got " + std::to_string(steps));
  if (!sys.model || !sys.input_law)
    throw InvalidInput("tabulate_inputs: reference system '" + sys.name + "' has no model or input law");
  const int nu = sys.model->nu();
  Mat u(nu, steps + 1);
  for (int k = 0; k <= steps; ++k) {
    const Vec uk = sys.input_law(k);
    if (uk.size() != nu)
      throw InvalidInput("tabulate_inputs: input law of '" + sys.name + "' returned size " +
                         std::to_string(uk.size()) + " at k = " + std::to_string(k) + ", expected " +
                         std::to_string(nu));
    u.col(k) = uk;
  }
  return u;
}

}  // namespace bomhe
