// bench_bo: the cost of Bayesian optimisation (docs/conventions.md, "Bayesian optimisation" and "Learning")
// and how well it searches.
//
//   bo/gp_fit_full/d:<d>/n:<n>     hyperparameter fit with the warm/default start + 3 random starts
//   bo/gp_fit_warm/d:<d>/n:<n>     refit from the previous optimum only (what most iterations do)
//   bo/acquisition/d:<d>/n:<n>     log-EI maximisation (DIRECT-L + LBFGS polish)
//   bo/leak_study/refine:<0|1>/seed:<1..5>  the full leak BOMHE study with the learner's defaults (the
//                                  trust region, the stability constraint), 200 evaluations, d = 9, one core
//   bo/leak_study_global/refine:<0|1>/seed:<1..5>  the same with the paper's global GP-EI loop
//   bo/leak_study_unconstrained/refine:0/seed:<1..5>  global GP-EI with allow_unstable (every θ
//                                  evaluated): the problem as the binaries before an earlier review posed it
//   bo/plant24_likelihood/strategy:<global|trust_region>  2x2, 4-state plant, d = 24, −log L, BO only
//   bo/plant24_learn/likelihood     the same plant, the whole learner (BO + gradient refinement)
//
// Synthetic GP data: n seeded uniform points in [0, 1]^d with a smooth multimodal target plus small
// noise, so the fitted length scales are moderate, as on a real J(θ) surface.
//
//   bench_bo --regret [--seeds=11] [--hartmann-budget=150] [--problem=Hartmann]  prints simple regret versus
//   evaluations (median over seeds) on
//                                  Forrester (d = 1), Branin, Hartmann-6 and the leak J(θ) for BO,
//                                  random search and NLopt's GN_CRS2_LM, LN_BOBYQA, GN_DIRECT_L at
//                                  equal budgets; BO with the defaults (the trust region) and with
//                                  the paper's global GP-EI loop.

#include <benchmark/benchmark.h>

#include <Eigen/LU>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <functional>
#include <limits>
#include <nlopt.hpp>
#include <numeric>
#include <string>
#include <vector>

#include "bomhe/engine/bomhe_learner.hpp"
#include "bomhe/engine/linear_mhe_pass.hpp"
#include "bomhe/engine/model_parametrization.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"
#include "bomhe/solvers/bo/acquisition.hpp"
#include "bomhe/solvers/bo/acquisition_optimizer.hpp"
#include "bomhe/solvers/bo/bayesian_optimizer.hpp"
#include "bomhe/solvers/bo/gaussian_process.hpp"
#include "bomhe/solvers/bo/test_functions.hpp"
#include "tests/support/plant24.hpp"

