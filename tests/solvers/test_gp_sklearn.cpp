// GaussianProcess against scikit-learn (1.2.1) at fixed hyperparameters: log marginal likelihood, its
// gradient w.r.t. the log-hyperparameters and the posterior mean/variance, to 1e−8. The values below
// were produced offline by tests/reference/sklearn_gp_reference.py (sklearn is not needed to run this
// test); the mapping is the one documented in gaussian_process.hpp and docs/gaussian-process.md:
// ConstantKernel(σ²) * RBF(ℓ) + WhiteKernel(σ_n²), normalize_y=False, on y − m (fixed-mean mode).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "bomhe/solvers/bo/gaussian_process.hpp"

namespace bomhe {
namespace {

struct SklearnCase {
  int n, d;
  double s2;
  std::vector<double> ell;
  double noise, mean;
  std::vector<double> X;  // n x d, column-major
  std::vector<double> y;
  double lml;
  std::vector<double> lml_gradient;          // ∂/∂(log σ², log ℓ_1..ℓ_d, log σ_n²)
  std::vector<double> Xs;                    // 3 x d, column-major
  std::vector<double> mean_at, variance_at;  // sklearn predict: mean of y − m, variance incl. σ_n²
};

// clang-format off
// kSmall: n = 8, d = 2, scikit-learn 1.2.1
const SklearnCase kSmall{8, 2, 1.7, {0.3, 0.8}, 0.001, 0.0,
  {0.931890330807703, 0.7637806616154061, 0.5956709924231092, 0.4275613232308122, 0.25945165403851433, 0.0913419848462178, 0.9232323156539204, 0.7551226464616239, 0.9507437470246898, 0.8014874940493795, 0.6522312410740687, 0.5029749880987584, 0.353718735123449, 0.20446248214813778, 0.05520622917282658, 0.9059499761975172},  // X: n x d, column-major (coordinate by coordinate)
  {3.9040339519564298, 2.8775117686521896, 2.037545691572731, 1.419701323195659, 0.9798318616809711, 0.6188067100772695, 1.8017965270294458, 3.4366775179902675},
  -15.617279202029836, {8.79186504670281, 5.130808888584212, -11.941560410145883, 1.1027777310986042},
  {0.33, 0.5, 0.97, 0.71, 0.5, 0.12},  // test points: 3 x d, column-major
  {1.7345267467366305, 1.4380583629235808, 2.0877630262490925}, {0.1709384229923396, 0.008632719971235268, 0.035215506897275255}};  // mean of y - m, predictive variance incl. noise
// kArd: n = 15, d = 4, scikit-learn 1.2.1
const SklearnCase kArd{15, 4, 0.6, {0.25, 0.5, 1.2, 0.4}, 2e-05, 1.5,
  {0.931890330807703, 0.7637806616154061, 0.5956709924231092, 0.4275613232308122, 0.25945165403851433, 0.0913419848462178, 0.9232323156539204, 0.7551226464616239, 0.5870129772693273, 0.418903308077029, 0.2507936388847334, 0.08268396969243597, 0.9145743005001403, 0.7464646313078411, 0.5783549621155455, 0.9507437470246898, 0.8014874940493795, 0.6522312410740687, 0.5029749880987584, 0.353718735123449, 0.20446248214813778, 0.05520622917282658, 0.9059499761975172, 0.7566937232222095, 0.6074374702469001, 0.4581812172715871, 0.3089249642962777, 0.15966871132096827, 0.010412458345655295, 0.8611562053703459, 0.9695971632416764, 0.8391943264833523, 0.7087914897250283, 0.578388652966705, 0.44798581620838007, 0.31758297945005864, 0.18718014269173366, 0.056777305933412237, 0.9263744691750873, 0.7959716324167623, 0.6655687956584373, 0.5351659589001159, 0.40476312214179444, 0.2743602853834659, 0.14395744862514448, 0.9884505794586631, 0.8769011589173257, 0.7653517383759887, 0.6538023178346517, 0.5422528972933165, 0.4307034767519795, 0.3191540562106425, 0.20760463566930554, 0.09605521512796855, 0.9845057945866316, 0.8729563740452946, 0.7614069535039576, 0.6498575329626135, 0.5383081124212836, 0.42675869187994664},  // X: n x d, column-major (coordinate by coordinate)
  {15.203823243698903, 11.357773309577778, 7.999090602713235, 5.14022464825864, 2.8186152902202783, 1.0855862344538005, 2.5554466216349745, 4.729665286587082, 7.023993481051435, 8.933605874791017, 5.56431077657028, 2.702151959092941, 4.422412636781764, 2.797952601574103, 4.760690489923453},
  -239.7164696342914, {228.989375031122, -20.156666428576468, -1.9295545800848337, -7.962059967038962, -37.32403404040105, 0.03591296574527331},
  {0.33, 0.5, 0.97, 0.71, 0.5, 0.12, 0.05, 0.5, 0.64, 0.9, 0.5, 0.3},  // test points: 3 x d, column-major
  {4.436961812654424, 2.9850299718446527, 1.371268155611756}, {0.20081974457173202, 0.035386416417587885, 0.0908821100856082}};  // mean of y - m, predictive variance incl. noise
// clang-format on

void check(const SklearnCase& c) {
  const Mat X = Eigen::Map<const Mat>(c.X.data(), c.n, c.d).transpose();
  const Vec y = Eigen::Map<const Vec>(c.y.data(), c.n);
  const Mat Xs = Eigen::Map<const Mat>(c.Xs.data(), 3, c.d).transpose();
  GpTargetOptions t;
  t.mode = GpTargetOptions::Mode::fixed_mean;
  t.mean = c.mean;
  GaussianProcess gp(c.d, t);
  Vec p(c.d + 2);
  p[0] = std::log(c.s2);
  for (int i = 0; i < c.d; ++i) p[1 + i] = std::log(c.ell[static_cast<std::size_t>(i)]);
  p[c.d + 1] = std::log(c.noise);
  gp.set_log_parameters(p);
  gp.set_data(X, y);
  ASSERT_EQ(gp.jitter(), 0.0);
  EXPECT_NEAR(gp.log_marginal_likelihood(), c.lml, 1e-8 * std::max(1.0, std::abs(c.lml)));
  Vec g;
  EXPECT_NEAR(gp.log_marginal_likelihood(p, &g), c.lml, 1e-8 * std::max(1.0, std::abs(c.lml)));
  for (int j = 0; j < c.d + 2; ++j) {
    const double ref = c.lml_gradient[static_cast<std::size_t>(j)];
    EXPECT_NEAR(g[j], ref, 1e-8 * std::max(1.0, std::abs(ref))) << "gradient entry " << j;
  }
  for (int s = 0; s < 3; ++s) {
    const GpPrediction q = gp.predict(Xs.col(s));
    EXPECT_NEAR(q.mean, c.mean_at[static_cast<std::size_t>(s)], 1e-8) << "test point " << s;
    EXPECT_NEAR(gp.predict_raw_mean(Xs.col(s)), c.mean + c.mean_at[static_cast<std::size_t>(s)], 1e-8);
    EXPECT_NEAR(q.variance + c.noise, c.variance_at[static_cast<std::size_t>(s)], 1e-8) << "test point " << s;
  }
}

TEST(GaussianProcessSklearn, TwoInputsIsotropicLengths) { check(kSmall); }
TEST(GaussianProcessSklearn, FourInputsArdWithPriorMean) { check(kArd); }

}  // namespace
}  // namespace bomhe
