#pragma once
// Pieces of Algorithm 1's steps (algorithm1.hpp) that both learners use: the fingerprint that ties a
// checkpoint to its run, the checkpointed BO phase, and the local refinement inside the box (starts,
// one NLopt run, the multi-start schedule on an executor). Internal to engine/.

#include <cmath>
#include <cstdint>
#include <functional>
#include <iomanip>
#include <limits>
#include <nlopt.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "bomhe/engine/learner_options.hpp"
#include "bomhe/solvers/bo/bayesian_optimizer.hpp"
#include "bomhe/solvers/bo/executor.hpp"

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

// The BO phase (the paper's sections 3–4) with its checkpoint (engine/checkpoint.hpp): when `checkpoint` is
// not empty the file is locked, on `resume` its records are read and validated against `fingerprint` and the
// box (more records than bo.budget is bad input), then it is (re)started. Replayed records are reported first
// (on_evaluation(record, true)), then every new evaluation is appended to the file and reported
// (on_evaluation(record, false)). Everything that can be bad input must be checked by the caller before:
// nothing else may fail after the checkpoint is touched. With write_checkpoint false the file is only
// read (resume), without the lock, and nothing is appended (LearnerBaseOptions::write_checkpoint).
CheckpointedBo run_checkpointed_bo(
    const BayesOptOptions& bo, const std::function<double(const Vec&)>& objective, const Vec& lo,
    const Vec& hi, const std::string& checkpoint, bool resume, const std::string& fingerprint,
    const std::function<void(const BayesOptEvaluation&, bool resumed)>& on_evaluation,
    bool write_checkpoint = true);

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

// One evaluation of a local search.
struct LocalEvaluation {
  Vec theta;
  double value = 0.0;    // as the objective gave it (+inf: infeasible, not evaluated)
  double seconds = 0.0;  // its evaluation time
  bool feasible = true;
};
// A search's evaluations as a task result (executor.hpp): per evaluation θ (d numbers), value, seconds
// and feasible (0 or 1), in order; and back.
std::vector<double> pack(const std::vector<LocalEvaluation>& evaluations);
std::vector<LocalEvaluation> unpack(const std::vector<double>& packed, int d);

// search(start, evaluations, step_fraction, polish): one local run, every evaluation in order.
using LocalSearch = std::function<std::vector<LocalEvaluation>(const Vec& start, int evaluations,
                                                               double step_fraction, bool polish)>;

// The refinement schedule: three quarters of `budget` for runs from each start (first step 5 % of
// the box), the rest for up to three restarts from the best point so far with a smaller first step
// (1 %: BOBYQA can stall on a long narrow valley), each only while the previous one improved it.
// The runs from the starts are independent tasks on `executor`, handed to merge() in start order
// (each as soon as the runs before it are merged: map_ordered), then each restart's run: so the
// result has the same bits however the tasks were executed.
// best(): the best (θ, value) after the merges so far.
void refinement_schedule(const std::vector<Vec>& starts, int budget, int d, Executor& executor,
                         const LocalSearch& search,
                         const std::function<void(const std::vector<LocalEvaluation>&)>& merge,
                         const std::function<std::pair<Vec, double>()>& best);

// The BO settings both learners take from their options (budget, design, ξ, transform, seed,
// strategy, a batch of `batch` proposals, evaluated on `threads` threads or the options' executor).
BayesOptOptions bo_options(const LearnerBaseOptions& o);

// A BO record as the learners report it (iteration, θ, value, timings; feasible left true).
LearnEvaluation learn_evaluation(const BayesOptEvaluation& b);

}  // namespace bomhe::learner_support
