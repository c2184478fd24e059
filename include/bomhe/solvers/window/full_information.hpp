#pragma once
// The full-information (batch) problem over the record k = 0..t (docs/conventions.md, "Window solvers",
// "CHOLMOD batch"): the window problem with s = 0 and the user's prior (x̂0, P0) on x_0. For a linear model
// its solution is the Rauch–Tung–Striebel smoother over 0..t, and its last state the Kalman filter's x̂_{t|t}.
// It is one long window for CholmodWindowSolver.

#include "bomhe/solvers/window/cholmod_window_solver.hpp"

namespace bomhe {

// The batch problem over 0..t (t < 0: the whole record, t = T). The problem points into `model`,
// `meas`, `u` and `Q_inv`, which must outlive it. Throws InvalidInput when t is past the record,
// or x0 / P0_inv have the wrong size.
WindowProblem full_information_problem(const Model& model, const MeasurementData& meas, const Mat& u,
                                       const Vec& x0, const Mat& P0_inv, const Mat& Q_inv, int t = -1);

// Convenience: solves the batch problem over 0..t with a fresh solver, from covariances Q and P0
// (SPD, checked) rather than their inverses. Requires a linear model (throws InvalidInput otherwise).
WindowSolution solve_full_information(const Model& model, const MeasurementData& meas, const Mat& u,
                                      const Vec& x0, const Mat& P0, const Mat& Q, int t = -1);

}  // namespace bomhe
