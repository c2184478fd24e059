#include "bomhe/engine/canonical_start.hpp"

namespace bomhe {

namespace {

CanonicalStart start_of(const ObservableCanonical& oc) {
  return {std::make_shared<const LinearModel>(oc.model), oc.free_A(), oc.indices, Mat()};
}

}  // namespace

CanonicalStart canonical_start(const LinearModel& base, MheOptions& mhe) {
  const ObservableCanonical oc = observable_canonical(base);
  mhe.Q = oc.T * mhe.Q * oc.T.transpose();
  mhe.P0 = oc.T * mhe.P0 * oc.T.transpose();
  mhe.x0 = oc.T * mhe.x0;
  return start_of(oc);
}

CanonicalStart canonical_start(const IdentifiedModel& identified, MheOptions& mhe) {
  const ObservableCanonical oc = observable_canonical(identified.model());
  mhe.Q = oc.T * identified.Q * oc.T.transpose();
  mhe.R = identified.R;
  mhe.P0 = oc.T * identified.P0 * oc.T.transpose();
  mhe.x0 = oc.T * identified.x0;
  mhe.Q = 0.5 * (mhe.Q + mhe.Q.transpose()).eval();
  mhe.P0 = 0.5 * (mhe.P0 + mhe.P0.transpose()).eval();
  CanonicalStart start = start_of(oc);
  if (identified.subspace.K.rows() == oc.T.cols()) start.K = oc.T * identified.subspace.K;
  return start;
}

}  // namespace bomhe
