// The prediction-error and simulation objectives (engine/prediction_error.hpp): their Jacobians and
// gradients against central differences at random θ (with the likelihood's, the learner's third
// objective), the Levenberg–Marquardt learner's guards, and prediction-error recovery of simulated
// innovation-form systems within the confidence region of the noise.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <limits>

#include "bomhe/engine/bomhe_learner.hpp"
#include "bomhe/engine/canonical_start.hpp"
#include "bomhe/engine/kalman_objective.hpp"
#include "bomhe/engine/model_validation.hpp"
#include "bomhe/engine/prediction_error.hpp"
#include "bomhe/engine/subspace_start.hpp"
#include "bomhe/models/observable_canonical.hpp"
#include "bomhe/models/random.hpp"
#include "support/finite_difference.hpp"
#include "support/random_systems.hpp"

using namespace bomhe;
using bomhe::testing::fd_gradient;
using bomhe::testing::fd_jacobian;
using bomhe::testing::scaled_error;

namespace {

// Every entry of A, B, C, c free (and K with the prediction error): all branches of the recursion.
ModelParametrization full_parametrization(const LinearModel& m, bool gain) {
  std::vector<FreeEntry> free =
      ModelParametrization::general(m.nx(), m.nu(), m.C(), -10.0, 10.0, true, true).free_entries();
  if (gain)
    for (int i = 0; i < m.nx(); ++i)
      for (int j = 0; j < m.ny(); ++j) free.push_back({'K', i, j, -10.0, 10.0});
  return ModelParametrization(m, free);
}

// z = (θ, x0) near the case's model: its entries perturbed by 2 %, a small gain, a random x0.
Vec random_point(const ModelParametrization& p, const LinearModel& m, std::uint64_t seed) {
  Rng rng(seed);
  const Mat K = 0.1 * Mat::Ones(m.nx(), m.ny());
  Vec th = p.theta(m, nullptr, nullptr, &K);
  for (Eigen::Index i = 0; i < th.size(); ++i) th[i] *= 1.0 + 0.02 * rng.normal();
  Vec z(th.size() + m.nx());
  z << th, rng.normal(m.nx());
  return z;
}

void check_derivatives(LearnObjective objective, std::uint64_t seed, int nx, int nu, int ny, double missing) {
  const auto c = bomhe::testing::random_linear_case(seed, nx, nu, ny, 50, missing);
  const ModelParametrization p =
      full_parametrization(*c.model, objective == LearnObjective::prediction_error);
  ErrorObjective obj(c.record, p, objective);
  const Vec z = random_point(p, *c.model, seed + 100);
  const ErrorObjectiveOutput out = obj.evaluate(z, true);
  ASSERT_TRUE(out.success);
  const Mat J = out.jacobian;
  const Vec g = out.gradient;
  auto errors = [&](const Vec& at) {
    const Mat e = obj.evaluate(at, false).errors;
    return Vec(Eigen::Map<const Vec>(e.data(), e.size()));
  };
  auto value = [&](const Vec& at) { return obj.evaluate(at, false).value; };
  const Mat Jfd = fd_jacobian(errors, z);
  const Vec gfd = fd_gradient(value, z);
  EXPECT_LT(scaled_error(J, Jfd), 1e-6) << learn_objective_name(objective) << " seed " << seed;
  EXPECT_LT(scaled_error(g, gfd), 1e-5 * std::max(1.0, gfd.cwiseAbs().maxCoeff()))
      << learn_objective_name(objective) << " seed " << seed;
}

}  // namespace

TEST(ErrorObjective, PredictionErrorDerivativesMatchCentralDifferences) {
  for (std::uint64_t seed : {1, 2, 3})
    check_derivatives(LearnObjective::prediction_error, seed, 3, 1, 1, 0.0);
  for (std::uint64_t seed : {4, 5}) check_derivatives(LearnObjective::prediction_error, seed, 4, 2, 2, 0.1);
}

TEST(ErrorObjective, SimulationDerivativesMatchCentralDifferences) {
  for (std::uint64_t seed : {6, 7}) check_derivatives(LearnObjective::simulation, seed, 3, 1, 1, 0.0);
  for (std::uint64_t seed : {8, 9}) check_derivatives(LearnObjective::simulation, seed, 4, 2, 2, 0.1);
}

