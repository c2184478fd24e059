#pragma once
// Seeded simulation of x_{k+1} = f(x_k, u_k) + w_k, y_k = h(x_k) + v_k (docs/conventions.md, "Estimation"), k
// = 0..T.
//
// Draw order (fixed, part of the reproducibility contract): one Rng(seed) stream; for k = 0..T,
// first v_k ~ N(0, measurement_noise) (ny normals), then, for k < T, w_k ~ N(0, process_noise)
// (nx normals), both through Rng::gaussian. Zero variances still consume their normals, so the
// stream does not depend on which entries are zero. Same seed, same binary => bitwise same record.

#include <cstdint>

#include "bomhe/models/model.hpp"
#include "bomhe/models/reference_systems.hpp"

namespace bomhe {

// inputs is nu x (T + 1) (0 rows when nu = 0); its column count sets T. The record holds t_k = k dt,
// u = inputs, y and the true state x (nx x (T + 1), x_0 = x0). Throws InvalidInput on wrong sizes,
// non-finite inputs or x0, covariances that are not symmetric positive semi-definite, dt <= 0, or a
// state that becomes non-finite.
Record simulate(const Model& model, const Mat& inputs, const Vec& x0, const Mat& process_noise,
                const Mat& measurement_noise, std::uint64_t seed, double dt = 1.0);

// The reference system's own setting over `steps` steps (steps < 0: sys.steps); the inputs follow
// sys.input_law, so a longer record continues the same input signal.
Record simulate(const ReferenceSystem& sys, std::uint64_t seed, int steps = -1);

}  // namespace bomhe
