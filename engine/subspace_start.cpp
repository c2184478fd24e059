#include "bomhe/engine/subspace_start.hpp"

#include <iomanip>
#include <limits>
#include <sstream>

#include "bomhe/engine/linear_mhe_pass.hpp"

namespace bomhe {

SubspaceStart identify_learner_start(const Record& record, int nx, bool offset, const LearnerOptions& lo) {
  SubspaceStart out;
  SubspaceOptions so;
  so.order = nx;
  IdentifiedModel first;
  double best_value = std::numeric_limits<double>::infinity();
  std::string last_error;
  // The block rows the identification used (0: it failed); a stable model is kept when its
  // objective is the best so far; the first model identified is the fallback when none is stable.
  const auto consider = [&](int s) -> int {
    so.block_rows = s;
    IdentifiedModel im;
    try {
      im = identify_model(record.u, record.y, so, offset);
    } catch (const std::exception& e) {  // too few samples for s, not persistently exciting, ...
      last_error = e.what();
      return 0;
    }
    const int used = im.subspace.block_rows;
    if (first.subspace.order == 0) first = im;
    if (!lo.allow_unstable && !(spectral_radius(im.subspace.A) < 1.0 - lo.stability_margin)) return used;
    MheOptions mhe = lo.mhe;
    mhe.Q = im.Q;
    mhe.R = im.R;
    mhe.P0 = im.P0;
    mhe.x0 = im.x0;
    LinearMhePass pass(record, mhe);
    const PassOutput& pass_out = pass.evaluate(im.model());  // a reference into `pass`
    const double v = !pass_out.success                          ? std::numeric_limits<double>::infinity()
                     : lo.objective != LearnObjective::mhe_cost ? pass_out.neg_log_likelihood
                                                                : pass_out.total_cost;
    if (v < best_value || out.model.subspace.order == 0) {
      if (v < best_value) best_value = v;
      out.model = std::move(im);
    }
    return used;
  };
  int automatic_s = 0;
  for (int s : {0, 10, 2 * nx + 1, nx + 1}) {
    if (s != 0 && s <= nx) continue;
    if ((automatic_s = consider(s)) > 0) break;
    if (s == nx + 1 || last_error.find("persistently exciting") == std::string::npos)
      throw InvalidInput("identify: " + last_error);
    out.notes.push_back(last_error + "; retrying with fewer block rows");
  }
  for (int s = nx + 1; s < automatic_s; ++s) consider(s);
  if (out.model.subspace.order == 0) {
    out.model = first;
    out.notes.push_back("no identified model of order " + std::to_string(nx) +
                        " has a stable A; the first design point is infeasible");
  } else if (automatic_s > nx + 1) {
    std::ostringstream os;
    os << "block rows s = " << out.model.subspace.block_rows << " (the best "
       << (lo.objective != LearnObjective::mhe_cost ? "-log L" : "J") << " of s = " << nx + 1 << ".."
       << automatic_s << ": " << std::setprecision(6) << best_value << ")";
    out.notes.push_back(os.str());
  }
  out.notes.insert(out.notes.end(), out.model.subspace.warnings.begin(), out.model.subspace.warnings.end());
  return out;
}

}  // namespace bomhe
