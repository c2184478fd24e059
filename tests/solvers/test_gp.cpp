// Gaussian process: likelihood and posterior against dense closed forms, analytic gradients against
// central finite differences, incremental update against a refit, and hyperparameter recovery.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "bomhe/models/random.hpp"
#include "bomhe/solvers/bo/gaussian_process.hpp"
#include "support/finite_difference.hpp"

namespace bomhe {
namespace {

using testing::fd_gradient;
using testing::scaled_error;

Mat random_inputs(int d, int n, Rng& rng) {
  Mat X(d, n);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < d; ++i) X(i, j) = rng.uniform();
  return X;
}

Vec smooth_targets(const Mat& X) {
  Vec y(X.cols());
  for (Eigen::Index j = 0; j < X.cols(); ++j)
    y[j] = std::sin(3.0 * X(0, j)) + X.col(j).squaredNorm() + 0.5 * std::cos(5.0 * X(X.rows() - 1, j));
  return 10.0 + 4.0 * y.array();
}

Vec params(double s2, const Vec& ell, double noise) {
  Vec p(ell.size() + 2);
  p[0] = std::log(s2);
  p.segment(1, ell.size()) = ell.array().log();
  p[ell.size() + 1] = std::log(noise);
  return p;
}

// Dense reference: K = [k(x_a, x_b)] + σ_n² I written out from eq. (10), solved by LU.
struct Dense {
  Mat K;
  Vec ystd;
  double s2;
  Vec ell;
  double k(const Vec& a, const Vec& b) const {
    double r = 0.0;
    for (Eigen::Index i = 0; i < a.size(); ++i) r += (a[i] - b[i]) * (a[i] - b[i]) / (ell[i] * ell[i]);
    return s2 * std::exp(-0.5 * r);
  }
};

Dense dense_reference(const Mat& X, const Vec& y, double s2, const Vec& ell, double noise) {
  Dense D{Mat(X.cols(), X.cols()), Vec(), s2, ell};
  for (Eigen::Index a = 0; a < X.cols(); ++a)
    for (Eigen::Index b = 0; b < X.cols(); ++b) D.K(a, b) = D.k(X.col(a), X.col(b)) + (a == b ? noise : 0.0);
  const double mean = y.mean();
  const double sd = std::sqrt((y.array() - mean).square().sum() / (y.size() - 1));
  D.ystd = (y.array() - mean) / sd;
  return D;
}

// A GP on (X, y) at fixed hyperparameters.
GaussianProcess fixed_gp(const Mat& X, const Vec& y, double s2, const Vec& ell, double noise) {
  GaussianProcess gp(static_cast<int>(X.rows()));
  gp.set_log_parameters(params(s2, ell, noise));
  gp.set_data(X, y);
  return gp;
}

TEST(GaussianProcess, PosteriorAndLikelihoodMatchDenseClosedForm) {
  Rng rng(11);
  const int d = 3, n = 25;
  const Mat X = random_inputs(d, n, rng);
  const Vec y = smooth_targets(X);
  Vec ell(d);
  ell << 0.3, 0.7, 1.2;
  const double s2 = 1.7, noise = 1e-3;
  const GaussianProcess gp = fixed_gp(X, y, s2, ell, noise);
  const Dense D = dense_reference(X, y, s2, ell, noise);
  EXPECT_NEAR(gp.target_mean(), y.mean(), 1e-12);
  EXPECT_LT(scaled_error(gp.standardised_targets(), D.ystd), 1e-12);

  const Eigen::PartialPivLU<Mat> lu(D.K);
  const double lml_dense =
      -0.5 * D.ystd.dot(lu.solve(D.ystd)) - 0.5 * std::log(lu.determinant()) - 0.5 * n * std::log(2.0 * M_PI);
  EXPECT_NEAR(gp.log_marginal_likelihood(), lml_dense, 1e-9 * std::abs(lml_dense));
  EXPECT_NEAR(gp.log_marginal_likelihood(gp.log_parameters(), nullptr), lml_dense,
              1e-9 * std::abs(lml_dense));

  for (int t = 0; t < 10; ++t) {
    Vec x(d);
    for (int i = 0; i < d; ++i) x[i] = rng.uniform();
    Vec ks(n);
    for (int j = 0; j < n; ++j) ks[j] = D.k(x, X.col(j));
    const double mean = ks.dot(lu.solve(D.ystd));  // eq. (13)
    const double var = s2 - ks.dot(lu.solve(ks));
    const GpPrediction p = gp.predict(x);
    EXPECT_NEAR(p.mean, mean, 1e-10);
    EXPECT_NEAR(p.variance, var, 1e-10);
    EXPECT_NEAR(gp.predict_raw_mean(x), gp.target_mean() + gp.target_scale() * mean, 1e-9);
  }
  // At a data point the variance is about the noise level, and far away it tends to σ².
  EXPECT_LT(gp.predict(X.col(3)).variance, 2.0 * noise);
  EXPECT_NEAR(gp.predict(Vec::Constant(d, 50.0)).variance, s2, 1e-12);
}

// Thompson sampling's joint posterior draws (pathwise conditioning on random Fourier features): over
// many draws, the sample mean and covariance at three points equal the posterior's, computed here by
// the dense closed form (the features are redrawn with every sample, so the moments are exact; the
// tolerances are 5 Monte Carlo standard errors).
TEST(GaussianProcess, PosteriorSamplesHaveThePosteriorMeanAndCovariance) {
  Rng rng(21);
  const int d = 2, n = 9;
  const Mat X = random_inputs(d, n, rng);
  const Vec y = smooth_targets(X);
  Vec ell(d);
  ell << 0.35, 0.6;
  const double s2 = 1.3, noise = 1e-2;
  const GaussianProcess gp = fixed_gp(X, y, s2, ell, noise);
  const Dense D = dense_reference(X, y, s2, ell, noise);
  const Eigen::PartialPivLU<Mat> lu(D.K);
  Mat P(d, 3);
  P.col(0) = X.col(2) + Vec::Constant(d, 0.02);  // next to a data point: small variance
  P.col(1) << 0.5, 0.5;
  P.col(2) << 1.6, -0.4;  // outside the data: about the prior
  Vec mean(3);
  Mat cov(3, 3), Ks(n, 3);
  for (int a = 0; a < 3; ++a)
    for (int j = 0; j < n; ++j) Ks(j, a) = D.k(P.col(a), X.col(j));
  mean = Ks.transpose() * lu.solve(D.ystd);
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) cov(a, b) = D.k(P.col(a), P.col(b)) - Ks.col(a).dot(lu.solve(Ks.col(b)));

