#include "bomhe/engine/bomhe_learner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <limits>
#include <mutex>
#include <nlopt.hpp>
#include <sstream>

#include "bomhe/engine/checkpoint.hpp"
#include "bomhe/engine/linear_mhe_pass.hpp"
#include "bomhe/solvers/bo/bayesian_optimizer.hpp"

namespace bomhe {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// FNV-1a over the bytes that define a run: a checkpoint is only resumed by the same run.
class Fingerprint {
 public:
  void add(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h_ = (h_ ^ p[i]) * 1099511628211ull;
  }
  void add(const Mat& m) {
    const Eigen::Index r = m.rows(), c = m.cols();
    add(&r, sizeof r);
    add(&c, sizeof c);
    for (Eigen::Index i = 0; i < m.size(); ++i) {
      const double v = std::isnan(m.data()[i]) ? std::numeric_limits<double>::quiet_NaN() : m.data()[i];
      add(&v, sizeof v);
    }
  }
  template <class T>
  void add_value(T v) {
    add(&v, sizeof v);
  }
  std::string hex() const {
    std::ostringstream os;
    os << std::hex << std::setw(16) << std::setfill('0') << h_;
    return os.str();
  }

 private:
  std::uint64_t h_ = 1469598103934665603ull;
};

// Each thread evaluating J(θ) needs its own pass workspace; a small pool hands them out.
class PassPool {
 public:
  PassPool(const Record& record, const MheOptions& options, int size) {
    for (int i = 0; i < size; ++i) free_.push_back(std::make_unique<LinearMhePass>(record, options));
  }
  std::unique_ptr<LinearMhePass> take() {
    std::lock_guard<std::mutex> lock(mutex_);
    auto p = std::move(free_.back());
    free_.pop_back();
    return p;
  }
  void give(std::unique_ptr<LinearMhePass> p) {
    std::lock_guard<std::mutex> lock(mutex_);
    free_.push_back(std::move(p));
  }

 private:
  std::mutex mutex_;
  std::vector<std::unique_ptr<LinearMhePass>> free_;
};

const char* objective_name(LearnObjective o) {
  return o == LearnObjective::mhe_cost ? "mhe-cost" : "likelihood";
}

}  // namespace

BomheLearner::BomheLearner(ModelParametrization parametrization, LearnerOptions options)
    : param_(std::move(parametrization)), options_(std::move(options)) {
  if (options_.budget < 1) throw InvalidInput("learner: budget must be >= 1");
  if (options_.threads < 1 || options_.threads > 64) throw InvalidInput("learner: threads must be in 1..64");
  if (options_.refine_starts < 1) throw InvalidInput("learner: refine_starts must be >= 1");
  if (options_.refine_evaluations < 0)
    throw InvalidInput("learner: refine_evaluations must be >= 0 (0: automatic)");
  if (options_.resume && options_.checkpoint.empty())
    throw InvalidInput("learner: resume needs a checkpoint file");
}

void BomheLearner::on_progress(std::function<void(const LearnEvaluation&, double)> callback) {
  progress_ = std::move(callback);
}

