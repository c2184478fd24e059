// JSON files (io): model files, learn specs and learn results — exact round trips and the
// message (file, field path, line for syntax errors) of every bad-input case.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <variant>

#include "io/file_error.hpp"
#include "io/learn_spec.hpp"
#include "io/model_json.hpp"
#include "io/result_json.hpp"

namespace bomhe::io {
namespace {

namespace fs = std::filesystem;
const double inf = std::numeric_limits<double>::infinity();

std::string json_error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const FileError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("not a FileError: ") + e.what();
  }
  return "no error";
}

std::string model_error(const std::string& text) {
  return json_error_of([&] { parse_model_json(text, "m.json"); });
}
std::string spec_error(const std::string& text) {
  return json_error_of([&] { parse_learn_spec(text, "learn.json"); });
}

const char* kModel = R"({
  "A": [[0.9, 0.1], [0, 0.8]],
  "B": [[1], [0.5]],
  "C": [[1, 0]],
  "Q": [1, 2], "R": 0.5, "P0": [[10, 1], [1, 10]],
  "horizon": 4
})";

fs::path temp_dir(const std::string& name) {
  const fs::path dir = fs::path(BOMHE_BINARY_DIR) / "test_io_json" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

TEST(ModelJson, ReadsModelAndWeightsWithShorthands) {
  const ModelFile m = parse_model_json(kModel, "m.json");
  ASSERT_TRUE(m.model);
  EXPECT_EQ(m.model->nx(), 2);
  EXPECT_EQ(m.model->nu(), 1);
  EXPECT_EQ(m.model->ny(), 1);
  EXPECT_EQ(m.model->A()(0, 1), 0.1);
  EXPECT_EQ(m.model->B()(1, 0), 0.5);
  EXPECT_TRUE(m.model->c().isZero(0.0));
  EXPECT_EQ(m.mhe.Q, Vec(Eigen::Vector2d(1, 2)).asDiagonal().toDenseMatrix());  // list = diagonal
  EXPECT_EQ(m.mhe.R, Mat::Constant(1, 1, 0.5));                                 // number = s·I
  EXPECT_EQ(m.mhe.P0(0, 1), 1.0);
  EXPECT_EQ(m.mhe.x0, Vec::Zero(2));  // default prior mean
  EXPECT_EQ(m.mhe.horizon, 4);
  EXPECT_FALSE(m.mhe.bounds.any());
}

TEST(ModelJson, NoInputAndDefaultHorizon) {
  const ModelFile m = parse_model_json(R"({"A": [[1]], "C": [[1]], "Q": 1, "R": 1, "P0": 1})", "m.json");
  EXPECT_EQ(m.model->nu(), 0);
  EXPECT_EQ(m.mhe.horizon, MheOptions().horizon);
  EXPECT_EQ(
      parse_model_json(R"({"A": [[1]], "B": [], "C": [[1]], "Q": 1, "R": 1, "P0": 1})", "m.json").model->nu(),
      0);
}

TEST(ModelJson, WriterRoundTripIsExact) {
  Mat A(3, 3), B(3, 2), C(2, 3), Q(3, 3);
  A << 0.1, 1.0 / 3.0, -2e-17, 0, 0.99999999999, 5, 1e10, -0.5, 0.25;
  B << 1, 0, 0, 1, 0.3, -0.7;
  C << 1, 0, 0, 0, 0, 1;
  Q << 2, 0.5, 0.1, 0.5, 3, 0.2, 0.1, 0.2, 1.5;
  MheOptions o;
  o.Q = Q;
  o.R = Vec(Eigen::Vector2d(0.1, 7)).asDiagonal();
  o.P0 = 10 * Mat::Identity(3, 3);
  o.x0 = Eigen::Vector3d(1, -2, 1.0 / 7.0);
  o.horizon = 13;
  o.bounds.x_lo = Eigen::Vector3d(0, -inf, -1);
  o.bounds.x_hi = Eigen::Vector3d(inf, inf, 1);
  const LinearModel model(A, B, C, Eigen::Vector3d(0.5, 0, -0.25));
  const fs::path dir = temp_dir("roundtrip");
  write_model_json((dir / "m.json").string(), model, o);
  const ModelFile back = read_model_json((dir / "m.json").string());
  EXPECT_EQ(back.model->A(), A);
  EXPECT_EQ(back.model->B(), B);
  EXPECT_EQ(back.model->C(), C);
  EXPECT_EQ(back.model->c(), model.c());
  EXPECT_EQ(back.mhe.Q, o.Q);
  EXPECT_EQ(back.mhe.R, o.R);
  EXPECT_EQ(back.mhe.P0, o.P0);
  EXPECT_EQ(back.mhe.x0, o.x0);
  EXPECT_EQ(back.mhe.horizon, 13);
  EXPECT_EQ(back.mhe.bounds.x_lo, o.bounds.x_lo);
  EXPECT_EQ(back.mhe.bounds.x_hi, o.bounds.x_hi);
  EXPECT_EQ(back.mhe.bounds.w_lo.size(), 0);
}

TEST(ModelJson, SyntaxErrorNamesLineAndColumn) {
  const std::string e = model_error("{\n  \"A\": [[1]],\n  \"C\": [[1]] \"Q\": 1\n}");
  // nlohmann points at the last character of the offending token (the closing quote of "Q").
  EXPECT_EQ(e.rfind("m.json:3: column 16: invalid JSON: ", 0), 0u) << e;
  EXPECT_EQ(model_error("").rfind("m.json: column 1: invalid JSON: ", 0), 0u) << model_error("");
}

// Found by the fuzzer: a number out of double range made the parser throw out_of_range, which
// escaped as an internal error instead of a clear bad-input message.
TEST(ModelJson, NumberOutOfRangeIsBadInput) {
  const std::string e = model_error("{\"A\": [[7e777]], \"C\": [[1]]}");
  EXPECT_EQ(e.rfind("m.json: invalid JSON: ", 0), 0u) << e;
  EXPECT_NE(e.find("7e777"), std::string::npos) << e;
}

TEST(ModelJson, MissingAndMisshapenFields) {
  EXPECT_EQ(model_error("[1]"), "m.json: field '(top level)': expected an object, got an array");
  EXPECT_EQ(model_error(R"({"C": [[1]]})"), "m.json: field 'A': missing");
  EXPECT_EQ(model_error(R"({"A": [[1, 0], [0]], "C": [[1, 0]]})"),
            "m.json: field 'A[1]': expected 2 numbers, got 1");
  EXPECT_EQ(model_error(R"({"A": [[1, "x"], [0, 1]], "C": [[1, 0]]})"),
            "m.json: field 'A[0][1]': expected a number, got a string");
  EXPECT_EQ(model_error(R"({"A": [[1, 0]], "C": [[1, 0]]})"), "m.json: field 'A': must be square, got 1x2");
  EXPECT_EQ(model_error(R"({"A": [[1]], "C": [[1, 0]]})"),
            "m.json: field 'C': expected 1 columns (the size of A), got 2");
  EXPECT_EQ(model_error(R"({"A": [[1]], "B": [[1], [2]], "C": [[1]]})"),
            "m.json: field 'B': expected 1 rows, got 2");
  EXPECT_EQ(model_error(R"({"A": [[1]], "C": [[1]], "R": 1, "P0": 1})"),
            "m.json: field 'Q': missing (a covariance of size 1)");
  EXPECT_EQ(model_error(R"({"A": [[1]], "C": [[1]], "Q": 1, "R": [1, 2], "P0": 1})"),
            "m.json: field 'R': expected 1 numbers, got 2");
  EXPECT_EQ(model_error(R"({"A": [[1]], "C": [[1]], "Q": 1, "R": 1, "P0": 1, "x0": [1, 2]})"),
            "m.json: field 'x0': expected 1 numbers, got 2");
  EXPECT_EQ(
      model_error(R"({"A": [[1]], "C": [[1]], "Q": 1, "R": 1, "P0": 1, "P_0": 1})"),
      "m.json: field 'P_0': unknown field (known: A, B, C, c, Q, R, P0, x0, horizon, x_lo, x_hi, w_lo, w_hi, "
      "name, description, K, solver_options)");
}

TEST(ModelJson, CovariancesMustBeSpd) {
  const std::string base = R"({"A": [[1, 0], [0, 1]], "C": [[1, 0]], "R": 1, "P0": 1, )";
  EXPECT_EQ(model_error(base + R"("Q": [[1, 2], [2, 1]]})"),
            "m.json: field 'Q': must be positive definite (a covariance: a number, its diagonal, or a full "
            "symmetric positive definite matrix)");
  EXPECT_EQ(model_error(base + R"("Q": [[1, 0.5], [0, 1]]})"),
            "m.json: field 'Q': must be symmetric (a covariance: a number, its diagonal, or a full symmetric "
            "positive definite matrix)");
  EXPECT_EQ(model_error(base + R"("Q": [1, -1]})").rfind("m.json: field 'Q': must be positive definite", 0),
            0u);
  EXPECT_EQ(model_error(base + R"("Q": 0})").rfind("m.json: field 'Q': must be positive definite", 0), 0u);
}

TEST(ModelJson, HorizonAndBounds) {
  const std::string base = R"({"A": [[1]], "C": [[1]], "Q": 1, "R": 1, "P0": 1, )";
  EXPECT_EQ(model_error(base + R"("horizon": 0})"), "m.json: field 'horizon': must be at least 1, got 0");
  EXPECT_EQ(model_error(base + R"("horizon": 2.5})"),
            "m.json: field 'horizon': expected an integer, got 2.5");
  EXPECT_EQ(model_error(base + R"("x_lo": 1, "x_hi": 0})"),
            "m.json: field 'x_lo[0]': lower bound exceeds the upper bound x_hi[0]");
  EXPECT_EQ(model_error(base + R"("w_lo": "zero"})"),
            "m.json: field 'w_lo': expected a number, \"inf\" or \"-inf\", got \"zero\"");
  const ModelFile m = parse_model_json(base + R"("w_lo": 0})", "m.json");
  EXPECT_EQ(m.mhe.bounds.w_lo[0], 0.0);
  EXPECT_EQ(m.mhe.bounds.w_hi[0], inf);  // the absent side is unbounded
}

TEST(ModelJson, FileErrors) {
  EXPECT_EQ(json_error_of([] { read_model_json("nowhere/m.json"); }),
            "nowhere/m.json: cannot open: No such file or directory");
}

const char* kLeakLikeBase =
    R"("base": {"A": [[0.5, 0, 1], [0.2, 0.4, 0], [0, 0.3, 0]], "C": [[1, 0, 0], [0, 0, 1]]},
  "Q": [1, 1, 2], "R": [4, 4], "P0": 10)";

