#include "global_ei.hpp"

#include <algorithm>

#include "bomhe/solvers/bo/acquisition.hpp"

namespace bomhe {

BoBatch GlobalEi::propose(BoRun& run, int b, int q) {
  const BayesOptOptions& o = run.options();
  const BoModel model = run.fit(0, b, std::chrono::steady_clock::now());
  if (b + q <= run.resumed()) return {q, {}};
  // The best observed points seed the perturbed polish starts.
  const int m = static_cast<int>(model.X.cols());
  const Mat incumbents = model.best_points(std::min(m, std::max(1, o.acquisition.perturbed_starts)));
  return run.believer_batch(b, q, model, [&](const GaussianProcess& gp, const Mat& existing, Rng& rng) {
    return maximize_acquisition(ExpectedImprovement(gp, o.xi), existing, incumbents, rng, o.acquisition);
  });
}

std::unique_ptr<BoStrategy> make_global_ei(const BoRun&) { return std::make_unique<GlobalEi>(); }

}  // namespace bomhe
