#include "bomhe/solvers/bo/acquisition_optimizer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlopt.hpp>
#include <numeric>
#include <string>
#include <vector>

namespace bomhe {

namespace {

// DIRECT and LBFGS need finite values; log EI is −inf only where σ = 0.
constexpr double kWorst = 1e300;

struct Candidate {
  double f;  // −log EI (minimised)
  Vec x;
};

struct SearchState {
  const ExpectedImprovement* acq;
  std::vector<Candidate>* candidates;
  Vec x, grad;
  int evaluations = 0;
};

double negative_log_ei(const std::vector<double>& x, std::vector<double>& grad, void* data) {
  auto* s = static_cast<SearchState*>(data);
  for (std::size_t i = 0; i < x.size(); ++i) s->x[static_cast<Eigen::Index>(i)] = x[i];
  const bool want_grad = !grad.empty();
  const double v = s->acq->log_value(s->x, want_grad ? &s->grad : nullptr);
  ++s->evaluations;
  const double f = std::isfinite(v) ? -v : kWorst;
  s->candidates->push_back({f, s->x});
  if (want_grad)
    for (std::size_t i = 0; i < grad.size(); ++i)
      grad[i] = std::isfinite(v) ? -s->grad[static_cast<Eigen::Index>(i)] : 0.0;
  return f;
}

// A trust-region candidate (TuRBO): the centre with each coordinate resampled uniformly in [lo, hi]
// with probability min(1, 20/d), at least one coordinate.
Vec perturbed_centre(const Vec& center, const Vec& lo, const Vec& hi, Rng& rng) {
  const int d = static_cast<int>(center.size());
  const double p = std::min(1.0, 20.0 / d);
  Vec x = center;
  bool any = false;
  for (int i = 0; i < d; ++i)
    if (rng.uniform() < p) {
      x[i] = rng.uniform(lo[i], hi[i]);
      any = true;
    }
  if (!any) {
    const int i = std::min(d - 1, static_cast<int>(rng.uniform() * d));
    x[i] = rng.uniform(lo[i], hi[i]);
  }
  return x;
}

void run(nlopt::opt& opt, const Vec& start) {
  std::vector<double> x(start.data(), start.data() + start.size());
  double f = 0.0;
  try {
    opt.optimize(x, f);
  } catch (const std::exception&) {
    // Round-off limits and the like: every point evaluated is already among the candidates.
  }
}

}  // namespace

bool is_near_duplicate(const Vec& x, const Mat& points, double tolerance) {
  for (Eigen::Index j = 0; j < points.cols(); ++j)
    if ((points.col(j) - x).squaredNorm() < tolerance * tolerance) return true;
  return false;
}

AcquisitionProposal maximize_acquisition_in_box(const ExpectedImprovement& acq, const Vec& lo, const Vec& hi,
                                                const Vec& center, const Mat& existing, Rng& rng,
                                                int candidates, int polish_evaluations,
                                                double duplicate_tolerance) {
  const int d = acq.dim();
  if (lo.size() != d || hi.size() != d || center.size() != d || (existing.cols() > 0 && existing.rows() != d))
    throw InvalidInput("maximize_acquisition_in_box: box, centre and points must have d = " +
                       std::to_string(d) + " entries");
  if (candidates < 1 || polish_evaluations < 1 || !(duplicate_tolerance >= 0.0))
    throw InvalidInput("maximize_acquisition_in_box: candidates and polish evaluations must be >= 1");
  for (int i = 0; i < d; ++i)
    if (!(0.0 <= lo[i] && lo[i] <= center[i] && center[i] <= hi[i] && hi[i] <= 1.0))
      throw InvalidInput("maximize_acquisition_in_box: need 0 <= lo <= center <= hi <= 1");
  std::vector<Candidate> all;
  all.reserve(static_cast<std::size_t>(candidates + polish_evaluations + 1));
  SearchState state{&acq, &all, Vec(d), Vec(d), 0};
  std::vector<double> unused;
  for (int c = 0; c < candidates; ++c) {
    const Vec x = perturbed_centre(center, lo, hi, rng);
    negative_log_ei(std::vector<double>(x.data(), x.data() + d), unused, &state);
  }
  // Polish starts: the three best candidates and two small perturbations of the centre (the local
  // exploitation move: the incumbent's neighbourhood is where EI is usually largest).
  std::vector<std::size_t> order(all.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return all[a].f < all[b].f; });
  std::vector<Vec> starts;
  for (std::size_t k = 0; k < order.size() && starts.size() < 3; ++k)
    if (all[order[k]].f < kWorst) starts.push_back(all[order[k]].x);
  for (int k = 0; k < 2; ++k) {
    Vec x = center;
    for (int i = 0; i < d; ++i) x[i] = std::clamp(x[i] + 0.02 * (hi[i] - lo[i]) * rng.normal(), lo[i], hi[i]);
    starts.push_back(x);
  }
  nlopt::opt lbfgs(nlopt::LD_LBFGS, static_cast<unsigned>(d));
  lbfgs.set_lower_bounds(std::vector<double>(lo.data(), lo.data() + d));
  lbfgs.set_upper_bounds(std::vector<double>(hi.data(), hi.data() + d));
  lbfgs.set_min_objective(negative_log_ei, &state);
  lbfgs.set_maxeval(polish_evaluations);
  lbfgs.set_ftol_rel(1e-10);
  lbfgs.set_xtol_rel(1e-8);
  for (const Vec& s : starts) run(lbfgs, s);
  AcquisitionProposal out;
  out.evaluations = state.evaluations;
  const Candidate* best = nullptr;
  for (const Candidate& c : all)
    if ((best == nullptr || c.f < best->f) && !is_near_duplicate(c.x, existing, duplicate_tolerance))
      best = &c;
  if (best != nullptr) {
    out.x = best->x;
    out.log_ei = best->f >= kWorst ? -std::numeric_limits<double>::infinity() : -best->f;
    return out;
  }
  out.replaced_duplicate = true;
  out.x.resize(d);
  do {
    for (int i = 0; i < d; ++i) out.x[i] = rng.uniform(lo[i], hi[i]);
  } while (is_near_duplicate(out.x, existing, duplicate_tolerance) && duplicate_tolerance > 0.0);
  out.log_ei = acq.log_value(out.x);
  ++out.evaluations;
  return out;
}

