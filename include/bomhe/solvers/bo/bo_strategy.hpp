#pragma once
// The seam between the BO loop (BayesianOptimizer::minimize) and the strategy that chooses its points
// (docs/design.md, "BO strategies"). The loop evaluates the initial design, then asks the strategy for
// one batch after another: observe() takes in the records so far, propose() returns the next batch.
// A strategy's state must be a function of the recorded values only (θ, value, hyperparameters), so a
// run resumed from a checkpoint retraces it exactly: a resumed run replays the same observe/propose
// sequence, and propose() only skips the proposals whose records already exist.
//
// A new strategy is one file pair (a class deriving from BoStrategy) and one line in the registry
// (solvers/bo/bo_strategy.cpp), or a register_bo_strategy() call before the first run.

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "bomhe/models/random.hpp"
#include "bomhe/models/types.hpp"
#include "bomhe/solvers/bo/acquisition_optimizer.hpp"
#include "bomhe/solvers/bo/bayesian_optimizer.hpp"
#include "bomhe/solvers/bo/gaussian_process.hpp"

namespace bomhe {

// The random streams of an iteration (iteration_seed's `stream`).
enum BoStream : std::uint64_t { kDesignStream = 0, kFitStream = 1, kAcquisitionStream = 2 };

// One batch of the loop: the iterations it covers and the points to evaluate.
struct BoBatch {
  int size = 0;                               // iterations covered, resumed ones included (>= 1)
  std::vector<BayesOptEvaluation> proposals;  // those not yet recorded, in iteration order
};

// The GP fitted for one batch, on the records [first, b) of the history.
struct BoModel {
  const GaussianProcess* gp = nullptr;  // owned by the BoRun
  Mat X;                                // its inputs (unit cube)
  Vec y;                                // its targets (fit_targets)
  std::vector<int> order;               // columns of X by ascending y
  bool refit = false;                   // the hyperparameters were fitted for this batch
  double fit_seconds = 0.0;             // the update's time (refit or appends)
  Mat best_points(int k) const;         // the k best columns of X
};

// What every strategy works on: the box and its unit-cube mapping, the records (resumed ones first),
// and the GP with its refit schedule (BayesOptOptions::refit_every, refit_surprise).
class BoRun {
 public:
  // Validates the resumed records against the box (InvalidInput naming the record).
  BoRun(const BayesOptOptions& options, const Vec& lo, const Vec& hi,
        const std::vector<BayesOptEvaluation>& resume);

  const BayesOptOptions& options() const { return options_; }
  int dimension() const { return static_cast<int>(lo_.size()); }
  int budget() const { return options_.budget; }
  int resumed() const { return resumed_; }  // records replayed, not evaluated by this run
  const std::vector<BayesOptEvaluation>& history() const { return history_; }
  // GP inputs are always derived from the recorded θ, so a resumed run sees the same bits.
  Vec to_unit(const Vec& x) const { return (x - lo_).cwiseQuotient(width_); }
  Vec to_box(const Vec& u) const { return (lo_ + width_.cwiseProduct(u)).cwiseMax(lo_).cwiseMin(hi_); }

  // The initial design every strategy starts from: user points first, then a seeded Latin hypercube,
  // max(10, d + 1) points unless the options say otherwise; design_size() iterations, of which the
  // ones not yet recorded are returned.
  int design_size() const { return design_size_; }
  std::vector<BayesOptEvaluation> initial_design() const;

  // The GP on the records [first, b): refitted (warm start) when the schedule says so, else the new
  // points appended; with resumed records the stored hyperparameters replace the fit. The clock of
  // fit_seconds starts at `since`.
  BoModel fit(int first, int b, std::chrono::steady_clock::time_point since);
  // The next fit starts afresh (a strategy's new run): no warm start, a refit.
  void forget_model();
  int fits() const { return fits_; }
  int surprise_refits() const { return surprise_refits_; }

  // A proposal rule: the next point (unit cube) given the model to use (the GP, or the kriging
  // believer holding the batch's earlier points at their posterior mean), the points it must not
  // duplicate (observed and pending) and the iteration's random stream.
  using Rule =
      std::function<AcquisitionProposal(const GaussianProcess& model, const Mat& existing, Rng& rng)>;
  // q model-based proposals for the iterations b..b+q−1 by the kriging believer, each by `rule`.
  BoBatch believer_batch(int b, int q, const BoModel& model, const Rule& rule) const;

  void record(BayesOptEvaluation e) { history_.push_back(std::move(e)); }

 private:
  const BayesOptOptions& options_;
  Vec lo_, hi_, width_;
  std::vector<BayesOptEvaluation> history_;
  int resumed_ = 0, design_size_ = 0;
  GaussianProcess gp_;
  GpFitOptions fit_options_;
  Vec last_h_;          // the previous fit's optimum: the warm start
  int fits_ = 0;        // fits so far
  int fitted_at_ = -1;  // records in the last fit (−1: none, the next fit is a refit)
  int surprise_refits_ = 0;
};

class BoStrategy {
 public:
  virtual ~BoStrategy() = default;
  // Takes in the records [0, n) (each once, in order; n grows by the previous batch's size).
  virtual void observe(const BoRun& run, int n) {
    (void)run;
    (void)n;
  }
  // The batch for iterations b, b+1, … (at most q of them): the records the run already holds there
  // (resume) are not proposed again, but the state moves on as if they had been.
  virtual BoBatch propose(BoRun& run, int b, int q) = 0;
  // The strategy's part of the result (trust_region, trust_region_restarts).
  virtual void summarize(BayesOptResult& result) const { (void)result; }
};

// The registry: a strategy by the name BayesOptOptions::strategy gives.
struct BoStrategyEntry {
  std::string name;
  std::function<std::unique_ptr<BoStrategy>(const BoRun& run)> make;
};
// Adds a strategy (InvalidInput when the name is taken or is "automatic"). Not thread-safe: register
// before the first run.
void register_bo_strategy(BoStrategyEntry entry);
// The strategy `name` for this run; InvalidInput naming the known ones when there is none.
std::unique_ptr<BoStrategy> make_bo_strategy(const std::string& name, const BoRun& run);

}  // namespace bomhe