LearnResult BomheLearner::learn(const Record& record) {
  record.validate();
  const LinearModel& base = param_.base();
  if (record.ny() != base.ny() || record.nu() != base.nu())
    throw InvalidInput("learner: the record has " + std::to_string(record.nu()) + " inputs and " +
                       std::to_string(record.ny()) + " outputs, the model " + std::to_string(base.nu()) +
                       " and " + std::to_string(base.ny()));
  const int threads = options_.threads;
  PassPool pool(record, options_.mhe, threads);  // validates Q, R, P0, x0, N
  const LearnObjective objective = options_.objective;

  // J(θ): one full MHE pass on the CHOLMOD path (the paper's Algorithm 1, lines 6–11).
  auto evaluate = [&](const Vec& theta) -> double {
    auto pass = pool.take();
    double v;
    try {
      const PassOutput& out = pass->evaluate(param_.model(theta));
      v = !out.success                            ? std::numeric_limits<double>::quiet_NaN()
          : objective == LearnObjective::mhe_cost ? out.total_cost
                                                  : out.neg_log_likelihood;
    } catch (...) {
      pool.give(std::move(pass));
      throw;
    }
    pool.give(std::move(pass));
    return v;
  };

  LearnResult result;
  result.objective = objective;
  double best = std::numeric_limits<double>::infinity();
  auto report = [&](const LearnEvaluation& e) {
    if (e.finite) best = std::min(best, e.value);
    if (progress_) progress_(e, best);
  };
  auto to_learn = [](const BayesOptEvaluation& b) {
    LearnEvaluation e;
    e.iteration = b.iteration;
    e.theta = b.x;
    e.value = b.value;
    e.finite = b.finite;
    e.fit_seconds = b.fit_seconds;
    e.acquisition_seconds = b.acquisition_seconds;
    e.evaluation_seconds = b.evaluation_seconds;
    return e;
  };

  // Bayesian optimisation (paper §3–4), checkpointed after every evaluation.
  BayesOptOptions bo;
  bo.budget = options_.budget;
  bo.initial_points = options_.initial_points;
  bo.initial_design = options_.initial_theta;
  bo.xi = options_.xi;
  bo.transform = options_.log_transform ? BayesOptOptions::Transform::log : BayesOptOptions::Transform::none;
  bo.seed = options_.seed;
  bo.batch_size = threads;
  bo.threads = threads;

  Fingerprint fp;
  fp.add(record.y);
  fp.add(record.u);
  fp.add(options_.mhe.Q);
  fp.add(options_.mhe.R);
  fp.add(options_.mhe.P0);
  fp.add(options_.mhe.x0);
  fp.add_value(options_.mhe.horizon);
  fp.add(base.A());
  fp.add(base.B());
  fp.add(base.C());
  fp.add(base.c());
  for (const FreeEntry& e : param_.free_entries()) {
    fp.add_value(e.matrix);
    fp.add_value(e.row);
    fp.add_value(e.col);
    fp.add_value(e.lo);
    fp.add_value(e.hi);
  }
  fp.add_value(static_cast<int>(objective));
  fp.add_value(options_.initial_points);
  for (const Vec& v : options_.initial_theta) fp.add(v);
  fp.add_value(options_.xi);
  fp.add_value(options_.log_transform);
  fp.add_value(options_.seed);
  fp.add_value(threads);

  std::vector<BayesOptEvaluation> resumed;
  std::unique_ptr<CheckpointWriter> checkpoint;
  if (!options_.checkpoint.empty()) {
    if (options_.resume) resumed = read_checkpoint(options_.checkpoint, fp.hex());
    checkpoint = std::make_unique<CheckpointWriter>(options_.checkpoint, fp.hex(), options_.resume);
  }
  for (const BayesOptEvaluation& b : resumed) {
    LearnEvaluation e = to_learn(b);
    e.resumed = true;
    report(e);
  }

  const auto bo_start = Clock::now();
  const BayesOptResult bo_result = BayesianOptimizer(bo).minimize(
      evaluate, param_.lower(), param_.upper(),
      [&](const BayesOptEvaluation& b) {
        if (checkpoint) checkpoint->write(b);
        report(to_learn(b));
      },
      resumed);
  result.bo_seconds = seconds_since(bo_start);
  result.fit_seconds = bo_result.fit_seconds;
  result.acquisition_seconds = bo_result.acquisition_seconds;
  result.evaluation_seconds = bo_result.evaluation_seconds;
  result.gp_fits = bo_result.fits;
  for (const BayesOptEvaluation& b : bo_result.history) result.history.push_back(to_learn(b));
  if (bo_result.best_x.size() == 0)
    throw InvalidInput("learner: no θ in the search box gave a finite " +
                       std::string(objective_name(objective)) + " (all " +
                       std::to_string(bo_result.history.size()) + " evaluations failed)");
  result.bo_theta = bo_result.best_x;
  result.bo_value = bo_result.best_value;
  result.theta = result.bo_theta;
  result.value = result.bo_value;

  // Local refinement from the best distinct BO points (SPEC §5): BOBYQA inside the box, each start
  // with an equal share of the budget. Its evaluations are reported separately.
  if (options_.refine) {
    const auto refine_start = Clock::now();
    std::vector<int> order(bo_result.history.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
    auto value_of = [&](int i) {
      const auto& h = bo_result.history[static_cast<std::size_t>(i)];
      return h.finite ? h.value : std::numeric_limits<double>::infinity();
    };
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return value_of(a) < value_of(b); });
    const Vec lo = param_.lower(), hi = param_.upper();
    const Vec width = hi - lo;
    std::vector<Vec> starts;
    for (int i : order) {
      if (static_cast<int>(starts.size()) >= options_.refine_starts || !std::isfinite(value_of(i))) break;
      const Vec& x = bo_result.history[static_cast<std::size_t>(i)].x;
      bool distinct = true;
      for (const Vec& s : starts) distinct &= ((x - s).cwiseQuotient(width)).norm() > 0.05;
      if (distinct) starts.push_back(x);
    }
    const int d = param_.dimension();
    int iteration = static_cast<int>(result.history.size());
    // One bounded BOBYQA run; every evaluation is recorded and the best point kept.
    auto local_search = [&](const Vec& start, int budget, double step_fraction) {
      nlopt::opt local(nlopt::LN_BOBYQA, static_cast<unsigned>(d));
      local.set_lower_bounds(std::vector<double>(lo.data(), lo.data() + d));
      local.set_upper_bounds(std::vector<double>(hi.data(), hi.data() + d));
      local.set_maxeval(budget);
      local.set_xtol_rel(1e-8);
      local.set_ftol_rel(1e-12);
      std::vector<double> step(static_cast<std::size_t>(d));
      for (int i = 0; i < d; ++i) step[static_cast<std::size_t>(i)] = step_fraction * width[i];
      local.set_initial_step(step);
      struct Context {
        std::function<double(const std::vector<double>&)> f;
      } ctx{[&](const std::vector<double>& xv) {
        const Vec x = Eigen::Map<const Vec>(xv.data(), d);
        const auto t0 = Clock::now();
        const double v = evaluate(x);
        LearnEvaluation e;
        e.iteration = iteration++;
        e.theta = x;
        e.value = v;
        e.finite = std::isfinite(v);
        e.evaluation_seconds = seconds_since(t0);
        e.refinement = true;
        result.history.push_back(e);
        report(e);
        if (e.finite && v < result.value) {
          result.value = v;
          result.theta = x;
        }
        // BOBYQA needs finite values; an unstable θ is pushed away by a large one.
        return e.finite ? v : 1e300;
      }};
      local.set_min_objective([](const std::vector<double>& x, std::vector<double>&,
                                 void* data) { return static_cast<Context*>(data)->f(x); },
                              &ctx);
      std::vector<double> x(start.data(), start.data() + d);
      double fx = 0.0;
      try {
        local.optimize(x, fx);
      } catch (const nlopt::roundoff_limited&) {
        // The best point seen is kept by the callback; a round-off stop is a normal end here.
      } catch (const std::runtime_error&) {
      }
    };
    // Three quarters of the budget for the multi-start, the rest for up to three restarts from
    // the best point with a smaller trust region (BOBYQA can stall on a long narrow valley).
    const int budget = refinement_budget();
    const int per_start = std::max(2 * d + 2, 3 * budget / 4 / static_cast<int>(starts.size()));
    for (const Vec& start : starts) local_search(start, per_start, 0.05);
    const int per_polish = std::max(2 * d + 2, budget / 4 / 3);
    for (int restart = 0; restart < 3; ++restart) {
      const double before = result.value;
      local_search(result.theta, per_polish, 0.01);
      if (!(result.value < before - 1e-9 * std::abs(before))) break;
    }
    result.refine_seconds = seconds_since(refine_start);
  }

  // The estimator the learned model gives (the data-driven MHE), and the paper-faithful BO one.
  result.model = std::make_shared<LinearModel>(param_.model(result.theta));
  MheOptions mhe = options_.mhe;
  mhe.bounds = Bounds();
  mhe.arrival = ArrivalUpdate::filtering;
  result.estimates = MovingHorizonEstimator(result.model, mhe).run(record);
  result.bo_estimates =
      MovingHorizonEstimator(std::make_shared<LinearModel>(param_.model(result.bo_theta)), mhe).run(record);
  return result;
}

