#include "bomhe/solvers/bo/bo_strategy.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "bomhe/solvers/bo/initial_design.hpp"
#include "global_ei.hpp"
#include "trust_region.hpp"

namespace bomhe {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The strategies BayesOptOptions::strategy can name. A new strategy: one line here.
std::vector<BoStrategyEntry>& registry() {
  static std::vector<BoStrategyEntry> entries = {
      {"global", make_global_ei},           // the paper's GP-EI loop on the whole box (global_ei.hpp)
      {"trust-region", make_trust_region},  // TuRBO-1 with Thompson sampling (trust_region.hpp)
  };
  return entries;
}

// GP targets from the recorded values: non-finite values capped at the worst finite one
// (docs/conventions.md), plus the scaled violation when the options give one, then the optional log
// transform. Records [first, n).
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

}  // namespace

Mat BoModel::best_points(int k) const {
  Mat points(X.rows(), k);
  for (int j = 0; j < k; ++j) points.col(j) = X.col(order[static_cast<std::size_t>(j)]);
  return points;
}

BoRun::BoRun(const BayesOptOptions& options, const Vec& lo, const Vec& hi,
             const std::vector<BayesOptEvaluation>& resume)
    : options_(options), lo_(lo), hi_(hi), width_(hi - lo), gp_(static_cast<int>(lo.size())) {
  const int d = dimension();
  if (static_cast<int>(resume.size()) > options.budget)
    throw InvalidInput("BayesianOptimizer::minimize: resume holds " + std::to_string(resume.size()) +
                       " evaluations, more than the budget " + std::to_string(options.budget));
  history_.reserve(static_cast<std::size_t>(options.budget));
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
    history_.push_back(std::move(e));
  }
  resumed_ = static_cast<int>(resume.size());
  const int n_user = static_cast<int>(options.initial_design.size());
  const int n0 =
      options.initial_points > 0 ? options.initial_points : (n_user > 0 ? n_user : std::max(10, d + 1));
  design_size_ = std::min(n0, options.budget);
  fit_options_ = options.gp_fit;
  fit_options_.random_starts = options.hyper_restarts;
}

std::vector<BayesOptEvaluation> BoRun::initial_design() const {
  const int d = dimension(), n0 = design_size_;
  const int n_user = static_cast<int>(options_.initial_design.size());
  Mat design(d, n0);
  if (n_user > 0) design.leftCols(n_user) = scale_to_unit_cube(options_.initial_design, lo_, hi_);
  if (n0 > n_user) {
    Rng rng(iteration_seed(options_.seed, 0, kDesignStream));
    design.rightCols(n0 - n_user) = latin_hypercube(n0 - n_user, d, rng);
  }
  std::vector<BayesOptEvaluation> points;
  for (int i = resumed_; i < n0; ++i) {
    BayesOptEvaluation e;
    e.x = n_user > i ? options_.initial_design[static_cast<std::size_t>(i)] : to_box(design.col(i));
    e.iteration = i;
    points.push_back(std::move(e));
  }
  return points;
}

// Refit schedule (a deterministic function of the history, so a resumed run replays it exactly): the
// hyperparameters are refitted (warm-started from the previous fit) at the first model-based batch,
// once refit_every points were added since the last fit, and as soon as a new point is a surprise
// (|standardised predictive residual| > refit_surprise under the model that proposed it). Between fits
// the points are appended to the Cholesky factor (O(n²)) and the targets re-solved.
BoModel BoRun::fit(int first, int b, Clock::time_point since) {
  const BayesOptOptions& o = options_;
  const int d = dimension(), m = b - first;
  BoModel model;
  model.X.resize(d, m);
  for (int i = 0; i < m; ++i) model.X.col(i) = to_unit(history_[static_cast<std::size_t>(first + i)].x);
  model.y = fit_targets(history_, static_cast<std::size_t>(first), static_cast<std::size_t>(b), o.transform,
                        o.violation);
  const Mat& X = model.X;
  const Vec& y = model.y;
  bool refit = fitted_at_ < 0 || b - fitted_at_ >= o.refit_every;
  if (!refit) {
    for (int i = gp_.size(); i < m && !refit; ++i) {
      if (o.refit_surprise > 0.0 && std::abs(gp_.standardised_residual(X.col(i), y[i])) > o.refit_surprise) {
        refit = true;
        ++surprise_refits_;
      } else {
        gp_.add_point(X.col(i), y[i]);
      }
    }
    if (!refit) gp_.set_targets(y);
  }
  if (refit) {
    const int fit_index = fits_++;
    // A resumed batch: its first record holds the fitted hyperparameters, which give the same factor.
    const Vec& stored = b < resumed_ ? history_[static_cast<std::size_t>(b)].hyperparameters : Vec();
    gp_ = GaussianProcess(d);
    if (stored.size() != 0) {
      gp_.set_log_parameters(stored);
      gp_.set_data(X, y);
    } else {
      gp_.set_log_parameters(last_h_.size() != 0 ? last_h_ : GaussianProcess::default_log_parameters(d));
      gp_.set_data(X, y);
      Rng rng(iteration_seed(o.seed, static_cast<std::uint64_t>(b), kFitStream));
      fit_options_.random_starts = fit_index % o.hyper_restart_every == 0 ? o.hyper_restarts : 0;
      gp_.fit(fit_options_, last_h_, rng);
    }
    fitted_at_ = b;
    last_h_ = gp_.log_parameters();
  }
  model.gp = &gp_;
  model.refit = refit;
  model.order.resize(static_cast<std::size_t>(m));
  std::iota(model.order.begin(), model.order.end(), 0);
  std::stable_sort(model.order.begin(), model.order.end(), [&](int a, int c) { return y[a] < y[c]; });
  model.fit_seconds = seconds_since(since);
  return model;
}

