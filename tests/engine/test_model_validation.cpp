// Validation metrics (engine/model_validation), the record's initial state (engine/initial_state)
// and the per-step outputs of the MHE (ŷ_{t|t−1}, diag P⁺_t), each against an independent
// computation: hand-written loops, closed forms, a scalar Kalman filter, the exact diffuse filter.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <cmath>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "bomhe/engine/initial_state.hpp"
#include "bomhe/engine/model_validation.hpp"
#include "bomhe/engine/moving_horizon_estimator.hpp"
#include "bomhe/models/random.hpp"
#include "bomhe/models/simulate.hpp"
#include "bomhe/solvers/filter/kalman.hpp"
#include "bomhe/solvers/identification/identified_model.hpp"
#include "support/random_systems.hpp"

namespace {

using namespace bomhe;
constexpr double kLog2Pi = 1.8378770664093454836;

ValidationOptions options(const Mat& Q, const Mat& R, const Mat& P0, bool diffuse = false) {
  ValidationOptions o;
  o.Q = Q;
  o.R = R;
  o.P0 = P0;
  o.P0_diffuse = diffuse;
  return o;
}

// A stable 2-state SISO model with an offset.
LinearModel two_state() {
  Mat A(2, 2), B(2, 1), C(1, 2);
  A << 0.9, 0.2, -0.1, 0.7;
  B << 0.5, 1.0;
  C << 1.0, 0.3;
  return LinearModel(A, B, C, Vec::Constant(2, 0.1));
}

Mat input_signal(int n, std::uint64_t seed) {
  Rng rng(seed);
  Mat u(1, n);
  for (int k = 0; k < n; ++k) u(0, k) = rng.normal();
  return u;
}

TEST(ModelValidation, FitPercentAndRmsMatchHandWrittenLoops) {
  Rng rng(3);
  Vec y(50), yh(50);
  for (int k = 0; k < 50; ++k) {
    y[k] = 2.0 + rng.normal();
    yh[k] = y[k] + 0.3 * rng.normal();
  }
  double mean = 0.0;
  for (int k = 0; k < 50; ++k) mean += y[k] / 50.0;
  double e2 = 0.0, d2 = 0.0;
  for (int k = 0; k < 50; ++k) {
    e2 += (y[k] - yh[k]) * (y[k] - yh[k]);
    d2 += (y[k] - mean) * (y[k] - mean);
  }
  EXPECT_NEAR(fit_percent(y, yh), 100.0 * (1.0 - std::sqrt(e2 / d2)), 1e-12);
  EXPECT_NEAR(rms_difference(y, yh), std::sqrt(e2 / 50.0), 1e-14);
  EXPECT_DOUBLE_EQ(fit_percent(y, y), 100.0);
  EXPECT_NEAR(fit_percent(y, Vec::Constant(50, mean)), 0.0, 1e-12);  // the mean is a 0 % fit
  EXPECT_TRUE(std::isnan(fit_percent(Vec::Constant(5, 1.0), Vec::Zero(5))));
  // Missing samples are skipped.
  Vec ym = y;
  ym[7] = std::nan("");
  Vec y49(49), yh49(49);
  for (int k = 0, j = 0; k < 50; ++k)
    if (k != 7) {
      y49[j] = y[k];
      yh49[j++] = yh[k];
    }
  EXPECT_NEAR(fit_percent(ym, yh), fit_percent(y49, yh49), 1e-12);
}

TEST(ModelValidation, ExactModelFitsOneHundredPercentFromTheEstimatedX0) {
  const LinearModel m = two_state();
  const int n = 200;
  const Mat u = input_signal(n, 11);
  const Vec x0 = (Vec(2) << 3.0, -2.0).finished();
  const Record rec = simulate(m, u, x0, Mat::Zero(2, 2), Mat::Zero(1, 1), 1);
  EXPECT_LT((free_run_initial_state(m, u, rec.y, Mat::Identity(1, 1)) - x0).norm(), 1e-9);
  ValidationOptions opt =
      options(0.01 * Mat::Identity(2, 2), 0.01 * Mat::Identity(1, 1), Mat::Identity(2, 2));
  const ValidationResult v = validate_model(m, rec, opt);
  EXPECT_NEAR(v.fit_percent[0], 100.0, 1e-7);
  EXPECT_LT(v.simulation_rms[0], 1e-8);
  // A wrong x0 given by the user is used as given: the fit drops.
  opt.x0 = Vec::Zero(2);
  EXPECT_LT(validate_model(m, rec, opt).fit_percent[0], 99.0);
}

TEST(ModelValidation, AutocorrelationOfAnArProcessIsPhiToTheLag) {
  Rng rng(5);
  const int n = 40000;
  const double phi = 0.6;
  Vec e(n);
  e[0] = rng.normal();
  for (int k = 1; k < n; ++k) e[k] = phi * e[k - 1] + rng.normal();
  const Vec r = normalized_autocorrelation(e, 5);
  for (int tau = 1; tau <= 5; ++tau) EXPECT_NEAR(r[tau - 1], std::pow(phi, tau), 0.02) << tau;
  // White noise: (nearly) every lag inside the 99 % band.
  Vec w(n);
  for (int k = 0; k < n; ++k) w[k] = rng.normal();
  EXPECT_GE(fraction_inside(normalized_autocorrelation(w, 25), 2.58 / std::sqrt(n)), 0.9);
  // φ^τ > 2.58/√n up to τ = 8: every one of those lags is outside.
  EXPECT_EQ(fraction_inside(normalized_autocorrelation(e, 8), 2.58 / std::sqrt(n)), 0.0);
}

TEST(ModelValidation, CrossCorrelationFindsADelayedInput) {
  Rng rng(6);
  const int n = 5000;
  Vec u(n), e(n);
  for (int k = 0; k < n; ++k) u[k] = rng.normal();
  for (int k = 0; k < n; ++k) e[k] = (k >= 3 ? u[k - 3] : 0.0) + 0.1 * rng.normal();
  const Vec r = normalized_cross_correlation(u, e, 10);
  EXPECT_GT(r[3], 0.98);
  for (int tau = 0; tau <= 10; ++tau)
    if (tau != 3) {
      EXPECT_LT(std::abs(r[tau]), 0.06) << tau;
    }
  EXPECT_NEAR(fraction_inside(r, 2.58 / std::sqrt(n)), 10.0 / 11.0, 0.1);
}

// A scalar Kalman predictor written out by hand: x⁺ = a x + b u, y = c x + v.
TEST(ModelValidation, OneStepPredictionAndLogLikelihoodMatchAScalarFilter) {
  const double a = 0.8, b = 0.5, c = 2.0, q = 0.3, r = 0.5, p0 = 4.0, x0 = 1.0;
  const LinearModel m((Mat(1, 1) << a).finished(), (Mat(1, 1) << b).finished(), (Mat(1, 1) << c).finished());
  const int n = 300;
  const Mat u = input_signal(n, 7);
  Record rec = simulate(m, u, Vec::Zero(1), q * Mat::Identity(1, 1), r * Mat::Identity(1, 1), 9);
  rec.y(0, 17) = std::nan("");  // a missing sample adds no term
  ValidationOptions opt = options(q * Mat::Identity(1, 1), r * Mat::Identity(1, 1), p0 * Mat::Identity(1, 1));
  opt.x0 = Vec::Constant(1, x0);
  const ValidationResult v = validate_model(m, rec, opt);

  double x = x0, p = p0, llf = 0.0, sse = 0.0;
  int used = 0;
  for (int k = 0; k < n; ++k) {
    const double yp = c * x, s = c * p * c + r, y = rec.y(0, k);
    EXPECT_NEAR(v.y_one_step(0, k), yp, 1e-10) << k;
    if (std::isfinite(y)) {
      const double e = y - yp, kg = p * c / s;
      llf -= 0.5 * (kLog2Pi + std::log(s) + e * e / s);
      sse += e * e;
      ++used;
      x += kg * e;
      p *= 1.0 - kg * c;
    }
    x = a * x + b * u(0, k);
    p = a * p * a + q;
  }
  EXPECT_NEAR(v.log_likelihood, llf, 1e-9 * std::abs(llf));
  EXPECT_NEAR(v.one_step_rms[0], std::sqrt(sse / used), 1e-10);
  EXPECT_EQ(v.innovation_samples, n - 1);
  EXPECT_EQ(v.diffuse_samples, 0);
  // The true model on its own data: white innovations, uncorrelated with the input.
  EXPECT_GE(v.whiteness_fraction_inside[0], 0.9);
  EXPECT_GE(v.cross_correlation_fraction_inside[0], 0.9);
  // A model with the wrong pole leaves coloured innovations.
  const LinearModel wrong((Mat(1, 1) << -0.5).finished(), (Mat(1, 1) << b).finished(),
                          (Mat(1, 1) << c).finished());
  const ValidationResult vw = validate_model(wrong, rec, opt);
  EXPECT_LT(vw.whiteness_fraction_inside[0], v.whiteness_fraction_inside[0]);
  EXPECT_GT(std::abs(vw.autocorrelation(0, 0)), 3.0 * vw.band);
  EXPECT_LT(vw.log_likelihood, v.log_likelihood);
}

// The Nile data (annual flow of the Nile at Aswan, 1871–1970, 10⁸ m³; Durbin & Koopman 2012, ch. 2).
const std::vector<double> kNile = {
    1120, 1160, 963,  1210, 1160, 1160, 813,  1230, 1370, 1140, 995,  935,  1110, 994, 1020, 960,  1180,
    799,  958,  1140, 1100, 1210, 1150, 1250, 1260, 1220, 1030, 1100, 774,  840,  874, 694,  940,  833,
    701,  916,  692,  1020, 1050, 969,  831,  726,  456,  824,  702,  1120, 1100, 832, 764,  821,  768,
    845,  864,  862,  698,  845,  744,  796,  1040, 759,  781,  865,  845,  944,  984, 897,  822,  1010,
    771,  676,  649,  846,  812,  742,  801,  1040, 860,  874,  848,  890,  744,  749, 838,  1050, 918,
    986,  797,  923,  975,  815,  1020, 906,  901,  1170, 912,  746,  919,  718,  714, 740};

TEST(ModelValidation, DiffusePriorMatchesTheExactDiffuseFilterOnTheNileLocalLevelModel) {
  ASSERT_EQ(kNile.size(), 100u);
  const double s_eps = 15099.0, s_eta = 1469.1;  // the maximum-likelihood variances (D&K §2.10)
  const LinearModel m(Mat::Identity(1, 1), Mat(1, 0), Mat::Identity(1, 1));
  Record rec;
  rec.y = Eigen::Map<const Eigen::RowVectorXd>(kNile.data(), 100);
  rec.u.resize(0, 100);
  rec.t = Vec::LinSpaced(100, 1871, 1970);

  // The exact diffuse filter of the local level: y_1 initialises μ with variance σ_ε²; the
  // first term of the likelihood is the diffuse one.
  std::vector<double> filtered(100);
  double mu = kNile[0], p = s_eps, llf = 0.0;
  filtered[0] = mu;
  for (int k = 1; k < 100; ++k) {
    p += s_eta;  // predict (A = 1)
    const double f = p + s_eps, v = kNile[static_cast<std::size_t>(k)] - mu, g = p / f;
    llf -= 0.5 * (kLog2Pi + std::log(f) + v * v / f);
    mu += g * v;
    p *= 1.0 - g;
    filtered[static_cast<std::size_t>(k)] = mu;
  }
  const Mat P0 = diffuse_covariance(1, rec.y);
  EXPECT_GE(P0(0, 0), 1e7 * 919.35 * 919.35);
  const KalmanResult kf = kalman_filter(
      m, rec.u, rec.y,
      KalmanOptions{s_eta * Mat::Identity(1, 1), s_eps * Mat::Identity(1, 1), P0, Vec::Zero(1)});
  for (int k = 0; k < 100; ++k)
    EXPECT_NEAR(kf.x_filtered(0, k), filtered[static_cast<std::size_t>(k)], 1e-6 * 1000.0) << k;

  // The MHE with the diffuse prior (CHOLMOD windows, P0⁻¹ = 1/κ) gives the same filtered states.
  MheOptions mo;
  mo.horizon = 5;
  mo.Q = s_eta * Mat::Identity(1, 1);
  mo.R = s_eps * Mat::Identity(1, 1);
  mo.P0 = P0;
  mo.x0 = Vec::Zero(1);
  MovingHorizonEstimator mhe(std::make_shared<LinearModel>(m), mo);
  const MheResult mr = mhe.run(rec);
  for (int k = 0; k < 100; ++k)
    EXPECT_NEAR(mr.x_hat(0, k), filtered[static_cast<std::size_t>(k)], 1e-6 * 1000.0) << k;

  // The exact diffuse initialisation (Koopman–Durbin) gives the exact filter, and validation its
  // diffuse log-likelihood: the first sample adds −½ (log 2π + log F∞), F∞ = 1 here (statsmodels'
  // UnobservedComponents(nile, 'local level', use_exact_diffuse=True) gives −633.4645636488787 at these
  // variances; python/tests/test_identify_validate.py compares with statsmodels itself).
  KalmanOptions exact{s_eta * Mat::Identity(1, 1), s_eps * Mat::Identity(1, 1), Mat(), Vec()};
  exact.prior = bomhe::KalmanPrior::diffuse;
  const KalmanResult kd = kalman_filter(m, rec.u, rec.y, exact);
  for (int k = 0; k < 100; ++k)
    EXPECT_NEAR(kd.x_filtered(0, k), filtered[static_cast<std::size_t>(k)], 1e-10 * 1000.0) << k;
  EXPECT_EQ(kd.diffuse_samples, 1);
  EXPECT_NEAR(kd.log_likelihood, llf - 0.5 * kLog2Pi, 1e-12 * std::abs(llf));
  EXPECT_NEAR(kd.log_likelihood, -633.4645636488787, 1e-9);

  ValidationOptions opt = options(s_eta * Mat::Identity(1, 1), s_eps * Mat::Identity(1, 1), P0, true);
  const ValidationResult v = validate_model(m, rec, opt);
  EXPECT_EQ(v.diffuse_samples, 1);
  EXPECT_EQ(v.innovation_samples, 99);
  EXPECT_NEAR(v.log_likelihood, llf - 0.5 * kLog2Pi, 1e-12 * std::abs(llf));
}

// x̂_{0|T} under the exact diffuse prior (the augmented filter's generalised least squares) is the
// limit of the RTS smoother under P0 = κ I as κ grows: the gap shrinks like 1/κ.
TEST(ModelValidation, SmoothedInitialStateIsTheLargeKappaLimitOfTheRtsSmoother) {
  const auto c = bomhe::testing::random_linear_case(21, 3, 1, 2, 80);
  const Vec x0 = smoothed_initial_state(*c.model, c.record.u, c.record.y, c.options.Q, c.options.R);
  double previous = INFINITY;
  for (double kappa : {1e2, 1e4, 1e6}) {
    const SmootherResult s =
        rts_smoother(*c.model, c.record.u, c.record.y,
                     KalmanOptions{c.options.Q, c.options.R, kappa * Mat::Identity(3, 3), Vec::Zero(3)});
    const double gap = (x0 - s.x_smoothed.col(0)).norm();
    EXPECT_LT(gap, previous / 30.0) << "kappa " << kappa;
    previous = gap;
  }
  EXPECT_LT(previous, 1e-5 * (1.0 + x0.norm()));
  // And it is close to the truth (the record is informative).
  EXPECT_LT((x0 - c.record.x.col(0)).norm(), 3.0 * std::sqrt(c.options.R.trace()) + 3.0);
}

// A random stable 13-state system with 2 inputs and 2 outputs and nearly no noise (σ_w = 1e-5,
// σ_v = 1e-4 against outputs of order 10): the high-order, nearly deterministic case, where the
// large-κ diffuse prior and the RTS smoother under it used to lose every digit.
struct NearlyDeterministic {
  std::shared_ptr<LinearModel> model;
  Record record;
  Vec x0;
};

NearlyDeterministic nearly_deterministic(std::uint64_t seed, int T = 1000) {
  Rng rng(seed);
  const int n = 13, m = 2, l = 2;
  Mat A(n, n), B(n, m), C(l, n);
  for (int i = 0; i < n * n; ++i) A.data()[i] = rng.normal();
  for (int i = 0; i < n * m; ++i) B.data()[i] = rng.normal();
  for (int i = 0; i < l * n; ++i) C.data()[i] = rng.normal();
  A *= 0.97 / Eigen::EigenSolver<Mat>(A, false).eigenvalues().cwiseAbs().maxCoeff();
  NearlyDeterministic out;
  out.model = std::make_shared<LinearModel>(A, B, C);
  out.x0 = 3.0 * rng.normal(n);
  Record& r = out.record;
  r.t = Vec::LinSpaced(T, 0, T - 1);
  r.u.resize(m, T);
  r.y.resize(l, T);
  Vec x = out.x0;
  for (int k = 0; k < T; ++k) {
    r.u.col(k) = rng.normal(m);
    r.y.col(k) = C * x + 1e-4 * rng.normal(l);
    x = A * x + B * r.u.col(k) + 1e-5 * rng.normal(n);
  }
  return out;
}

// The identified 13-state model on its own training record: the x0 estimated for the record (the
// default) must not be worse than the model file's own x0, and the diffuse prior must work (it
// aborted with "innovation covariance: not positive definite" on every such model).
TEST(ModelValidation, NearlyNoiseFreeThirteenStateModelOnItsOwnRecord) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const NearlyDeterministic c = nearly_deterministic(seed);
    SubspaceOptions so;
    so.order = 13;
    const IdentifiedModel im = identify_model(c.record.u, c.record.y, so, true);
    const LinearModel model = im.model();
    const ValidationResult estimated = validate_model(model, c.record, options(im.Q, im.R, im.P0));
    ValidationOptions given = options(im.Q, im.R, im.P0);
    given.x0 = im.x0;
    const ValidationResult from_file = validate_model(model, c.record, given);
    EXPECT_TRUE(std::isfinite(estimated.log_likelihood)) << "seed " << seed;
    EXPECT_GE(estimated.log_likelihood, from_file.log_likelihood - 0.01 * std::abs(from_file.log_likelihood))
        << "seed " << seed << ": x0 estimated " << estimated.log_likelihood << ", the model file's "
        << from_file.log_likelihood;
    ValidationResult diffuse;
    ASSERT_NO_THROW(diffuse = validate_model(model, c.record,
                                             options(im.Q, im.R, diffuse_covariance(13, c.record.y), true)))
        << "seed " << seed;
    EXPECT_TRUE(std::isfinite(diffuse.log_likelihood)) << "seed " << seed;
    EXPECT_GE(diffuse.diffuse_samples, 7) << "seed " << seed;  // 13 states seen 2 outputs at a time
    EXPECT_LE(diffuse.diffuse_samples, 13) << "seed " << seed;
    EXPECT_NEAR(diffuse.log_likelihood, estimated.log_likelihood, 0.05 * std::abs(estimated.log_likelihood))
        << "seed " << seed;
  }
}

