#include "bomhe/solvers/bo/bayesian_optimizer.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <exception>
#include <iomanip>
#include <limits>
#include <numeric>
#include <optional>
#include <sstream>
#include <thread>

#include "bomhe/solvers/bo/initial_design.hpp"

namespace bomhe {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

enum Stream : std::uint64_t { kDesign = 0, kFit = 1, kAcquisition = 2 };

std::uint64_t splitmix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

struct Outcome {
  double value = 0.0;
  double seconds = 0.0;
  std::exception_ptr error;
};

// Evaluates every point, up to `threads` at once; outcomes keep the order of `points`.
std::vector<Outcome> evaluate_all(const std::function<double(const Vec&)>& objective,
                                  const std::vector<Vec>& points, int threads) {
  std::vector<Outcome> out(points.size());
  auto one = [&](std::size_t i) {
    const auto t0 = Clock::now();
    try {
      out[i].value = objective(points[i]);
    } catch (...) {
      out[i].error = std::current_exception();
    }
    out[i].seconds = seconds_since(t0);
  };
  const std::size_t workers = std::min<std::size_t>(static_cast<std::size_t>(threads), points.size());
  if (workers <= 1) {
    for (std::size_t i = 0; i < points.size(); ++i) one(i);
    return out;
  }
  std::atomic<std::size_t> next{0};
  std::vector<std::thread> pool;
  for (std::size_t w = 0; w < workers; ++w)
    pool.emplace_back([&] {
      for (std::size_t i = next++; i < points.size(); i = next++) one(i);
    });
  for (auto& t : pool) t.join();
  return out;
}

// GP targets from the recorded values: non-finite values capped at the worst finite one (SPEC §4),
// plus the scaled violation when the options give one, then the optional log transform.
// Records [first, n).
Vec fit_targets(const std::vector<BayesOptEvaluation>& h, std::size_t first, std::size_t n,
                BayesOptOptions::Transform transform, const std::function<double(const Vec&)>& violation) {
  Vec y(static_cast<Eigen::Index>(n - first));
  double worst = -std::numeric_limits<double>::infinity(), best = std::numeric_limits<double>::infinity();
  for (std::size_t i = first; i < n; ++i)
    if (h[i].finite) {
      worst = std::max(worst, h[i].value);
      best = std::min(best, h[i].value);
    }
  const bool any = std::isfinite(worst);
  const double span = any && worst > best ? worst - best : 1.0;
  for (std::size_t i = first; i < n; ++i)
    y[static_cast<Eigen::Index>(i - first)] =
        h[i].finite ? h[i].value : (any ? worst : 0.0) + (violation ? span * violation(h[i].x) : 0.0);
  if (transform == BayesOptOptions::Transform::log && any) {
    if (best > 0.0) {
      y = y.array().log();
    } else {
      const double range = worst - best;
      const double eps = range > 0.0 ? 1e-3 * range : 1.0;
      y = (y.array() - best + eps).log();
    }
  } else if (transform == BayesOptOptions::Transform::log && violation) {
    y = (y.array() + 1.0).log();  // violations only (>= 0)
  }
  return y;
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
}

}  // namespace