void BoRun::forget_model() {
  fitted_at_ = -1;
  last_h_.resize(0);
}

BoBatch BoRun::believer_batch(int b, int q, const BoModel& model, const Rule& rule) const {
  BoBatch batch;
  batch.size = q;
  const Vec h = model.gp->log_parameters();
  Mat existing = model.X;
  std::optional<GaussianProcess> believer;
  for (int j = 0; j < q; ++j) {
    const int idx = b + j;
    const auto t_acq = Clock::now();
    Vec u;
    BayesOptEvaluation e;
    if (idx < resumed_) {
      u = to_unit(history_[static_cast<std::size_t>(idx)].x);
    } else {
      Rng rng(iteration_seed(options_.seed, static_cast<std::uint64_t>(idx), kAcquisitionStream));
      const AcquisitionProposal p = rule(believer ? *believer : *model.gp, existing, rng);
      e.x = to_box(p.x);
      e.iteration = idx;
      e.hyperparameters = h;
      e.log_ei = p.log_ei;
      e.replaced_duplicate = p.replaced_duplicate;
      e.fit_seconds = j == 0 ? model.fit_seconds : 0.0;
      e.refit = j == 0 && model.refit;
      u = to_unit(e.x);
    }
    existing.conservativeResize(Eigen::NoChange, existing.cols() + 1);
    existing.col(existing.cols() - 1) = u;
    // Kriging believer: the next proposal of the batch treats this one as observed at its mean (on a
    // copy: the model itself only ever holds observed points).
    if (j + 1 < q) {
      if (!believer) believer = *model.gp;
      believer->add_point(u, believer->predict_raw_mean(u));
    }
    if (idx >= resumed_) {
      e.acquisition_seconds = seconds_since(t_acq);
      batch.proposals.push_back(std::move(e));
    }
  }
  return batch;
}

void register_bo_strategy(BoStrategyEntry entry) {
  if (entry.name == "automatic" || !entry.make)
    throw InvalidInput("register_bo_strategy: \"" + entry.name +
                       "\" needs a factory and a name other than \"automatic\"");
  for (const BoStrategyEntry& e : registry())
    if (e.name == entry.name)
      throw InvalidInput("register_bo_strategy: \"" + entry.name + "\" is registered already");
  registry().push_back(std::move(entry));
}

std::vector<std::string> bo_strategy_names() {
  std::vector<std::string> names = {"automatic"};
  for (const BoStrategyEntry& e : registry()) names.push_back(e.name);
  return names;
}

std::string bo_strategy_name(const BayesOptOptions& o, int d) {
  if (o.strategy != "automatic") return o.strategy;
  return d > o.trust_region_threshold ? "trust-region" : "global";
}

std::unique_ptr<BoStrategy> make_bo_strategy(const std::string& name, const BoRun& run) {
  for (const BoStrategyEntry& e : registry())
    if (e.name == name) return e.make(run);
  throw InvalidInput("BayesOptOptions.strategy: no strategy \"" + name + "\" is registered");
}

}  // namespace bomhe