// The true 13-state model: the estimated x0 reproduces the record's free response (outputs only).
TEST(ModelValidation, NearlyNoiseFreeThirteenStateX0EstimateMatchesTheTruthInTheOutputs) {
  const NearlyDeterministic c = nearly_deterministic(4, 400);
  const Mat Q = 1e-10 * Mat::Identity(13, 13), R = 1e-8 * Mat::Identity(2, 2);
  const Vec x0 = smoothed_initial_state(*c.model, c.record.u, c.record.y, Q, R);
  const Mat a = free_run_outputs(*c.model, Mat::Zero(2, 60), x0, 60);
  const Mat b = free_run_outputs(*c.model, Mat::Zero(2, 60), c.x0, 60);
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), 1e-3 * b.cwiseAbs().maxCoeff());
}

TEST(ModelValidation, SmoothedInitialStateSurvivesAnUnstableModeTheOutputDoesNotSee) {
  // x₁ grows as 2^k and is not measured: the filter covariance overflows on 1200 samples.
  const LinearModel m((Mat(2, 2) << 2.0, 0.0, 0.0, 0.5).finished(), Mat(2, 0),
                      (Mat(1, 2) << 0.0, 1.0).finished());
  Rng rng(4);
  Mat y(1, 1200);
  for (int k = 0; k < 1200; ++k) y(0, k) = rng.normal();
  const Vec x0 = smoothed_initial_state(m, Mat(0, 1200), y, Mat::Identity(2, 2), Mat::Identity(1, 1));
  EXPECT_TRUE(x0.allFinite());
}