TEST(LearnSpec, NonzerosOfAWithSettings) {
  const LearnSpec s = parse_learn_spec(std::string("{") + kLeakLikeBase + R"(, "free": "nonzeros_of_A",
    "bounds": [0, 5], "budget": 40, "seed": 7, "objective": "likelihood", "refine": false, "threads": 2,
    "batch": 3, "initial_points": 12, "horizon": 6, "mae_states": [1, 3], "x0": [1, 2, 3], "bo_strategy": "trust-region"})",
                                       "learn.json");
  EXPECT_EQ(s.free_set, FreeSet::nonzeros_of_A);
  EXPECT_EQ(s.options.bo_strategy, "trust-region");
  EXPECT_EQ(s.lo, 0.0);
  EXPECT_EQ(s.hi, 5.0);
  EXPECT_EQ(s.base->nx(), 3);
  EXPECT_EQ(s.options.budget, 40);
  EXPECT_EQ(s.options.seed, 7u);
  EXPECT_EQ(s.options.objective, LearnObjective::likelihood);
  EXPECT_FALSE(s.options.refine);
  EXPECT_EQ(s.options.threads, 2);
  EXPECT_EQ(s.options.batch, 3);
  EXPECT_EQ(s.options.initial_points, 12);
  EXPECT_EQ(s.options.mhe.horizon, 6);
  EXPECT_EQ(s.options.mhe.Q(2, 2), 2.0);
  EXPECT_EQ(s.options.mhe.R(1, 1), 4.0);
  EXPECT_EQ(s.options.mhe.P0(1, 1), 10.0);
  EXPECT_EQ(s.options.mhe.x0, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(s.mae_states, (std::vector<int>{0, 2}));
}

