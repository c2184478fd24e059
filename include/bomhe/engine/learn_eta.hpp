#pragma once
// Remaining time of a learning run from measured iteration times (no guess from a rate constant).
//
// BO phase: the wall time of each model-based iteration grows with the number n of points the GP
// holds, in two parts that grow differently. Without the hyperparameter fit (GP append, acquisition,
// objective) the measured durations are fitted by least squares with t(n) = a + b·n² (a, b ≥ 0). The
// fits come in bursts (every few points, some with random restarts) and cost about c·n^p each: p is
// 2.75 until four fits spanning a factor 2 in n give it by log-log least squares (clamped to [2, 3]),
// c is the mean of the measured t_i / n_i^p. The fits ahead are priced at the refit schedule's rate,
// one per refit_every points (BayesOptOptions::refit_every), not at the rate measured so far: the
// surprise refits cluster while the GP is young (in the leak study 9 of the first 11 model-based
// iterations and about half up to iteration 45 refit, then about one in nine), so an early measured rate
// overstates the rest of the run many times over (docs/performance.md). With refit_every = 0 the measured
// rate is used. The remaining BO time is Σ_{n = done}^{budget − 1} t(n) + rate · c·n^p. Until a model-based
// iteration has been timed the BO part is unknown (NaN): the design points' durations say nothing about the
// model's. Refinement: the remaining refinement evaluations times the mean measured refinement evaluation,
// or, before the first ones, the mean measured objective time of the BO phase; the refinement budget is an
// upper bound (the local search may stop earlier), so the refinement share of the ETA is one too.
//
// The clock is injectable (seconds, monotone) so the estimate can be tested deterministically.

#include <functional>
#include <vector>

#include "bomhe/solvers/bo/bayesian_optimizer.hpp"

namespace bomhe {

class LearnEta {
 public:
  using Clock = std::function<double()>;
  // bo_budget: BO evaluations (design included); refine_budget: at most this many refinement
  // evaluations (0: no refinement). clock: empty = std::chrono::steady_clock. Timing starts here.
  // refit_every: the BO's hyperparameter refit schedule (0: price the fits at their measured rate).
  LearnEta(int bo_budget, int refine_budget, Clock clock = {},
           int refit_every = BayesOptOptions{}.refit_every);  // the learners use the BO's default

  // An evaluation finished now. iteration: 0-based index in the run (BO iterations first);
  // model_based: a GP proposal (false for design points); objective_seconds: its objective's share;
  // fit_seconds: the hyperparameter fit this iteration ran (0: none).
  void observe(int iteration, bool refinement, bool model_based, double objective_seconds,
               double fit_seconds = 0.0);
  // A record replayed from a checkpoint: counted as done, not timed (the clock restarts from now).
  void replayed(int iteration, bool refinement);

  int bo_budget() const { return bo_budget_; }
  int refine_budget() const { return refine_budget_; }
  double elapsed() const;
  // Seconds left in each phase; NaN until the first duration of this process is measured.
  double remaining_bo() const;
  double remaining_refinement() const;  // an upper bound (see above)
  double remaining() const { return remaining_bo() + remaining_refinement(); }
  // The fitted t(n) = a + b·n² (a = mean, b = 0 with fewer than three model-based iterations),
  // without the hyperparameter fits; fit_seconds(n) = c·n^p is one fit at n, fits_per_iteration() the
  // rate the remaining fits are priced at (1 / refit_every, or the measured rate).
  double iteration_seconds(int n) const;
  double fit_seconds(int n) const;
  double fits_per_iteration() const;

 private:
  Clock clock_;
  double start_, last_;
  int bo_budget_, refine_budget_, refit_every_;
  int bo_done_ = 0, refine_done_ = 0;
  std::vector<double> n_, t_;  // model-based iterations of this process: n and duration
  double objective_sum_ = 0.0;
  int objective_count_ = 0;
  double refine_sum_ = 0.0;
  int refine_count_ = 0;
  double a_ = 0.0, b_ = 0.0;
  void fit_cost_model();
  std::vector<double> fit_n_, fit_t_;  // hyperparameter fits of this process: n and duration
  double fit_c_ = 0.0, fit_p_ = 3.0;
};

}  // namespace bomhe