// Real data (docs/conventions.md, "Identification and validation", an earlier review): the DaISy dryer, an
// ARX(2,2) model by least squares on the first half, validated on the second. The x0 estimated for the record
// beats the model file's x0 = 0.
TEST(ModelValidationRealData, DryerX0EstimatedForTheRecordBeatsACarriedOverX0) {
  std::ifstream in(BOMHE_SOURCE_DIR "/../shared/data/real/daisy_dryer.csv");
  if (!in) GTEST_SKIP() << "shared/data/real is absent";
  std::string line;
  std::getline(in, line);  // k,t_s,u,y
  std::vector<double> u, y;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string k, t, uk, yk;
    std::getline(ss, k, ',');
    std::getline(ss, t, ',');
    std::getline(ss, uk, ',');
    std::getline(ss, yk, ',');
    u.push_back(std::stod(uk));
    y.push_back(std::stod(yk));
  }
  ASSERT_EQ(y.size(), 1000u);
  const int h = 500;
  // y_{k+1} = a1 y_k + a2 y_{k−1} + b1 u_k + b2 u_{k−1} + d
  Mat X(h - 2, 5);
  Vec Y(h - 2);
  for (int k = 1; k < h - 1; ++k) {
    const auto i = static_cast<std::size_t>(k);
    X.row(k - 1) << y[i], y[i - 1], u[i], u[i - 1], 1.0;
    Y[k - 1] = y[i + 1];
  }
  const Vec th = X.colPivHouseholderQr().solve(Y);
  const double s2 = (Y - X * th).squaredNorm() / (h - 2);
  const LinearModel m((Mat(2, 2) << th[0], 1.0, th[1], 0.0).finished(),
                      (Mat(2, 1) << th[2], th[3]).finished(), (Mat(1, 2) << 1.0, 0.0).finished(),
                      (Vec(2) << th[4], 0.0).finished());
  Record val;
  val.y = Eigen::Map<const Eigen::RowVectorXd>(y.data() + h, h);
  val.u = Eigen::Map<const Eigen::RowVectorXd>(u.data() + h, h);
  ValidationOptions opt = options((Vec(2) << 0.9 * s2, 0.01 * s2).finished().asDiagonal(),
                                  0.1 * s2 * Mat::Identity(1, 1), Mat::Identity(2, 2));
  const ValidationResult estimated = validate_model(m, val, opt);
  opt.x0 = Vec::Zero(2);
  const ValidationResult carried = validate_model(m, val, opt);
  EXPECT_GT(estimated.fit_percent[0], 60.0);
  EXPECT_LT(estimated.one_step_rms[0], 1.2 * std::sqrt(s2));  // the ARX residual level
  EXPECT_LT(estimated.one_step_rms[0], 0.5 * carried.one_step_rms[0]);
  EXPECT_LT(estimated.simulation_rms[0], carried.simulation_rms[0]);
}

