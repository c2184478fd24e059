// The Kalman-filter form of J(θ) and of the likelihood against LinearMhePass (the window-by-window
// CHOLMOD pass), and their analytic gradients against central finite differences.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>

#include "bomhe/engine/kalman_objective.hpp"
#include "bomhe/engine/linear_mhe_pass.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/random.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "bomhe/solvers/filter/kalman.hpp"

using namespace bomhe;

namespace {

struct Case {
  std::string name;
  Record rec;
  MheOptions mhe;
  ModelParametrization param;
  Vec theta;  // a point to check at
};

// Knocks out a deterministic pattern of measurements (whole samples and single components).
void add_missing(Record& rec) {
  for (int k = 3; k < rec.samples(); k += 7) rec.y(0, k) = std::numeric_limits<double>::quiet_NaN();
  for (int k = 5; k < rec.samples(); k += 11)
    rec.y.col(k).setConstant(std::numeric_limits<double>::quiet_NaN());
}

Case leak_case(bool missing) {
  const ReferenceSystem sys = leak_system();
  Record rec = simulate(sys, 2, 60);
  if (missing) add_missing(rec);
  ModelParametrization p = ModelParametrization::nonzeros_of_A(*sys.linear, sys.theta_lo, sys.theta_hi);
  Vec th = p.theta(*sys.linear);
  th *= 0.97;
  return {missing ? "leak, missing" : "leak", rec, estimator_options(sys), p, th};
}

Case heat_case(bool noise) {
  const ReferenceSystem sys = heat_system();
  Record rec = simulate(sys, 1, 80);
  add_missing(rec);
  MheOptions mhe = estimator_options(sys);
  ModelParametrization g = ModelParametrization::general(3, 1, sys.linear->C(), sys.theta_lo, sys.theta_hi,
                                                         false, true, -10.0, 10.0);
  std::vector<FreeEntry> free = g.free_entries();
  LinearModel base(sys.linear->A(), sys.linear->B(), sys.linear->C(), sys.linear->c());
  if (noise) {
    for (int i = 0; i < 3; ++i) free.push_back({'Q', i, 0, -20.0, 5.0});
    for (int i = 0; i < 2; ++i) free.push_back({'R', i, 0, -20.0, 5.0});
  }
  ModelParametrization p(base, free);
  Vec th = noise ? p.theta(base, &mhe.Q, &mhe.R) : p.theta(base);
  th.head(9) *= 0.98;
  th.tail(noise ? 5 : 0).array() += 0.3;
  return {noise ? "heat, offset, noise" : "heat, offset", rec, mhe, p, th};
}

// A random 3-state, 2-input, 2-output system with every entry of A, B, C and c free.
Case random_case(std::uint64_t seed, bool noise) {
  Rng rng(seed);
  const int nx = 3, nu = 2, ny = 2;
  Mat A(nx, nx), B(nx, nu), C(ny, nx);
  Vec c(nx);
  for (int i = 0; i < A.size(); ++i) A.data()[i] = 0.3 * rng.normal();
  for (int i = 0; i < B.size(); ++i) B.data()[i] = rng.normal();
  for (int i = 0; i < C.size(); ++i) C.data()[i] = rng.normal();
  for (int i = 0; i < nx; ++i) c[i] = 0.1 * rng.normal();
  const LinearModel m(A, B, C, c);
  Mat inputs(nu, 70);
  for (int i = 0; i < inputs.size(); ++i) inputs.data()[i] = rng.normal();
  Record rec =
      simulate(m, inputs, Vec::Zero(nx), 0.01 * Mat::Identity(nx, nx), 0.04 * Mat::Identity(ny, ny), seed);
  add_missing(rec);
  MheOptions mhe;
  mhe.horizon = 6;
  mhe.Q = 0.02 * Mat::Identity(nx, nx);
  mhe.Q(0, 1) = mhe.Q(1, 0) = 0.005;
  mhe.R = 0.05 * Mat::Identity(ny, ny);
  mhe.P0 = Mat::Identity(nx, nx);
  mhe.x0 = Vec::Constant(nx, 0.1);
  std::vector<FreeEntry> free =
      ModelParametrization::general(nx, nu, C, -3, 3, true, true, -3, 3).free_entries();
  if (noise) {
    for (int i = 0; i < nx; ++i) free.push_back({'Q', i, 0, -20.0, 5.0});
    for (int i = 0; i < ny; ++i) free.push_back({'R', i, 0, -20.0, 5.0});
  }
  ModelParametrization p(m, free);
  Vec th = noise ? p.theta(m, &mhe.Q, &mhe.R) : p.theta(m);
  return {"random " + std::to_string(seed) + (noise ? ", noise" : ""), rec, mhe, p, th};
}

std::vector<Case> all_cases() {
  return {leak_case(false),      leak_case(true),      heat_case(false),    heat_case(true),
          random_case(1, false), random_case(2, true), random_case(3, true)};
}

TEST(KalmanObjective, EqualsTheWindowByWindowMhePass) {
  for (const Case& c : all_cases()) {
    if (c.param.has_noise()) continue;  // LinearMhePass has fixed Q, R
    LinearMhePass pass(c.rec, c.mhe);
    KalmanObjective kf(c.rec, c.mhe, c.param);
    for (double scale : {1.0, 0.9}) {
      const Vec th = scale * c.theta;
      const PassOutput& ref = pass.evaluate(c.param.model(th));
      const KalmanObjectiveOutput& out = kf.evaluate(th, false);
      ASSERT_TRUE(ref.success && out.success) << c.name;
      EXPECT_NEAR(out.J, ref.total_cost, 1e-9 * std::abs(ref.total_cost)) << c.name;
      EXPECT_NEAR(out.nll, ref.neg_log_likelihood, 1e-9 * std::max(1.0, std::abs(ref.neg_log_likelihood)))
          << c.name;
    }
  }
}

TEST(KalmanObjective, LogVarianceEntriesEqualThePassWithThoseCovariances) {
  const Case c = random_case(2, true);
  KalmanObjective kf(c.rec, c.mhe, c.param);
  const KalmanObjectiveOutput out = kf.evaluate(c.theta, false);
  MheOptions mhe = c.mhe;
  mhe.Q = c.param.noise_Q(c.theta, c.mhe.Q);
  mhe.R = c.param.noise_R(c.theta, c.mhe.R);
  LinearMhePass pass(c.rec, mhe);
  const PassOutput& ref = pass.evaluate(c.param.model(c.theta));  // owned by pass
  EXPECT_NEAR(out.J, ref.total_cost, 1e-9 * std::abs(ref.total_cost));
  EXPECT_NEAR(out.nll, ref.neg_log_likelihood, 1e-9 * std::abs(ref.neg_log_likelihood));
}

TEST(KalmanObjective, GradientsMatchCentralFiniteDifferences) {
  for (const Case& c : all_cases()) {
    KalmanObjective kf(c.rec, c.mhe, c.param);
    const KalmanObjectiveOutput out = kf.evaluate(c.theta, true);
    ASSERT_TRUE(out.success) << c.name;
    ASSERT_EQ(out.dJ.size(), c.param.dimension());
    for (int i = 0; i < c.param.dimension(); ++i) {
      const double h = 1e-5 * std::max(1.0, std::abs(c.theta[i]));
      Vec tp = c.theta, tm = c.theta;
      tp[i] += h;
      tm[i] -= h;
      const KalmanObjectiveOutput p = kf.evaluate(tp, false);
      const KalmanObjectiveOutput m = kf.evaluate(tm, false);
      const double fdJ = (p.J - m.J) / (2 * h), fdL = (p.nll - m.nll) / (2 * h);
      // Relative 1e-6 of the gradient's scale (a component that is ~0 is held to the scale).
      const double sJ = std::max(std::abs(fdJ), 1e-3 * out.dJ.norm());
      const double sL = std::max(std::abs(fdL), 1e-3 * out.dnll.norm());
      EXPECT_NEAR(out.dJ[i], fdJ, 1e-6 * sJ) << c.name << " dJ/d" << c.param.describe(i);
      EXPECT_NEAR(out.dnll[i], fdL, 1e-6 * sL) << c.name << " dNLL/d" << c.param.describe(i);
    }
  }
}

// d = 50 (5 states, 2 inputs, 2 outputs, A, B, C, c free), T = 1000: the cost of the gradient
// against the value alone (printed; docs/learning-from-data.md quotes it), spot-checked by FD.
TEST(KalmanObjective, FiftyParametersCost) {
  Rng rng(7);
  const int nx = 5, nu = 2, ny = 2, T = 1000;
  Mat A(nx, nx), B(nx, nu), C(ny, nx);
  for (int i = 0; i < A.size(); ++i) A.data()[i] = 0.2 * rng.normal();
  for (int i = 0; i < B.size(); ++i) B.data()[i] = rng.normal();
  for (int i = 0; i < C.size(); ++i) C.data()[i] = rng.normal();
  const LinearModel m(A, B, C, Vec::Constant(nx, 0.1));
  Mat inputs(nu, T);
  for (int i = 0; i < inputs.size(); ++i) inputs.data()[i] = rng.normal();
  const Record rec =
      simulate(m, inputs, Vec::Zero(nx), 0.01 * Mat::Identity(nx, nx), 0.04 * Mat::Identity(ny, ny), 3);
  MheOptions mhe;
  mhe.horizon = 10;
  mhe.Q = 0.01 * Mat::Identity(nx, nx);
  mhe.R = 0.04 * Mat::Identity(ny, ny);
  mhe.P0 = Mat::Identity(nx, nx);
  mhe.x0 = Vec::Zero(nx);
  const ModelParametrization p(m, ModelParametrization::general(nx, nu, C, -3, 3, true, true).free_entries());
  ASSERT_EQ(p.dimension(), 50);
  KalmanObjective kf(rec, mhe, p);
  const Vec th = p.theta(m);
  auto seconds = [&](bool gradient) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int r = 0; r < 3; ++r) kf.evaluate(th, gradient);
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / 3;
  };
  const double t_value = seconds(false), t_grad = seconds(true);
  std::printf("KalmanObjective d = 50, T = 1000: value %.2f ms, value + gradient %.2f ms (%.1fx)\n",
              1e3 * t_value, 1e3 * t_grad, t_grad / t_value);
  const KalmanObjectiveOutput out = kf.evaluate(th, true);
  for (int i : {0, 24, 30, 44, 49}) {
    const double h = 1e-5;
    Vec tp = th, tm = th;
    tp[i] += h;
    tm[i] -= h;
    const double fd = (kf.evaluate(tp, false).nll - kf.evaluate(tm, false).nll) / (2 * h);
    EXPECT_NEAR(out.dnll[i], fd, 1e-6 * std::max(std::abs(fd), 1e-3 * out.dnll.norm())) << p.describe(i);
  }
}

