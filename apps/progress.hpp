#pragma once
// Learner progress on stderr: one updating line (iteration, value, best, ETA) on a terminal, otherwise
// a plain line every few evaluations so that logs stay readable — and at least every 5 s, in the BO
// phase as in the refinement, so that a slow run always shows where its time goes. The objective is named as
// it is
// ("J(θ)" for the MHE cost, "−log L" for the likelihood objective); the ETA comes from the measured
// iteration times (bomhe/engine/learn_eta.hpp) and covers the BO phase and the refinement (whose
// budget is an upper bound: "≤").

#include <cstdio>
#include <mutex>
#include <string>

#include "bomhe/engine/bomhe_learner.hpp"
#include "bomhe/engine/grey_box_learner.hpp"
#include "bomhe/engine/learn_eta.hpp"

namespace bomhe::cli {

// "J(θ)" or "−log L": how progress lines, reports and figures name the learner's objective value.
std::string objective_label(LearnObjective objective);

class Progress {
 public:
  // budget: the BO evaluations; refine_budget: at most this many refinement evaluations (0: none).
  // offset is added to the values shown (LearnResult::objective_constant: −log L with ½ log 2π).
  Progress(int budget, int refine_budget, LearnObjective objective, std::FILE* stream,
           LearnEta::Clock clock = {}, double offset = 0.0);
  // Thread-safe: the learner may report from its evaluation threads.
  void update(const LearnEvaluation& evaluation, double best);
  void finish();
  const LearnEta& eta() const { return eta_; }

 private:
  int budget_, refine_budget_;
  std::string label_;
  std::FILE* stream_;
  bool tty_;
  int every_;
  double offset_;
  bool open_line_ = false;
  bool header_ = false;
  double last_line_ = 0.0;  // elapsed seconds at the last line written (not a terminal)
  static constexpr double kQuietSeconds = 5.0;
  LearnEta eta_;
  std::mutex mutex_;
};

// Runs the learner with progress on stderr (none when quiet); the progress line is closed before
// an error propagates, so the error message starts on a line of its own.
LearnResult learn_with_progress(BomheLearner& learner, const Record& record, bool quiet);
GreyBoxResult learn_with_progress(GreyBoxLearner& learner, const Record& record, bool quiet);

}  // namespace bomhe::cli
