#include "bomhe/engine/learn_eta.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace bomhe {

namespace {
const double kNaN = std::numeric_limits<double>::quiet_NaN();
}

LearnEta::LearnEta(int bo_budget, int refine_budget, Clock clock, int refit_every)
    : clock_(clock ? std::move(clock) : Clock([] {
        return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
      })),
      start_(clock_()),
      last_(start_),
      bo_budget_(std::max(bo_budget, 0)),
      refine_budget_(std::max(refine_budget, 0)),
      refit_every_(std::max(refit_every, 0)) {}

double LearnEta::elapsed() const { return clock_() - start_; }

void LearnEta::observe(int iteration, bool refinement, bool model_based, double objective_seconds,
                       double fit_seconds) {
  const double now = clock_();
  double dt = std::max(0.0, now - last_);
  last_ = now;
  if (refinement) {
    refine_done_ = std::max(refine_done_, iteration + 1 - bo_budget_);
    refine_sum_ += dt;
    ++refine_count_;
    return;
  }
  bo_done_ = std::max(bo_done_, iteration + 1);
  if (std::isfinite(objective_seconds) && objective_seconds >= 0.0) {
    objective_sum_ += objective_seconds;
    ++objective_count_;
  }
  if (!model_based) return;
  if (std::isfinite(fit_seconds) && fit_seconds > 0.0 && iteration > 0) {
    fit_seconds = std::min(fit_seconds, dt);
    dt -= fit_seconds;
    fit_n_.push_back(iteration);
    fit_t_.push_back(fit_seconds);
    fit_cost_model();
  }
  n_.push_back(iteration);
  t_.push_back(dt);
  // Least squares for t = a + b n² (closed form in the two unknowns), with a, b ≥ 0.
  const std::size_t m = n_.size();
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < m; ++i) {
    const double x = n_[i] * n_[i];
    sx += x;
    sy += t_[i];
    sxx += x * x;
    sxy += x * t_[i];
  }
  const double mean_t = sy / static_cast<double>(m);
  const double det = static_cast<double>(m) * sxx - sx * sx;
  if (m < 3 || !(det > 1e-12 * sxx * static_cast<double>(m))) {
    a_ = mean_t;
    b_ = 0.0;
    return;
  }
  b_ = (static_cast<double>(m) * sxy - sx * sy) / det;
  a_ = (sy - b_ * sx) / static_cast<double>(m);
  if (b_ < 0.0) {  // times do not grow (yet): the mean
    a_ = mean_t;
    b_ = 0.0;
  } else if (a_ < 0.0) {  // through the origin: t = b n²
    a_ = 0.0;
    b_ = sxy / sxx;
  }
}

void LearnEta::replayed(int iteration, bool refinement) {
  last_ = clock_();
  if (refinement)
    refine_done_ = std::max(refine_done_, iteration + 1 - bo_budget_);
  else
    bo_done_ = std::max(bo_done_, iteration + 1);
}

void LearnEta::fit_cost_model() {
  // Exponent: 2.75 (an n³ factorisation with overheads) until four fits spanning a factor 2 in n are
  // measured, then log t = log c + p log n by least squares, p within [2, 3]. (The leak study's fits
  // at n = 10–200 grow as about n², so the prior is an upper bound there; the early surprise refits
  // at n = 10–20 already give the measured exponent at iteration 20.)
  const std::size_t m = fit_n_.size();
  double sx = 0, sy = 0, sxx = 0, sxy = 0, lo = fit_n_[0], hi = fit_n_[0];
  for (std::size_t i = 0; i < m; ++i) {
    const double x = std::log(fit_n_[i]), y = std::log(std::max(fit_t_[i], 1e-12));
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
    lo = std::min(lo, fit_n_[i]);
    hi = std::max(hi, fit_n_[i]);
  }
  const double dm = static_cast<double>(m);
  const double det = dm * sxx - sx * sx;
  fit_p_ = 2.75;
  if (m >= 4 && hi >= 2.0 * lo && det > 1e-12) fit_p_ = std::clamp((dm * sxy - sx * sy) / det, 2.0, 3.0);
  // Scale: the mean of t_i / n_i^p, every fit weighted alike (a schedule of cheap warm fits and dear
  // restarted ones then averages to its mix, whatever n the dear ones happened at).
  double sum = 0.0;
  for (std::size_t i = 0; i < m; ++i) sum += fit_t_[i] / std::pow(fit_n_[i], fit_p_);
  fit_c_ = sum / dm;
}

double LearnEta::iteration_seconds(int n) const {
  return a_ + b_ * static_cast<double>(n) * static_cast<double>(n);
}

double LearnEta::fit_seconds(int n) const { return fit_c_ * std::pow(static_cast<double>(n), fit_p_); }

double LearnEta::fits_per_iteration() const {
  if (n_.empty()) return 0.0;
  if (refit_every_ > 0) return 1.0 / refit_every_;
  return static_cast<double>(fit_n_.size()) / static_cast<double>(n_.size());
}

double LearnEta::remaining_bo() const {
  if (bo_done_ >= bo_budget_) return 0.0;
  if (n_.empty()) {
    // Still in the initial design (or resumed into it): no model-based iteration timed yet.
    return kNaN;
  }
  const double rate = fits_per_iteration();
  double s = 0.0;
  for (int n = bo_done_; n < bo_budget_; ++n) s += iteration_seconds(n) + rate * fit_seconds(n);
  return s;
}

double LearnEta::remaining_refinement() const {
  if (refine_budget_ == 0) return 0.0;
  const int left = std::max(0, refine_budget_ - refine_done_);
  if (refine_count_ > 0) return refine_sum_ / refine_count_ * left;
  if (objective_count_ > 0) return objective_sum_ / objective_count_ * left;
  return kNaN;
}

}  // namespace bomhe