// The third objective at random θ, on the same kind of case (its own tests cover more).
TEST(ErrorObjective, LikelihoodGradientMatchesCentralDifferencesAtRandomTheta) {
  for (std::uint64_t seed : {11, 12}) {
    const auto c = bomhe::testing::random_linear_case(seed, 3, 1, 2, 50, 0.1);
    const ModelParametrization p = ModelParametrization::general(3, 1, c.model->C(), -10.0, 10.0, true, true);
    Rng rng(seed);
    Vec th = p.theta(*c.model);
    for (Eigen::Index i = 0; i < th.size(); ++i) th[i] *= 1.0 + 0.02 * rng.normal();
    KalmanObjective kf(c.record, c.options, p);
    const Vec g = kf.evaluate(th, true).dnll;
    const Vec gfd = fd_gradient([&](const Vec& t) { return kf.evaluate(t, false).nll; }, th);
    EXPECT_LT(scaled_error(g, gfd), 1e-5 * std::max(1.0, gfd.cwiseAbs().maxCoeff())) << "seed " << seed;
  }
}

TEST(ErrorObjective, ValueIsHalfNLogDetOfTheErrorCovariance) {
  const auto c = bomhe::testing::random_linear_case(21, 3, 1, 2, 40);
  const ModelParametrization p = full_parametrization(*c.model, true);
  ErrorObjective obj(c.record, p, LearnObjective::prediction_error);
  const Vec z = random_point(p, *c.model, 22);
  const ErrorObjectiveOutput& out = obj.evaluate(z, false);
  // An independent pass of the predictor.
  const LinearModel m = obj.model(z);
  const Mat K = obj.gain(z);
  Vec x = z.tail(3);
  Mat S = Mat::Zero(2, 2);
  for (Eigen::Index k = 0; k < c.record.samples(); ++k) {
    const Vec e = c.record.y.col(k) - m.C() * x;
    S += e * e.transpose();
    x = m.A() * x + m.B() * c.record.u.col(k) + m.c() + K * e;
  }
  S /= static_cast<double>(c.record.samples());
  EXPECT_NEAR(out.value, 0.5 * c.record.samples() * std::log(S.determinant()), 1e-9 * std::abs(out.value));
}

TEST(ErrorObjective, RejectsWhatDoesNotBelong) {
  const auto c = bomhe::testing::random_linear_case(31, 2, 1, 1, 20);
  const ModelParametrization with_gain = full_parametrization(*c.model, true);
  EXPECT_THROW(ErrorObjective(c.record, with_gain, LearnObjective::simulation), InvalidInput);
  EXPECT_THROW(ErrorObjective(c.record, with_gain, LearnObjective::likelihood), InvalidInput);
  std::vector<FreeEntry> noise = with_gain.free_entries();
  noise.push_back({'R', 0, 0, -5.0, 5.0});
  EXPECT_THROW(
      ErrorObjective(c.record, ModelParametrization(*c.model, noise), LearnObjective::prediction_error),
      InvalidInput);
  LearnerOptions o;
  o.objective = LearnObjective::likelihood;
  EXPECT_THROW(BomheLearner(with_gain, o), InvalidInput);  // K entries need the prediction error
  ErrorObjective ok(c.record, with_gain, LearnObjective::prediction_error);
  EXPECT_THROW(ok.evaluate(Vec::Zero(3), false), InvalidInput);
}

TEST(StabilityLimit, AdmitsTheStart) {
  EXPECT_EQ(stability_limit(1e-3, 0.5), 1.0 - 1e-3);
  EXPECT_GT(stability_limit(1e-3, 0.99904), 0.99904);
  EXPECT_LT(stability_limit(1e-3, 0.99904), 1.0);
  EXPECT_EQ(stability_limit(1e-3, 1.2), 1.2);
}

namespace {

// A random innovation-form system x⁺ = A x + B u + K e, y = C x + e in observable canonical form with
// A and A − K C stable, its record (white-noise input, e ~ N(0, σ² I)).
struct InnovationSystem {
  LinearModel model;
  Mat K;
  Record record;
};

InnovationSystem innovation_system(std::uint64_t seed, int nx, int ny, int T, double sigma) {
  Rng rng(seed);
  for (;;) {
    const int nu = ny;
    Mat Af = Eigen::Map<const Mat>(rng.normal(nx * nx).data(), nx, nx);
    Af *= (0.85 + 0.1 * rng.uniform()) / spectral_radius(Af);
    Mat B = Eigen::Map<const Mat>(rng.normal(nx * nu).data(), nx, nu);
    Mat C = Eigen::Map<const Mat>(rng.normal(ny * nx).data(), ny, nx);
    Mat K = 0.3 * Eigen::Map<const Mat>(rng.normal(nx * ny).data(), nx, ny);
    if (!(spectral_radius(Af - K * C) < 0.9)) continue;
    const ObservableCanonical oc = observable_canonical(LinearModel(Af, B, C));
    const Mat Kc = oc.T * K;
    Record rec;
    rec.u = Eigen::Map<const Mat>(rng.normal(nu * T).data(), nu, T);
    rec.y.resize(ny, T);
    rec.t = Vec::LinSpaced(T, 0.0, T - 1.0);
    Vec x = Vec::Zero(nx);
    for (int k = 0; k < T; ++k) {
      const Vec e = sigma * rng.normal(ny);
      rec.y.col(k) = oc.model.C() * x + e;
      x = oc.model.A() * x + oc.model.B() * rec.u.col(k) + Kc * e;
    }
    return {oc.model, Kc, rec};
  }
}

}  // namespace

