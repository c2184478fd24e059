// Window solver options by their C++ names: every name sets the member it names (checked against the
// struct itself), bad names and values are InvalidInput naming them, a model file's "solver_options"
// round-trips through estimator_to_json, and the options change what the estimator does (the SQP's
// iteration limit, real-time iteration).
#include <gtest/gtest.h>

#include "bomhe/engine/reference_study.hpp"
#include "bomhe/engine/solver_options.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "io/arguments.hpp"
#include "io/model_json.hpp"

namespace solver_options_tests {
namespace {

using namespace bomhe;

TEST(SolverOptions, EveryNameSetsItsMember) {
  MheOptions o;
  set_solver_option(o, "sqp.tol", "1e-6");
  set_solver_option(o, "sqp.max_iterations", "7");
  set_solver_option(o, "sqp.real_time_iterations", "2");
  set_solver_option(o, "sqp.exact_hessian_after", "-1");
  set_solver_option(o, "qp.tol", "1e-9");
  set_solver_option(o, "qp.max_iterations", "33");
  set_solver_option(o, "qp.step_fraction", "0.9");
  set_solver_option(o, "ipopt.tol", "1e-7");
  set_solver_option(o, "ipopt.acceptable_tol", "1e-5");
  set_solver_option(o, "ipopt.max_iter", "50");
  set_solver_option(o, "ipopt.mu_strategy", "monotone");
  set_solver_option(o, "ipopt.print_level", "3");
  set_solver_option(o, "ipopt.warm_start", "false");
  set_solver_option(o, "ipopt.warm_start_mu_init", "1e-4");
  EXPECT_EQ(o.sqp.tol, 1e-6);
  EXPECT_EQ(o.sqp.max_iterations, 7);
  EXPECT_EQ(o.sqp.real_time_iterations, 2);
  EXPECT_EQ(o.sqp.exact_hessian_after, -1);
  EXPECT_EQ(o.qp.tol, 1e-9);
  EXPECT_EQ(o.qp.max_iterations, 33);
  EXPECT_EQ(o.qp.step_fraction, 0.9);
  EXPECT_EQ(o.ipopt.tol, 1e-7);
  EXPECT_EQ(o.ipopt.acceptable_tol, 1e-5);
  EXPECT_EQ(o.ipopt.max_iter, 50);
  EXPECT_EQ(o.ipopt.mu_strategy, "monotone");
  EXPECT_EQ(o.ipopt.print_level, 3);
  EXPECT_FALSE(o.ipopt.warm_start);
  EXPECT_EQ(o.ipopt.warm_start_mu_init, 1e-4);
  EXPECT_EQ(changed_solver_options(o).size(), solver_option_names().size());
  EXPECT_TRUE(changed_solver_options(MheOptions()).empty());
}

TEST(SolverOptions, BadNamesAndValuesAreNamed) {
  MheOptions o;
  try {
    set_solver_option(o, "sqp.maxiter", "3");
    FAIL();
  } catch (const InvalidInput& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("sqp.maxiter"), std::string::npos) << w;
    for (const std::string& n : solver_option_names()) EXPECT_NE(w.find(n), std::string::npos) << n;
  }
  for (const auto& [name, value] :
       std::vector<std::pair<std::string, std::string>>{{"sqp.max_iterations", "0"},
                                                        {"sqp.max_iterations", "2.5"},
                                                        {"sqp.max_iterations", ""},
                                                        {"sqp.tol", "-1"},
                                                        {"sqp.tol", "nan"},
                                                        {"sqp.tol", "1e-3x"},
                                                        {"qp.step_fraction", "1"},
                                                        {"ipopt.mu_strategy", "fast"},
                                                        {"ipopt.warm_start", "1"},
                                                        {"ipopt.print_level", "13"},
                                                        {"sqp.exact_hessian_after", "-2"}}) {
    EXPECT_THROW(set_solver_option(o, name, value), InvalidInput) << name << "=" << value;
  }
  EXPECT_EQ(o.sqp.max_iterations, SqpOptions().max_iterations);  // a refused value changes nothing
  EXPECT_THROW(io::apply_solver_options({"sqp.tol"}, o, "--solver-option"), InvalidInput);
  io::apply_solver_options({"sqp.tol=1e-5", "ipopt.mu_strategy=monotone"}, o, "--solver-option");
  EXPECT_EQ(o.sqp.tol, 1e-5);
}

TEST(SolverOptions, AModelFileCarriesThemAndWritesThemBack) {
  const std::string text = R"({"A": [[0.9]], "C": [[1]], "Q": 1, "R": 1, "P0": 1,
      "solver_options": {"sqp.max_iterations": 12, "ipopt.warm_start": false, "ipopt.mu_strategy": "monotone",
                         "qp.tol": 1e-9}})";
  const io::ModelFile m = io::parse_model_json(text, "m.json");
  EXPECT_EQ(m.mhe.sqp.max_iterations, 12);
  EXPECT_FALSE(m.mhe.ipopt.warm_start);
  EXPECT_EQ(m.mhe.ipopt.mu_strategy, "monotone");
  EXPECT_EQ(m.mhe.qp.tol, 1e-9);
  const nlohmann::json back = io::model_to_json(*m.model, m.mhe);
  EXPECT_EQ(back["solver_options"]["sqp.max_iterations"].get<double>(), 12);
  const io::ModelFile again = io::parse_model_json(back.dump(), "back.json");
  EXPECT_EQ(changed_solver_options(again.mhe), changed_solver_options(m.mhe));
  try {
    io::parse_model_json(R"({"A": [[0.9]], "C": [[1]], "Q": 1, "R": 1, "P0": 1,
      "solver_options": {"sqp.iterations": 12}})",
                         "m.json");
    FAIL();
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("solver_options.sqp.iterations"), std::string::npos) << e.what();
  }
  // No options: no "solver_options" written (files read and written as before).
  EXPECT_FALSE(io::model_to_json(*m.model, MheOptions()).contains("solver_options"));
}

TEST(SolverOptions, TheyChangeWhatTheEstimatorDoes) {
  const ReferenceSystem sys = reactor_system();
  const Record rec = simulate(sys, 1);
  MheOptions o = estimator_options(sys);
  const MheResult full = MovingHorizonEstimator(sys.model, o).run(rec);
  MheOptions rti = o;
  set_solver_option(rti, "sqp.real_time_iterations", "1");
  const MheResult one = MovingHorizonEstimator(sys.model, rti).run(rec);
  // One SQP step per window: exactly one iteration per SQP window.
  EXPECT_EQ(one.summary.iterations_by("sqp"), one.summary.windows_by("sqp"));
  EXPECT_GT(full.summary.iterations_by("sqp"), full.summary.windows_by("sqp"));
  MheOptions capped = o;
  set_solver_option(capped, "sqp.max_iterations", "1");
  const MheResult c = MovingHorizonEstimator(sys.model, capped).run(rec);
  EXPECT_GT(c.summary.fallback_windows + c.summary.windows_by("ipopt"), 0);  // the cap makes the SQP give up
}

}  // namespace
}  // namespace solver_options_tests