  const int draws = 20000;
  Vec sum = Vec::Zero(3);
  Mat sum2 = Mat::Zero(3, 3);
  Rng draw(7);
  for (int t = 0; t < draws; ++t) {
    const Vec f = posterior_sample(gp, P, draw, 64);
    sum += f;
    sum2 += f * f.transpose();
  }
  const Vec m = sum / draws;
  const Mat c = sum2 / draws - m * m.transpose();
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(m[a], mean[a], 5.0 * std::sqrt(cov(a, a) / draws)) << "point " << a;
    for (int b = 0; b < 3; ++b)
      EXPECT_NEAR(c(a, b), cov(a, b),
                  5.0 * std::sqrt((cov(a, a) * cov(b, b) + cov(a, b) * cov(a, b)) / draws))
          << "points " << a << ", " << b;
  }
  // The draws vary: the posterior is not the mean (the near point's variance is small but not zero).
  EXPECT_GT(c(2, 2), 0.5 * s2);
  EXPECT_LT(c(0, 0), 0.1 * s2);
  EXPECT_THROW(posterior_sample(gp, Mat::Zero(d + 1, 2), draw), InvalidInput);
}

TEST(GaussianProcess, LikelihoodGradientMatchesFiniteDifferences) {
  Rng rng(5);
  const int d = 4, n = 30;
  const Mat X = random_inputs(d, n, rng);
  GaussianProcess gp(d);
  gp.set_data(X, smooth_targets(X));
  for (int t = 0; t < 4; ++t) {
    Vec ell(d);
    for (int i = 0; i < d; ++i) ell[i] = rng.uniform(0.2, 2.0);
    const Vec p = params(rng.uniform(0.3, 3.0), ell, std::pow(10.0, rng.uniform(-6.0, -1.0)));
    Vec g;
    const double v = gp.log_marginal_likelihood(p, &g);
    EXPECT_TRUE(std::isfinite(v));
    const Vec fd = fd_gradient([&](const Vec& q) { return gp.log_marginal_likelihood(q, nullptr); }, p, 1e-6);
    EXPECT_LT(scaled_error(g, fd), 1e-6) << "analytic " << g.transpose() << "\nfd " << fd.transpose();
  }
}