TEST(LearnSpec, ListedEntriesAreOneBased) {
  const LearnSpec s = parse_learn_spec(std::string("{") + kLeakLikeBase + R"(, "bounds": [-1, 1],
    "free": [{"matrix": "A", "row": 1, "col": 3, "lo": 0, "hi": 5}, {"matrix": "C", "row": 2, "col": 2}],
    "initial_theta": [[1, 0.5]]})",
                                       "learn.json");
  ASSERT_EQ(s.free.size(), 2u);
  EXPECT_EQ(s.free[0].matrix, 'A');
  EXPECT_EQ(s.free[0].row, 0);
  EXPECT_EQ(s.free[0].col, 2);
  EXPECT_EQ(s.free[0].hi, 5.0);
  EXPECT_EQ(s.free[1].matrix, 'C');
  EXPECT_EQ(s.free[1].row, 1);
  EXPECT_EQ(s.free[1].lo, -1.0);  // the spec-wide bounds
  ASSERT_EQ(s.options.initial_theta.size(), 1u);
  EXPECT_EQ(s.options.initial_theta[0], Eigen::Vector2d(1, 0.5));
  EXPECT_EQ(s.options.batch, 1);  // the default: one proposal per BO iteration
}

TEST(LearnSpec, BaseFromAModelFileRelativeToTheSpec) {
  const fs::path dir = temp_dir("base");
  write(dir / "model.json", kModel);
  write(dir / "learn.json", R"({"base": "model.json", "free": "all", "bounds": [-2, 2], "offset": true})");
  const LearnSpec s = read_learn_spec((dir / "learn.json").string());
  EXPECT_EQ(s.free_set, FreeSet::all);
  EXPECT_TRUE(s.offset);
  EXPECT_EQ(s.options.mhe.horizon, 4);  // weights come from the base model file
  EXPECT_EQ(s.options.mhe.R, Mat::Constant(1, 1, 0.5));
  write(dir / "bad.json", R"({"base": "missing.json", "free": "all", "bounds": [0, 1]})");
  EXPECT_EQ(json_error_of([&] { read_learn_spec((dir / "bad.json").string()); }),
            (dir / "bad.json").string() + ": field 'base': cannot read the base model: " +
                (dir / "missing.json").string() + ": cannot open: No such file or directory");
}