// Nearly noise-free and high order (8 states, Q = 1e-12 I, R = 1e-10 I against P0 = 1e4 I): the
// square-root form keeps S positive definite; the likelihood is the Kalman filter's (also square root)
// and its gradient still matches central differences.
TEST(KalmanObjective, NearlyNoiseFreeHighOrderModel) {
  Rng rng(71);
  const int nx = 8, nu = 1, ny = 2;
  Mat A(nx, nx), B(nx, nu), C(ny, nx);
  for (int i = 0; i < A.size(); ++i) A.data()[i] = rng.normal();
  for (int i = 0; i < B.size(); ++i) B.data()[i] = rng.normal();
  for (int i = 0; i < C.size(); ++i) C.data()[i] = rng.normal();
  A *= 0.95 / spectral_radius(A);
  const LinearModel m(A, B, C);
  Mat inputs(nu, 120);
  for (int i = 0; i < inputs.size(); ++i) inputs.data()[i] = rng.normal();
  const Record rec = simulate(m, inputs, 3.0 * rng.normal(nx), 1e-12 * Mat::Identity(nx, nx),
                              1e-10 * Mat::Identity(ny, ny), 72);
  MheOptions mhe;
  mhe.horizon = 5;
  mhe.Q = 1e-12 * Mat::Identity(nx, nx);
  mhe.R = 1e-10 * Mat::Identity(ny, ny);
  mhe.P0 = 1e4 * Mat::Identity(nx, nx);
  mhe.x0 = Vec::Zero(nx);
  std::vector<FreeEntry> free;
  for (int j = 0; j < nx; ++j) free.push_back({'B', j, 0, -10.0, 10.0});
  const ModelParametrization p(m, free);
  const Vec theta = p.theta(m);
  KalmanObjective kf(rec, mhe, p);
  const KalmanObjectiveOutput out = kf.evaluate(theta, true);
  ASSERT_TRUE(out.success);
  const KalmanResult ref = kalman_filter(m, rec.u, rec.y, KalmanOptions{mhe.Q, mhe.R, mhe.P0, mhe.x0});
  EXPECT_NEAR(out.nll, ref.neg_log_likelihood, 1e-9 * std::abs(ref.neg_log_likelihood));
  for (int i = 0; i < p.dimension(); ++i) {
    const double h = 1e-6;
    Vec tp = theta, tm = theta;
    tp[i] += h;
    tm[i] -= h;
    const double fd = (kf.evaluate(tp, false).nll - kf.evaluate(tm, false).nll) / (2 * h);
    EXPECT_NEAR(out.dnll[i], fd, 1e-4 * std::max(std::abs(fd), 1e-3 * out.dnll.norm())) << p.describe(i);
  }
}

TEST(KalmanObjective, UnstableModelOrBadInputIsReported) {
  const Case c = leak_case(false);
  EXPECT_THROW(KalmanObjective(c.rec, c.mhe, c.param).evaluate(Vec::Zero(2), false), InvalidInput);
  Record wrong = c.rec;
  wrong.y.conservativeResize(1, Eigen::NoChange);
  EXPECT_THROW(KalmanObjective(wrong, c.mhe, c.param), InvalidInput);
}

}  // namespace