AcquisitionProposal thompson_in_box(const GaussianProcess& gp, const Vec& lo, const Vec& hi,
                                    const Vec& center, const Mat& existing, Rng& rng, int candidates,
                                    int features, double duplicate_tolerance,
                                    const std::function<double(const Vec&)>& violation) {
  const int d = gp.dim();
  if (lo.size() != d || hi.size() != d || center.size() != d || (existing.cols() > 0 && existing.rows() != d))
    throw InvalidInput("thompson_in_box: box, centre and points must have d = " + std::to_string(d) +
                       " entries");
  if (candidates < 1 || features < 1 || gp.size() < 1)
    throw InvalidInput("thompson_in_box: need candidates, features and data");
  Mat C(d, candidates);
  for (int c = 0; c < candidates; ++c) C.col(c) = perturbed_centre(center, lo, hi, rng);
  const Vec f = posterior_sample(gp, C, rng, features);
  // Candidates by increasing sample value: the first that is no duplicate and feasible; when the
  // constraint is known and no candidate satisfies it, the one of least violation (ties: the smaller
  // sample value, the order of the scan).
  std::vector<int> order(static_cast<std::size_t>(candidates));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return f[a] < f[b]; });
  int best = -1, least_violating = -1;
  double least_violation = std::numeric_limits<double>::infinity();
  for (int c : order) {
    if (is_near_duplicate(C.col(c), existing, duplicate_tolerance)) continue;
    const double v = violation ? violation(C.col(c)) : 0.0;
    if (!(v > 0.0)) {
      best = c;
      break;
    }
    if (least_violating < 0 || v < least_violation) {
      least_violating = c;
      least_violation = v;
    }
  }
  if (best < 0) best = least_violating;
  AcquisitionProposal out;
  out.evaluations = candidates;
  if (best < 0) {
    out.replaced_duplicate = true;
    out.x.resize(d);
    do {
      for (int i = 0; i < d; ++i) out.x[i] = rng.uniform(lo[i], hi[i]);
    } while (is_near_duplicate(out.x, existing, duplicate_tolerance) && duplicate_tolerance > 0.0);
  } else {
    out.x = C.col(best);
  }
  out.log_ei = ExpectedImprovement(gp, 0.0).log_value(out.x);
  return out;
}