namespace {

using namespace bomhe;
using Clock = std::chrono::steady_clock;

constexpr std::uint64_t kDataSeed = 11;
constexpr std::uint64_t kLeakSeed = 4;
constexpr int kReferenceStarts = 10;
constexpr int kReferenceEvaluations = 2000;

struct GpData {
  Mat X;
  Vec y;
};

GpData synthetic_data(int n, int d) {
  Rng rng(kDataSeed + static_cast<std::uint64_t>(1000 * d + n));
  GpData data{Mat(d, n), Vec(n)};
  for (int j = 0; j < n; ++j) {
    double v = 0.0;
    for (int i = 0; i < d; ++i) {
      const double x = rng.uniform();
      data.X(i, j) = x;
      v += std::sin(3.0 * x + 0.5 * i) + 0.5 * (x - 0.5) * (x - 0.5);
    }
    data.y[j] = v + 0.01 * rng.normal();
  }
  return data;
}

GpFitOptions fit_options(int random_starts) {
  GpFitOptions o;
  o.random_starts = random_starts;
  return o;
}

void BM_GpFitFull(benchmark::State& state, int d, int n) {
  const GpData data = synthetic_data(n, d);
  GaussianProcess gp(d);
  gp.set_data(data.X, data.y);
  int evaluations = 0, fits = 0;
  for (auto _ : state) {
    Rng rng(5);
    const GpFitResult r = gp.fit(fit_options(3), Vec(), rng);
    evaluations += r.evaluations;
    ++fits;
  }
  state.counters["lml_evaluations"] = static_cast<double>(evaluations) / std::max(1, fits);
  state.counters["n"] = n;
  state.counters["d"] = d;
}

void BM_GpFitWarm(benchmark::State& state, int d, int n) {
  const GpData data = synthetic_data(n, d);
  GaussianProcess gp(d);
  gp.set_data(data.X, data.y);
  Rng rng0(5);
  const Vec optimum = gp.fit(fit_options(3), Vec(), rng0).log_parameters;
  int evaluations = 0, fits = 0;
  for (auto _ : state) {
    Rng rng(6);
    const GpFitResult r = gp.fit(fit_options(0), optimum, rng);
    evaluations += r.evaluations;
    ++fits;
  }
  state.counters["lml_evaluations"] = static_cast<double>(evaluations) / std::max(1, fits);
  state.counters["n"] = n;
  state.counters["d"] = d;
}

void BM_Acquisition(benchmark::State& state, int d, int n) {
  const GpData data = synthetic_data(n, d);
  GaussianProcess gp(d);
  gp.set_data(data.X, data.y);
  Rng rng0(5);
  gp.fit(fit_options(3), Vec(), rng0);
  const ExpectedImprovement ei(gp, 0.01);
  std::vector<int> order(static_cast<std::size_t>(n));
  std::iota(order.begin(), order.end(), 0);
  std::partial_sort(order.begin(), order.begin() + 3, order.end(),
                    [&](int a, int b) { return data.y[a] < data.y[b]; });
  Mat incumbents(d, 3);
  for (int j = 0; j < 3; ++j) incumbents.col(j) = data.X.col(order[static_cast<std::size_t>(j)]);
  int evaluations = 0, calls = 0;
  for (auto _ : state) {
    Rng rng(7);
    const AcquisitionProposal p = maximize_acquisition(ei, data.X, incumbents, rng);
    benchmark::DoNotOptimize(p.log_ei);
    evaluations += p.evaluations;
    ++calls;
  }
  state.counters["acq_evaluations"] = static_cast<double>(evaluations) / std::max(1, calls);
  state.counters["n"] = n;
  state.counters["d"] = d;
}

struct LeakStudy {
  ReferenceSystem sys = leak_system();
  Record record = simulate(sys, kLeakSeed);
  ModelParametrization param = ModelParametrization::nonzeros_of_A(*sys.linear, sys.theta_lo, sys.theta_hi);

