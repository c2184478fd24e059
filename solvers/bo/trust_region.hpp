#pragma once
// The trust region, TuRBO-1 (Eriksson et al., NeurIPS 2019; docs/gaussian-process.md): the GP holds
// the records of the current run; each proposal is chosen inside a box around the run's best point
// (side length·ℓ_i/geomean(ℓ) in the unit cube) by Thompson sampling among perturbations of the centre
// (or by EI, BayesOptOptions::tr_selection). Successes in a row double the side, failures in a row
// halve it; a side below tr_length_min restarts the run with a fresh Latin hypercube and a fresh GP.
// The state is rebuilt record by record in observe(), from the recorded values only.

#include <limits>
#include <memory>

#include "bomhe/solvers/bo/bo_strategy.hpp"

namespace bomhe {

class TrustRegion final : public BoStrategy {
 public:
  explicit TrustRegion(const BoRun& run);
  void observe(const BoRun& run, int n) override;
  BoBatch propose(BoRun& run, int b, int q) override;
  void summarize(BayesOptResult& result) const override;

 private:
  void restart(BoRun& run, int b);
  BoBatch design_batch(const BoRun& run, int b, int q);

  int failure_tolerance_;
  double length_;
  double best_ = std::numeric_limits<double>::infinity();
  double best_violation_ = std::numeric_limits<double>::infinity();
  int success_ = 0, failure_ = 0;
  int observed_ = 0;  // records taken in by observe()
  int first_ = 0;     // first record of the current run
  Mat design_;        // a restart's Latin hypercube (unit cube), proposed before the model resumes
  int design_next_ = 0;
  int restarts_ = 0;
};

std::unique_ptr<BoStrategy> make_trust_region(const BoRun& run);

}  // namespace bomhe
