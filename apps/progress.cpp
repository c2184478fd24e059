#include "progress.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "bomhe/solvers/filter/kalman.hpp"

namespace bomhe::cli {

namespace {
std::string duration(double seconds) {
  if (!std::isfinite(seconds)) return "?";
  char buf[32];
  if (seconds < 9.95)  // short runs: tenths, so a study of a second or two does not read "0 s"
    std::snprintf(buf, sizeof buf, "%.1f s", seconds);
  else if (seconds < 59.5)
    std::snprintf(buf, sizeof buf, "%.0f s", seconds);
  else if (seconds < 3600)
    std::snprintf(buf, sizeof buf, "%d min %02d s", static_cast<int>(seconds) / 60,
                  static_cast<int>(seconds) % 60);
  else
    std::snprintf(buf, sizeof buf, "%d h %02d min", static_cast<int>(seconds) / 3600,
                  static_cast<int>(seconds) % 3600 / 60);
  return buf;
}
}  // namespace

std::string objective_label(LearnObjective objective) {
  return objective == LearnObjective::mhe_cost ? "J(θ)" : "−log L";
}

Progress::Progress(int budget, int refine_budget, LearnObjective objective, std::FILE* stream,
                   LearnEta::Clock clock, double offset)
    : budget_(std::max(budget, 1)),
      refine_budget_(std::max(refine_budget, 0)),
      label_(objective_label(objective)),
      stream_(stream),
      tty_(::isatty(::fileno(stream)) == 1),
      every_(std::max(1, std::min(10, budget_ / 20))),
      offset_(offset),
      eta_(budget_, refine_budget_, std::move(clock)) {}

void Progress::update(const LearnEvaluation& e, double best) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (e.resumed)
    eta_.replayed(e.iteration, e.refinement);
  else
    // An infeasible θ (unstable A) is not evaluated: its ~0 s says nothing about the objective's cost.
    // Only refits are priced as fits (c·n^p); the appends between them stay in the iteration's time.
    eta_.observe(e.iteration, e.refinement, e.acquisition_seconds > 0.0,
                 e.feasible ? e.evaluation_seconds : std::nan(""), e.refit ? e.fit_seconds : 0.0);
  if (!header_) {
    header_ = true;
    std::fprintf(stream_, "learning: %d BO evaluations", budget_);
    if (refine_budget_ > 0) std::fprintf(stream_, " + at most %d refinement evaluations", refine_budget_);
    std::fprintf(stream_, ", objective %s\n", label_.c_str());
  }
  const int done = e.iteration + 1;  // evaluations finished, counting this one
  const double remaining = eta_.remaining();
  std::string eta;
  if (done >= budget_ + refine_budget_ || (done >= budget_ && refine_budget_ == 0)) {
    eta = "done";
  } else if (refine_budget_ > 0 && std::isfinite(eta_.remaining_bo())) {
    // The refinement's share is "?" until an objective evaluation has been timed.
    const double refine = eta_.remaining_refinement();
    eta = "ETA " + (done < budget_ ? duration(eta_.remaining_bo()) + " + " : std::string()) +
          (std::isfinite(refine) ? "≤ " + duration(refine) : std::string("?")) + " refinement";
  } else if (!std::isfinite(remaining)) {
    eta = "ETA ?";
  } else {
    eta = "ETA " + duration(remaining);
  }
  char line[240];
  const std::string elapsed = duration(eta_.elapsed());
  if (e.refinement) {
    std::snprintf(line, sizeof line, "refinement %d/≤%d  %s %-12.6g best %-12.6g  %s  (%s elapsed)",
                  done - budget_, refine_budget_, label_.c_str(), e.value + offset_, best + offset_,
                  eta.c_str(), elapsed.c_str());
  } else {
    std::snprintf(line, sizeof line, "iteration %d/%d  %s %-12.6g best %-12.6g  %s  (%s elapsed)", done,
                  budget_, label_.c_str(), e.value + offset_, best + offset_, eta.c_str(), elapsed.c_str());
  }
  if (tty_) {
    std::fprintf(stream_, "\r\033[K%s", line);
    open_line_ = true;
  } else if ((e.refinement ? (done - budget_) % 250 == 0
                           : (done == 1 || done % every_ == 0 || done == budget_)) ||
             eta_.elapsed() - last_line_ >= kQuietSeconds || (e.refinement && done - budget_ == 1)) {
    // A line every few evaluations, the first of the refinement, and at least one every
    // kQuietSeconds whatever the phase: a slow phase (d = 210: seconds per evaluation) is never silent.
    std::fprintf(stream_, "%s\n", line);
    last_line_ = eta_.elapsed();
  }
  std::fflush(stream_);
}

void Progress::finish() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (open_line_) std::fprintf(stream_, "\n");
  open_line_ = false;
  std::fflush(stream_);
}

namespace {
// Runs learner.learn with progress on stderr (none when quiet), closing the line before an error.
template <class Learner>
auto run_with_progress(Learner& learner, const Record& record, bool quiet, LearnObjective objective,
                       double offset) {
  Progress progress(learner.options().budget, learner.refinement_budget(), objective, stderr, {}, offset);
  if (!quiet)
    learner.on_progress([&progress](const LearnEvaluation& e, double best) { progress.update(e, best); });
  try {
    auto result = learner.learn(record);
    progress.finish();
    return result;
  } catch (...) {
    progress.finish();
    throw;
  }
}
}  // namespace

LearnResult learn_with_progress(BomheLearner& learner, const Record& record, bool quiet) {
  const LearnObjective objective = learner.options().objective;
  double offset = objective == LearnObjective::mhe_cost ? 0.0 : log_likelihood_constant(record.y);
  if (objective == LearnObjective::prediction_error || objective == LearnObjective::simulation) {
    // The error objectives' −log L adds N ny / 2 (engine/prediction_error.hpp, objective_constant).
    const auto observed = record.y.array().isFinite().colwise().any().count();
    offset += 0.5 * static_cast<double>(observed) * record.ny();
  }
  return run_with_progress(learner, record, quiet, objective, offset);
}

GreyBoxResult learn_with_progress(GreyBoxLearner& learner, const Record& record, bool quiet) {
  return run_with_progress(learner, record, quiet, LearnObjective::mhe_cost, 0.0);
}

}  // namespace bomhe::cli
