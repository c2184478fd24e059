#include "bomhe/engine/smoothing.hpp"

#include "bomhe/solvers/filter/kalman.hpp"
#include "bomhe/solvers/window/full_information.hpp"

namespace bomhe {

SmoothedRecord smooth_record(const Model& model, const Record& record, const MheOptions& options,
                             SmootherKind kind, bool diffuse) {
  record.validate();
  const Mat u = model.nu() > 0 ? record.u : Mat(0, record.samples());
  SmoothedRecord out;
  if (kind == SmootherKind::full_information) {
    out.x = solve_full_information(model, MeasurementData::build(record.y, options.R), u, options.x0,
                                   options.P0, options.Q)
                .x;
  } else {
    KalmanOptions k{options.Q, options.R, options.P0, options.x0};
    if (diffuse) k.prior = KalmanPrior::diffuse;
    out.x = rts_smoother(model, u, record.y, k).x_smoothed;
  }
  out.y.resize(model.ny(), out.x.cols());
  for (Eigen::Index t = 0; t < out.x.cols(); ++t) out.y.col(t) = model.h(out.x.col(t));
  return out;
}

}  // namespace bomhe
