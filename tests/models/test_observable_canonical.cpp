// The observable canonical form (docs/conventions.md, "Identification and validation"): same Markov
// parameters as the model it came from, the documented structure, the same form for every similar model
// (uniqueness), and a round trip.
#include <gtest/gtest.h>

#include <Eigen/LU>

#include "bomhe/models/observable_canonical.hpp"
#include "bomhe/models/random.hpp"

using namespace bomhe;

namespace {

LinearModel random_model(std::uint64_t seed, int nx, int nu, int ny) {
  Rng rng(seed);
  Mat A(nx, nx), B(nx, nu), C(ny, nx);
  Vec c(nx);
  for (int i = 0; i < A.size(); ++i) A.data()[i] = 0.4 * rng.normal();
  for (int i = 0; i < B.size(); ++i) B.data()[i] = rng.normal();
  for (int i = 0; i < C.size(); ++i) C.data()[i] = rng.normal();
  for (int i = 0; i < nx; ++i) c[i] = rng.normal();
  return LinearModel(A, B, C, c);
}

// C A^k [B c], k = 0..2 nx: the input–output behaviour (and the offset's).
Mat markov(const LinearModel& m) {
  const int nx = m.nx();
  Mat Bc(nx, m.nu() + 1);
  Bc << m.B(), m.c();
  Mat out(m.ny() * (2 * nx + 1), Bc.cols());
  Mat Ak = Mat::Identity(nx, nx);
  for (int k = 0; k <= 2 * nx; ++k) {
    out.middleRows(k * m.ny(), m.ny()) = m.C() * Ak * Bc;
    Ak = Ak * m.A();
  }
  return out;
}

LinearModel similar(const LinearModel& m, std::uint64_t seed) {
  Rng rng(seed);
  Mat S(m.nx(), m.nx());
  for (int i = 0; i < S.size(); ++i) S.data()[i] = rng.normal();
  S += 3.0 * Mat::Identity(m.nx(), m.nx());
  const Mat Si = S.inverse();
  return LinearModel(S * m.A() * Si, S * m.B(), m.C() * Si, S * m.c());
}

TEST(ObservableCanonical, SameMarkovParametersStructureAndUniqueness) {
  struct Shape {
    int nx, nu, ny;
  };
  for (const Shape sh : {Shape{1, 1, 1}, Shape{3, 1, 1}, Shape{4, 2, 2}, Shape{5, 2, 3}, Shape{4, 1, 2}}) {
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      const LinearModel m = random_model(seed, sh.nx, sh.nu, sh.ny);
      const ObservableCanonical oc = observable_canonical(m);
      const Mat M = markov(m);
      const double scale = M.cwiseAbs().maxCoeff();
      EXPECT_LT((markov(oc.model) - M).cwiseAbs().maxCoeff(), 1e-9 * scale) << sh.nx << "x" << sh.ny;
      int sum = 0;
      for (int v : oc.indices) sum += v;
      EXPECT_EQ(sum, sh.nx);
      // Structure: a unit in C for every output with a block, and nothing free outside free_A.
      std::vector<std::vector<bool>> is_free(sh.nx, std::vector<bool>(sh.nx, false));
      for (const auto& rc : oc.free_A()) is_free[rc.first][rc.second] = true;
      int shift_ones = 0;
      for (int i = 0; i < sh.nx; ++i)
        for (int j = 0; j < sh.nx; ++j) {
          const double a = oc.model.A()(i, j);
          if (!is_free[i][j]) {
            EXPECT_TRUE(a == 0.0 || a == 1.0);
            shift_ones += a == 1.0;
          }
        }
      EXPECT_EQ(shift_ones, sh.nx - static_cast<int>(std::count_if(oc.indices.begin(), oc.indices.end(),
                                                                   [](int v) { return v > 0; })));
      // Uniqueness: any similar model has the same canonical form; a round trip changes nothing.
      const ObservableCanonical os = observable_canonical(similar(m, seed + 10));
      EXPECT_EQ(os.indices, oc.indices);
      EXPECT_LT((os.model.A() - oc.model.A()).cwiseAbs().maxCoeff(), 1e-8);
      EXPECT_LT((os.model.B() - oc.model.B()).cwiseAbs().maxCoeff(), 1e-8);
      EXPECT_LT((os.model.C() - oc.model.C()).cwiseAbs().maxCoeff(), 1e-8);
      const ObservableCanonical rt = observable_canonical(oc.model);
      EXPECT_LT((rt.model.A() - oc.model.A()).cwiseAbs().maxCoeff(), 1e-9);
      EXPECT_LT((rt.model.B() - oc.model.B()).cwiseAbs().maxCoeff(), 1e-9);
      EXPECT_LT((rt.T - Mat::Identity(sh.nx, sh.nx)).cwiseAbs().maxCoeff(), 1e-9);
    }
  }
}

TEST(ObservableCanonical, TheMassSpringDamperIsOneBlockAndAnUnobservableModelIsRejected) {
  // x = (position, velocity), y = position: ν = 2, A's last row holds the two α.
  Mat A(2, 2);
  A << 1.0, 0.1, -0.2, 0.95;
  const LinearModel m(A, (Mat(2, 1) << 0.0, 0.1).finished(), (Mat(1, 2) << 1.0, 0.0).finished());
  const ObservableCanonical oc = observable_canonical(m);
  EXPECT_EQ(oc.indices, std::vector<int>{2});
  EXPECT_EQ(oc.free_A().size(), 2u);
  // Characteristic polynomial z² − tr z + det: the last row is (−det, tr).
  EXPECT_NEAR(oc.model.A()(1, 0), -A.determinant(), 1e-12);
  EXPECT_NEAR(oc.model.A()(1, 1), A.trace(), 1e-12);
  const LinearModel un(Mat::Identity(2, 2), Mat::Zero(2, 1), (Mat(1, 2) << 1.0, 0.0).finished());
  EXPECT_THROW(observable_canonical(un), InvalidInput);
}

}  // namespace
