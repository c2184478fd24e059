// Parametrised (grey-box) models: the reactor family in its rate constants (models/reactor.hpp).
#include <gtest/gtest.h>

#include <cmath>

#include "bomhe/models/parametrized_model.hpp"
#include "bomhe/models/random.hpp"
#include "bomhe/models/reactor.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "support/finite_difference.hpp"

namespace {

using namespace bomhe;
using bomhe::testing::fd_hessian_from_gradient;
using bomhe::testing::fd_jacobian;
using bomhe::testing::scaled_error;

Vec random_state(Rng& rng) {
  Vec x(3);
  for (int i = 0; i < 3; ++i) x[i] = 0.05 + 2.0 * rng.uniform();
  return x;
}

TEST(ReactorFamily, NamesAndNominalValuesAreSpecs) {
  const ModelFamily fam = reactor_family();
  EXPECT_EQ(fam.name, "reactor");
  EXPECT_EQ(fam.parameter_names, (std::vector<std::string>{"k1", "km1", "k2", "km2"}));
  ASSERT_EQ(fam.nominal.size(), 4);
  EXPECT_EQ(fam.nominal[0], 0.5);  // Rawlings & Mayne Example 4.27, docs/conventions.md, "Reference systems"
  EXPECT_EQ(fam.nominal[1], 0.05);
  EXPECT_EQ(fam.nominal[2], 0.2);
  EXPECT_EQ(fam.nominal[3], 0.01);
}

TEST(ReactorFamily, NominalConstantsReproduceTheReferenceModelExactly) {
  const ReferenceSystem sys = reactor_system();
  const auto m = reactor_family().model(reactor_rate_constants());
  ASSERT_EQ(m->nx(), 3);
  ASSERT_EQ(m->nu(), 0);
  ASSERT_EQ(m->ny(), 1);
  Rng rng(3);
  const Vec u;
  for (int trial = 0; trial < 20; ++trial) {
    const Vec x = random_state(rng);
    const Vec lambda = Vec::Random(3), mu = Vec::Random(1);
    EXPECT_EQ(m->f(x, u), sys.model->f(x, u));
    EXPECT_EQ(m->h(x), sys.model->h(x));
    EXPECT_EQ(m->f_jacobian(x, u), sys.model->f_jacobian(x, u));
    EXPECT_EQ(m->h_jacobian(x), sys.model->h_jacobian(x));
    EXPECT_EQ(m->f_hessian(x, u, lambda), sys.model->f_hessian(x, u, lambda));
    EXPECT_EQ(m->h_hessian(x, mu), sys.model->h_hessian(x, mu));
  }
}

TEST(ReactorFamily, JacobiansAndHessiansMatchFiniteDifferencesAtOtherConstants) {
  const ModelFamily fam = reactor_family();
  Rng rng(7);
  const Vec u;
  for (int trial = 0; trial < 10; ++trial) {
    Vec p(4);
    for (int i = 0; i < 4; ++i) p[i] = fam.nominal[i] * (0.5 + rng.uniform());
    const auto m = fam.model(p);
    const Vec x = random_state(rng);
    const Mat Jf = fd_jacobian([&](const Vec& z) { return m->f(z, u); }, x);
    const Mat Jh = fd_jacobian([&](const Vec& z) { return m->h(z); }, x);
    EXPECT_LT(scaled_error(m->f_jacobian(x, u), Jf), 1e-8) << "trial " << trial;
    EXPECT_LT(scaled_error(m->h_jacobian(x), Jh), 1e-8) << "trial " << trial;
    const Vec lambda = Vec::Random(3);
    const Mat Hf = fd_hessian_from_gradient(
        [&](const Vec& z) { return Vec(m->f_jacobian(z, u).transpose() * lambda); }, x);
    EXPECT_LT(scaled_error(m->f_hessian(x, u, lambda), Hf), 1e-7) << "trial " << trial;
  }
}

TEST(ReactorFamily, ConstantsChangeTheDynamicsAsTheOdeSays) {
  // One forward-Euler-free check independent of the RK4 code: dc_A/dt = −k1 cA + k−1 cB cC, so at
  // small dt the step in c_A is linear in k1 with slope −cA·dt to first order; compare the change
  // between two k1 with the exact difference of the two models' f (same state).
  const ModelFamily fam = reactor_family();
  Vec p = fam.nominal, q = fam.nominal;
  q[0] += 1e-6;
  const Vec x = (Vec(3) << 1.0, 0.2, 0.3).finished();
  const double dfa = (fam.model(q)->f(x, Vec())[0] - fam.model(p)->f(x, Vec())[0]) / 1e-6;
  // d f_A / d k1 over one sample of 0.25: −cA·dt (1 + O(dt)); the model's value is within 20 %.
  EXPECT_LT(dfa, 0.0);
  EXPECT_NEAR(dfa, -1.0 * 0.25, 0.05);
}

TEST(ParametrizedModel, BadParameterVectorsAreRejected) {
  const ModelFamily fam = reactor_family();
  EXPECT_THROW(fam.model(Vec::Ones(3)), InvalidInput);
  Vec p = fam.nominal;
  p[2] = std::nan("");
  EXPECT_THROW(fam.model(p), InvalidInput);
  EXPECT_THROW(make_model_family(ReactorFamily{}, "r", {"a"}, Vec::Ones(4)), InvalidInput);
}

}  // namespace
