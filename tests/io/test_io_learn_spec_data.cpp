// Learn-spec keys for learning from data: observable-canonical, initial design, box around the
// initial θ, learned noise, refinement method and the stability constraint.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "io/learn_spec.hpp"

using namespace bomhe;
using namespace bomhe::io;

namespace {

std::string spec_error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

const char* kBase =
    R"("base": {"A": [[0.9, 0.1], [-0.2, 0.8]], "B": [[0], [1]], "C": [[1, 0]]}, "Q": [0.1, 0.2], "R": [0.5],
  "P0": 1)";

TEST(LearnSpecData, ObservableCanonicalWithInitialBoxAndNoise) {
  const LearnSpec s = parse_learn_spec(std::string("{") + kBase + R"(, "free": "observable-canonical",
    "initial": "base", "box_width": 0.25, "objective": "likelihood", "learn_noise": true, "offset": true,
    "refine_method": "bobyqa", "stability_margin": 0.01, "allow_unstable": true})",
                                       "learn.json");
  EXPECT_EQ(s.free_set, FreeSet::observable_canonical);
  EXPECT_TRUE(s.box_around_initial);  // implied without "bounds"
  EXPECT_TRUE(s.initial_base);
  EXPECT_EQ(s.options.refine_method, RefineMethod::bobyqa);
  EXPECT_EQ(s.options.stability_margin, 0.01);
  EXPECT_TRUE(s.options.allow_unstable);
  // The base is in canonical form: C = [1 0], A's last row = (−det, tr) of the original A.
  EXPECT_EQ(s.base->C()(0, 0), 1.0);
  EXPECT_NEAR(s.base->A()(1, 0), -(0.9 * 0.8 + 0.1 * 0.2), 1e-12);
  EXPECT_NEAR(s.base->A()(1, 1), 1.7, 1e-12);
  const ModelParametrization p = make_parametrization(s);
  // 2 α + 2 B + 2 c + 2 log Q + 1 log R.
  ASSERT_EQ(p.dimension(), 9);
  EXPECT_EQ(p.describe(0), "A(2,1)");
  EXPECT_EQ(p.describe(8), "logR(1)");
  LearnerOptions o = s.options;
  add_initial_design(s, p, o);
  ASSERT_EQ(o.initial_theta.size(), 1u);
  const Vec t0 = o.initial_theta[0];
  for (int i = 0; i < 9; ++i) {
    EXPECT_LE(p.lower()[i], t0[i]);
    EXPECT_GE(p.upper()[i], t0[i]);
  }
  // around-initial: θ0 ± 0.25 |θ0| for A(2,2) = 1.7; the noise keeps log v ± ln 1e4, except R's floor:
  // a hundredth of the innovation variance C P0 Cᵀ + R = 1 + 0.5 (P0 = I, C T⁻¹ = [1 0], T P0 Tᵀ's (1,1) =
  // 1).
  EXPECT_NEAR(p.upper()[1] - p.lower()[1], 2 * 0.25 * 1.7, 1e-12);
  EXPECT_NEAR(p.upper()[7] - p.lower()[7], 2 * std::log(1e4), 1e-12);
  EXPECT_NEAR(p.lower()[8], std::log(0.01 * 1.5), 1e-12);
  EXPECT_NEAR(p.upper()[8], std::log(0.5) + std::log(1e4), 1e-12);
  EXPECT_NEAR(t0[8], std::log(0.5), 1e-12);
  // Q was transformed with the model: T = [C; C A] = [[1, 0], [0.9, 0.1]].
  EXPECT_NEAR(s.options.mhe.Q(1, 1), 0.81 * 0.1 + 0.01 * 0.2, 1e-12);
}

TEST(LearnSpecData, BadValuesNameTheField) {
  auto err = [](const std::string& extra) {
    return spec_error_of(
        [&] { parse_learn_spec(std::string("{") + kBase + ", " + extra + "}", "learn.json"); });
  };
  EXPECT_NE(err(R"("free": "all", "bounds": [-1, 1], "learn_noise": true)").find("learn_noise"),
            std::string::npos);
  EXPECT_NE(err(R"("free": "all", "bounds": [-1, 1], "refine_method": "newton")").find("refine_method"),
            std::string::npos);
  EXPECT_NE(err(R"("free": "all", "bounds": [-1, 1], "stability_margin": 1.5)").find("stability_margin"),
            std::string::npos);
  EXPECT_NE(err(R"("free": "all", "bounds": [-1, 1], "initial": "magic")").find("initial"),
            std::string::npos);
  EXPECT_NE(err(R"("free": "all", "bounds": [-1, 1], "box": "huge")").find("box"), std::string::npos);
  EXPECT_NE(err(R"("free": "all", "bounds": [-1, 1], "box_width": 0)").find("box_width"), std::string::npos);
  // Unobservable base: a clear message naming "free".
  const std::string un = spec_error_of([] {
    parse_learn_spec(R"({"base": {"A": [[1, 0], [0, 1]], "C": [[1, 0]]}, "Q": 1, "R": 1, "P0": 1,
      "free": "observable-canonical"})",
                     "learn.json");
  });
  EXPECT_NE(un.find("free"), std::string::npos);
  EXPECT_NE(un.find("not observable"), std::string::npos);
  // "initial": "base" with a θ0 outside the given bounds.
  const LearnSpec s = parse_learn_spec(std::string("{") + kBase + R"(, "free": "all", "bounds": [-0.5, 0.5],
    "initial": "base"})",
                                       "learn.json");
  LearnerOptions o = s.options;
  EXPECT_NE(spec_error_of([&] { add_initial_design(s, make_parametrization(s), o); }).find("outside"),
            std::string::npos);
}

}  // namespace