// From the subspace start, prediction-error learning recovers the canonical (A, B, K) of the system
// within the confidence region of its noise: the true θ inside the likelihood-ratio region at the χ²_d
// 0.9999 quantile (Wilson–Hilferty), with a fit at least the truth's. Also: never worse than its start.
TEST(PredictionErrorLearner, RecoversInnovationFormSystems) {
  int runs = 0;
  for (int ny : {1, 2})
    for (int nx = 2; nx <= 5; ++nx) {
      if (ny == 2 && nx < 2) continue;
      for (std::uint64_t seed : {1u, 2u, 3u}) {
        const InnovationSystem sys = innovation_system(1000 * nx + 100 * ny + seed, nx, ny, 1500, 0.1);
        LearnerOptions options;
        options.objective = LearnObjective::prediction_error;
        options.mhe.Q = 0.01 * Mat::Identity(nx, nx);
        options.mhe.R = 0.01 * Mat::Identity(ny, ny);
        options.mhe.P0 = Mat::Identity(nx, nx);
        options.mhe.x0 = Vec::Zero(nx);
        const SubspaceStart start = identify_learner_start(sys.record, nx, false, options);
        MheOptions mhe = options.mhe;
        const CanonicalStart cs = canonical_start(start.model, mhe);
        const ObservableCanonical truth_oc = observable_canonical(sys.model);
        if (cs.indices != truth_oc.indices) continue;  // a different structure: not comparable entry-wise
        std::vector<FreeEntry> free;
        for (const auto& rc : cs.free_A) free.push_back({'A', rc.first, rc.second, -1.0, 1.0});
        for (int i = 0; i < nx; ++i)
          for (int j = 0; j < ny; ++j) free.push_back({'B', i, j, -1.0, 1.0});
        for (int i = 0; i < nx; ++i)
          for (int j = 0; j < ny; ++j) free.push_back({'K', i, j, -1.0, 1.0});
        const Vec start_theta = ModelParametrization(*cs.base, free).theta(*cs.base, nullptr, nullptr, &cs.K);
        for (std::size_t i = 0; i < free.size(); ++i) {  // a box that only keeps the search finite
          const double t = start_theta[static_cast<Eigen::Index>(i)];
          free[i].lo = t - 100.0 * std::max(std::abs(t), 1.0);
          free[i].hi = t + 100.0 * std::max(std::abs(t), 1.0);
        }
        const ModelParametrization param(*cs.base, free);
        options.mhe = mhe;
        options.gain = cs.K;
        options.initial_theta = {param.theta(*cs.base, nullptr, nullptr, &cs.K)};
        BomheLearner learner(param, options);
        const LearnResult r = learner.learn(sys.record);
        EXPECT_LE(r.value, r.start_value);
        // The likelihood-ratio region: 2 (V(θ) − V(θ̂)) ≤ χ²_d, V the concentrated −log L (x0 of θ̂
        // for both: conservative for θ). The Wald form with the Gauss–Newton covariance is not used:
        // near a pole–zero cancellation the MIMO canonical form's covariance is nearly singular.
        ErrorObjective obj(sys.record, param, LearnObjective::prediction_error, cs.K);
        const int d = param.dimension();
        Vec zt(d + nx);
        zt << param.theta(sys.model, nullptr, nullptr, &sys.K), r.x0;
        const double v_truth = obj.evaluate(zt, false).value;
        const double h = 2.0 / (9.0 * d), zq = 3.719;  // z of 0.9999
        const double chi2 = d * std::pow(1.0 - h + zq * std::sqrt(h), 3.0);
        EXPECT_LT(r.value, v_truth) << "nx " << nx << " ny " << ny << " seed "
                                    << seed;  // at least the truth's fit
        EXPECT_LT(2.0 * (v_truth - r.value), chi2)
            << "nx " << nx << " ny " << ny << " seed " << seed << ": " << r.brief_report();
        ++runs;
      }
    }
  EXPECT_GE(runs, 18);  // most cases keep the generic structure
}

