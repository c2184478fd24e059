// The grey-box learner over a symbolic model's parameters (symbolic_model_family) and the warnings for
// poorly determined constants: the family is with_parameters (the same model as reading the file with
// other values), its J(θ) is the built-in reactor family's, and a constant that ends on a bound of its
// box is named as such.
#include <gtest/gtest.h>

#include "bomhe/engine/grey_box_learner.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/reactor.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "io/atomic_file.hpp"
#include "io/symbolic_model_json.hpp"

namespace grey_box_symbolic_tests {
namespace {

using namespace bomhe;

io::SymbolicModelFile reactor_file() {
  const std::string path = std::string(BOMHE_SOURCE_DIR) + "/docs/examples/reactor.json";
  return io::parse_symbolic_model_json(io::read_text_file(path), path);
}

TEST(GreyBoxSymbolic, TheFamilyIsTheModelAtOtherParameterValues) {
  const io::SymbolicModelFile file = reactor_file();
  const ModelFamily family = symbolic_model_family(file.model, "reactor");
  EXPECT_EQ(family.parameter_names, (std::vector<std::string>{"k1", "km1", "k2", "km2", "RT"}));
  EXPECT_EQ(family.nominal, file.model->parameter_values());
  EXPECT_FALSE(family.structure.empty());
  Vec p = family.nominal;
  p[0] = 0.7;
  p[2] = 0.31;
  // The same model written with those values in the file, read independently.
  std::string text = io::read_text_file(std::string(BOMHE_SOURCE_DIR) + "/docs/examples/reactor.json");
  text.replace(text.find("\"k1\": 0.5"), 9, "\"k1\": 0.7");
  text.replace(text.find("\"k2\": 0.2"), 9, "\"k2\": 0.31");
  const io::SymbolicModelFile other = io::parse_symbolic_model_json(text, "reactor (edited)");
  const std::shared_ptr<const Model> m = family.model(p);
  const Vec x = (Vec(3) << 0.4, 0.2, 0.9).finished(), u(0), lambda = (Vec(3) << 0.3, -1.2, 0.5).finished();
  EXPECT_EQ(m->f(x, u), other.model->f(x, u));
  EXPECT_EQ(m->f_jacobian(x, u), other.model->f_jacobian(x, u));
  EXPECT_EQ(m->f_hessian(x, u, lambda), other.model->f_hessian(x, u, lambda));
  EXPECT_EQ(m->h(x), other.model->h(x));
  EXPECT_THROW(family.model(Vec::Zero(4)), InvalidInput);
  // Another structure, another fingerprint.
  text.replace(text.find("\"r1 + r2\""), 9, "\"r1 - r2\"");
  EXPECT_NE(symbolic_model_family(io::parse_symbolic_model_json(text, "x").model, "reactor").structure,
            family.structure);
}

TEST(GreyBoxSymbolic, ObjectiveEqualsTheBuiltInReactorFamilys) {
  const ReferenceSystem sys = reactor_system();
  const Record rec = simulate(sys, 2);
  GreyBoxOptions o;
  o.mhe = estimator_options(sys);
  const std::vector<FreeParameter> free = {{"k1", 0.1, 2.0}, {"k2", 0.02, 1.0}};
  const GreyBoxParametrization builtin(reactor_family(), free);
  const GreyBoxParametrization symbolic(symbolic_model_family(reactor_file().model, "reactor"), free);
  for (const Vec& theta : {Vec((Vec(2) << 0.5, 0.2).finished()), Vec((Vec(2) << 0.8, 0.05).finished())}) {
    const MheResult a = MovingHorizonEstimator(builtin.model(theta), o.mhe).run(rec);
    const MheResult b = MovingHorizonEstimator(symbolic.model(theta), o.mhe).run(rec);
    EXPECT_NEAR(a.neg_log_likelihood, b.neg_log_likelihood, 1e-9 * std::abs(a.neg_log_likelihood));
    EXPECT_NEAR(a.total_cost, b.total_cost, 1e-9 * a.total_cost);
  }
}

TEST(GreyBoxSymbolic, AConstantEndingOnABoundIsWarnedAbout) {
  const ReferenceSystem sys = reactor_system();
  const Record rec = simulate(sys, 1);
  GreyBoxOptions o;
  o.mhe = estimator_options(sys);
  o.budget = 10;
  o.refine_starts = 1;
  // k1 = 0.5 lies above the box: the learned k1 ends on its upper bound.
  const GreyBoxResult r =
      GreyBoxLearner(GreyBoxParametrization(reactor_family(), {{"k1", 0.1, 0.3}}), o).learn(rec);
  ASSERT_FALSE(r.warnings.empty());
  bool on_bound = false;
  for (const GreyBoxWarning& w : r.warnings) {
    EXPECT_EQ(w.name, "k1");
    EXPECT_FALSE(w.advice.empty());
    if (w.kind == GreyBoxWarning::Kind::on_bound) {
      on_bound = true;
      EXPECT_NE(w.message.find("upper bound"), std::string::npos) << w.message;
      EXPECT_NE(w.advice.find("widening the box"), std::string::npos) << w.advice;
    }
  }
  EXPECT_TRUE(on_bound);
  EXPECT_STREQ(grey_box_warning_name(GreyBoxWarning::Kind::on_bound), "on-bound");
  EXPECT_NE(r.brief_report().find("poorly determined: k1"), std::string::npos) << r.brief_report();
}

TEST(GreyBoxSymbolic, CorrelationIsTheScaledCovariance) {
  const ReferenceSystem sys = reactor_system();
  const Record rec = simulate(sys, 3, 240);
  GreyBoxOptions o;
  o.mhe = estimator_options(sys);
  o.budget = 10;
  o.refine_starts = 1;
  const GreyBoxResult r =
      GreyBoxLearner(GreyBoxParametrization(reactor_family(), {{"k1", 0.1, 2.0}, {"k2", 0.02, 1.0}}), o)
          .learn(rec);
  ASSERT_TRUE(r.hessian_spd);
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      EXPECT_NEAR(r.correlation(i, j),
                  r.covariance(i, j) / std::sqrt(r.covariance(i, i) * r.covariance(j, j)), 1e-12);
}

}  // namespace
}  // namespace grey_box_symbolic_tests