AcquisitionProposal maximize_acquisition(const ExpectedImprovement& acq, const Mat& existing,
                                         const Mat& incumbents, Rng& rng,
                                         const AcquisitionOptimizerOptions& options) {
  const int d = acq.dim();
  if (existing.rows() != d && existing.cols() > 0)
    throw InvalidInput("maximize_acquisition: existing points must have d = " + std::to_string(d) + " rows");
  if (incumbents.rows() != d && incumbents.cols() > 0)
    throw InvalidInput("maximize_acquisition: incumbents must have d = " + std::to_string(d) + " rows");
  if (options.polish_starts < 0 || options.perturbed_starts < 0 || options.polish_evaluations < 1 ||
      !(options.duplicate_tolerance >= 0.0) || !(options.perturbation >= 0.0) ||
      !(options.start_separation >= 0.0))
    throw InvalidInput("AcquisitionOptimizerOptions: counts and tolerances must be non-negative");
  const int direct_budget = options.direct_evaluations > 0 ? options.direct_evaluations : 100 + 100 * d;

  std::vector<Candidate> candidates;
  candidates.reserve(static_cast<std::size_t>(
      direct_budget + (options.polish_starts + options.perturbed_starts) * options.polish_evaluations + 8));
  SearchState state{&acq, &candidates, Vec(d), Vec(d), 0};
  const std::vector<double> zeros(static_cast<std::size_t>(d), 0.0), ones(static_cast<std::size_t>(d), 1.0);

  // Global phase: DIRECT-L (deterministic) from the cube's centre.
  nlopt::opt direct(nlopt::GN_DIRECT_L, static_cast<unsigned>(d));
  direct.set_lower_bounds(zeros);
  direct.set_upper_bounds(ones);
  direct.set_min_objective(negative_log_ei, &state);
  direct.set_maxeval(direct_budget);
  run(direct, Vec::Constant(d, 0.5));

  // Local phase: the best few distinct DIRECT points, plus perturbed incumbents.
  std::vector<std::size_t> order(candidates.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return candidates[a].f < candidates[b].f; });
  std::vector<Vec> starts;
  for (std::size_t idx : order) {
    if (static_cast<int>(starts.size()) >= options.polish_starts) break;
    const Vec& x = candidates[idx].x;
    bool distinct = true;
    for (const Vec& s : starts) distinct = distinct && (s - x).norm() > options.start_separation;
    if (distinct) starts.push_back(x);
  }
  for (int k = 0; k < options.perturbed_starts && incumbents.cols() > 0; ++k) {
    Vec x = incumbents.col(k % incumbents.cols());
    for (int i = 0; i < d; ++i) x[i] = std::clamp(x[i] + options.perturbation * rng.normal(), 0.0, 1.0);
    starts.push_back(x);
  }
  nlopt::opt lbfgs(nlopt::LD_LBFGS, static_cast<unsigned>(d));
  lbfgs.set_lower_bounds(zeros);
  lbfgs.set_upper_bounds(ones);
  lbfgs.set_min_objective(negative_log_ei, &state);
  lbfgs.set_maxeval(options.polish_evaluations);
  lbfgs.set_ftol_rel(1e-10);
  lbfgs.set_xtol_rel(1e-8);
  for (const Vec& s : starts) run(lbfgs, s);

  // The best candidate that does not duplicate an existing point (ties keep evaluation order).
  AcquisitionProposal out;
  out.evaluations = state.evaluations;
  const Candidate* best = nullptr;
  const Candidate* best_any = nullptr;
  for (const Candidate& c : candidates) {
    if (best_any == nullptr || c.f < best_any->f) best_any = &c;
    if ((best == nullptr || c.f < best->f) && !is_near_duplicate(c.x, existing, options.duplicate_tolerance))
      best = &c;
  }
  out.replaced_duplicate = best_any != nullptr && best != best_any;
  if (best != nullptr) {
    out.x = best->x;
    out.log_ei = best->f >= kWorst ? -std::numeric_limits<double>::infinity() : -best->f;
    return out;
  }
  out.replaced_duplicate = true;
  out.x.resize(d);
  do {
    for (int i = 0; i < d; ++i) out.x[i] = rng.uniform();
  } while (is_near_duplicate(out.x, existing, options.duplicate_tolerance));
  out.log_ei = acq.log_value(out.x);
  ++out.evaluations;
  return out;
}

}  // namespace bomhe
