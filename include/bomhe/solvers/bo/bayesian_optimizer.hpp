#pragma once
// Bayesian optimisation of a black-box objective on a box (docs/gaussian-process.md): a seeded
// Latin-hypercube (or user) initial design, then batches of proposals from a strategy (bo_strategy.hpp):
// by default a trust region with Thompson sampling (TuRBO-1, trust_region.hpp), or the paper's loop, GP
// (SE-ARD, standardised targets) + expected improvement maximised by DIRECT-L and an LBFGS polish on the
// whole box ("global", global_ei.hpp). Each batch is evaluated through an Executor (executor.hpp).
//
// Determinism and resume: every random draw of iteration i comes from an Rng seeded from (seed, i), and
// the only state carried between iterations — the GP hyperparameters used as the next fit's warm start —
// is stored in each evaluation record. A run resumed from the first k records of another run with the
// same options therefore continues with exactly the same sequence (bitwise, same binary), provided the
// records are restored exactly (θ, value and hyperparameters at full double precision). The sequence
// depends on batch_size, never on where or how concurrently the evaluations run.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "bomhe/models/types.hpp"
#include "bomhe/solvers/bo/acquisition_optimizer.hpp"
#include "bomhe/solvers/bo/executor.hpp"
#include "bomhe/solvers/bo/gaussian_process.hpp"