TEST(LearnSpec, BadInput) {
  const std::string b = std::string("{") + kLeakLikeBase + ", ";
  EXPECT_EQ(spec_error(b + R"("free": "all", "bounds": [0, 1], "bo_strategy": "turbo"})"),
            "learn.json: field 'bo_strategy': expected \"automatic\", \"global\" or \"trust-region\", got "
            "\"turbo\"");
  EXPECT_EQ(spec_error(b + R"("free": "all", "bounds": [0, 1], "batch": 0})"),
            "learn.json: field 'batch': must be in [1, 1024], got 0");
  EXPECT_EQ(spec_error(b + R"("free": "all", "bounds": [0, 1], "batch": 1025})"),
            "learn.json: field 'batch': must be in [1, 1024], got 1025");
  EXPECT_NE(spec_error(b + R"("free": "all", "bounds": [0, 1], "batch": 1.5})").find("field 'batch'"),
            std::string::npos);
  EXPECT_EQ(spec_error(b + R"("free": "nonzeros_of_A"})"),
            "learn.json: field 'bounds': missing (required with \"free\": \"nonzeros_of_A\")");
  EXPECT_EQ(spec_error(b + R"("free": "some", "bounds": [0, 1]})"),
            "learn.json: field 'free': expected \"nonzeros_of_A\", \"all\", \"observable-canonical\" or a "
            "list of entries, got \"some\"");
  EXPECT_EQ(spec_error(b + R"("free": "all", "bounds": [2, 1]})"),
            "learn.json: field 'bounds': needs lo < hi, got [2, 1]");
  EXPECT_EQ(spec_error(b + R"("free": [{"matrix": "A", "row": 4, "col": 1}], "bounds": [0, 1]})"),
            "learn.json: field 'free[0].row': must be in [1, 3], got 4");
  EXPECT_EQ(spec_error(b + R"("free": [{"matrix": "B", "row": 1, "col": 1}], "bounds": [0, 1]})"),
            "learn.json: field 'free[0].matrix': the base model has no input, so B has no entries");
  EXPECT_EQ(
      spec_error(b + R"("free": [{"matrix": "A", "row": 1, "col": 1}, {"matrix": "A", "row": 1, "col": 1}],
             "bounds": [0, 1]})"),
      "learn.json: field 'free[1]': entry listed twice");
  EXPECT_EQ(spec_error(b + R"("free": [{"matrix": "A", "row": 1, "col": 1, "lo": 3, "hi": 1}]})"),
            "learn.json: field 'free[0]': needs lo < hi");
  EXPECT_EQ(spec_error(b + R"("free": [{"matrix": "A", "row": 1, "col": 1}]})"),
            "learn.json: field 'free[0]': needs lo and hi (or a spec-wide \"bounds\")");
  EXPECT_EQ(spec_error(b + R"("free": "all", "bounds": [0, 1], "objective": "mse"})"),
            "learn.json: field 'objective': expected \"mhe-cost\", \"likelihood\", \"prediction-error\" or "
            "\"simulation\", got \"mse\"");
  EXPECT_EQ(spec_error(b + R"("free": "all", "bounds": [0, 1], "threads": 0})"),
            "learn.json: field 'threads': must be in [1, 64], got 0");
  EXPECT_EQ(spec_error(b + R"("free": "all", "bounds": [0, 1], "horizon": 0})"),
            "learn.json: field 'horizon': must be in [1, 1000000], got 0");
  EXPECT_EQ(spec_error(b + R"("free": "all", "bounds": [0, 1], "seed": -1})"),
            "learn.json: field 'seed': expected a non-negative integer");
  EXPECT_EQ(spec_error(b + R"("free": "nonzeros_of_A", "bounds": [0, 1], "initial_theta": [[1, 2]]})"),
            "learn.json: field 'initial_theta': each point needs 5 numbers (one per free entry), got 2");
  EXPECT_EQ(spec_error(b + R"("free": "all", "bounds": [0, 1], "mae_states": [4]})"),
            "learn.json: field 'mae_states[0]': must be in [1, 3], got 4");
  EXPECT_EQ(
      spec_error(R"({"base": {"A": [[1]], "C": [[1]]}, "free": "all", "bounds": [0, 1], "R": 1, "P0": 1})"),
      "learn.json: field 'Q': missing (give it in the spec or in the base model)");
  std::string b_bad_r = b;
  b_bad_r.replace(b_bad_r.find("\"R\": [4, 4]"), 11, "\"R\": [[1, 2], [2, 1]]");
  EXPECT_EQ(spec_error(b_bad_r + R"("free": "all", "bounds": [0, 1]})")
                .rfind("learn.json: field 'R': must be positive definite", 0),
            0u);
  EXPECT_EQ(spec_error(b + R"("free": "all", "bounds": [0, 1], "budgte": 3})")
                .rfind("learn.json: field 'budgte': unknown field", 0),
            0u);
}

