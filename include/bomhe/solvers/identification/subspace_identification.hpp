#pragma once
// Subspace identification of a linear state-space model from an input-output record, on SLICOT's
// IB01AD (data compression and order), IB01BD (A, C, K and the noise covariances) and IB01CD
// (B with D = 0, and the record's initial state). docs/identification.md describes the choices.
// This header does not include SLICOT: the Fortran routines are declared in the .cpp only.

#include <string>
#include <vector>

#include "bomhe/models/types.hpp"

namespace bomhe {

enum class SubspaceMethod { moesp, n4sid, combined };

struct SubspaceOptions {
  SubspaceMethod method = SubspaceMethod::combined;
  // 0 = automatic, by the free-run simulation error on a held-out tail of the record: every n in
  // 1..min(s−1, number of singular values above the rank tolerance 1e-10 sv(1)) is identified on the
  // first two thirds of the record, simulated over the rest, and scored by its RMS error there over
  // the standard deviation of y (mean over outputs); the smallest n within 5 % of the best score whose
  // model of the whole record is stable is kept (docs/identification.md). A given order must satisfy 0 < n <
  // s and sv(n) above the rank tolerance.
  int order = 0;
  // s; 0 = automatic: s = min(15, (T + 1) / (2 (m + l + 1))) but at least 2, so that a small record
  // still satisfies SLICOT's T >= 2 (m + l + 1) s - 1 (T = the number of samples with every output
  // observed).
  int block_rows = 0;
};

struct SubspaceResult {
  Mat A, B, C;  // innovation form x+ = A x + B u + K e, y = C x + e (D = 0)
  Mat D;  // IB01BD's direct feedthrough estimate (l x m; not part of the model: B is re-estimated with D = 0)
  Mat K;  // Kalman gain (predictor form: K = (A X C' + S)(R + C X C')^-1)
  // Noise covariances from IB01BD for x+ = A x + B u + w, y = C x + v: Q = cov(w), R = cov(v),
  // S = cov(w, v). The model file has no S (w and v independent): `bomhe identify` writes Q and R
  // and drops S (docs/identification.md); K above keeps the full information.
  Mat Q, R, S;
  Vec x0;               // initial state for the record (IB01CD, with the final A, B, C)
  Vec singular_values;  // from IB01AD (l * s values, descending), for the order choice
  int order = 0, block_rows = 0;
  // Automatic order: the held-out score of each candidate order 1..nmax (entry n − 1; NaN where the
  // order could not be identified on the first part) and the first held-out sample. Empty and 0 for
  // a given order (and when nmax = 1: nothing to choose).
  Vec order_score;
  int held_out_from = 0;
  std::vector<std::string> warnings;
};

// u: nu x T, y: ny x T (record convention: column k = sample k; NaN in y = a missing output).
// Missing outputs: SLICOT's block-Hankel rows are built within the segments of samples whose
// outputs are all observed (unconnected batches of IB01AD; segments shorter than 2s are left out),
// and B and x0 come from the free-run least squares over the observed samples (fit_free_run)
// instead of IB01CD. Throws InvalidInput naming the problem (NaN in u, infinite data, empty record,
// too few samples for the block rows, an order the data do not support, a constant or
// rank-deficient input); NumericalFailure naming the SLICOT routine when a routine fails on valid
// input.
SubspaceResult identify_subspace(const Mat& u, const Mat& y, const SubspaceOptions& options = {});

// Steady-state one-step prediction covariance X of x+ = A x + w, y = C x + v with cov(w) = Q,
// cov(v) = R, cov(w, v) = S: the fixed point of X <- A X A' + Q - (A X C' + S)(C X C' + R)^-1 (.)'
// by iterating the Riccati recursion from X = Q. Throws InvalidInput when R is not positive
// definite or the recursion does not converge (e.g. an unstable, undetectable A).
Mat steady_state_prediction_covariance(const Mat& A, const Mat& C, const Mat& Q, const Mat& R, const Mat& S);

}  // namespace bomhe
