#pragma once
// Maximiser of log EI on the unit cube (docs/conventions.md, "Bayesian optimisation"): NLopt GN_DIRECT_L with
// an evaluation budget scaled with d, then an LD_LBFGS polish (analytic gradient) from the best few distinct
// DIRECT points and from perturbations of the best observed points. Near-duplicates of existing points are
// never proposed.

#include <functional>

#include "bomhe/models/random.hpp"
#include "bomhe/models/types.hpp"
#include "bomhe/solvers/bo/acquisition.hpp"
#include "bomhe/solvers/bo/gaussian_process.hpp"

namespace bomhe {

struct AcquisitionOptimizerOptions {
  int direct_evaluations = -1;    // −1: 100 + 100·d
  int polish_starts = 5;          // best DIRECT points polished by LBFGS, pairwise ≥ start_separation apart
  double start_separation = 0.1;  // unit-cube distance between polish starts (spreads them over basins)
  int perturbed_starts = 2;       // starts at perturbations of the best observed points
  double perturbation = 0.02;     // sd of those perturbations, unit-cube units
  int polish_evaluations = 40;    // per LBFGS start
  double duplicate_tolerance = 1e-6;  // Euclidean distance in the unit cube
};

struct AcquisitionProposal {
  Vec x;                            // in the unit cube
  double log_ei = 0.0;              // log EI at x (−inf only if EI vanishes everywhere tried)
  bool replaced_duplicate = false;  // the best candidate was a near-duplicate and was replaced
  int evaluations = 0;              // acquisition evaluations spent
};

// True when some column of `points` lies within `tolerance` (Euclidean) of x.
bool is_near_duplicate(const Vec& x, const Mat& points, double tolerance);

// Maximises acq.log_value over [0, 1]^d. `existing` (d x m): points a proposal must not duplicate
// (observations and pending proposals). `incumbents` (d x k, k may be 0): best observed points, seeds
// of the perturbed starts. The best candidate that is not a near-duplicate is returned; when every
// candidate is one, a uniform random point from rng.
AcquisitionProposal maximize_acquisition(const ExpectedImprovement& acq, const Mat& existing,
                                         const Mat& incumbents, Rng& rng,
                                         const AcquisitionOptimizerOptions& options = {});

// Trust-region proposal (TuRBO-style): the best of `candidates` random points in the box [lo, hi] ⊂
// [0, 1]^d, each a copy of `center` with every coordinate resampled uniformly in the box with
// probability min(1, 20/d) (at least one coordinate), followed by an LD_LBFGS polish of log EI inside
// the box from the best candidate. Near-duplicates of `existing` are never proposed.
AcquisitionProposal maximize_acquisition_in_box(const ExpectedImprovement& acq, const Vec& lo, const Vec& hi,
                                                const Vec& center, const Mat& existing, Rng& rng,
                                                int candidates, int polish_evaluations = 40,
                                                double duplicate_tolerance = 1e-6);

// Thompson sampling in a trust region (TuRBO-1's selection): `candidates` TuRBO-style perturbations of
// `center` in [lo, hi]; one joint posterior sample drawn at all of them (posterior_sample,
// gaussian_process.hpp, from `features` random Fourier features); the candidate where the sample is
// smallest is proposed. With `violation` (a known, cheap constraint on unit-cube points: >= 0, and 0
// exactly when feasible) the smallest among the feasible candidates when there is one, else the
// candidate of least violation (SCBO's rule, Eriksson & Poloczek 2021, with the constraint known
// instead of modelled). Near-duplicates of `existing` are never proposed. log_ei of the result is the
// EI there (for the records).
AcquisitionProposal thompson_in_box(const GaussianProcess& gp, const Vec& lo, const Vec& hi,
                                    const Vec& center, const Mat& existing, Rng& rng, int candidates,
                                    int features = 256, double duplicate_tolerance = 1e-6,
                                    const std::function<double(const Vec&)>& violation = {});

}  // namespace bomhe
