#pragma once
// θ ↔ (A, B, C, c): which entries of a linear model are free, with per-entry bounds (docs/conventions.md,
// "Learning").

#include <string>
#include <vector>

#include "bomhe/models/linear_model.hpp"

namespace bomhe {

struct FreeEntry {
  // 'A', 'B', 'C', 'c' (offset), or 'Q' / 'R': the log-variance log Q_ii / log R_ii of a diagonal
  // entry of the noise covariances (row = i, col = 0; likelihood objective only, docs/conventions.md,
  // "Learning"), or 'K': an entry of the predictor gain of the innovation form x⁺ = A x + B u + c + K e (nx x
  // ny; the prediction-error objective only, engine/prediction_error.hpp).
  char matrix = 'A';
  int row = 0, col = 0;
  double lo = 0.0, hi = 1.0;
};

class ModelParametrization {
 public:
  // `base` supplies the fixed entries (and the sizes); entries listed in `free` are replaced by θ.
  // Throws InvalidInput for an entry out of range, listed twice, or with lo > hi / non-finite bounds.
  ModelParametrization(LinearModel base, std::vector<FreeEntry> free);

  // The paper's leak case: the non-zero entries of A0 free in [lo, hi], B, C fixed.
  static ModelParametrization nonzeros_of_A(const LinearModel& base, double lo, double hi);
  // The general case: every entry of A and B (and C when free_C) free in [lo, hi]; with_offset adds c.
  static ModelParametrization general(int nx, int nu, const Mat& C, double lo, double hi, bool free_C = false,
                                      bool with_offset = false, double offset_lo = -10.0,
                                      double offset_hi = 10.0);

  int dimension() const { return static_cast<int>(free_.size()); }
  const std::vector<FreeEntry>& free_entries() const { return free_; }
  Vec lower() const;
  Vec upper() const;
  LinearModel model(const Vec& theta) const;  // throws InvalidInput on a wrong-sized θ
  // The free entries of a model of the same shape; the noise entries ('Q', 'R') are read from Q and
  // R (log of the diagonal), which must then be given (InvalidInput otherwise).
  // The gain entries ('K') are read from K, which must then be given.
  Vec theta(const LinearModel& model, const Mat* Q = nullptr, const Mat* R = nullptr,
            const Mat* K = nullptr) const;
  bool has_noise() const;  // any 'Q' or 'R' entry
  bool has_gain() const;   // any 'K' entry
  // K (nx x ny) with the entries that θ holds replaced by them.
  Mat gain(const Vec& theta, const Mat& K) const;
  // Q (R) with the diagonal entries that θ holds replaced by exp(θ_i); a covariance with any entry
  // in θ is diagonal (its off-diagonal entries are dropped), so it is SPD everywhere in the box.
  Mat noise_Q(const Vec& theta, const Mat& Q) const;
  Mat noise_R(const Vec& theta, const Mat& R) const;
  const LinearModel& base() const { return base_; }
  // The same entries with their boxes around θ0 = theta(base(), Q, R): θ0_i ± width · max(|θ0_i|,
  // 0.1 · mean |θ0| over the entries of its matrix, 1e-2) (a learn spec's "box": "around-initial");
  // the noise entries ('Q', 'R') and the gain entries ('K') keep their boxes.
  ModelParametrization around_base(double width, const Mat* Q = nullptr, const Mat* R = nullptr,
                                   const Mat* K = nullptr) const;
  // True when a change of state coordinates x → T x can keep the free structure and the
  // input–output behaviour: A fully free and C free somewhere or nx > ny. The states of such a
  // parametrization are defined only up to that change; physical states need a structured
  // (grey-box) parametrization, unique ones the observable canonical form.
  bool has_similarity_freedom() const;
  std::string describe(int i) const;  // e.g. "A(2,3)", "logQ(1)" (1-based)

 private:
  LinearModel base_;
  std::vector<FreeEntry> free_;
};

}  // namespace bomhe
