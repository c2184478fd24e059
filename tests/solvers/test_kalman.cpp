#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>

#include "bomhe/solvers/filter/kalman.hpp"
#include "support/finite_difference.hpp"
#include "support/window_systems.hpp"

namespace {

using bomhe::InvalidInput;
using bomhe::LinearModel;
using bomhe::Mat;
using bomhe::Model;
using bomhe::Rng;
using bomhe::Vec;
using bomhe::test_systems::OpaqueLinear;
namespace ts = bomhe::test_systems;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bomhe::KalmanOptions options_of(const ts::System& sys) { return {sys.Q, sys.R, sys.P0, sys.x0}; }

// The record as one joint Gaussian: ξ = (x_0, w_0..w_{T-1}) ~ N((x̂0, 0), diag(P0, Q, ..)), X = m + Gξ
// stacked, and y_obs = C_obs X + v. Conditioning on the observations up to a sample gives the
// filtered (last block) and smoothed (all blocks) posteriors with no recursion at all.
struct JointGaussian {
  int nx, n;
  Vec mX;
  Mat SX;                         // covariance of X
  std::vector<int> obs_k, obs_i;  // observed (sample, component) pairs
  Vec y_obs;
  Mat R;

  JointGaussian(const ts::System& sys, const Mat& u, const Mat& y)
      : nx(sys.model.nx()), n(static_cast<int>(y.cols())), R(sys.R) {
    const LinearModel& m = sys.model;
    mX.resize(nx * n);
    Mat G = Mat::Zero(nx * n, nx * n), Sxi = Mat::Zero(nx * n, nx * n);
    mX.head(nx) = sys.x0;
    G.topLeftCorner(nx, nx).setIdentity();
    Sxi.topLeftCorner(nx, nx) = sys.P0;
    for (int k = 0; k + 1 < n; ++k) {
      mX.segment((k + 1) * nx, nx) = m.f(mX.segment(k * nx, nx), u.col(k));
      G.middleRows((k + 1) * nx, nx) = m.A() * G.middleRows(k * nx, nx);
      G.block((k + 1) * nx, (k + 1) * nx, nx, nx) += Mat::Identity(nx, nx);
      Sxi.block((k + 1) * nx, (k + 1) * nx, nx, nx) = sys.Q;
    }
    SX = G * Sxi * G.transpose();
    for (int k = 0; k < n; ++k)
      for (int i = 0; i < m.ny(); ++i)
        if (!std::isnan(y(i, k))) {
          obs_k.push_back(k);
          obs_i.push_back(i);
        }
    y_obs.resize(static_cast<Eigen::Index>(obs_k.size()));
    for (std::size_t a = 0; a < obs_k.size(); ++a)
      y_obs[static_cast<Eigen::Index>(a)] = y(obs_i[a], obs_k[a]);
    Cobs = Mat::Zero(y_obs.size(), nx * n);
    for (std::size_t a = 0; a < obs_k.size(); ++a)
      Cobs.row(static_cast<Eigen::Index>(a)).segment(obs_k[a] * nx, nx) = m.C().row(obs_i[a]);
  }

  // Observations with sample index <= t.
  std::vector<int> rows_upto(int t) const {
    std::vector<int> r;
    for (std::size_t a = 0; a < obs_k.size(); ++a)
      if (obs_k[a] <= t) r.push_back(static_cast<int>(a));
    return r;
  }

  // Mean and covariance of X given the observations up to t, plus the marginal nll of those.
  void condition(int t, Vec& mean, Mat& cov, double* nll = nullptr) const {
    const std::vector<int> r = rows_upto(t);
    const int m = static_cast<int>(r.size());
    Mat Co(m, nx * n), Syy(m, m);
    Vec e(m);
    for (int a = 0; a < m; ++a) {
      Co.row(a) = Cobs.row(r[a]);
      e[a] = y_obs[r[a]];
    }
    e -= Co * mX;
    Syy = Co * SX * Co.transpose();
    for (int a = 0; a < m; ++a)
      for (int b = 0; b < m; ++b)
        if (obs_k[r[a]] == obs_k[r[b]]) Syy(a, b) += R(obs_i[r[a]], obs_i[r[b]]);
    const Mat Sxy = SX * Co.transpose();
    const Eigen::PartialPivLU<Mat> lu(Syy);
    mean = mX + Sxy * lu.solve(e);
    cov = SX - Sxy * lu.solve(Sxy.transpose());
    if (nll) *nll = 0.5 * (e.dot(lu.solve(e)) + std::log(Syy.determinant()));
  }

