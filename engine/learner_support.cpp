#include "learner_support.hpp"

#include <algorithm>
#include <chrono>
#include <memory>
#include <stdexcept>

#include "bomhe/engine/checkpoint.hpp"

namespace bomhe::learner_support {

CheckpointedBo run_checkpointed_bo(const BayesOptOptions& bo,
                                   const std::function<double(const Vec&)>& objective, const Vec& lo,
                                   const Vec& hi, const std::string& checkpoint, bool resume,
                                   const std::string& fingerprint,
                                   const std::function<void(const BayesOptEvaluation&, bool)>& on_evaluation,
                                   bool write_checkpoint) {
  std::vector<BayesOptEvaluation> resumed;
  std::unique_ptr<Checkpoint> file;
  if (!checkpoint.empty() && !write_checkpoint) {
    if (resume) resumed = read_checkpoint(checkpoint, fingerprint, CheckpointBox{lo, hi});
    if (static_cast<int>(resumed.size()) > bo.budget)
      throw InvalidInput("checkpoint " + checkpoint + ": holds " + std::to_string(resumed.size()) +
                         " evaluations, more than the budget " + std::to_string(bo.budget) + " (--budget)");
  } else if (!checkpoint.empty()) {
    file = std::make_unique<Checkpoint>(checkpoint, resume);  // locked from here
    if (resume) resumed = file->read(fingerprint, CheckpointBox{lo, hi});
    if (static_cast<int>(resumed.size()) > bo.budget)
      throw InvalidInput("checkpoint " + checkpoint + ": holds " + std::to_string(resumed.size()) +
                         " evaluations, more than the budget " + std::to_string(bo.budget) + " (--budget)");
    file->start(fingerprint, resume);
  }
  for (const BayesOptEvaluation& b : resumed)
    if (on_evaluation) on_evaluation(b, true);
  CheckpointedBo out;
  out.resumed = resumed.size();
  const auto start = std::chrono::steady_clock::now();
  out.result = BayesianOptimizer(bo).minimize(
      objective, lo, hi,
      [&](const BayesOptEvaluation& b) {
        if (file) file->write(b);
        if (on_evaluation) on_evaluation(b, false);
      },
      resumed);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

std::vector<Vec> refinement_starts(const std::vector<BayesOptEvaluation>& history, const Vec& width,
                                   int count) {
  if (history.empty()) return {};
  std::vector<int> order(history.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  auto value_of = [&](int i) {
    const auto& h = history[static_cast<std::size_t>(i)];
    return h.finite ? h.value : std::numeric_limits<double>::infinity();
  };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return value_of(a) < value_of(b); });
  std::vector<Vec> starts;
  // A trust-region history consists of runs, each starting with a design block (records without
  // hyperparameters) after model-based records: the best point of each run comes first, best runs
  // first, so the starts cover the basins the runs explored.
  std::vector<int> run_of(history.size(), 0);
  for (std::size_t i = 1; i < history.size(); ++i)
    run_of[i] = run_of[i - 1] +
                (history[i].hyperparameters.size() == 0 && history[i - 1].hyperparameters.size() != 0);
  if (run_of.back() > 0) {
    std::vector<bool> seen(static_cast<std::size_t>(run_of.back() + 1), false);
    for (int i : order) {
      if (static_cast<int>(starts.size()) >= count || !std::isfinite(value_of(i))) break;
      const std::size_t r = static_cast<std::size_t>(run_of[static_cast<std::size_t>(i)]);
      if (seen[r]) continue;
      seen[r] = true;
      starts.push_back(history[static_cast<std::size_t>(i)].x);
    }
  }
  for (int i : order) {
    if (static_cast<int>(starts.size()) >= count || !std::isfinite(value_of(i))) break;
    const Vec& x = history[static_cast<std::size_t>(i)].x;
    bool distinct = true;
    for (const Vec& s : starts) distinct &= ((x - s).cwiseQuotient(width)).norm() > 0.05;
    if (distinct) starts.push_back(x);
  }
  return starts;
}

namespace {
struct Callback {
  const LocalFunction* f;
};
double call(const std::vector<double>& x, std::vector<double>& grad, void* data) {
  return (*static_cast<Callback*>(data)->f)(x, grad);
}
}  // namespace

void run_local(const LocalRunOptions& o, const LocalFunction& objective, const Vec& start, const Vec& lo,
               const Vec& hi, const LocalFunction* constraint) {
  const auto d = static_cast<unsigned>(start.size());
  nlopt::opt local(o.algorithm, d);
  local.set_lower_bounds(std::vector<double>(lo.data(), lo.data() + d));
  local.set_upper_bounds(std::vector<double>(hi.data(), hi.data() + d));
  local.set_maxeval(o.budget);
  local.set_xtol_rel(o.xtol_rel);
  local.set_ftol_rel(o.ftol_rel);
  if (o.initial_step.size() > 0)
    local.set_initial_step(std::vector<double>(o.initial_step.data(), o.initial_step.data() + d));
  Callback f{&objective}, c{constraint};
  local.set_min_objective(call, &f);
  if (constraint) local.add_inequality_constraint(call, &c, 1e-12);
  std::vector<double> x(start.data(), start.data() + d);
  double fx = 0.0;
  try {
    local.optimize(x, fx);
  } catch (const nlopt::roundoff_limited&) {
    // The best point seen is kept by the caller; a round-off stop is a normal end here.
  } catch (const std::runtime_error&) {
  }
}

std::vector<double> pack(const std::vector<LocalEvaluation>& evaluations) {
  std::vector<double> out;
  for (const LocalEvaluation& e : evaluations) {
    out.insert(out.end(), e.theta.data(), e.theta.data() + e.theta.size());
    out.push_back(e.value);
    out.push_back(e.seconds);
    out.push_back(e.feasible ? 1.0 : 0.0);
  }
  return out;
}

std::vector<LocalEvaluation> unpack(const std::vector<double>& packed, int d) {
  const std::size_t stride = static_cast<std::size_t>(d) + 3;
  if (packed.size() % stride != 0) throw std::logic_error("learner: a local search's result is malformed");
  std::vector<LocalEvaluation> out(packed.size() / stride);
  for (std::size_t i = 0; i < out.size(); ++i) {
    const double* p = packed.data() + i * stride;
    out[i].theta = Eigen::Map<const Vec>(p, d);
    out[i].value = p[d];
    out[i].seconds = p[d + 1];
    out[i].feasible = p[d + 2] != 0.0;
  }
  return out;
}

void refinement_schedule(const std::vector<Vec>& starts, int budget, int d, Executor& executor,
                         const LocalSearch& search,
                         const std::function<void(const std::vector<LocalEvaluation>&)>& merge,
                         const std::function<std::pair<Vec, double>()>& best) {
  if (starts.empty()) return;
  const int per_start = std::max(2 * d + 2, 3 * budget / 4 / static_cast<int>(starts.size()));
  executor.map_ordered(
      static_cast<int>(starts.size()),
      [&](int i) { return pack(search(starts[static_cast<std::size_t>(i)], per_start, 0.05, false)); },
      [&](int, std::vector<double>&& run) { merge(unpack(run, d)); });
  const int per_polish = std::max(2 * d + 2, budget / 4 / 3);
  for (int restart = 0; restart < 3; ++restart) {
    const std::pair<Vec, double> before = best();
    merge(search(before.first, per_polish, 0.01, true));
    if (!(best().second < before.second - 1e-9 * std::abs(before.second))) break;
  }
}

BayesOptOptions bo_options(const LearnerBaseOptions& o) {
  BayesOptOptions bo;
  bo.budget = o.budget;
  bo.initial_points = o.initial_points;
  bo.initial_design = o.initial_theta;
  bo.xi = o.xi;
  bo.transform = o.log_transform ? BayesOptOptions::Transform::log : BayesOptOptions::Transform::none;
  bo.seed = o.seed;
  bo.strategy = o.bo_strategy;
  bo.batch_size = o.batch;
  bo.threads = o.threads;
  bo.executor = o.executor;
  return bo;
}

LearnEvaluation learn_evaluation(const BayesOptEvaluation& b) {
  LearnEvaluation e;
  e.iteration = b.iteration;
  e.theta = b.x;
  e.value = b.value;
  e.finite = b.finite;
  e.fit_seconds = b.fit_seconds;
  e.refit = b.refit;
  e.acquisition_seconds = b.acquisition_seconds;
  e.evaluation_seconds = b.evaluation_seconds;
  return e;
}

}  // namespace bomhe::learner_support
