#include "bomhe/solvers/bo/bayesian_optimizer.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <iomanip>
#include <limits>
#include <sstream>

#include "bomhe/solvers/bo/bo_strategy.hpp"

namespace bomhe {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::uint64_t splitmix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

void validate(const BayesOptOptions& o, const Vec& lo, const Vec& hi) {
  if (lo.size() < 1 || lo.size() != hi.size())
    throw InvalidInput("BayesianOptimizer: lo and hi must have the same size >= 1 (got " +
                       std::to_string(lo.size()) + " and " + std::to_string(hi.size()) + ")");
  for (Eigen::Index i = 0; i < lo.size(); ++i)
    if (!std::isfinite(lo[i]) || !std::isfinite(hi[i]) || !(lo[i] < hi[i]))
      throw InvalidInput("BayesianOptimizer: bounds must be finite with lo < hi; component " +
                         std::to_string(i) + " is [" + std::to_string(lo[i]) + ", " + std::to_string(hi[i]) +
                         "]");
  if (o.budget < 1) throw InvalidInput("BayesOptOptions.budget must be >= 1");
  if (o.initial_points != -1 && o.initial_points < 1)
    throw InvalidInput("BayesOptOptions.initial_points must be -1 (default) or >= 1");
  if (o.initial_points != -1 && o.initial_points < static_cast<int>(o.initial_design.size()))
    throw InvalidInput("BayesOptOptions.initial_points is smaller than initial_design");
  if (static_cast<int>(o.initial_design.size()) > o.budget)
    throw InvalidInput("BayesOptOptions.initial_design holds more points than the budget");
  if (!(o.xi >= 0.0) || !std::isfinite(o.xi))
    throw InvalidInput("BayesOptOptions.xi must be finite and >= 0");
  if (o.hyper_restarts < 0) throw InvalidInput("BayesOptOptions.hyper_restarts must be >= 0");
  if (o.hyper_restart_every < 1) throw InvalidInput("BayesOptOptions.hyper_restart_every must be >= 1");
  if (o.refit_every < 1) throw InvalidInput("BayesOptOptions.refit_every must be >= 1");
  if (!(o.refit_surprise >= 0.0)) throw InvalidInput("BayesOptOptions.refit_surprise must be >= 0");
  if (!(0.0 < o.tr_length_min && o.tr_length_min <= o.tr_length_init && o.tr_length_init <= o.tr_length_max))
    throw InvalidInput("BayesOptOptions: need 0 < tr_length_min <= tr_length_init <= tr_length_max");
  if (o.tr_success_tolerance < 1) throw InvalidInput("BayesOptOptions.tr_success_tolerance must be >= 1");
  if (o.trust_region_threshold < 0) throw InvalidInput("BayesOptOptions.trust_region_threshold must be >= 0");
  if (o.tr_features < 1) throw InvalidInput("BayesOptOptions.tr_features must be >= 1");
  if (o.batch_size < 1) throw InvalidInput("BayesOptOptions.batch_size must be >= 1");
  if (o.threads < 1) throw InvalidInput("BayesOptOptions.threads must be >= 1");
  const std::vector<std::string> names = bo_strategy_names();
  if (std::find(names.begin(), names.end(), o.strategy) == names.end()) {
    std::string known;
    for (std::size_t i = 0; i < names.size(); ++i)
      known += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + ("\"" + names[i] + "\"");
    throw InvalidInput("BayesOptOptions.strategy: expected " + known + ", got \"" + o.strategy + "\"");
  }
}

// Evaluates `batch` on the executor and records it in order. An objective exception is rethrown after
// the records before it (in iteration order) have been recorded and reported.
void evaluate_batch(const std::function<double(const Vec&)>& objective, Executor& executor,
                    std::vector<BayesOptEvaluation> batch, BoRun& run, BayesOptResult& result,
                    const std::function<void(const BayesOptEvaluation&)>& on_evaluation) {
  if (batch.empty()) return;
  std::vector<std::exception_ptr> errors(batch.size());
  // A task's result: {value, seconds, failed}, serialisable for an executor of several processes.
  const std::vector<std::vector<double>> out =
      executor.map(static_cast<int>(batch.size()), [&](int i) -> std::vector<double> {
        const auto t0 = Clock::now();
        try {
          const double v = objective(batch[static_cast<std::size_t>(i)].x);
          return {v, seconds_since(t0), 0.0};
        } catch (...) {
          errors[static_cast<std::size_t>(i)] = std::current_exception();
          return {std::numeric_limits<double>::quiet_NaN(), seconds_since(t0), 1.0};
        }
      });
  for (std::size_t j = 0; j < batch.size(); ++j) {
    if (out[j].size() != 3)
      throw std::logic_error("BayesianOptimizer: an executor returned a malformed result");
    if (out[j][2] != 0.0) {
      if (errors[j]) std::rethrow_exception(errors[j]);
      throw std::runtime_error("BayesianOptimizer: the objective failed at iteration " +
                               std::to_string(batch[j].iteration) + " in another process");
    }
    BayesOptEvaluation& e = batch[j];
    e.value = out[j][0];
    e.finite = std::isfinite(e.value);
    e.evaluation_seconds = out[j][1];
    result.evaluation_seconds += e.evaluation_seconds;
    result.fit_seconds += e.fit_seconds;
    result.acquisition_seconds += e.acquisition_seconds;
    run.record(std::move(e));
    if (on_evaluation) on_evaluation(run.history().back());
  }
}

}  // namespace