bool runs_trust_region(const BayesOptOptions& o, int d) {
  return o.strategy == BayesOptOptions::Strategy::trust_region ||
         (o.strategy == BayesOptOptions::Strategy::automatic && d > o.trust_region_threshold);
}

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
  const int d = static_cast<int>(lo.size());
  const int budget = o.budget;
  const Vec width = hi - lo;
  // GP inputs are always derived from the recorded θ, so a resumed run sees the same bits.
  auto to_unit = [&](const Vec& x) { return Vec((x - lo).cwiseQuotient(width)); };
  auto to_box = [&](const Vec& u) { return Vec((lo + width.cwiseProduct(u)).cwiseMax(lo).cwiseMin(hi)); };

  if (static_cast<int>(resume.size()) > budget)
    throw InvalidInput("BayesianOptimizer::minimize: resume holds " + std::to_string(resume.size()) +
                       " evaluations, more than the budget " + std::to_string(budget));
  BayesOptResult result;
  result.history.reserve(static_cast<std::size_t>(budget));
  for (std::size_t i = 0; i < resume.size(); ++i) {
    BayesOptEvaluation e = resume[i];
    const std::string name = "resume record " + std::to_string(i);
    if (e.x.size() != d)
      throw InvalidInput(name + ": x has size " + std::to_string(e.x.size()) + ", expected " +
                         std::to_string(d));
    if (!e.x.allFinite() || (e.x.array() < lo.array()).any() || (e.x.array() > hi.array()).any())
      throw InvalidInput(name + ": x is not finite or lies outside [lo, hi]");
    if (e.hyperparameters.size() != 0 &&
        (e.hyperparameters.size() != d + 2 || !e.hyperparameters.allFinite()))
      throw InvalidInput(name + ": hyperparameters must be empty or d + 2 finite values");
    e.finite = std::isfinite(e.value);
    e.iteration = static_cast<int>(i);
    result.history.push_back(std::move(e));
  }
  const int resumed = static_cast<int>(resume.size());
  result.resumed = resumed;

  auto record = [&](BayesOptEvaluation e, const Outcome& out) {
    e.value = out.value;
    e.finite = std::isfinite(out.value);
    e.evaluation_seconds = out.seconds;
    result.evaluation_seconds += out.seconds;
    result.fit_seconds += e.fit_seconds;
    result.acquisition_seconds += e.acquisition_seconds;
    result.history.push_back(std::move(e));
    if (on_evaluation) on_evaluation(result.history.back());
  };
  // Records the outcomes in order; rethrows the first objective exception after the earlier ones.
  auto record_all = [&](std::vector<BayesOptEvaluation>& pending, const std::vector<Outcome>& outs) {
    for (std::size_t j = 0; j < pending.size(); ++j) {
      if (outs[j].error) std::rethrow_exception(outs[j].error);
      record(std::move(pending[j]), outs[j]);
    }
  };

  // Initial design: user points first, then a seeded Latin hypercube.
  const int n_user = static_cast<int>(o.initial_design.size());
  int n0 = o.initial_points > 0 ? o.initial_points : (n_user > 0 ? n_user : std::max(10, d + 1));
  n0 = std::min(n0, budget);
  {
    Mat design(d, n0);
    if (n_user > 0) design.leftCols(n_user) = scale_to_unit_cube(o.initial_design, lo, hi);
    if (n0 > n_user) {
      Rng rng(iteration_seed(o.seed, 0, kDesign));
      design.rightCols(n0 - n_user) = latin_hypercube(n0 - n_user, d, rng);
    }
    for (int start = resumed; start < n0; start += o.threads) {
      const int end = std::min(n0, start + o.threads);
      std::vector<BayesOptEvaluation> pending;
      std::vector<Vec> points;
      for (int i = start; i < end; ++i) {
        BayesOptEvaluation e;
        e.x = n_user > i ? o.initial_design[static_cast<std::size_t>(i)] : to_box(design.col(i));
        e.iteration = i;
        points.push_back(e.x);
        pending.push_back(std::move(e));
      }
      record_all(pending, evaluate_all(objective, points, o.threads));
    }
  }

  GpFitOptions fit_options = o.gp_fit;
  fit_options.random_starts = o.hyper_restarts;
  // Refit schedule (a deterministic function of the history, so a resumed run replays it exactly):
  // the hyperparameters are refitted (warm-started from the previous fit) at the first BO iteration,
  // once refit_every points were added since the last fit, and as soon as a new point is a surprise
  // (|standardised predictive residual| > refit_surprise under the model that proposed it). Between
  // fits the points are appended to the Cholesky factor (O(n²)) and the targets re-solved.
  Vec last_h;          // the previous fit's optimum: the warm start, restored from the records on resume
  int fits = 0;        // fits so far
  int fitted_at = -1;  // points in the last fit
  GaussianProcess gp(d);
  // Trust region (TuRBO-1, Eriksson et al. 2019): its state is a function of the recorded values only,
  // rebuilt record by record, so a resumed run takes the same path.
  const bool tr = runs_trust_region(o, d);
  // The known constraint on unit-cube points, as a violation (0: feasible): with o.violation the
  // trust region moves toward the feasible set while it has no feasible candidate.
  std::function<double(const Vec&)> unit_violation;
  if (o.known_feasible)
    unit_violation = [&](const Vec& u) {
      const Vec x = to_box(u);
      if (o.known_feasible(x)) return 0.0;
      const double v = o.violation ? o.violation(x) : 1.0;
      return v > 0.0 ? v : std::numeric_limits<double>::min();  // infeasible: never 0
    };
  result.trust_region = tr;
  const int tr_fail_tol = o.tr_failure_tolerance > 0 ? o.tr_failure_tolerance
                                                     : std::max(3, (d / 4 + o.batch_size - 1) / o.batch_size);
  double tr_length = o.tr_length_init, tr_best = std::numeric_limits<double>::infinity();
  double tr_best_violation = std::numeric_limits<double>::infinity();
  int tr_success = 0, tr_failure = 0, tr_processed = 0;
  int first = 0;  // first record of the current trust-region run (0 without trust region)
  Mat tr_design;  // a restart's Latin hypercube (unit cube), proposed before the model resumes
  int tr_design_next = 0;
  for (int b = n0; b < budget; b += o.batch_size) {
    const int q = std::min(o.batch_size, budget - b);
    const auto t_fit = Clock::now();
    if (tr) {
      for (; tr_processed < b; ++tr_processed) {
        const BayesOptEvaluation& e = result.history[static_cast<std::size_t>(tr_processed)];
        const double v = e.finite ? e.value : std::numeric_limits<double>::infinity();
        // A non-finite value with a constraint violation is judged by the violation while the run has
        // no finite value yet: getting closer to the feasible set is progress (on a box that is
        // mostly infeasible, the region would otherwise only ever shrink and restart).
        const double violation =
            e.finite || !o.violation ? std::numeric_limits<double>::infinity() : o.violation(e.x);
        if (tr_processed >= first && e.hyperparameters.size() != 0) {
          const bool better = std::isfinite(v)
                                  ? !std::isfinite(tr_best) || v < tr_best - 1e-3 * std::abs(tr_best)
                                  : !std::isfinite(tr_best) && violation < tr_best_violation * (1.0 - 1e-3);
          if (better) {
            ++tr_success;
            tr_failure = 0;
          } else {
            ++tr_failure;
            tr_success = 0;
          }
          if (tr_success >= o.tr_success_tolerance) {
            tr_length = std::min(2.0 * tr_length, o.tr_length_max);
            tr_success = 0;
          } else if (tr_failure >= tr_fail_tol) {
            tr_length *= 0.5;
            tr_failure = 0;
          }
        }
        if (tr_processed >= first) {
          tr_best = std::min(tr_best, v);
          tr_best_violation = std::min(tr_best_violation, violation);
        }
      }
      if (tr_length < o.tr_length_min) {  // collapsed: restart with a fresh design in the whole cube
        ++result.trust_region_restarts;
        first = b;
        tr_length = o.tr_length_init;
        tr_success = tr_failure = 0;
        tr_best = tr_best_violation = std::numeric_limits<double>::infinity();
        Rng rng(iteration_seed(o.seed, static_cast<std::uint64_t>(b), kDesign));
        tr_design = latin_hypercube(std::min(std::max(10, d + 1), budget - b), d, rng);
        tr_design_next = 0;
        fitted_at = -1;
        last_h.resize(0);
      }
      if (tr_design_next < tr_design.cols()) {
        std::vector<BayesOptEvaluation> pending;
        std::vector<Vec> points;
        int taken = 0;
        for (int j = 0; j < q && tr_design_next < tr_design.cols(); ++j, ++tr_design_next, ++taken) {
          if (b + j < resumed) continue;
          BayesOptEvaluation e;
          e.x = to_box(tr_design.col(tr_design_next));
          e.iteration = b + j;
          points.push_back(e.x);
          pending.push_back(std::move(e));
        }
        record_all(pending, evaluate_all(objective, points, o.threads));
        b += taken - o.batch_size;  // the loop adds batch_size: the next batch starts after the design
        continue;
      }
    }
    const int m = b - first;  // points of the GP
    Mat X(d, m);
    for (int i = 0; i < m; ++i) X.col(i) = to_unit(result.history[static_cast<std::size_t>(first + i)].x);
    const Vec y = fit_targets(result.history, static_cast<std::size_t>(first), static_cast<std::size_t>(b),
                              o.transform, o.violation);
    bool refit = fitted_at < 0 || b - fitted_at >= o.refit_every;
    if (!refit) {
      for (int i = gp.size(); i < m && !refit; ++i) {
        if (o.refit_surprise > 0.0 && std::abs(gp.standardised_residual(X.col(i), y[i])) > o.refit_surprise) {
          refit = true;
          ++result.surprise_refits;
        } else {
          gp.add_point(X.col(i), y[i]);
        }
      }
      if (!refit) gp.set_targets(y);
    }
    if (refit) {
      const int fit_index = fits++;
      // A resumed batch: its first record holds the fitted hyperparameters, which give the same factor.
      const Vec& stored = b < resumed ? result.history[static_cast<std::size_t>(b)].hyperparameters : Vec();
      gp = GaussianProcess(d);
      if (stored.size() != 0) {
        gp.set_log_parameters(stored);
        gp.set_data(X, y);
      } else {
        gp.set_log_parameters(last_h.size() != 0 ? last_h : GaussianProcess::default_log_parameters(d));
        gp.set_data(X, y);
        Rng rng(iteration_seed(o.seed, static_cast<std::uint64_t>(b), kFit));
        fit_options.random_starts = fit_index % o.hyper_restart_every == 0 ? o.hyper_restarts : 0;
        gp.fit(fit_options, last_h, rng);
      }
      fitted_at = b;
      last_h = gp.log_parameters();
    }
    if (b + q <= resumed) continue;
    const Vec h = gp.log_parameters();
    const double fit_seconds = seconds_since(t_fit);

    // Incumbents for the perturbed polish starts: the best observed points.
    std::vector<int> order(static_cast<std::size_t>(m));
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int c) { return y[a] < y[c]; });
    const int n_inc = std::min(m, std::max(1, o.acquisition.perturbed_starts));
    // The trust region: a box around the run's best point, side tr_length·w_i with w_i = ℓ_i / geometric
    // mean of ℓ (longer along the directions the GP finds flat), clipped to the cube.
    Vec tr_lo, tr_hi, tr_center;
    if (tr) {
      tr_center = X.col(order[0]);
      const Vec ell = h.segment(1, d).array().exp();
      const Vec w = ell / std::exp(h.segment(1, d).mean());
      tr_lo = (tr_center - 0.5 * tr_length * w).cwiseMax(0.0);
      tr_hi = (tr_center + 0.5 * tr_length * w).cwiseMin(1.0);
    }
    Mat incumbents(d, n_inc);
    for (int j = 0; j < n_inc; ++j) incumbents.col(j) = X.col(order[static_cast<std::size_t>(j)]);

    Mat existing = X;
    std::optional<GaussianProcess> believer;
    std::vector<BayesOptEvaluation> pending;
    std::vector<Vec> points;
    for (int j = 0; j < q; ++j) {
      const int idx = b + j;
      const auto t_acq = Clock::now();
      Vec u;
      BayesOptEvaluation e;
      if (idx < resumed) {
        u = to_unit(result.history[static_cast<std::size_t>(idx)].x);
      } else {
        Rng rng(iteration_seed(o.seed, static_cast<std::uint64_t>(idx), kAcquisition));
        const ExpectedImprovement acq(believer ? *believer : gp, o.xi);
        const AcquisitionProposal p =
            (tr && o.tr_selection == BayesOptOptions::TrustRegionSelection::thompson)
                ? thompson_in_box(believer ? *believer : gp, tr_lo, tr_hi, tr_center, existing, rng,
                                  o.tr_candidates > 0 ? o.tr_candidates : std::min(5000, 100 * d),
                                  o.tr_features, o.acquisition.duplicate_tolerance, unit_violation)
            : tr ? maximize_acquisition_in_box(
                       acq, tr_lo, tr_hi, tr_center, existing, rng,
                       o.tr_candidates > 0 ? o.tr_candidates : std::min(5000, 100 * d),
                       o.acquisition.polish_evaluations, o.acquisition.duplicate_tolerance)
                 : maximize_acquisition(acq, existing, incumbents, rng, o.acquisition);
        e.x = to_box(p.x);
        e.iteration = idx;
        e.hyperparameters = h;
        e.log_ei = p.log_ei;
        e.replaced_duplicate = p.replaced_duplicate;
        e.fit_seconds = j == 0 ? fit_seconds : 0.0;
        e.refit = j == 0 && refit;
        u = to_unit(e.x);
      }
      existing.conservativeResize(Eigen::NoChange, existing.cols() + 1);
      existing.col(existing.cols() - 1) = u;
      // Kriging believer: the next proposal of the batch treats this one as observed at its mean (on
      // a copy: the model itself only ever holds observed points).
      if (j + 1 < q) {
        if (!believer) believer = gp;
        believer->add_point(u, believer->predict_raw_mean(u));
      }
      if (idx >= resumed) {
        e.acquisition_seconds = seconds_since(t_acq);
        points.push_back(e.x);
        pending.push_back(std::move(e));
      }
    }
    record_all(pending, evaluate_all(objective, points, o.threads));
  }
  result.fits = fits;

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