LearnResult sample_result(const Record& rec) {
  Mat A(2, 2);
  A << 0.9, 0.1, 0, 0.8;
  LearnResult r;
  r.model = std::make_shared<const LinearModel>(A, Mat(2, 0), Mat::Identity(2, 2));
  r.bo_theta = Eigen::Vector3d(0.9, 0.1, 0.8);
  r.bo_value = 12.5;
  r.theta = Eigen::Vector3d(0.91, 0.1, 0.8);
  r.value = 12.25;
  r.bo_seconds = 1.5;
  r.estimates.x_hat = rec.x * 1.01;
  for (int i = 0; i < 4; ++i) {
    LearnEvaluation e;
    e.iteration = i + 1;
    e.theta = r.bo_theta * (1 + 0.1 * i);
    e.value = 20.0 - i;
    e.finite = i != 1;
    e.refinement = i == 3;
    r.history.push_back(e);
  }
  return r;
}

TEST(ResultJson, RoundTripAndModelIsLoadable) {
  Record rec;
  rec.t = Vec::LinSpaced(4, 0, 3);
  rec.u.resize(0, 4);
  rec.y = Mat::Random(2, 4);
  rec.y(1, 2) = std::numeric_limits<double>::quiet_NaN();
  rec.x = Mat::Random(2, 4);
  const LearnResult r = sample_result(rec);
  LearnerOptions o;
  o.mhe.Q = Mat::Identity(2, 2);
  o.mhe.R = 2 * Mat::Identity(2, 2);
  o.mhe.P0 = 3 * Mat::Identity(2, 2);
  o.mhe.x0 = Vec::Zero(2);
  o.mhe.horizon = 5;
  LearnMetrics m{1.25, 1.5, 0.75, 1.3, {1}};
  const std::string text = format_learn_result(r, o, {"A(1,1)", "A(1,2)", "A(2,2)"}, rec, m, "0.1.0");

  const LearnResultFile back = parse_learn_result(text, "result.json");
  EXPECT_EQ(back.objective, "mhe-cost");
  EXPECT_EQ(back.theta_names[2], "A(2,2)");
  EXPECT_EQ(back.bo_theta, r.bo_theta);
  EXPECT_EQ(back.theta, r.theta);
  EXPECT_EQ(back.bo_value, 12.5);
  EXPECT_EQ(back.value, 12.25);
  ASSERT_EQ(back.values.size(), 4u);
  EXPECT_TRUE(std::isnan(back.values[1]));  // a failed evaluation
  EXPECT_EQ(back.values[2], 18.0);
  EXPECT_EQ(back.refinement, (std::vector<bool>{false, false, false, true}));
  EXPECT_EQ(back.iterations[3], 4);
  EXPECT_EQ(back.t, rec.t);
  EXPECT_EQ(back.x, rec.x);
  EXPECT_EQ(back.x_hat, r.estimates.x_hat);
  EXPECT_TRUE(std::isnan(back.y(1, 2)));
  EXPECT_EQ(back.y(0, 3), rec.y(0, 3));
  EXPECT_EQ(back.C, Mat::Identity(2, 2));
  ASSERT_TRUE(back.metrics);
  EXPECT_EQ(back.metrics->mae, 1.25);
  EXPECT_EQ(back.metrics->mae_states, std::vector<int>{1});

  // `bomhe estimate --model result.json` reads the learned model from the result.
  const ModelFile model = std::get<ModelFile>(parse_estimate_model(text, "result.json"));
  EXPECT_EQ(model.model->A(), r.model->A());
  EXPECT_EQ(model.mhe.R, o.mhe.R);
  EXPECT_EQ(model.mhe.horizon, 5);
}

