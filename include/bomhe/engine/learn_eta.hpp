#pragma once
// Remaining time of a learning run from measured iteration times (no guess from a rate constant).
//
// BO phase: the wall time of each model-based iteration (GP update or fit + acquisition + objective)
// grows with the number n of points the GP holds. The measured durations t_n of this process are fitted
// by least squares with t(n) = a + b·n² (a, b ≥ 0; the n² term is the O(n²) append, prediction and
// amortised refit cost), and the remaining BO time is Σ_{n = done}^{budget − 1} t(n). Design points
// (no model) cost their mean measured duration. Refinement: the remaining refinement evaluations times
// the mean measured refinement evaluation, or, before the first ones, the mean measured objective time
// of the BO phase; the refinement budget is an upper bound (the local search may stop earlier), so the
// refinement share of the ETA is one too.
//
// The clock is injectable (seconds, monotone) so the estimate can be tested deterministically.

#include <functional>
#include <vector>

namespace bomhe {

class LearnEta {
 public:
  using Clock = std::function<double()>;
  // bo_budget: BO evaluations (design included); refine_budget: at most this many refinement
  // evaluations (0: no refinement). clock: empty = std::chrono::steady_clock. Timing starts here.
  LearnEta(int bo_budget, int refine_budget, Clock clock = {});

  // An evaluation finished now. iteration: 0-based index in the run (BO iterations first);
  // model_based: a GP proposal (false for design points); objective_seconds: its objective's share.
  void observe(int iteration, bool refinement, bool model_based, double objective_seconds);
  // A record replayed from a checkpoint: counted as done, not timed (the clock restarts from now).
  void replayed(int iteration, bool refinement);

  int bo_budget() const { return bo_budget_; }
  int refine_budget() const { return refine_budget_; }
  double elapsed() const;
  // Seconds left in each phase; NaN until the first duration of this process is measured.
  double remaining_bo() const;
  double remaining_refinement() const;  // an upper bound (see above)
  double remaining() const { return remaining_bo() + remaining_refinement(); }
  // The fitted t(n) = a + b·n² (a = mean, b = 0 with fewer than three model-based iterations).
  double iteration_seconds(int n) const;

 private:
  Clock clock_;
  double start_, last_;
  int bo_budget_, refine_budget_;
  int bo_done_ = 0, refine_done_ = 0;
  std::vector<double> n_, t_;  // model-based iterations of this process: n and duration
  double design_sum_ = 0.0;
  int design_count_ = 0;
  double objective_sum_ = 0.0;
  int objective_count_ = 0;
  double refine_sum_ = 0.0;
  int refine_count_ = 0;
  double a_ = 0.0, b_ = 0.0;
};

}  // namespace bomhe