namespace bomhe {

struct BayesOptOptions {
  int budget = 200;                 // total objective evaluations, initial design included
  int initial_points = -1;          // −1: max(10, d+1), or the size of initial_design when that is given
  std::vector<Vec> initial_design;  // user θ in original units (first points of the design; LHS fills up)
  double xi = 0.01;                 // EI exploration margin, standardised units
  enum class Transform {
    none,
    log
  } transform = Transform::none;  // log: log J if all J > 0, else log(J − J_min + ε)
  std::uint64_t seed = 1;
  int hyper_restarts = 3;       // random hyperparameter starts besides the warm start, on restart fits
  int hyper_restart_every = 3;  // fits 0, k, 2k, … use the random starts; the others only the warm start
                                // (it converges in a few evaluations; the random starts dominate the cost)
  // Refit schedule: the hyperparameters are fitted (warm start) at the first BO iteration, then once
  // refit_every points were added since the last fit, or earlier when a new point's standardised
  // predictive residual |y − μ| / √(σ² + σ_n²) under the current model exceeds refit_surprise (0: never).
  // Between fits each point is appended to the Cholesky factor (O(n²)). refit_every = 1 refits at every
  // iteration (the schedule before this option).
  int refit_every = 10;
  double refit_surprise = 4.0;
  // Many free parameters: a trust-region BO, TuRBO-1 (Eriksson et al., NeurIPS 2019). The GP holds
  // the points of the current run; each proposal is chosen inside a box around the run's best point
  // (side tr_length·ℓ_i/geomean(ℓ), in the unit cube) among tr_candidates TuRBO-style perturbations
  // of the centre, by Thompson sampling (tr_selection). tr_success_tolerance improvements in a row
  // (by 1e−3 relative; while the run has no finite value, a smaller constraint violation) double the
  // side (up to tr_length_max), tr_failure_tolerance misses in a row (−1: max(3, ⌈d/4 / batch⌉);
  // TuRBO's max(4, d) suits budgets of thousands, not hundreds) halve it; below tr_length_min the run
  // restarts with a fresh Latin hypercube of max(10, d+1) points and a fresh GP. The state is a
  // function of the recorded values, so resume is exact.
  // The strategy by name (bo_strategy_names()): "trust-region", "global" (the paper's loop, which stays
  // available as such) or "automatic" (the default): the trust region when d > trust_region_threshold
  // (default 0: at every d), else global GP-EI.
  // Measured (docs/performance.md, docs/gaussian-process.md): the trust region with Thompson sampling
  // gives the better BO phase at every d measured (Branin d = 2, Hartmann-6, the leak study d = 9,
  // heat d = 15, a 20-d test, the 24-parameter plant), at less CPU.
  std::string strategy = "automatic";
  int trust_region_threshold = 0;
  // How a trust-region proposal is chosen: Thompson sampling (TuRBO-1's rule: the smallest value of
  // one joint posterior sample over the candidates, drawn from tr_features random Fourier features
  // and conditioned on the data, thompson_in_box; the best feasible candidate under known_feasible)
  // or the EI maximiser inside the box with an LBFGS polish (the rule before Thompson sampling).
  enum class TrustRegionSelection {
    thompson,
    expected_improvement
  } tr_selection = TrustRegionSelection::thompson;
  int tr_features = 256;
  double tr_length_init = 0.8, tr_length_min = 0.0078125, tr_length_max = 1.6;
  int tr_success_tolerance = 3;
  int tr_failure_tolerance = -1;
  int tr_candidates = -1;  // −1: min(5000, 100·d)
  int batch_size = 1;      // proposals per iteration (kriging believer beyond the first): fixes the sequence
  // Where the evaluations run: `executor` when set, else `threads` threads (the objective must then be
  // thread-safe). The initial design is evaluated in chunks of the executor's width; neither changes
  // the sequence, only how fast it is computed.
  int threads = 1;
  std::shared_ptr<Executor> executor;
  GpFitOptions gp_fit;  // hyperparameter bounds and evaluations per start (random_starts unused)
  AcquisitionOptimizerOptions acquisition;
  // Optional constraint violation (>= 0) of a point whose value is not finite (e.g. the learner's
  // unstable θ): the GP then sees it at worst + violation · (worst − best) (span 1 when there is no
  // finite spread) instead of at the worst finite value, so the surrogate slopes toward the feasible set.
  std::function<double(const Vec&)> violation;
  // Optional known constraint, cheap to evaluate (the learner's stability of A, original units): the
  // trust region's Thompson sampling proposes the best feasible candidate when it has one, else the
  // candidate of least `violation` (SCBO's rule; without `violation`, any infeasible candidate). The
  // global strategy does not use it: the paper's loop is unchanged.
  std::function<bool(const Vec&)> known_feasible;
};

struct BayesOptEvaluation {
  Vec x;               // θ, original units
  double value = 0.0;  // J(θ) as returned (may be non-finite)
  bool finite = true;
  double fit_seconds = 0.0;          // the batch's GP update (on its first record): a refit or the appends
  bool refit = false;                // the hyperparameters were refitted for this batch (first record)
  double acquisition_seconds = 0.0;  // proposal of this point
  double evaluation_seconds = 0.0;   // objective call
  int iteration = 0;                 // 0-based index in the run
  Vec hyperparameters;  // GP log-parameters (log σ², log ℓ_i, log σ_n²) that proposed x; empty for the design
  double log_ei = 0.0;  // log EI at the proposal (standardised units); 0 for the design
  bool replaced_duplicate = false;
};

struct BayesOptResult {
  Vec best_x;               // empty when no finite value was seen
  double best_value = 0.0;  // +inf when no finite value was seen
  int best_iteration = -1;
  std::vector<BayesOptEvaluation> history;  // resumed records first, in order
  int resumed = 0;
  int non_finite = 0;
  int duplicates_replaced = 0;
  int fits = 0;                   // hyperparameter fits (this run and replayed ones)
  int surprise_refits = 0;        // of which triggered by a surprising point
  std::string strategy;           // the strategy that ran (bo_strategy_name)
  bool trust_region = false;      // the trust-region strategy ran
  int trust_region_restarts = 0;  // collapsed trust regions restarted
  double fit_seconds = 0.0, acquisition_seconds = 0.0, evaluation_seconds = 0.0;  // this run only
  double wall_seconds = 0.0;
  std::string report() const;
};

class BayesianOptimizer {
 public:
  explicit BayesianOptimizer(BayesOptOptions options);
  const BayesOptOptions& options() const { return options_; }

  // Minimises objective (original units) over [lo, hi]. on_evaluation is called after every evaluation,
  // in iteration order. `resume`: evaluations already done (from a checkpoint) — not re-evaluated; the
  // run continues the sequence an uninterrupted run would take. Throws InvalidInput on bad options,
  // bounds or resume records; an exception thrown by the objective propagates after the evaluations
  // that precede it have been recorded and reported.
  BayesOptResult minimize(const std::function<double(const Vec&)>& objective, const Vec& lo, const Vec& hi,
                          const std::function<void(const BayesOptEvaluation&)>& on_evaluation = {},
                          const std::vector<BayesOptEvaluation>& resume = {}) const;

 private:
  BayesOptOptions options_;
};

// The strategies BayesOptOptions::strategy accepts: "automatic", then the registered ones.
std::vector<std::string> bo_strategy_names();
// The strategy a run of these options on a d-dimensional box uses ("automatic" resolved).
std::string bo_strategy_name(const BayesOptOptions& options, int d);

// Seed of the random stream `stream` at iteration `iteration` (splitmix64 mixing): independent of
// everything else the run does, so iterations can be replayed in isolation.
std::uint64_t iteration_seed(std::uint64_t seed, std::uint64_t iteration, std::uint64_t stream);

}  // namespace bomhe
