#pragma once
// Pieces the two learners share (BomheLearner over a linear θ, GreyBoxLearner over a parametrised
// nonlinear model): the fingerprint that ties a checkpoint to its run, the checkpointed BO phase,
// and the local refinement inside the box (starts, one NLopt run, the multi-start schedule).
// Internal to engine/.

#include <cmath>
#include <cstdint>
#include <functional>
#include <iomanip>
#include <limits>
#include <nlopt.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "bomhe/solvers/bo/bayesian_optimizer.hpp"

namespace bomhe::learner_support {

// FNV-1a over the bytes that define a run: a checkpoint is only resumed by the same run.
class Fingerprint {
 public:
  void add(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) h_ = (h_ ^ p[i]) * 1099511628211ull;
  }
  void add(const Mat& m) {
    const Eigen::Index r = m.rows(), c = m.cols();
    add(&r, sizeof r);
    add(&c, sizeof c);
    for (Eigen::Index i = 0; i < m.size(); ++i) {
      const double v = std::isnan(m.data()[i]) ? std::numeric_limits<double>::quiet_NaN() : m.data()[i];
      add(&v, sizeof v);
    }
  }
  void add(const std::string& s) {
    const std::size_t n = s.size();
    add(&n, sizeof n);
    add(s.data(), n);
  }
  template <class T>
  void add_value(T v) {
    add(&v, sizeof v);
  }
  std::string hex() const {
    std::ostringstream os;
    os << std::hex << std::setw(16) << std::setfill('0') << h_;
    return os.str();
  }

 private:
  std::uint64_t h_ = 1469598103934665603ull;
};

struct CheckpointedBo {
  BayesOptResult result;
  std::size_t resumed = 0;  // records replayed from the checkpoint
  double seconds = 0.0;     // the BO run itself (after the replay)
};

// The BO phase (paper §3–4) with its checkpoint (engine/checkpoint.hpp): when `checkpoint` is not
// empty the file is locked, on `resume` its records are read and validated against `fingerprint` and
// the box (more records than bo.budget is bad input), then it is (re)started. Replayed records are
// reported first (on_evaluation(record, true)), then every new evaluation is appended to the file and
// reported (on_evaluation(record, false)). Everything that can be bad input must be checked by the
// caller before: nothing else may fail after the checkpoint is touched.
CheckpointedBo run_checkpointed_bo(
    const BayesOptOptions& bo, const std::function<double(const Vec&)>& objective, const Vec& lo,
    const Vec& hi, const std::string& checkpoint, bool resume, const std::string& fingerprint,
    const std::function<void(const BayesOptEvaluation&, bool resumed)>& on_evaluation);

// Local starts from a BO history: the best finite points by value, at most `count`, each more than
// 5 % of the box (distance in box-width units) from those already chosen.
std::vector<Vec> refinement_starts(const std::vector<BayesOptEvaluation>& history, const Vec& width,
                                   int count);

// f(x, grad) in NLopt's convention (grad empty: no gradient wanted).
using LocalFunction = std::function<double(const std::vector<double>& x, std::vector<double>& grad)>;

struct LocalRunOptions {
  nlopt::algorithm algorithm = nlopt::LN_BOBYQA;
  int budget = 100;  // evaluations
  double xtol_rel = 1e-8, ftol_rel = 1e-12;
  Vec initial_step;  // derivative-free methods' first step per coordinate; empty: NLopt's default
};

// One bounded NLopt run from `start` inside [lo, hi], with an optional inequality constraint
// c(x) <= 0 (tolerance 1e-12). A round-off or runtime stop is a normal end: the callers record every
// point the objective sees and keep the best.
void run_local(const LocalRunOptions& options, const LocalFunction& objective, const Vec& start,
               const Vec& lo, const Vec& hi, const LocalFunction* constraint = nullptr);

// The refinement schedule: three quarters of `budget` for runs from each start (first step 5 % of
// the box), the rest for up to three restarts from the best point so far with a smaller first step
// (1 %: BOBYQA can stall on a long narrow valley), each only while the previous one improved it.
// `search(start, evaluations, step_fraction)` is one local run; `best()` the best (θ, value) so far;
// `before_polish()` (optional) runs before each restart.
void refinement_schedule(const std::vector<Vec>& starts, int budget, int d,
                         const std::function<void(const Vec&, int, double)>& search,
                         const std::function<std::pair<Vec, double>()>& best,
                         const std::function<void()>& before_polish = {});

// The BO settings both learners take from their options (budget, design, ξ, transform, seed; a batch
// of `threads` proposals evaluated on `threads` threads).
template <class Options>
BayesOptOptions bo_options(const Options& o, int threads) {
  BayesOptOptions bo;
  bo.budget = o.budget;
  bo.initial_points = o.initial_points;
  bo.initial_design = o.initial_theta;
  bo.xi = o.xi;
  bo.transform = o.log_transform ? BayesOptOptions::Transform::log : BayesOptOptions::Transform::none;
  bo.seed = o.seed;
  bo.strategy = o.bo_strategy;
  bo.batch_size = threads;
  bo.threads = threads;
  return bo;
}

// A BO record as the learners report it (iteration, θ, value, timings; feasible left true).
template <class Evaluation>
Evaluation learn_evaluation(const BayesOptEvaluation& b) {
  Evaluation e;
  e.iteration = b.iteration;
  e.theta = b.x;
  e.value = b.value;
  e.finite = b.finite;
  e.fit_seconds = b.fit_seconds;
  e.refit = b.refit;
  e.acquisition_seconds = b.acquisition_seconds;
  e.evaluation_seconds = b.evaluation_seconds;
  return e;
}

}  // namespace bomhe::learner_support