// The simulation objective from a perturbed start on an output-error system: lowers its objective,
// reaches the noise level, and keeps A stable.
TEST(SimulationLearner, ReachesTheNoiseLevelOfAnOutputErrorSystem) {
  const InnovationSystem sys = innovation_system(77, 3, 1, 800, 0.0);
  Record rec = sys.record;
  Rng rng(78);
  for (Eigen::Index k = 0; k < rec.samples(); ++k) rec.y(0, k) += 0.05 * rng.normal();
  const ObservableCanonical oc = observable_canonical(sys.model);
  std::vector<FreeEntry> free;
  for (const auto& rc : oc.free_A()) free.push_back({'A', rc.first, rc.second, -10.0, 10.0});
  for (int i = 0; i < 3; ++i) free.push_back({'B', i, 0, -10.0, 10.0});
  const ModelParametrization param(sys.model, free);
  LearnerOptions options;
  options.objective = LearnObjective::simulation;
  options.mhe.Q = 0.01 * Mat::Identity(3, 3);
  options.mhe.R = 0.01 * Mat::Identity(1, 1);
  options.mhe.P0 = Mat::Identity(3, 3);
  Vec th = param.theta(sys.model);
  th *= 0.97;
  options.initial_theta = {th};
  const LearnResult r = BomheLearner(param, options).learn(rec);
  EXPECT_LT(r.value, r.start_value);
  EXPECT_LT(r.spectral_radius, 1.0 - options.stability_margin);
  ErrorObjective obj(rec, param, LearnObjective::simulation);
  Vec z(param.dimension() + 3);
  z << r.theta, r.x0;
  const double rms = std::sqrt(obj.evaluate(z, false).sigma(0, 0));
  EXPECT_LT(rms, 0.05 * 1.05);
  EXPECT_GT(rms, 0.05 * 0.9);
}

// validate_model with the innovation form's gain runs the same predictor: at the learner's z its
// log-likelihood is −(V + constant) with R = Σ̂, and its innovations are the learner's errors.
TEST(ErrorObjective, ValidationWithTheGainRunsTheSamePredictor) {
  const auto c = bomhe::testing::random_linear_case(41, 3, 1, 2, 80, 0.05);
  const ModelParametrization p = full_parametrization(*c.model, true);
  ErrorObjective obj(c.record, p, LearnObjective::prediction_error);
  Vec z = random_point(p, *c.model, 42);
  // A stable predictor A − K C (its errors stay of the data's size).
  for (int i = 0; i < 60 && !(spectral_radius(obj.model(z).A() - obj.gain(z) * obj.model(z).C()) < 0.98); ++i)
    for (int j = 0; j < p.dimension(); ++j)
      if (p.free_entries()[static_cast<std::size_t>(j)].matrix == 'K') z[j] *= 0.5;
  ASSERT_LT(spectral_radius(obj.model(z).A() - obj.gain(z) * obj.model(z).C()), 0.98);
  const ErrorObjectiveOutput out = obj.evaluate(z, false);
  ValidationOptions vo;
  vo.Q = Mat::Identity(3, 3);
  vo.R = out.sigma;
  vo.P0 = Mat::Identity(3, 3);
  vo.x0 = z.tail(3);
  vo.K = obj.gain(z);
  vo.max_lag = 5;
  const ValidationResult v = validate_model(obj.model(z), c.record, vo);
  // With missing components the likelihood of validate uses each sample's observed block of R; on
  // the fully observed samples the two agree term by term, so compare on a fully observed record too.
  for (Eigen::Index k = 0; k < c.record.samples(); ++k)
    for (int i = 0; i < 2; ++i)
      if (std::isfinite(c.record.y(i, k))) {
        EXPECT_NEAR(v.innovations(i, k), out.errors(i, k), 1e-10 * std::max(1.0, std::abs(out.errors(i, k))));
      }
  Record full = c.record;
  for (Eigen::Index k = 0; k < full.samples(); ++k)
    for (int i = 0; i < 2; ++i)
      if (!std::isfinite(full.y(i, k))) full.y(i, k) = 0.0;
  ErrorObjective obj_full(full, p, LearnObjective::prediction_error);
  const ErrorObjectiveOutput of = obj_full.evaluate(z, false);
  vo.R = of.sigma;
  const ValidationResult vf = validate_model(obj_full.model(z), full, vo);
  EXPECT_NEAR(vf.log_likelihood, -(of.value + obj_full.objective_constant()), 1e-8 * std::abs(of.value));
  // And the x0 validate estimates for the gain's predictor is the least-squares one: no worse.
  vo.x0 = Vec();
  const ValidationResult ve = validate_model(obj_full.model(z), full, vo);
  EXPECT_GE(ve.log_likelihood, vf.log_likelihood - 1e-9);
  EXPECT_EQ(ve.diffuse_samples, 0);
}
