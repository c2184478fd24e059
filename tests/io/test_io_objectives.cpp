// The learn spec's prediction-error and simulation objectives and the model file's "K".
#include <gtest/gtest.h>

#include <cmath>

#include "io/learn_spec.hpp"
#include "io/model_json.hpp"

using namespace bomhe;
using namespace bomhe::io;

namespace objectives_test {

const char* kBase =
    R"("base": {"A": [[0.9, 0.1], [-0.2, 0.8]], "B": [[0], [1]], "C": [[1, 0]]}, "Q": [0.1, 0.2], "R": [0.5],
  "P0": 1)";

std::string spec_error(const std::string& body) {
  try {
    parse_learn_spec("{" + std::string(kBase) + ", " + body + "}", "s.json");
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

}  // namespace objectives_test

TEST(LearnSpecObjectives, PredictionErrorAddsTheGainAroundItsStart) {
  LearnSpec s = parse_learn_spec(std::string("{") + objectives_test::kBase +
                                     R"(, "free": "observable-canonical", "objective": "prediction-error"})",
                                 "s.json");
  EXPECT_EQ(s.options.objective, LearnObjective::prediction_error);
  EXPECT_EQ(s.box_width, 100.0);  // the error objectives' default box
  // The start gain, as prepare_learn sets it without a subspace start: the steady-state gain of Q, R.
  Record rec;
  rec.u = Mat::Zero(1, 30);
  rec.y = Mat::Zero(1, 30);
  const LearnSetup setup = prepare_learn(s, rec, "s.json");
  ASSERT_EQ(setup.options.gain.rows(), 2);
  ASSERT_EQ(setup.options.gain.cols(), 1);
  const ModelParametrization& p = setup.param;
  ASSERT_EQ(p.dimension(), 2 + 2 + 2);  // α, B, K
  EXPECT_EQ(p.describe(4), "K(1,1)");
  EXPECT_EQ(p.describe(5), "K(2,1)");
  const Vec t = p.theta(*s.base, nullptr, nullptr, &setup.options.gain);
  EXPECT_EQ(t[4], setup.options.gain(0, 0));
  EXPECT_TRUE(p.has_gain());
  // K = A P Cᵀ (C P Cᵀ + R)⁻¹ at the Riccati fixed point: A − K C is stable.
  const Mat Acl = s.base->A() - setup.options.gain * s.base->C();
  EXPECT_LT(spectral_radius(Acl), 1.0);
}

TEST(LearnSpecObjectives, SimulationAndTheErrors) {
  const LearnSpec s =
      parse_learn_spec(std::string("{") + objectives_test::kBase +
                           R"(, "free": "observable-canonical", "objective": "simulation", "box_width": 2})",
                       "s.json");
  EXPECT_EQ(s.options.objective, LearnObjective::simulation);
  EXPECT_EQ(s.box_width, 2.0);                        // given: kept
  EXPECT_EQ(make_parametrization(s).dimension(), 4);  // α, B: no K
  EXPECT_NE(objectives_test::spec_error(R"("free": "all", "bounds": [-1, 1], "objective": "pem")")
                .find("prediction-error"),
            std::string::npos);
  EXPECT_NE(objectives_test::spec_error(
                R"("free": "all", "bounds": [-1, 1], "objective": "simulation", "learn_noise": true)")
                .find("learn_noise"),
            std::string::npos);
  // Grey-box learning keeps its two objectives.
  try {
    parse_grey_box_spec(R"({"system": "reactor", "free": {"k1": [0.1, 1]}, "objective": "simulation"})",
                        "g.json");
    ADD_FAILURE() << "accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("objective"), std::string::npos);
  }
}

TEST(ModelJsonGain, RoundTripsAndChecksItsShape) {
  const LinearModel m(Mat::Identity(2, 2) * 0.5, Mat::Ones(2, 1), Mat::Ones(1, 2));
  MheOptions mhe;
  mhe.Q = Mat::Identity(2, 2);
  mhe.R = Mat::Identity(1, 1);
  mhe.P0 = Mat::Identity(2, 2);
  Mat K(2, 1);
  K << 0.25, -0.125;
  const ModelFile f = parse_model_json(model_to_json(m, mhe, K).dump(), "m.json");
  EXPECT_EQ(f.K, K);
  EXPECT_EQ(parse_model_json(model_to_json(m, mhe).dump(), "m.json").K.size(), 0);
  nlohmann::json j = model_to_json(m, mhe, K);
  j["K"] = {{1.0, 2.0}, {3.0, 4.0}};
  try {
    parse_model_json(j.dump(), "m.json");
    ADD_FAILURE() << "accepted a 2x2 K for one output";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("'K'"), std::string::npos) << e.what();
  }
}