TEST(ResultJson, RejectsOtherFiles) {
  EXPECT_EQ(json_error_of([] { parse_learn_result(kModel, "m.json"); }), "m.json: field 'format': missing");
  EXPECT_EQ(json_error_of([] { parse_learn_result(R"({"format": "x"})", "r.json"); }),
            "r.json: field 'format': expected \"bomhe-learn-result\" or \"bomhe-grey-box-result\" (is this a "
            "`bomhe learn` result?)");
  // A grey-box result without what `estimate` needs: named fields.
  EXPECT_EQ(json_error_of([] { parse_grey_box_model(R"({"format": "bomhe-grey-box-result"})", "g.json"); }),
            "g.json: field 'system': missing");
  EXPECT_EQ(json_error_of([] {
              parse_grey_box_model(R"({"system": "leak", "constants": {}})", "g.json");
            }).rfind("g.json: field 'system': no grey-box", 0),
            0u);
  EXPECT_EQ(json_error_of([] {
              parse_grey_box_model(
                  R"({"system": "reactor", "constants": {"k1": {"value": 1, "free": true}}})", "g.json");
            }),
            "g.json: field 'constants.km1': missing (every constant of reactor is recorded)");
  // The constants are read as `report` reads them: each names whether it was free.
  EXPECT_EQ(json_error_of([] {
              parse_grey_box_model(R"({"system": "reactor", "constants": {"k1": {"value": 1}}})", "g.json");
            }),
            "g.json: field 'constants.k1.free': missing");
  // `estimate --model` tells the kinds apart by "format" in one parse; a grey-box result is then held
  // to the grey-box reader, anything else to the model-file reader.
  EXPECT_TRUE(std::holds_alternative<ModelFile>(parse_estimate_model(kModel, "m.json")));
  EXPECT_EQ(json_error_of([] { parse_estimate_model(R"({"format": "bomhe-grey-box-result"})", "g.json"); }),
            "g.json: field 'system': missing");
  EXPECT_EQ(json_error_of([] { parse_estimate_model("not json", "x.json"); }).rfind("x.json:1:", 0), 0u);
}

}  // namespace
}  // namespace bomhe::io