TEST(ModelValidation, BadInputIsInvalidInput) {
  const LinearModel m = two_state();
  const Mat u = input_signal(30, 1);
  const Record rec = simulate(m, u, Vec::Zero(2), Mat::Zero(2, 2), Mat::Zero(1, 1), 1);
  ValidationOptions opt = options(Mat::Identity(2, 2), Mat::Identity(1, 1), Mat::Identity(2, 2));
  EXPECT_NO_THROW(validate_model(m, rec, opt));
  ValidationOptions bad = opt;
  bad.x0 = Vec::Zero(3);
  EXPECT_THROW(validate_model(m, rec, bad), InvalidInput);
  bad = opt;
  bad.P0 = -Mat::Identity(2, 2);
  EXPECT_THROW(validate_model(m, rec, bad), InvalidInput);
  bad = opt;
  bad.max_lag = 30;
  EXPECT_THROW(validate_model(m, rec, bad), InvalidInput);
}

// The MHE's per-step outputs: the one-step prediction and diag P⁺_t are the Kalman filter's.
TEST(MheStepOutputs, PredictionAndFilteredVarianceAreTheKalmanFilters) {
  const auto c = bomhe::testing::random_linear_case(8, 4, 2, 3, 60, 0.1);
  MovingHorizonEstimator mhe(c.model, c.options);
  const MheResult r = mhe.run(c.record);
  const KalmanResult kf = kalman_filter(*c.model, c.record.u, c.record.y,
                                        KalmanOptions{c.options.Q, c.options.R, c.options.P0, c.options.x0});
  ASSERT_EQ(r.y_predicted.cols(), c.record.samples());
  Mat var(4, c.record.samples());
  for (int k = 0; k < c.record.samples(); ++k)
    var.col(k) = kf.P_filtered[static_cast<std::size_t>(k)].diagonal();
  EXPECT_LT(bomhe::testing::relative_difference(r.y_predicted, c.model->C() * kf.x_predicted), 1e-9);
  EXPECT_LT(bomhe::testing::relative_difference(r.P_filtered_diagonal, var), 1e-9);
}

}  // namespace