TEST(GaussianProcess, PosteriorGradientsMatchFiniteDifferences) {
  Rng rng(7);
  const int d = 3, n = 20;
  const Mat X = random_inputs(d, n, rng);
  GaussianProcess gp(d);
  Vec ell(d);
  ell << 0.25, 0.5, 0.9;
  gp.set_log_parameters(params(1.3, ell, 1e-4));
  gp.set_data(X, smooth_targets(X));
  for (int t = 0; t < 6; ++t) {
    Vec x(d);
    for (int i = 0; i < d; ++i) x[i] = rng.uniform();
    const GpPrediction p = gp.predict(x, true);
    const Vec fd_mean = fd_gradient([&](const Vec& z) { return gp.predict(z).mean; }, x);
    const Vec fd_var = fd_gradient([&](const Vec& z) { return gp.predict(z).variance; }, x);
    EXPECT_LT(scaled_error(p.mean_gradient, fd_mean), 1e-7);
    EXPECT_LT(scaled_error(p.variance_gradient, fd_var), 1e-7);
  }
}

TEST(GaussianProcess, IncrementalUpdateEqualsRefactorisation) {
  Rng rng(3);
  const int d = 2, n = 15;
  const Mat X = random_inputs(d, n + 3, rng);
  const Vec y = smooth_targets(X);
  GaussianProcess inc(d), full(d);
  const Vec p = params(0.8, Vec::Constant(d, 0.4), 1e-5);
  inc.set_log_parameters(p);
  full.set_log_parameters(p);
  inc.set_data(X.leftCols(n), y.head(n));
  for (int j = n; j < n + 3; ++j) inc.add_point(X.col(j), y[j]);
  full.set_data(X, y);
  EXPECT_NEAR(inc.log_marginal_likelihood(), full.log_marginal_likelihood(), 1e-9);
  for (int t = 0; t < 5; ++t) {
    Vec x(d);
    for (int i = 0; i < d; ++i) x[i] = rng.uniform();
    EXPECT_NEAR(inc.predict(x).mean, full.predict(x).mean, 1e-10);
    EXPECT_NEAR(inc.predict(x).variance, full.predict(x).variance, 1e-10);
  }
}