  MheOptions mhe() const { return estimator_options(sys); }
};

const LeakStudy& leak_study() {
  static const LeakStudy study;
  return study;
}

void BM_LeakStudy(benchmark::State& state, bool refine, std::uint64_t seed, bool allow_unstable,
                  const std::string& strategy) {
  const LeakStudy& s = leak_study();
  LearnerOptions o;
  o.mhe = s.mhe();
  o.budget = 200;
  o.refine = refine;
  o.seed = seed;
  o.threads = 1;
  o.allow_unstable = allow_unstable;
  o.bo_strategy = strategy;
  LearnResult r;
  for (auto _ : state) r = BomheLearner(s.param, o).learn(s.record);
  double fit = 0, acq = 0, bo_eval = 0, refine_eval = 0;
  int bo_n = 0, refine_n = 0;
  for (const LearnEvaluation& e : r.history) {
    fit += e.fit_seconds;
    acq += e.acquisition_seconds;
    (e.refinement ? refine_eval : bo_eval) += e.evaluation_seconds;
    (e.refinement ? refine_n : bo_n) += 1;
  }
  state.counters["fit_s"] = fit;
  state.counters["gp_fits"] = r.gp_fits;
  state.counters["acquisition_s"] = acq;
  state.counters["bo_evaluation_s"] = bo_eval;
  state.counters["bo_s"] = r.bo_seconds;
  state.counters["refine_s"] = r.refine_seconds;
  state.counters["refine_evaluation_s"] = refine_eval;
  state.counters["bo_evaluations"] = bo_n;
  state.counters["refine_evaluations"] = refine_n;
  state.counters["bo_J"] = r.bo_value;
  state.counters["final_J"] = r.value;
  state.counters["J_true_model"] = LinearMhePass(s.record, s.mhe()).evaluate(*s.sys.linear).total_cost;
}

// The 24-parameter case of an earlier review: a 2-input, 2-output, 4-state plant (a complex eigenvalue pair
// 0.9 ± 0.2i and two real ones, 0.7 and 0.5, in a fixed non-modal basis), T = 200, every entry of A
// and B free in [−1.5, 1.5] (d = 24), the likelihood objective, BO only (the gradient refinement is
// branch learn's). Reported: the BO's best −log L against the true model's.
using test::Plant24;  // tests/support/plant24.hpp

void BM_Plant24(benchmark::State& state, const std::string& strategy) {
  static const Plant24 p;
  const MheOptions mhe = estimator_options(p.sys);
  LinearMhePass pass(p.record, mhe);
  const auto nll = [&](const Vec& theta) {
    const PassOutput& out = pass.evaluate(p.param.model(theta));
    return out.success ? out.neg_log_likelihood : std::numeric_limits<double>::quiet_NaN();
  };
  BayesOptOptions o;
  o.budget = 200;
  o.seed = 1;
  o.transform = BayesOptOptions::Transform::log;  // as the learner does
  o.strategy = strategy;
  BayesOptResult r;
  for (auto _ : state) r = BayesianOptimizer(o).minimize(nll, p.param.lower(), p.param.upper());
  state.counters["d"] = p.param.dimension();
  state.counters["bo_nll"] = r.best_value;
  state.counters["true_nll"] = nll(p.param.theta(*p.sys.linear));
  state.counters["fit_s"] = r.fit_seconds;
  state.counters["acquisition_s"] = r.acquisition_seconds;
  state.counters["evaluation_s"] = r.evaluation_seconds;
  state.counters["gp_fits"] = r.fits;
  state.counters["tr_restarts"] = r.trust_region_restarts;
}

// The whole learner on the 24-parameter plant (BO 200 evaluations + the L-BFGS/SLSQP refinement with
// analytic gradients), likelihood objective: tests/accuracy/accuracy_plant24.cpp checks its accuracy; this
// times it (target: ≤ 60 s on one core).
void BM_Plant24Learn(benchmark::State& state) {
  static const Plant24 p;
  LearnerOptions o;
  o.mhe = estimator_options(p.sys);
  o.objective = LearnObjective::likelihood;
  o.budget = 200;
  o.seed = 1;
  LearnResult r;
  for (auto _ : state) r = BomheLearner(p.param, o).learn(p.record);
  state.counters["d"] = p.param.dimension();
  state.counters["bo_nll"] = r.bo_value;
  state.counters["refined_nll"] = r.value;
  state.counters["true_nll"] = LinearMhePass(p.record, o.mhe).evaluate(*p.sys.linear).neg_log_likelihood;
  state.counters["bo_s"] = r.bo_seconds;
  state.counters["refine_s"] = r.refine_seconds;
}

void register_benchmarks() {
  for (int d : {9, 18})
    for (int n : {50, 100, 200, 400}) {
      const std::string tail = "/d:" + std::to_string(d) + "/n:" + std::to_string(n);
      benchmark::RegisterBenchmark(("bo/gp_fit_full" + tail).c_str(), BM_GpFitFull, d, n)
          ->Unit(benchmark::kMillisecond);
      benchmark::RegisterBenchmark(("bo/gp_fit_warm" + tail).c_str(), BM_GpFitWarm, d, n)
          ->Unit(benchmark::kMillisecond);
      benchmark::RegisterBenchmark(("bo/acquisition" + tail).c_str(), BM_Acquisition, d, n)
          ->Unit(benchmark::kMillisecond);
    }
  for (auto [name, strategy] :
       {std::pair{"global", std::string("global")}, std::pair{"trust_region", std::string("trust-region")}})
    benchmark::RegisterBenchmark((std::string("bo/plant24_likelihood/strategy:") + name).c_str(), BM_Plant24,
                                 strategy)
        ->Unit(benchmark::kSecond)
        ->Iterations(1)
        ->Repetitions(1);
  benchmark::RegisterBenchmark("bo/plant24_learn/likelihood", BM_Plant24Learn)
      ->Unit(benchmark::kSecond)
      ->Iterations(1)
      ->Repetitions(1);
  // Seeds 1..5 of the BO (the record is the same): the J median over seeds is the quality check.
  // leak_study: the learner's defaults (the trust region; unstable A infeasible); leak_study_global:
  // the paper's global GP-EI loop under the same constraint; leak_study_unconstrained: global GP-EI
  // with every θ of the box evaluated (allow_unstable), the problem as the BO saw it before the
  // stability constraint, so that GP and acquisition changes compare like for like with older binaries.
  for (int refine : {0, 1})
    for (std::uint64_t seed = 1; seed <= 5; ++seed)
      for (const char* variant : {"", "_global", "_unconstrained"}) {
        const bool unconstrained = std::string(variant) == "_unconstrained";
        const bool global = unconstrained || std::string(variant) == "_global";
        if (unconstrained && refine == 1) continue;
        const std::string name = std::string("bo/leak_study") + variant +
                                 "/refine:" + std::to_string(refine) + "/seed:" + std::to_string(seed);
        benchmark::RegisterBenchmark(name.c_str(), BM_LeakStudy, refine == 1, seed, unconstrained,
                                     global ? std::string("global") : std::string("automatic"))
            ->Unit(benchmark::kSecond)
            ->Iterations(1)
            ->Repetitions(1)
            ->UseRealTime();
      }
}

// ---- simple regret ---------------------------------------------------------------------------------

struct Problem {
  std::string name;
  std::function<double(const Vec&)> f;  // may return a non-finite value
  Vec lo, hi;
  double minimum;  // NaN: unknown, the best value any run finds is used
  int budget;
  bool log_transform;
};

// Best finite value after each evaluation (+inf until the first finite one), padded to the budget
// with the last value when a method stops early.
using Trace = std::vector<double>;

class Recorder {
 public:
  Recorder(const std::function<double(const Vec&)>& f, int budget) : f_(f), budget_(budget) {}
  double operator()(const Vec& x) {
    const double v = f_(x);
    if (static_cast<int>(trace_.size()) < budget_) {
      best_ = std::isfinite(v) ? std::min(best_, v) : best_;
      trace_.push_back(best_);
    }
    return v;
  }
  Trace finish() {
    trace_.resize(static_cast<std::size_t>(budget_), best_);
    return trace_;
  }
  bool full() const { return static_cast<int>(trace_.size()) >= budget_; }