int BomheLearner::refinement_budget() const {
  const int d = param_.dimension();
  if (!options_.refine) return 0;
  return options_.refine_evaluations > 0 ? options_.refine_evaluations : 100 * d * d;
}

std::string LearnResult::brief_report() const {
  std::ostringstream os;
  const auto bo_evals =
      std::count_if(history.begin(), history.end(), [](const LearnEvaluation& e) { return !e.refinement; });
  os << "BOMHE (" << objective_name(objective) << "): BO best " << std::setprecision(6) << bo_value
     << " after " << bo_evals << " evaluations (" << std::setprecision(3) << bo_seconds << " s); refined "
     << std::setprecision(6) << value << " (" << (history.size() - static_cast<std::size_t>(bo_evals))
     << " evaluations, " << std::setprecision(3) << refine_seconds << " s)";
  return os.str();
}

std::string LearnResult::full_report() const {
  std::ostringstream os;
  double fit = 0, acq = 0, eval = 0;
  int non_finite = 0;
  for (const auto& e : history) {
    fit += e.fit_seconds;
    acq += e.acquisition_seconds;
    eval += e.evaluation_seconds;
    non_finite += !e.finite;
  }
  os << "BOMHE learner summary\n"
     << "  objective               " << objective_name(objective) << "\n"
     << std::setprecision(8) << "  BO best value           " << bo_value << "\n"
     << "  final value             " << value
     << (value < bo_value ? " (refined)" : " (refinement found no better)") << "\n"
     << "  evaluations             " << history.size() << " (" << non_finite << " non-finite)\n"
     << std::setprecision(4) << "  time: GP fit            " << fit << " s\n"
     << "        acquisition       " << acq << " s\n"
     << (objective == LearnObjective::likelihood ? "        −log L evaluations"
                                                 : "        J(θ) evaluations  ")
     << eval << " s\n"
     << "        BO phase / refine " << bo_seconds << " / " << refine_seconds << " s\n"
     << "  final estimator         " << estimates.summary.brief_report() << "\n";
  return os.str();
}

}  // namespace bomhe