// The BO appends points between hyperparameter fits: the appended factor must be the fresh one.
TEST(GaussianProcess, AppendedFactorEqualsFreshFactorisation) {
  Rng rng(8);
  const int d = 5, n = 30, extra = 40;
  const Mat X = random_inputs(d, n + extra, rng);
  const Vec y = smooth_targets(X);
  GaussianProcess inc(d), full(d);
  const Vec p = params(1.3, Vec::Constant(d, 0.6), 1e-6);
  inc.set_log_parameters(p);
  full.set_log_parameters(p);
  inc.set_data(X.leftCols(n), y.head(n));
  for (int j = n; j < n + extra; ++j) inc.add_point(X.col(j), y[j]);
  full.set_data(X, y);
  ASSERT_EQ(inc.jitter(), 0.0);
  const Mat Li = inc.cholesky_factor().triangularView<Eigen::Lower>();
  const Mat Lf = full.cholesky_factor().triangularView<Eigen::Lower>();
  EXPECT_LT((Li - Lf).cwiseAbs().maxCoeff(), 1e-10);
  // And it factorises K + σ_n² I written out independently.
  const Dense D = dense_reference(X, y, 1.3, Vec::Constant(d, 0.6), 1e-6);
  EXPECT_LT((Li * Li.transpose() - D.K).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(inc.log_marginal_likelihood(), full.log_marginal_likelihood(), 1e-9);
}

TEST(GaussianProcess, SetTargetsAndResidualMatchAFreshModel) {
  Rng rng(9);
  const int d = 3, n = 20;
  const Mat X = random_inputs(d, n + 1, rng);
  const Vec y = smooth_targets(X);
  const Vec p = params(0.9, Vec::Constant(d, 0.5), 1e-4);
  GaussianProcess a(d), b(d);
  a.set_log_parameters(p);
  b.set_log_parameters(p);
  a.set_data(X.leftCols(n), y.head(n));
  const Vec y2 = (y.head(n).array() * 0.5 + 3.0).log();  // every target changes, the inputs do not
  a.set_targets(y2);
  b.set_data(X.leftCols(n), y2);
  EXPECT_NEAR(a.log_marginal_likelihood(), b.log_marginal_likelihood(), 1e-10);
  const Vec x = X.col(n);
  EXPECT_NEAR(a.predict(x).mean, b.predict(x).mean, 1e-12);
  // Residual by hand: (y_std − μ) / √(σ²(x) + σ_n²).
  const GpPrediction q = b.predict(x);
  const double ystd = (1.7 - b.target_mean()) / b.target_scale();
  EXPECT_NEAR(a.standardised_residual(x, 1.7), (ystd - q.mean) / std::sqrt(q.variance + 1e-4), 1e-12);
}

TEST(GaussianProcess, FixedMeanTargetsAreNotScaled) {
  Rng rng(10);
  const int d = 2, n = 12;
  const Mat X = random_inputs(d, n, rng);
  const Vec y = smooth_targets(X);
  GpTargetOptions t;
  t.mode = GpTargetOptions::Mode::fixed_mean;
  t.mean = 10.0;
  GaussianProcess gp(d, t);
  gp.set_log_parameters(params(4.0, Vec::Constant(d, 0.5), 1e-3));
  gp.set_data(X, y);
  EXPECT_EQ(gp.target_mean(), 10.0);
  EXPECT_EQ(gp.target_scale(), 1.0);
  // Dense closed form on y − 10 (no scaling): lml = −½ rᵀK⁻¹r − ½ log|K| − n/2 log 2π.
  Dense D = dense_reference(X, y, 4.0, Vec::Constant(d, 0.5), 1e-3);
  const Vec r = y.array() - 10.0;
  const Eigen::LDLT<Mat> ldlt(D.K);
  const double lml =
      -0.5 * r.dot(ldlt.solve(r)) - 0.5 * std::log(D.K.determinant()) - 0.5 * n * std::log(2.0 * M_PI);
  EXPECT_NEAR(gp.log_marginal_likelihood(), lml, 1e-9);
}

TEST(GaussianProcess, DuplicateInputsStayFactorisable) {
  const int d = 2;
  Mat X(d, 4);
  X << 0.2, 0.2, 0.2, 0.7, 0.4, 0.4, 0.4, 0.1;
  Vec y(4);
  y << 1.0, 1.1, 0.9, 3.0;
  GaussianProcess gp(d);
  gp.set_log_parameters(params(1.0, Vec::Constant(d, 3.0), 1e-12));  // raised to the 1e-8 floor
  EXPECT_NEAR(std::exp(gp.log_parameters()[d + 1]), 1e-8, 1e-20);
  gp.set_data(X, y);
  EXPECT_TRUE(std::isfinite(gp.log_marginal_likelihood()));
  gp.add_point(X.col(0), 1.05);  // exact duplicate: the rank-1 extension loses positivity, refactorise
  EXPECT_TRUE(std::isfinite(gp.predict(X.col(0)).mean));
  EXPECT_EQ(gp.size(), 5);
}

TEST(GaussianProcess, FitRecoversKnownLengthScales) {
  const int d = 2, n = 150;
  Rng rng(2024);
  const Mat X = random_inputs(d, n, rng);
  Vec ell(d);
  ell << 0.1, 0.5;
  const Dense D = dense_reference(X, Vec::LinSpaced(n, 0.0, 1.0), 1.0, ell, 1e-4);
  const Vec y = rng.gaussian(D.K);  // one draw from the GP prior with known ℓ
  GaussianProcess gp(d);
  gp.set_data(X, y);
  Rng fit_rng(1);
  GpFitOptions opt;
  opt.random_starts = 4;
  opt.max_evaluations = 150;
  const GpFitResult r = gp.fit(opt, Vec(), fit_rng);
  const Vec found = gp.kernel().length_scales();
  for (int i = 0; i < d; ++i) {
    EXPECT_LT(found[i], 1.5 * ell[i]) << "dimension " << i;
    EXPECT_GT(found[i], ell[i] / 1.5) << "dimension " << i;
  }
  // The fit is a maximum: it beats the default start and the true parameters are not better by much.
  EXPECT_GE(r.log_marginal_likelihood,
            gp.log_marginal_likelihood(GaussianProcess::default_log_parameters(d), nullptr));
  const double sd = gp.target_scale();
  const double lml_true = gp.log_marginal_likelihood(params(1.0 / (sd * sd), ell, 1e-4 / (sd * sd)), nullptr);
  EXPECT_GE(r.log_marginal_likelihood, lml_true - 1e-3);
}

TEST(GaussianProcess, FitIsDeterministicAndWarmStartKeepsOptimum) {
  Rng rng(9);
  const int d = 3;
  const Mat X = random_inputs(d, 40, rng);
  GaussianProcess a(d), b(d);
  a.set_data(X, smooth_targets(X));
  b.set_data(X, smooth_targets(X));
  GpFitOptions opt;
  Rng ra(4), rb(4);
  const GpFitResult fa = a.fit(opt, Vec(), ra);
  const GpFitResult fb = b.fit(opt, Vec(), rb);
  EXPECT_EQ(fa.log_parameters, fb.log_parameters);
  opt.random_starts = 0;
  Rng rc(5);
  const GpFitResult fc = a.fit(opt, fa.log_parameters, rc);
  EXPECT_GE(fc.log_marginal_likelihood, fa.log_marginal_likelihood - 1e-9);
}

TEST(GaussianProcess, RejectsBadInput) {
  GaussianProcess gp(2);
  EXPECT_THROW(GaussianProcess(0), InvalidInput);
  EXPECT_THROW(gp.set_data(Mat::Zero(3, 4), Vec::Zero(4)), InvalidInput);
  EXPECT_THROW(gp.set_data(Mat::Zero(2, 4), Vec::Zero(3)), InvalidInput);
  Mat X = Mat::Zero(2, 2);
  X(0, 0) = NAN;
  EXPECT_THROW(gp.set_data(X, Vec::Zero(2)), InvalidInput);
  EXPECT_THROW(gp.set_log_parameters(Vec::Zero(3)), InvalidInput);
  EXPECT_THROW(gp.predict(Vec::Zero(3)), InvalidInput);
  Rng rng(1);
  EXPECT_THROW(gp.fit(GpFitOptions{}, Vec(), rng), InvalidInput);  // no data
}

}  // namespace
}  // namespace bomhe