 private:
  std::function<double(const Vec&)> f_;
  int budget_;
  double best_ = std::numeric_limits<double>::infinity();
  Trace trace_;
};

Trace run_bo(const Problem& p, std::uint64_t seed, const std::string& strategy) {
  BayesOptOptions o;
  o.strategy = strategy;
  o.budget = p.budget;
  o.seed = seed;
  o.transform = p.log_transform ? BayesOptOptions::Transform::log : BayesOptOptions::Transform::none;
  Recorder rec(p.f, p.budget);
  BayesianOptimizer(o).minimize([&](const Vec& x) { return rec(x); }, p.lo, p.hi);
  return rec.finish();
}

Trace run_random(const Problem& p, std::uint64_t seed) {
  Rng rng(seed);
  Recorder rec(p.f, p.budget);
  const Eigen::Index d = p.lo.size();
  for (int i = 0; i < p.budget; ++i) {
    Vec x(d);
    for (Eigen::Index j = 0; j < d; ++j) x[j] = rng.uniform(p.lo[j], p.hi[j]);
    rec(x);
  }
  return rec.finish();
}

Trace run_nlopt(const Problem& p, nlopt::algorithm algorithm, std::uint64_t seed) {
  const unsigned d = static_cast<unsigned>(p.lo.size());
  nlopt::srand(seed);
  nlopt::opt opt(algorithm, d);
  opt.set_lower_bounds(std::vector<double>(p.lo.data(), p.lo.data() + d));
  opt.set_upper_bounds(std::vector<double>(p.hi.data(), p.hi.data() + d));
  opt.set_maxeval(p.budget);
  Recorder rec(p.f, p.budget);
  struct Context {
    Recorder* rec;
    unsigned d;
  } ctx{&rec, d};
  opt.set_min_objective(
      [](const std::vector<double>& x, std::vector<double>&, void* data) {
        auto* c = static_cast<Context*>(data);
        const double v = (*c->rec)(Eigen::Map<const Vec>(x.data(), c->d));
        return std::isfinite(v) ? v : 1e300;  // the local methods need finite values
      },
      &ctx);
  // The starting point matters for BOBYQA (and seeds CRS2's population): uniform per seed.
  Rng rng(seed);
  std::vector<double> x(d);
  for (unsigned j = 0; j < d; ++j) x[j] = rng.uniform(p.lo[j], p.hi[j]);
  double fx = 0.0;
  try {
    opt.optimize(x, fx);
  } catch (const std::exception&) {
    // roundoff_limited / forced stops: the trace holds what was evaluated.
  }
  return rec.finish();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

int run_regret(int seeds, int hartmann_budget, const std::string& only) {
  const LeakStudy& leak = leak_study();
  LinearMhePass pass(leak.record, leak.mhe());
  const auto leak_J = [&](const Vec& theta) {
    const PassOutput& out = pass.evaluate(leak.param.model(theta));
    return out.success ? out.total_cost : std::numeric_limits<double>::quiet_NaN();
  };
  const test_functions::TestProblem branin = test_functions::branin_problem();
  const test_functions::TestProblem hartmann = test_functions::hartmann6_problem();
  // Forrester et al. (2008), Engineering Design via Surrogate Modelling: (6x − 2)² sin(12x − 4) on
  // [0, 1], global minimum −6.02074 at x = 0.75725.
  const auto forrester = [](const Vec& x) { return std::pow(6 * x[0] - 2, 2) * std::sin(12 * x[0] - 4); };
  const std::vector<Problem> problems = {
      {"Forrester (d=1)", forrester, Vec::Zero(1), Vec::Ones(1), -6.020740055767083, 20, false},
      {"Branin (d=2)", branin.f, branin.lo, branin.hi, branin.minimum, 50, false},
      {"Hartmann-6 (d=6)", hartmann.f, hartmann.lo, hartmann.hi, hartmann.minimum, hartmann_budget, false},
      {"leak J(θ) (d=9)", leak_J, leak.param.lower(), leak.param.upper(),
       std::numeric_limits<double>::quiet_NaN(), 200, true},
  };
  struct Method {
    std::string name;
    std::function<Trace(const Problem&, std::uint64_t)> run;
  };
  const std::vector<Method> methods = {
      {"BO, defaults (trust region, Thompson sampling)",
       [](const Problem& p, std::uint64_t s) { return run_bo(p, s, std::string("automatic")); }},
      {"BO, global GP-EI (the paper's loop)",
       [](const Problem& p, std::uint64_t s) { return run_bo(p, s, std::string("global")); }},
      {"random search", run_random},
      {"NLopt GN_CRS2_LM",
       [](const Problem& p, std::uint64_t s) { return run_nlopt(p, nlopt::GN_CRS2_LM, s); }},
      {"NLopt LN_BOBYQA",
       [](const Problem& p, std::uint64_t s) { return run_nlopt(p, nlopt::LN_BOBYQA, s); }},
      {"NLopt GN_DIRECT_L",
       [](const Problem& p, std::uint64_t s) { return run_nlopt(p, nlopt::GN_DIRECT_L, s); }},
  };

  std::printf("# Simple regret versus evaluations (median over %d seeds; seeds 1..%d)\n\n", seeds, seeds);
  for (const Problem& p : problems) {
    if (!only.empty() && p.name.find(only) == std::string::npos) continue;
    std::vector<std::vector<Trace>> traces(methods.size());
    std::vector<double> seconds(methods.size(), 0.0);
    for (std::size_t m = 0; m < methods.size(); ++m)
      for (int s = 1; s <= seeds; ++s) {
        // Process CPU time, not wall time: the comparison must hold on a shared machine.
        const std::clock_t c0 = std::clock();
        traces[m].push_back(methods[m].run(p, static_cast<std::uint64_t>(s)));
        seconds[m] += static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
      }
    double f_star = p.minimum;
    const bool estimated = !std::isfinite(f_star);
    if (estimated) {
      // Unknown minimum: the best of every run here and of a long BOBYQA multi-start.
      f_star = std::numeric_limits<double>::infinity();
      for (const auto& tm : traces)
        for (const Trace& t : tm) f_star = std::min(f_star, t.back());
      Problem longer = p;
      longer.budget = kReferenceEvaluations;
      for (int s = 1; s <= kReferenceStarts; ++s)
        f_star = std::min(f_star,
                          run_nlopt(longer, nlopt::LN_BOBYQA, 1000 + static_cast<std::uint64_t>(s)).back());
    }
    std::vector<int> marks;
    for (int e : {10, 20, 50, 100, 150, 200})
      if (e <= p.budget) marks.push_back(e);
    std::printf(
        "## %s, budget %d, f* = %.6g%s\n\n| method |", p.name.c_str(), p.budget, f_star,
        estimated ? " (best of all runs and a 10 × 2000-evaluation BOBYQA multi-start)" : " (known minimum)");
    for (int e : marks) std::printf(" regret @%d |", e);
    std::printf(" CPU s per run |\n|---|");
    for (std::size_t i = 0; i < marks.size(); ++i) std::printf("---:|");
    std::printf("---:|\n");
    for (std::size_t m = 0; m < methods.size(); ++m) {
      std::printf("| %s |", methods[m].name.c_str());
      for (int e : marks) {
        std::vector<double> r;
        for (const Trace& t : traces[m]) r.push_back(t[static_cast<std::size_t>(e - 1)] - f_star);
        std::printf(" %.3g |", median(r));
      }
      std::printf(" %.3g |\n", seconds[m] / seeds);
    }
    std::printf("\n");
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  bool regret = false;
  int seeds = 11;
  int hartmann_budget = 150;
  std::string only;
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    if (std::strcmp(argv[i], "--regret") == 0) {
      regret = true;
    } else if (std::strncmp(argv[i], "--seeds=", 8) == 0) {
      seeds = std::max(1, std::atoi(argv[i] + 8));
    } else if (std::strncmp(argv[i], "--hartmann-budget=", 18) == 0) {
      hartmann_budget = std::max(10, std::atoi(argv[i] + 18));
    } else if (std::strncmp(argv[i], "--problem=", 10) == 0) {
      only = argv[i] + 10;
    } else {
      rest.push_back(argv[i]);
    }
  }
  if (regret) return run_regret(seeds, hartmann_budget, only);
  register_benchmarks();
  int n = static_cast<int>(rest.size());
  benchmark::Initialize(&n, rest.data());
  if (benchmark::ReportUnrecognizedArguments(n, rest.data())) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
