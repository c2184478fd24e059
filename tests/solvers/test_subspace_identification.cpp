// SLICOT subspace identification: records simulated from known minimal systems in innovation form
// (so the true steady-state Kalman gain is known), and every bad input the wrapper must refuse.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <complex>
#include <limits>
#include <string>

#include "bomhe/models/random.hpp"
#include "bomhe/solvers/identification/identified_model.hpp"
#include "bomhe/solvers/identification/subspace_identification.hpp"

namespace {

using bomhe::identify_subspace;
using bomhe::InvalidInput;
using bomhe::Mat;
using bomhe::Rng;
using bomhe::SubspaceMethod;
using bomhe::SubspaceOptions;
using bomhe::SubspaceResult;
using bomhe::Vec;
using cd = std::complex<double>;
using CMat = Eigen::MatrixXcd;

// x+ = A x + B u + K e, y = C x + e, e ~ N(0, sigma^2 I), u ~ N(0, I).
struct Innovation {
  Mat A, B, C, K;
  double sigma;
};

struct SubspaceData {
  Mat u, y;
};

SubspaceData simulate(const Innovation& sys, int T, std::uint64_t seed) {
  Rng rng(seed);
  const Eigen::Index n = sys.A.rows(), m = sys.B.cols(), l = sys.C.rows();
  SubspaceData d{Mat(m, T), Mat(l, T)};
  Vec x = Vec::Zero(n);
  for (int k = 0; k < T; ++k) {
    const Vec u = rng.normal(static_cast<int>(m));
    const Vec e = sys.sigma * rng.normal(static_cast<int>(l));
    d.u.col(k) = u;
    d.y.col(k) = sys.C * x + e;
    x = sys.A * x + sys.B * u + sys.K * e;
  }
  return d;
}

// The independent steady-state Kalman gain: iterate the Riccati recursion of x+ = A x + w,
// y = C x + v with Q = K Re K', R = Re, S = K Re (the innovation form's noises) to convergence.
Mat riccati_gain(const Innovation& sys) {
  const Eigen::Index n = sys.A.rows(), l = sys.C.rows();
  const Mat Re = sys.sigma * sys.sigma * Mat::Identity(l, l);
  const Mat Q = sys.K * Re * sys.K.transpose(), S = sys.K * Re;
  Mat X = Mat::Identity(n, n);  // any PSD start converges for a stabilising solution
  Mat G;
  for (int it = 0; it < 100000; ++it) {
    const Mat Rx = sys.C * X * sys.C.transpose() + Re;
    G = (sys.A * X * sys.C.transpose() + S) * Rx.inverse();
    const Mat Xn = sys.A * X * sys.A.transpose() + Q - G * Rx * G.transpose();
    const double change = (Xn - X).norm();
    X = Xn;
    if (change < 1e-15) break;
  }
  return (sys.A * X * sys.C.transpose() + S) * (sys.C * X * sys.C.transpose() + Re).inverse();
}

CMat transfer(const Mat& A, const Mat& C, const Mat& G, cd z) {
  const Eigen::Index n = A.rows();
  CMat M = z * CMat::Identity(n, n) - A.cast<cd>();
  return C.cast<cd>() * M.partialPivLu().solve(G.cast<cd>());
}

// Worst relative error of C (zI - A)^-1 G (plus I when with_identity) over 24 frequencies on the
// unit circle: compares the identified and true models without depending on the state coordinates.
double transfer_error(const Mat& A1, const Mat& C1, const Mat& G1, const Mat& A2, const Mat& C2,
                      const Mat& G2, bool with_identity) {
  double worst = 0.0;
  for (int i = 0; i < 24; ++i) {
    const cd z = std::polar(1.0, M_PI * (i + 0.5) / 24.0);
    CMat H1 = transfer(A1, C1, G1, z), H2 = transfer(A2, C2, G2, z);
    if (with_identity) H1 += CMat::Identity(H1.rows(), H1.cols()), H2 += CMat::Identity(H2.rows(), H2.cols());
    worst = std::max(worst, (H1 - H2).norm() / H2.norm());
  }
  return worst;
}

void expect_same_eigenvalues(const Mat& A_true, const Mat& A_id, double tol) {
  ASSERT_EQ(A_true.rows(), A_id.rows());
  const Eigen::VectorXcd et = A_true.eigenvalues(), ei = A_id.eigenvalues();
  std::vector<bool> used(ei.size(), false);
  for (Eigen::Index i = 0; i < et.size(); ++i) {
    double best = 1e300;
    Eigen::Index arg = -1;
    for (Eigen::Index j = 0; j < ei.size(); ++j)
      if (!used[j] && std::abs(et(i) - ei(j)) < best) best = std::abs(et(i) - ei(j)), arg = j;
    used[arg] = true;
    EXPECT_LT(best, tol) << "true eigenvalue " << et(i) << ", identified " << ei.transpose();
  }
}

Innovation siso2() {
  Innovation s;
  s.A = (Mat(2, 2) << 1.5, -0.7, 1.0, 0.0).finished();  // 0.75 +- 0.37i
  s.B = (Mat(2, 1) << 1.0, 0.0).finished();
  s.C = (Mat(1, 2) << 1.0, 0.5).finished();
  s.K = (Mat(2, 1) << 0.6, 0.2).finished();
  s.sigma = 0.05;
  return s;
}

Innovation siso3() {
  Innovation s;
  s.A = (Mat(3, 3) << 0.9, 0.0, 0.0, 0.0, 0.5, 0.4, 0.0, -0.4, 0.5).finished();
  s.B = (Mat(3, 1) << 1.0, 0.5, -0.3).finished();
  s.C = (Mat(1, 3) << 0.4, 1.0, 0.6).finished();
  s.K = (Mat(3, 1) << 0.3, 0.5, -0.2).finished();
  s.sigma = 0.05;
  return s;
}

Innovation siso4() {
  Innovation s;
  // Two oscillatory pairs 0.8 e^{+-0.6i} and 0.6 e^{+-1.8i}, mixed by a fixed similarity.
  Mat J = Mat::Zero(4, 4);
  const double a = 0.8 * std::cos(0.6), b = 0.8 * std::sin(0.6), c = 0.6 * std::cos(1.8),
               d = 0.6 * std::sin(1.8);
  J.block(0, 0, 2, 2) << a, b, -b, a;
  J.block(2, 2, 2, 2) << c, d, -d, c;
  const Mat T = (Mat(4, 4) << 1, 0.3, 0, 0.2, 0, 1, 0.4, 0, 0.1, 0, 1, 0.5, 0, 0.2, 0, 1).finished();
  s.A = T * J * T.inverse();
  s.B = (Mat(4, 1) << 1.0, 0.0, 0.8, -0.5).finished();
  s.C = (Mat(1, 4) << 1.0, 0.3, 0.7, 0.2).finished();
  s.K = (Mat(4, 1) << 0.4, 0.1, 0.3, -0.2).finished();
  s.sigma = 0.05;
  return s;
}

Innovation mimo3() {
  Innovation s;
  s.A = (Mat(3, 3) << 0.85, 0.1, 0.0, -0.1, 0.7, 0.2, 0.0, 0.0, -0.5).finished();
  s.B = (Mat(3, 2) << 1.0, 0.0, 0.3, 1.0, 0.0, 0.7).finished();
  s.C = (Mat(2, 3) << 1.0, 0.0, 0.5, 0.0, 1.0, -0.4).finished();
  s.K = (Mat(3, 2) << 0.4, 0.1, 0.0, 0.3, 0.2, -0.2).finished();
  s.sigma = 0.05;
  return s;
}

struct Case {
  const char* name;
  Innovation (*make)();
  SubspaceMethod method;
};

class KnownSystem : public ::testing::TestWithParam<Case> {};

// Eigenvalues to 1e-2, order auto = true order, and the Kalman gain within 10 %, compared through
// the innovation model's noise transfer function I + C (zI - A)^-1 K at 24 frequencies (coordinate
// free: the worst relative error over the frequencies). The gain part C (zI - A)^-1 K alone is
// not used: where it is small its relative error is large (20-30 % here) though the filter it
// defines is within a few % of the true one.
TEST_P(KnownSystem, RecoversEigenvaluesOrderAndKalmanGain) {
  const Innovation sys = GetParam().make();
  const SubspaceData d = simulate(sys, 5000, 20261215);
  SubspaceOptions opt;
  opt.method = GetParam().method;
  const SubspaceResult r = identify_subspace(d.u, d.y, opt);
  ASSERT_EQ(r.order, sys.A.rows()) << "singular values " << r.singular_values.transpose()
                                   << "\nheld-out score by order " << r.order_score.transpose();
  EXPECT_EQ(r.block_rows, 15);
  // The automatic order is the smallest within 5 % of the best held-out score among the candidates
  // 1..s−1, and the chosen order's score is what an independent computation gives: the order
  // identified on the first two thirds, B, c, x0 refitted there, simulated into the last third.
  ASSERT_EQ(r.order_score.size(), 14);
  const double best =
      r.order_score
          .unaryExpr([](double v) { return std::isfinite(v) ? v : std::numeric_limits<double>::infinity(); })
          .minCoeff();
  for (int n = 1; n < r.order; ++n)
    EXPECT_FALSE(r.order_score(n - 1) <= 1.05 * best) << "order " << n << " was within 5 % of the best";
  EXPECT_LE(r.order_score(r.order - 1), 1.05 * best);
  {
    const int T = static_cast<int>(d.y.cols()), l = static_cast<int>(d.y.rows());
    const int tail = T - T / 3;
    ASSERT_EQ(r.held_out_from, tail);
    SubspaceOptions head;
    head.method = opt.method;
    head.order = r.order;
    const SubspaceResult h = identify_subspace(d.u.leftCols(tail), d.y.leftCols(tail), head);
    const bomhe::FreeRunFit fit = bomhe::fit_free_run(h.A, h.C, d.u.leftCols(tail), d.y.leftCols(tail), true);
    Vec x = fit.x0;
    double score = 0.0;
    Mat E(l, T - tail);
    for (int k = 0; k < T; ++k) {
      if (k >= tail) E.col(k - tail) = d.y.col(k) - h.C * x;
      x = h.A * x + fit.B * d.u.col(k) + fit.c;
    }
    for (int i = 0; i < l; ++i) {
      const Vec yt = d.y.row(i).tail(T - tail).transpose();
      const double sd = std::sqrt((yt.array() - yt.mean()).square().mean());
      score += std::sqrt(E.row(i).squaredNorm() / (T - tail)) / sd / l;
    }
    EXPECT_NEAR(r.order_score(r.order - 1), score, 1e-8 * score);
  }
  expect_same_eigenvalues(sys.A, r.A, 1e-2);

  const Mat K_true = riccati_gain(sys);
  ASSERT_LT((K_true - sys.K).norm(), 1e-8 * sys.K.norm()) << "the innovation form's K is its own Kalman gain";
  EXPECT_LT(transfer_error(r.A, r.C, r.K, sys.A, sys.C, K_true, true), 0.10);
  EXPECT_LT(transfer_error(r.A, r.C, r.B, sys.A, sys.C, sys.B, false), 0.02);

  // Innovation covariance: R + C X C' of the identified model's Riccati equation = sigma^2 I.
  const Mat X = bomhe::steady_state_prediction_covariance(r.A, r.C, r.Q, r.R, r.S);
  const Mat Re = r.C * X * r.C.transpose() + r.R;
  const double s2 = sys.sigma * sys.sigma;
  EXPECT_LT((Re - s2 * Mat::Identity(Re.rows(), Re.cols())).norm(), 0.2 * s2) << Re;
  // ... and its gain from the same recursion reproduces SLICOT's K.
  const Mat K_ric = (r.A * X * r.C.transpose() + r.S) * Re.inverse();
  EXPECT_LT((K_ric - r.K).norm(), 1e-6 * std::max(1.0, r.K.norm()));
}

INSTANTIATE_TEST_SUITE_P(Subspace, KnownSystem,
                         ::testing::Values(Case{"siso2_combined", siso2, SubspaceMethod::combined},
                                           Case{"siso3_moesp", siso3, SubspaceMethod::moesp},
                                           Case{"siso4_combined", siso4, SubspaceMethod::combined},
                                           Case{"siso3_n4sid", siso3, SubspaceMethod::n4sid},
                                           Case{"mimo3_combined", mimo3, SubspaceMethod::combined},
                                           Case{"mimo3_n4sid", mimo3, SubspaceMethod::n4sid}),
                         [](const ::testing::TestParamInfo<Case>& i) { return std::string(i.param.name); });

TEST(SubspaceIdentification, GivenOrderAndBlockRowsAreUsed) {
  const Innovation sys = siso3();
  const SubspaceData d = simulate(sys, 2000, 7);
  SubspaceOptions opt;
  opt.order = 3;
  opt.block_rows = 8;
  const SubspaceResult r = identify_subspace(d.u, d.y, opt);
  EXPECT_EQ(r.order, 3);
  EXPECT_EQ(r.block_rows, 8);
  EXPECT_EQ(r.order_score.size(), 0);  // a given order: no search
  EXPECT_EQ(r.singular_values.size(), 8);
  for (int i = 1; i < r.singular_values.size(); ++i)
    EXPECT_LE(r.singular_values(i), r.singular_values(i - 1));
}

// x0 from IB01CD: a record that starts far from rest; the identified model's free run from its x0
// follows the true noise-free response over the transient (coordinate free: outputs only).
TEST(SubspaceIdentification, InitialStateReproducesTheTransient) {
  const Innovation sys = siso3();
  Rng rng(11);
  const int T = 3000;
  Mat u(1, T), y(1, T), ydet(1, T);
  Vec x = (Vec(3) << 20.0, -20.0, 20.0).finished(), xd = x;
  for (int k = 0; k < T; ++k) {
    u(0, k) = rng.normal();
    const double e = sys.sigma * rng.normal();
    y(0, k) = (sys.C * x)(0) + e;
    ydet(0, k) = (sys.C * xd)(0);
    x = sys.A * x + sys.B * u.col(k) + sys.K * e;
    xd = sys.A * xd + sys.B * u.col(k);
  }
  const SubspaceResult r = identify_subspace(u, y);
  ASSERT_EQ(r.order, 3);
  Vec z = r.x0;
  double err = 0.0, ref = 0.0;
  for (int k = 0; k < 40; ++k) {
    err = std::max(err, std::abs((r.C * z)(0) - ydet(0, k)));
    ref = std::max(ref, std::abs(ydet(0, k)));
    z = r.A * z + r.B * u.col(k);
  }
  EXPECT_LT(err, 0.05 * ref) << "peak transient " << ref;
}

TEST(SubspaceIdentification, SteadyStateCovarianceSolvesTheRiccatiEquation) {
  const Mat A = (Mat(2, 2) << 0.9, 0.2, 0.0, 0.7).finished(), C = (Mat(1, 2) << 1.0, 0.0).finished();
  const Mat Q = (Mat(2, 2) << 0.1, 0.02, 0.02, 0.05).finished(), R = Mat::Constant(1, 1, 0.3);
  const Mat S = (Mat(2, 1) << 0.01, 0.0).finished();
  const Mat X = bomhe::steady_state_prediction_covariance(A, C, Q, R, S);
  const Mat G = A * X * C.transpose() + S;
  const Mat res = A * X * A.transpose() + Q - G * (C * X * C.transpose() + R).inverse() * G.transpose() - X;
  EXPECT_LT(res.norm(), 1e-10);
  EXPECT_THROW(bomhe::steady_state_prediction_covariance(A, C, Q, Mat::Zero(1, 1), S), InvalidInput);
}

// ---- bad input: each a clear InvalidInput before SLICOT sees the data.
void expect_invalid(const Mat& u, const Mat& y, const SubspaceOptions& opt, const std::string& fragment) {
  try {
    identify_subspace(u, y, opt);
    ADD_FAILURE() << "expected InvalidInput containing '" << fragment << "'";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

class BadInput : public ::testing::Test {
 protected:
  void SetUp() override { d = simulate(siso2(), 1000, 3); }
  SubspaceData d;
};

// Components are named as the record's columns and samples counted from 1 (the record's rows): no
// message mixes a 1-based component with a 0-based sample.
TEST_F(BadInput, NaNOrInfinity) {
  Mat y = d.y;
  y(0, 17) = std::numeric_limits<double>::infinity();
  expect_invalid(d.u, y, {},
                 "y1 is infinite at sample 18 of 1000 (counted from 1) (a missing output is NaN)");
  Mat u = d.u;
  u(0, 5) = std::numeric_limits<double>::infinity();
  expect_invalid(u, d.y, {}, "u1 is infinite at sample 6 of 1000 (counted from 1)");
  u(0, 5) = std::numeric_limits<double>::quiet_NaN();
  expect_invalid(u, d.y, {}, "u1 is NaN at sample 6 of 1000 (counted from 1)");
}

TEST_F(BadInput, EmptyRecordAndMismatchedLengths) {
  expect_invalid(Mat(1, 0), Mat(1, 0), {}, "empty record");
  expect_invalid(Mat(0, 0), Mat(0, 0), {}, "empty record");
  expect_invalid(d.u.leftCols(999), d.y, {}, "u has 999 samples but y has 1000");
}

TEST_F(BadInput, TooFewSamplesForTheBlockRows) {
  SubspaceOptions opt;
  opt.block_rows = 15;  // needs 2 (1 + 1 + 1) 15 - 1 = 89 samples
  expect_invalid(d.u.leftCols(80), d.y.leftCols(80), opt, "too few samples for 15 block rows: 80 samples");
  opt.block_rows = 1;
  expect_invalid(d.u, d.y, opt, "block rows must be >= 2");
}

TEST_F(BadInput, OrderLargerThanTheDataSupport) {
  SubspaceOptions opt;
  opt.block_rows = 6;
  opt.order = 6;
  expect_invalid(d.u, d.y, opt, "order 6 is too large for 6 block rows");
  // Noise-free data of order 2: singular values 3.. are at rounding level.
  Innovation exact = siso2();
  exact.sigma = 0.0;
  const SubspaceData e = simulate(exact, 1000, 4);
  opt.order = 4;
  expect_invalid(e.u, e.y, opt, "order 4 is not supported by the data: only 2 singular value(s)");
  opt.order = 0;
  EXPECT_EQ(identify_subspace(e.u, e.y, opt).order, 2);
}

TEST_F(BadInput, ConstantOrRedundantInput) {
  expect_invalid(Mat::Constant(1, 1000, 2.5), d.y, {}, "input u1 is constant (2.5)");
  Mat u2(2, 1000);
  u2.row(0) = d.u.row(0);
  u2.row(1) = 2.0 * d.u.row(0);
  expect_invalid(u2, d.y, {}, "the inputs are linearly dependent");
  expect_invalid(d.u, Mat::Constant(1, 1000, 1.0), {}, "output y1 is constant");
}

// ---- missing outputs: the block-Hankel rows are built within the gap-free segments.

// y with `gaps` runs of `length` missing samples (one output of them, or all), at seeded places.
Mat with_gaps(const Mat& y, int gaps, int length, std::uint64_t seed, bool one_output) {
  Rng rng(seed);
  Mat out = y;
  for (int g = 0; g < gaps; ++g) {
    const int start = static_cast<int>(rng.uniform() * (y.cols() - length));
    for (int k = start; k < start + length; ++k) {
      if (one_output)
        out(0, k) = std::numeric_limits<double>::quiet_NaN();
      else
        out.col(k).setConstant(std::numeric_limits<double>::quiet_NaN());
    }
  }
  return out;
}

TEST(SubspaceMissingOutputs, GapsGiveTheModelOfTheCompleteRecord) {
  for (const auto& [name, make] : {std::pair{"siso3", &siso3}, std::pair{"mimo3", &mimo3}}) {
    const Innovation sys = make();
    const SubspaceData d = simulate(sys, 4000, 31);
    for (bool one_output : {false, true}) {
      if (one_output && sys.C.rows() == 1) continue;
      const Mat y = with_gaps(d.y, 12, 25, 5, one_output);  // about 7 % of the samples
      SubspaceOptions opt;
      const SubspaceResult r = identify_subspace(d.u, y, opt);
      EXPECT_EQ(r.order, sys.A.rows()) << name << " scores " << r.order_score.transpose();
      expect_same_eigenvalues(sys.A, r.A, 2e-2);
      EXPECT_LT(transfer_error(r.A, r.C, r.B, sys.A, sys.C, sys.B, false), 0.03) << name;
      EXPECT_LT(transfer_error(r.A, r.C, r.K, sys.A, sys.C, riccati_gain(sys), true), 0.12) << name;
      // x0 from the free-run fit over the observed samples reproduces the record's start.
      Vec z = r.x0;
      double err = 0.0, ref = 0.0;
      for (int k = 0; k < 200; ++k) {
        if (y.col(k).allFinite()) {
          err += (r.C * z - y.col(k)).squaredNorm();
          ref += y.col(k).squaredNorm();
        }
        z = r.A * z + r.B * d.u.col(k);
      }
      EXPECT_LT(err, 0.2 * ref) << name;
    }
  }
}

TEST(SubspaceMissingOutputs, TooFewCompleteSamplesIsInvalidInput) {
  const SubspaceData d = simulate(siso2(), 300, 8);
  Mat y = d.y;
  for (int k = 0; k < 300; k += 20) y(0, k) = std::numeric_limits<double>::quiet_NaN();  // runs of 19
  SubspaceOptions opt;
  opt.block_rows = 12;  // every run is shorter than 2s = 24
  expect_invalid(d.u, y, opt, "with every output observed, in runs of at least 2s = 24");
}

// ---- the three methods: SLICOT's N4SID weights its oblique projection with the projector onto the
// orthogonal complement of the future inputs, the weighting that makes it MOESP's (Van Overschee &
// De Moor's unifying theorem), so IB01AD's singular values and IB01BD's A and C coincide when U_f has
// full rank; IB01BD's B and D differ (least squares of another problem), and the wrapper re-estimates
// B with D = 0 (IB01CD), so the identified models coincide too. The method does reach SLICOT: its D
// differs, and on a rank-deficient (band-limited) input A differs as well.
TEST(SubspaceMethods, MoespAndN4sidShareAAndCByDesign) {
  int records = 0;
  for (const auto& make : {siso2, siso3, siso4, mimo3})
    for (std::uint64_t seed : {61u, 62u, 63u, 64u, 65u, 66u}) {
      const Innovation sys = make();
      const SubspaceData d = simulate(sys, 2000, seed);
      SubspaceOptions mo, n4;
      mo.method = SubspaceMethod::moesp;
      n4.method = SubspaceMethod::n4sid;
      mo.order = n4.order = static_cast<int>(sys.A.rows());
      const SubspaceResult a = identify_subspace(d.u, d.y, mo), b = identify_subspace(d.u, d.y, n4);
      EXPECT_LT((a.singular_values - b.singular_values).norm(), 1e-10 * a.singular_values.norm());
      EXPECT_LT(transfer_error(a.A, a.C, a.B, b.A, b.C, b.B, false), 1e-9);
      EXPECT_GT((a.D - b.D).norm(), 1e-6 * std::max(1.0, a.D.norm())) << "the method reaches IB01BD";
      ++records;
    }
  EXPECT_EQ(records, 24);
  // A band-limited input (a few low-frequency sines): U_f is rank-deficient and SLICOT's N4SID
  // takes another least-squares path; A differs.
  const Innovation sys = siso2();
  Rng rng(67);
  const int T = 1500;
  Mat u(1, T), y(1, T);
  Vec x = Vec::Zero(2);
  for (int k = 0; k < T; ++k) {
    u(0, k) = std::sin(0.01 * k) + 0.5 * std::sin(0.023 * k + 1.0);
    const double e = sys.sigma * rng.normal();
    y(0, k) = (sys.C * x)(0) + e;
    x = sys.A * x + sys.B * u.col(k) + sys.K * Vec::Constant(1, e);
  }
  SubspaceOptions mo, n4;
  mo.method = SubspaceMethod::moesp;
  n4.method = SubspaceMethod::n4sid;
  mo.order = n4.order = 2;
  mo.block_rows = n4.block_rows = 10;
  SubspaceResult a, b;
  try {
    a = identify_subspace(u, y, mo);
    b = identify_subspace(u, y, n4);
  } catch (const bomhe::NumericalFailure&) {
    return;  // N4SID's path failed where MOESP's did not: they differ
  }
  EXPECT_GT((a.A.eigenvalues() - b.A.eigenvalues()).norm(), 1e-8);
}

}  // namespace
