#include "trust_region.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "bomhe/solvers/bo/acquisition.hpp"
#include "bomhe/solvers/bo/initial_design.hpp"

namespace bomhe {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}

TrustRegion::TrustRegion(const BoRun& run) : length_(run.options().tr_length_init) {
  const BayesOptOptions& o = run.options();
  const int d = run.dimension();
  // TuRBO's max(4, d) suits budgets of thousands, not hundreds (bayesian_optimizer.hpp).
  failure_tolerance_ = o.tr_failure_tolerance > 0 ? o.tr_failure_tolerance
                                                  : std::max(3, (d / 4 + o.batch_size - 1) / o.batch_size);
}

void TrustRegion::observe(const BoRun& run, int n) {
  const BayesOptOptions& o = run.options();
  for (; observed_ < n; ++observed_) {
    const BayesOptEvaluation& e = run.history()[static_cast<std::size_t>(observed_)];
    if (observed_ < first_) continue;
    const double v = e.finite ? e.value : kInf;
    // A non-finite value with a constraint violation is judged by the violation while the run has no
    // finite value yet: getting closer to the feasible set is progress (on a box that is mostly
    // infeasible, the region would otherwise only ever shrink and restart).
    const double violation = e.finite || !o.violation ? kInf : o.violation(e.x);
    if (e.hyperparameters.size() != 0) {  // model-based: a success or a failure
      const bool better = std::isfinite(v)
                              ? !std::isfinite(best_) || v < best_ - 1e-3 * std::abs(best_)
                              : !std::isfinite(best_) && violation < best_violation_ * (1.0 - 1e-3);
      if (better) {
        ++success_;
        failure_ = 0;
      } else {
        ++failure_;
        success_ = 0;
      }
      if (success_ >= o.tr_success_tolerance) {
        length_ = std::min(2.0 * length_, o.tr_length_max);
        success_ = 0;
      } else if (failure_ >= failure_tolerance_) {
        length_ *= 0.5;
        failure_ = 0;
      }
    }
    best_ = std::min(best_, v);
    best_violation_ = std::min(best_violation_, violation);
  }
}

// Collapsed: a fresh design in the whole cube, a fresh GP.
void TrustRegion::restart(BoRun& run, int b) {
  const BayesOptOptions& o = run.options();
  const int d = run.dimension();
  ++restarts_;
  first_ = b;
  length_ = o.tr_length_init;
  success_ = failure_ = 0;
  best_ = best_violation_ = kInf;
  Rng rng(iteration_seed(o.seed, static_cast<std::uint64_t>(b), kDesignStream));
  design_ = latin_hypercube(std::min(std::max(10, d + 1), run.budget() - b), d, rng);
  design_next_ = 0;
  run.forget_model();
}

BoBatch TrustRegion::design_batch(const BoRun& run, int b, int q) {
  BoBatch batch;
  for (int j = 0; j < q && design_next_ < design_.cols(); ++j, ++design_next_, ++batch.size) {
    if (b + j < run.resumed()) continue;
    BayesOptEvaluation e;
    e.x = run.to_box(design_.col(design_next_));
    e.iteration = b + j;
    batch.proposals.push_back(std::move(e));
  }
  return batch;
}

BoBatch TrustRegion::propose(BoRun& run, int b, int q) {
  const auto since = std::chrono::steady_clock::now();
  const BayesOptOptions& o = run.options();
  const int d = run.dimension();
  if (length_ < o.tr_length_min) restart(run, b);
  if (design_next_ < design_.cols()) return design_batch(run, b, q);
  const BoModel model = run.fit(first_, b, since);
  if (b + q <= run.resumed()) return {q, {}};
  // The box around the run's best point, side length·w_i with w_i = ℓ_i / geometric mean of ℓ (longer
  // along the directions the GP finds flat), clipped to the cube.
  const Vec h = model.gp->log_parameters();
  const Vec center = model.X.col(model.order[0]);
  const Vec ell = h.segment(1, d).array().exp();
  const Vec w = ell / std::exp(h.segment(1, d).mean());
  const Vec lo = (center - 0.5 * length_ * w).cwiseMax(0.0);
  const Vec hi = (center + 0.5 * length_ * w).cwiseMin(1.0);
  const int candidates = o.tr_candidates > 0 ? o.tr_candidates : std::min(5000, 100 * d);
  // The known constraint on unit-cube points, as a violation (0: feasible): with o.violation the
  // region moves toward the feasible set while it has no feasible candidate.
  std::function<double(const Vec&)> unit_violation;
  if (o.known_feasible)
    unit_violation = [&](const Vec& u) {
      const Vec x = run.to_box(u);
      if (o.known_feasible(x)) return 0.0;
      const double v = o.violation ? o.violation(x) : 1.0;
      return v > 0.0 ? v : std::numeric_limits<double>::min();  // infeasible: never 0
    };
  const bool thompson = o.tr_selection == BayesOptOptions::TrustRegionSelection::thompson;
  return run.believer_batch(b, q, model, [&](const GaussianProcess& gp, const Mat& existing, Rng& rng) {
    if (thompson)
      return thompson_in_box(gp, lo, hi, center, existing, rng, candidates, o.tr_features,
                             o.acquisition.duplicate_tolerance, unit_violation);
    return maximize_acquisition_in_box(ExpectedImprovement(gp, o.xi), lo, hi, center, existing, rng,
                                       candidates, o.acquisition.polish_evaluations,
                                       o.acquisition.duplicate_tolerance);
  });
}

void TrustRegion::summarize(BayesOptResult& result) const {
  result.trust_region = true;
  result.trust_region_restarts = restarts_;
}

std::unique_ptr<BoStrategy> make_trust_region(const BoRun& run) { return std::make_unique<TrustRegion>(run); }

}  // namespace bomhe
