#pragma once
// The observable canonical form (docs/conventions.md, "Identification and validation"), one block per output
// for MIMO (Luenberger's form with the observability indices chosen in the order c_1, …, c_p, c_1 A, …, c_p
// A, c_1 A², …):
//   z = T x with the rows of T = c_i A^k (i = 1..p, k < ν_i), so C T⁻¹ has a unit row per output
//   (the first state of its block), every row of A but the last of each block is a shift, and the
//   last row of block i holds the coefficients α of c_i A^{ν_i} = Σ_j Σ_{k < ν_ij} α_ijk c_j A^k,
//   ν_ij = min(ν_i + 1, ν_j) for j < i and min(ν_i, ν_j) for j ≥ i (the other entries are zero).
// For given indices the form is unique: two models with the same input–output behaviour (Markov
// parameters C A^k B and C A^k c) have the same canonical form, so its states are unique.

#include <vector>

#include "bomhe/models/linear_model.hpp"

namespace bomhe {

struct ObservableCanonical {
  LinearModel model;         // (T A T⁻¹, T B, C T⁻¹, T c), structure entries exact
  Mat T;                     // z = T x
  std::vector<int> indices;  // ν_1..ν_p (Σ ν_i = nx; an output that adds nothing has ν_i = 0)
  // The free entries of A in this form (0-based row, col): the α of every block's last row.
  std::vector<std::pair<int, int>> free_A() const;
};

// Throws InvalidInput when (A, C) is not observable (rank of the observability rows < nx, with a
// relative tolerance 1e-10 on the pivots).
ObservableCanonical observable_canonical(const LinearModel& model);

}  // namespace bomhe
