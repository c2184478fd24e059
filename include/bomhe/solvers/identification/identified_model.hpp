#pragma once
// The model `bomhe identify` writes, from a record: subspace identification (optionally on the
// detrended data) turned into the model file's form x+ = A x + B u + c + w, y = C x + v with
// definite Q, R, the record's x0 and the steady-state P0. Shared by the CLI and the Python module.

#include <string>
#include <vector>

#include "bomhe/models/linear_model.hpp"
#include "bomhe/models/types.hpp"
#include "bomhe/solvers/identification/subspace_identification.hpp"

namespace bomhe {

struct IdentifiedModel {
  SubspaceResult subspace;  // identification of the (detrended) data; its warnings include ours
  Mat B;                    // input matrix of the model file (subspace.B without detrending)
  Vec c;                    // offset of the model file (zero without detrending)
  Mat Q, R, P0;             // definite covariances of the model file (S dropped)
  Vec x0;                   // the record's initial state in the model file's coordinates
  Vec u_mean, y_mean;       // the means removed (zero without detrending)
  // ‖K_written − K‖ / ‖K‖: the Kalman gain of the written Q, R (S dropped) against the identified
  // K; NaN when the Riccati recursion did not converge (then P0 = 100 tr(Q)/n I and a warning).
  double gain_difference = 0.0;
  LinearModel model() const { return LinearModel(subspace.A, B, subspace.C, c); }
};

// x0, B (and with `offset` c) of x+ = A x + B u + c, y = C x minimising the free-run output error
// Σ_k ‖y_k − ŷ_k‖² over the observed entries of y (NaN: missing), for given A and C: a linear least
// squares problem (the simulated output is linear in them), solved by a rank-revealing QR of the
// column-scaled regressor with a relative threshold of 1e-8 (least norm where a combination of x0
// and c barely reaches y, e.g. A with a mode near 1 or one output and an offset).
// u: nu x T, y: ny x T. rms: the root mean square free-run residual at the solution. With
// `feedthrough` a direct term D u_k (y = C x + D u) is fitted too (D is zero otherwise).
struct FreeRunFit {
  Vec x0;
  Mat B;
  Vec c;
  Mat D;
  double rms = 0.0;
};
FreeRunFit fit_free_run(const Mat& A, const Mat& C, const Mat& u, const Mat& y, bool offset,
                        bool feedthrough = false);

// Does the record ask for a direct feedthrough? The free-run fits of fit_free_run for the identified
// A and C with and without D, compared on the same data (like with like): the relative reduction
// 1 − rms_D / rms_0 of the free-run RMS residual that a fitted D buys. A physical feedthrough leaves in
// the D = 0 residual the whole instantaneous response D u; without one, D only absorbs a little of
// the noise and of the model error. identify_model warns above 0.1 (docs/identification.md).
struct FeedthroughCheck {
  double rms_without = 0.0, rms_with = 0.0, reduction = 0.0;
  Mat D;  // the fitted feedthrough
};
FeedthroughCheck check_feedthrough(const Mat& A, const Mat& C, const Mat& u, const Mat& y, bool offset);

// Symmetric part of M with its eigenvalues raised to at least 1e-6 of the largest in magnitude
// (1e-12 when all vanish): SLICOT's covariances are positive semi-definite, a model file's definite.
Mat definite_covariance(const Mat& M);

// u: nu x T, y: ny x T. With detrend, the means of u and y are removed before identify_subspace (A,
// C, Q, R, K of the detrended data), then B, the offset c and x0 are refitted on the raw record by
// fit_free_run: the offset need not put the steady state at the record's mean, so a record that
// starts in a transient is modelled correctly. Throws what identify_subspace throws.
IdentifiedModel identify_model(const Mat& u, const Mat& y, const SubspaceOptions& options, bool detrend);

}  // namespace bomhe