  Mat Cobs;
};

std::vector<ts::System> systems_for(std::uint64_t seed) {
  Rng rng(seed);
  return {ts::random_system(rng), ts::leak_system()};
}

TEST(Kalman, ObservedIndices) {
  Vec y(5);
  y << 1.0, kNaN, -2.0, kNaN, 0.0;
  EXPECT_EQ(bomhe::observed_indices(y), (std::vector<int>{0, 2, 4}));
  EXPECT_TRUE(bomhe::observed_indices(Vec::Constant(3, kNaN)).empty());
}

TEST(Kalman, CovarianceUpdateEqualsInformationForm) {
  Rng rng(11);
  const Mat P = ts::random_spd(rng, 4, 2.0), R = ts::random_spd(rng, 3, 1.0);
  const Mat H = ts::random_matrix(rng, 3, 4);
  for (const std::vector<int>& obs :
       {std::vector<int>{0, 1, 2}, std::vector<int>{2}, std::vector<int>{0, 2}}) {
    const int m = static_cast<int>(obs.size());
    Mat Ho(m, 4), Ro(m, m);
    for (int a = 0; a < m; ++a) {
      Ho.row(a) = H.row(obs[a]);
      for (int b = 0; b < m; ++b) Ro(a, b) = R(obs[a], obs[b]);
    }
    const Mat expected = (P.inverse() + Ho.transpose() * Ro.inverse() * Ho).inverse();
    const Mat got = bomhe::covariance_update(P, H, R, obs);
    EXPECT_LT(ts::rel_error(got, expected), 1e-12);
    EXPECT_EQ(got, got.transpose());
  }
  EXPECT_EQ(bomhe::covariance_update(P, H, R, {}), P);
}

TEST(Kalman, CovariancePredictIsSymmetricFPFtPlusQ) {
  Rng rng(12);
  const Mat P = ts::random_spd(rng, 4, 1.0), Q = ts::random_spd(rng, 4, 0.3),
            F = ts::random_matrix(rng, 4, 4);
  const Mat got = bomhe::covariance_predict(P, F, Q);
  EXPECT_LT(ts::rel_error(got, F * P * F.transpose() + Q), 1e-14);
  EXPECT_EQ(got, got.transpose());
}

TEST(Kalman, InnovationNllIsGaussianLogDensity) {
  Rng rng(13);
  const Mat P = ts::random_spd(rng, 4, 2.0), R = ts::random_spd(rng, 3, 1.0),
            H = ts::random_matrix(rng, 3, 4);
  Vec y = rng.normal(3);
  const Vec h = rng.normal(3);
  y[1] = kNaN;
  const std::vector<int> obs{0, 2};
  Mat S = (H * P * H.transpose() + R);
  Mat So(2, 2);
  So << S(0, 0), S(0, 2), S(2, 0), S(2, 2);
  Vec e(2);
  e << y[0] - h[0], y[2] - h[2];
  const double density =
      std::exp(-0.5 * e.dot(So.inverse() * e)) / std::sqrt(std::pow(2 * M_PI, 2) * So.determinant());
  // innovation_nll leaves out the constant (m/2) log 2π.
  EXPECT_NEAR(bomhe::innovation_nll(y, h, H, P, R, obs), -std::log(density) - std::log(2 * M_PI), 1e-12);
  EXPECT_EQ(bomhe::innovation_nll(y, h, H, P, R, {}), 0.0);
}

class KalmanSeeds : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(KalmanSeeds, FilterMatchesInformationFormAndJointConditioning) {
  for (const ts::System& sys : systems_for(GetParam())) {
    Rng rng(GetParam() + 100);
    const int T = 14;
    const ts::Data d = ts::simulate(sys, rng, T, 0.2, 5);
    const bomhe::KalmanResult kf = bomhe::kalman_filter(sys.model, d.u, d.y, options_of(sys));
    const LinearModel& m = sys.model;
    const int nx = m.nx();

    // Information-form filter, dense: Y⁺ = Y⁻ + C_oᵀR_oo⁻¹C_o, Y⁺x⁺ = Y⁻x⁻ + C_oᵀR_oo⁻¹y_o.
    Vec x = sys.x0;
    Mat P = sys.P0;
    for (int k = 0; k <= T; ++k) {
      if (k > 0) {
        x = m.A() * x + m.drive(d.u.col(k - 1));
        P = m.A() * P * m.A().transpose() + sys.Q;
      }
      EXPECT_LT(ts::rel_error(kf.x_predicted.col(k), x), 1e-11) << "k = " << k;
      EXPECT_LT(ts::rel_error(kf.P_predicted[static_cast<std::size_t>(k)], P), 1e-11) << "k = " << k;
      Mat Y = P.inverse();
      Vec eta = Y * x;
      const std::vector<int> o = bomhe::observed_indices(d.y.col(k));
      if (!o.empty()) {
        const int no = static_cast<int>(o.size());
        Mat Co(no, nx), Ro(no, no);
        Vec yo(no);
        for (int a = 0; a < no; ++a) {
          Co.row(a) = m.C().row(o[a]);
          yo[a] = d.y(o[a], k);
          for (int b = 0; b < no; ++b) Ro(a, b) = sys.R(o[a], o[b]);
        }
        Y += Co.transpose() * Ro.inverse() * Co;
        eta += Co.transpose() * Ro.inverse() * yo;
      }
      P = Y.inverse();
      x = P * eta;
      EXPECT_LT(ts::rel_error(kf.x_filtered.col(k), x), 1e-10) << "k = " << k;
      EXPECT_LT(ts::rel_error(kf.P_filtered[static_cast<std::size_t>(k)], P), 1e-10) << "k = " << k;
    }

    // Joint Gaussian conditioning: the filtered estimate at t is E[x_t | y_0..t]; the summed
    // innovation nll is the marginal nll of all observations (prediction error decomposition).
    const JointGaussian joint(sys, d.u, d.y);
    for (int t = 0; t <= T; ++t) {
      Vec mean;
      Mat cov;
      joint.condition(t, mean, cov);
      EXPECT_LT(ts::rel_error(kf.x_filtered.col(t), mean.segment(t * nx, nx)), 1e-9) << "t = " << t;
      EXPECT_LT(ts::rel_error(kf.P_filtered[static_cast<std::size_t>(t)], cov.block(t * nx, t * nx, nx, nx)),
                1e-9);
    }
    Vec mean;
    Mat cov;
    double nll = 0.0;
    joint.condition(T, mean, cov, &nll);
    EXPECT_NEAR(kf.neg_log_likelihood, nll, 1e-9 * std::abs(nll));

    // RTS: the smoothed posterior is E[X | all y], covariance blocks of Cov[X | all y].
    const bomhe::SmootherResult rts = bomhe::rts_smoother(sys.model, d.u, d.y, options_of(sys));
    for (int k = 0; k <= T; ++k) {
      EXPECT_LT(ts::rel_error(rts.x_smoothed.col(k), mean.segment(k * nx, nx)), 1e-9) << "k = " << k;
      EXPECT_LT(ts::rel_error(rts.P_smoothed[static_cast<std::size_t>(k)], cov.block(k * nx, k * nx, nx, nx)),
                1e-9);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, KalmanSeeds, ::testing::Values(1u, 2u, 3u, 4u));

// f = A x + B u + c + 0.3 sin(x), h = C x + 0.2 (x_1², .., x_ny²): a mildly nonlinear system.
class Bent final : public Model {
 public:
  explicit Bent(const LinearModel& m) : m_(m) {}
  int nx() const override { return m_.nx(); }
  int nu() const override { return m_.nu(); }
  int ny() const override { return m_.ny(); }
  Vec f(const Vec& x, const Vec& u) const override { return m_.f(x, u) + 0.3 * x.array().sin().matrix(); }
  Vec h(const Vec& x) const override { return m_.h(x) + 0.2 * x.head(ny()).array().square().matrix(); }
  Mat f_jacobian(const Vec& x, const Vec&) const override {
    return m_.A() + Mat((0.3 * x.array().cos()).matrix().asDiagonal());
  }
  Mat h_jacobian(const Vec& x) const override {
    Mat H = m_.C();
    for (int i = 0; i < ny(); ++i) H(i, i) += 0.4 * x[i];
    return H;
  }
  Mat f_hessian(const Vec&, const Vec&, const Vec&) const override { return Mat::Zero(nx(), nx()); }
  Mat h_hessian(const Vec&, const Vec&) const override { return Mat::Zero(nx(), nx()); }

 private:
  const LinearModel& m_;
};

TEST(Kalman, EkfOnOpaqueLinearModelEqualsKalmanFilter) {
  Rng rng(21);
  const ts::System sys = ts::random_system(rng);
  const ts::Data d = ts::simulate(sys, rng, 20, 0.2, 3);
  const OpaqueLinear opaque(sys.model);
  ASSERT_EQ(opaque.as_linear(), nullptr);
  const auto a = bomhe::kalman_filter(sys.model, d.u, d.y, options_of(sys));
  const auto b = bomhe::kalman_filter(opaque, d.u, d.y, options_of(sys));
  EXPECT_LT(ts::rel_error(a.x_filtered, b.x_filtered), 1e-14);
  EXPECT_NEAR(a.neg_log_likelihood, b.neg_log_likelihood, 1e-12 * std::abs(a.neg_log_likelihood));
}

TEST(Kalman, EkfLinearisesAtTheRightPoints) {
  Rng rng(22);
  const ts::System sys = ts::random_system(rng);
  const Bent bent(sys.model);
  const ts::Data d = ts::simulate(sys, rng, 6, 0.0, 2);
  // The test model's Jacobians are checked first, so the hand-written EKF below is trustworthy.
  const Vec xt = rng.normal(4), ut = rng.normal(2);
  EXPECT_LT(bomhe::testing::scaled_error(
                bent.f_jacobian(xt, ut),
                bomhe::testing::fd_jacobian([&](const Vec& z) { return bent.f(z, ut); }, xt)),
            1e-8);
  EXPECT_LT(
      bomhe::testing::scaled_error(bent.h_jacobian(xt),
                                   bomhe::testing::fd_jacobian([&](const Vec& z) { return bent.h(z); }, xt)),
      1e-8);

  const auto kf = bomhe::kalman_filter(bent, d.u, d.y, options_of(sys));
  // Textbook EKF (simple covariance form): H at x̂_{k|k-1}, F at x̂_{k|k}.
  Vec x = sys.x0;
  Mat P = sys.P0;
  double nll = 0.0;
  for (int k = 0; k < d.y.cols(); ++k) {
    if (k > 0) {
      const Mat F = bent.f_jacobian(x, d.u.col(k - 1));
      x = bent.f(x, d.u.col(k - 1));
      P = F * P * F.transpose() + sys.Q;
    }
    if (k == 2) {  // the all-missing sample: no update
      EXPECT_LT(ts::rel_error(kf.x_filtered.col(k), x), 1e-12);
      continue;
    }
    const Mat H = bent.h_jacobian(x);
    const Mat S = H * P * H.transpose() + sys.R;
    const Mat K = P * H.transpose() * S.inverse();
    const Vec e = d.y.col(k) - bent.h(x);
    nll += 0.5 * (e.dot(S.inverse() * e) + std::log(S.determinant()));
    x += K * e;
    P = (Mat::Identity(4, 4) - K * H) * P;
    EXPECT_LT(ts::rel_error(kf.x_filtered.col(k), x), 1e-10) << "k = " << k;
    EXPECT_LT(ts::rel_error(kf.P_filtered[static_cast<std::size_t>(k)], P), 1e-9) << "k = " << k;
  }
  EXPECT_NEAR(kf.neg_log_likelihood, nll, 1e-10 * std::abs(nll));
}

// The exact diffuse initialisation (Koopman–Durbin) is the large-κ limit of the filter from P0 = κ I
// on multistate models, with a full R and missing outputs: the filtered states after the diffuse
// phase converge like 1/κ, and the log-likelihood from κ I plus ½ log κ per diffuse update (the part
// that diverges) converges to the exact diffuse one.
TEST(Kalman, ExactDiffuseIsTheLargeKappaLimit) {
  for (std::uint64_t seed : {41u, 42u, 43u}) {
    Rng rng(seed);
    ts::System sys = ts::random_system(rng, 4, 1, 2);
    const ts::Data d = ts::simulate(sys, rng, 40, 0.15);
    bomhe::KalmanOptions exact{sys.Q, sys.R, Mat(), Vec()};
    exact.prior = bomhe::KalmanPrior::diffuse;
    const bomhe::KalmanResult kd = bomhe::kalman_filter(sys.model, d.u, d.y, exact);
    int updates = 0;
    for (int u : kd.diffuse_updates) updates += u;
    EXPECT_EQ(updates, 4) << "each diffuse update removes one of the 4 diffuse directions";
    ASSERT_LT(kd.diffuse_phase, 40);
    double previous_x = INFINITY, previous_ll = INFINITY;
    for (double kappa : {1e3, 1e5, 1e7}) {
      const bomhe::KalmanResult kk = bomhe::kalman_filter(
          sys.model, d.u, d.y, {sys.Q, sys.R, kappa * Mat::Identity(4, 4), Vec::Zero(4)});
      const Mat tail_exact = kd.x_filtered.rightCols(40 - kd.diffuse_phase);
      const double gap_x = ts::rel_error(kk.x_filtered.rightCols(40 - kd.diffuse_phase), tail_exact);
      const double gap_ll = std::abs(kk.log_likelihood + 0.5 * updates * std::log(kappa) - kd.log_likelihood);
      EXPECT_LT(gap_x, previous_x / 30.0) << "seed " << seed << ", kappa " << kappa;
      EXPECT_LT(gap_ll, previous_ll / 30.0) << "seed " << seed << ", kappa " << kappa;
      previous_x = gap_x;
      previous_ll = gap_ll;
    }
    EXPECT_LT(previous_x, 1e-5);
    EXPECT_LT(previous_ll, 1e-3);
    // And the smoother's means: RTS from the known x0 = x̂_{0|T} against RTS under κ I.
    const bomhe::SmootherResult sd = bomhe::rts_smoother(sys.model, d.u, d.y, exact);
    double previous_s = INFINITY;
    for (double kappa : {1e4, 1e6, 1e8}) {
      const bomhe::SmootherResult sk =
          bomhe::rts_smoother(sys.model, d.u, d.y, {sys.Q, sys.R, kappa * Mat::Identity(4, 4), Vec::Zero(4)});
      const double gap = ts::rel_error(sk.x_smoothed, sd.x_smoothed);
      EXPECT_LT(gap, previous_s / 30.0) << "seed " << seed << ", kappa " << kappa;
      previous_s = gap;
    }
    EXPECT_LT(previous_s, 1e-5) << "seed " << seed;
  }
}

// Nearly noise-free and high order: R and Q many orders below the prior and the state. The
// square-root filter keeps every covariance positive semi-definite and matches the joint Gaussian
// conditioning (no recursion) where the covariance form loses them.
TEST(Kalman, SquareRootFilterOnANearlyNoiseFreeModel) {
  Rng rng(51);
  ts::System sys = ts::random_system(rng, 8, 1, 2);
  sys.Q = 1e-12 * Mat::Identity(8, 8);
  sys.R = 1e-10 * Mat::Identity(2, 2);
  sys.P0 = 1e4 * Mat::Identity(8, 8);
  const ts::Data d = ts::simulate(sys, rng, 12);
  const bomhe::KalmanResult kf = bomhe::kalman_filter(sys.model, d.u, d.y, options_of(sys));
  for (const Mat& P : kf.P_filtered)
    EXPECT_GE(Eigen::SelfAdjointEigenSolver<Mat>(P).eigenvalues().minCoeff(), -1e-14 * P.norm());
  const JointGaussian joint(sys, d.u, d.y);
  Vec mean;
  Mat cov;
  joint.condition(12, mean, cov);
  EXPECT_LT(ts::rel_error(kf.x_filtered.col(12), mean.segment(12 * 8, 8)), 1e-6);
}

// Known state: P0 = 0 is allowed and the first update leaves x0 unchanged along C's null space.
TEST(Kalman, KnownStatePrior) {
  Rng rng(52);
  const ts::System sys = ts::random_system(rng);
  const ts::Data d = ts::simulate(sys, rng, 10);
  bomhe::KalmanOptions known{sys.Q, sys.R, Mat(), sys.x0, bomhe::KalmanPrior::known_state};
  const bomhe::KalmanResult kf = bomhe::kalman_filter(sys.model, d.u, d.y, known);
  EXPECT_EQ(kf.x_filtered.col(0), sys.x0);  // S = R, K = 0
  EXPECT_LT(kf.P_filtered[0].norm(), 1e-300);
  auto tiny = options_of(sys);
  tiny.P0 = 1e-14 * Mat::Identity(4, 4);
  const bomhe::KalmanResult kt = bomhe::kalman_filter(sys.model, d.u, d.y, tiny);
  EXPECT_LT(ts::rel_error(kt.x_filtered, kf.x_filtered), 1e-10);
  EXPECT_NEAR(kt.log_likelihood, kf.log_likelihood, 1e-9 * std::abs(kf.log_likelihood));
}

TEST(Kalman, RejectsBadInput) {
  Rng rng(31);
  const ts::System sys = ts::random_system(rng);
  const ts::Data d = ts::simulate(sys, rng, 5);
  auto opt = options_of(sys);
  EXPECT_NO_THROW(bomhe::kalman_filter(sys.model, d.u, d.y, opt));

  auto bad = opt;
  bad.Q(0, 0) = -1.0;
  EXPECT_THROW(bomhe::kalman_filter(sys.model, d.u, d.y, bad), InvalidInput);
  bad = opt;
  bad.R(0, 1) += 0.5;  // not symmetric
  EXPECT_THROW(bomhe::kalman_filter(sys.model, d.u, d.y, bad), InvalidInput);
  bad = opt;
  bad.P0 = Mat::Identity(3, 3);
  EXPECT_THROW(bomhe::kalman_filter(sys.model, d.u, d.y, bad), InvalidInput);
  bad = opt;
  bad.x0 = Vec::Zero(5);
  EXPECT_THROW(bomhe::kalman_filter(sys.model, d.u, d.y, bad), InvalidInput);
  EXPECT_THROW(bomhe::kalman_filter(sys.model, d.u, d.y.topRows(2), opt), InvalidInput);
  EXPECT_THROW(bomhe::kalman_filter(sys.model, d.u.leftCols(3), d.y, opt), InvalidInput);
  Mat y_inf = d.y;
  y_inf(1, 2) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(bomhe::kalman_filter(sys.model, d.u, y_inf, opt), InvalidInput);
  try {
    bad = opt;
    bad.Q(0, 0) = -1.0;
    bomhe::kalman_filter(sys.model, d.u, d.y, bad);
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("Q"), std::string::npos) << e.what();
  }
}

}  // namespace
