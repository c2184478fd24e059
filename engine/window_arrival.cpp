#include "engine/window_arrival.hpp"

namespace bomhe {

ArrivalCost::ArrivalCost(const Vec& x0, const Mat& P0) : x0_(x0), llt_(P0.rows()) {
  llt_.compute(P0);
  P0_inv_.setIdentity(P0.rows(), P0.cols());
  llt_.solveInPlace(P0_inv_);
}

}  // namespace bomhe