std::uint64_t iteration_seed(std::uint64_t seed, std::uint64_t iteration, std::uint64_t stream) {
  return splitmix64(splitmix64(seed) ^ splitmix64(3 * iteration + stream + 0x5bd1e995ULL));
}

BayesianOptimizer::BayesianOptimizer(BayesOptOptions options) : options_(std::move(options)) {}

BayesOptResult BayesianOptimizer::minimize(
    const std::function<double(const Vec&)>& objective, const Vec& lo, const Vec& hi,
    const std::function<void(const BayesOptEvaluation&)>& on_evaluation,
    const std::vector<BayesOptEvaluation>& resume) const {
  const auto t_start = Clock::now();
  const BayesOptOptions& o = options_;
  validate(o, lo, hi);
  if (!objective) throw InvalidInput("BayesianOptimizer::minimize: objective is empty");
  BoRun run(o, lo, hi, resume);  // the resumed records, validated
  const std::shared_ptr<Executor> executor = executor_or_threads(o.executor, o.threads);
  BayesOptResult result;
  result.resumed = run.resumed();
  result.strategy = bo_strategy_name(o, run.dimension());
  const std::unique_ptr<BoStrategy> strategy = make_bo_strategy(result.strategy, run);
  auto evaluate = [&](std::vector<BayesOptEvaluation> batch) {
    evaluate_batch(objective, *executor, std::move(batch), run, result, on_evaluation);
  };

  // The initial design (user points, then a Latin hypercube), in chunks of the executor's width so that
  // a checkpoint keeps each chunk as soon as it is done.
  const std::vector<BayesOptEvaluation> design = run.initial_design();
  const std::size_t chunk = static_cast<std::size_t>(std::max(1, executor->width()));
  for (std::size_t i = 0; i < design.size(); i += chunk)
    evaluate({design.begin() + static_cast<std::ptrdiff_t>(i),
              design.begin() + static_cast<std::ptrdiff_t>(std::min(design.size(), i + chunk))});

  // Then the strategy's batches: it takes in the records so far and proposes the next batch_size points.
  for (int b = run.design_size(); b < run.budget();) {
    strategy->observe(run, b);
    BoBatch batch = strategy->propose(run, b, std::min(o.batch_size, run.budget() - b));
    evaluate(std::move(batch.proposals));
    b += batch.size;
  }

  strategy->summarize(result);
  result.fits = run.fits();
  result.surprise_refits = run.surprise_refits();
  result.history = run.history();
  result.best_value = std::numeric_limits<double>::infinity();
  for (const BayesOptEvaluation& e : result.history) {
    if (!e.finite) ++result.non_finite;
    if (e.replaced_duplicate) ++result.duplicates_replaced;
    if (e.finite && e.value < result.best_value) {
      result.best_value = e.value;
      result.best_x = e.x;
      result.best_iteration = e.iteration;
    }
  }
  result.wall_seconds = seconds_since(t_start);
  return result;
}

std::string BayesOptResult::report() const {
  std::ostringstream s;
  const int n = static_cast<int>(history.size());
  const int run = n - resumed;
  s << "Bayesian optimisation: " << n << " evaluations (" << resumed << " resumed, " << run << " this run)\n";
  if (best_iteration >= 0) {
    s << std::setprecision(10) << "  best value " << best_value << " at iteration " << best_iteration << "\n";
    s << "  best x [" << best_x.transpose() << "]\n";
  } else {
    s << "  no finite objective value\n";
  }
  s << "  non-finite values " << non_finite << ", duplicate proposals replaced " << duplicates_replaced
    << "\n";
  s << "  hyperparameter fits " << fits << " (" << surprise_refits << " on a surprising point)\n";
  if (trust_region) s << "  trust region: " << trust_region_restarts << " restarts\n";
  s << std::setprecision(4) << "  time: fit " << fit_seconds << " s, acquisition " << acquisition_seconds
    << " s, objective " << evaluation_seconds << " s, wall " << wall_seconds << " s";
  if (run > 0) s << " (" << 1e3 * wall_seconds / run << " ms per evaluation)";
  s << "\n";
  return s.str();
}

}  // namespace bomhe
