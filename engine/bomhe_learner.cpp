#include "bomhe/engine/bomhe_learner.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <functional>
#include <iomanip>
#include <limits>
#include <mutex>
#include <nlopt.hpp>
#include <sstream>

#include "algorithm1.hpp"
#include "bomhe/engine/kalman_objective.hpp"
#include "bomhe/engine/linear_mhe_pass.hpp"
#include "bomhe/engine/prediction_error.hpp"
#include "bomhe/solvers/filter/kalman.hpp"

namespace bomhe {

namespace {

using Clock = std::chrono::steady_clock;
using algorithm1::Fingerprint;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Workspaces for concurrent J(θ) evaluations: each call takes one of its own, a new one when every
// workspace is in use (so any executor's concurrency is served), and gives it back.
template <class Workspace>
class Pool {
 public:
  explicit Pool(std::function<std::unique_ptr<Workspace>()> make) : make_(std::move(make)) {
    free_.push_back(make_());  // the first now: its constructor validates the inputs
  }
  template <class F>
  double run(F&& f) const {
    std::unique_ptr<Workspace> w = take();
    struct Give {
      const Pool* pool;
      std::unique_ptr<Workspace>& w;
      ~Give() { pool->give(std::move(w)); }
    } give{this, w};
    return f(*w);
  }

 private:
  std::unique_ptr<Workspace> take() const {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!free_.empty()) {
        auto w = std::move(free_.back());
        free_.pop_back();
        return w;
      }
    }
    return make_();
  }
  void give(std::unique_ptr<Workspace> w) const {
    std::lock_guard<std::mutex> lock(mutex_);
    free_.push_back(std::move(w));
  }
  std::function<std::unique_ptr<Workspace>()> make_;
  mutable std::mutex mutex_;
  mutable std::vector<std::unique_ptr<Workspace>> free_;
};

// ρ(A) and dρ/dA (real, nx x nx) from the dominant eigenvalue λ = w A v (w v = 1):
// dρ/dA_ij = Re(conj(λ) w_i v_j) / |λ|. Zero when A has no usable eigen-decomposition.
double spectral_radius_gradient(const Mat& A, Mat& grad) {
  const int n = static_cast<int>(A.rows());
  grad = Mat::Zero(n, n);
  Eigen::EigenSolver<Mat> es(A, true);
  if (es.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  Eigen::Index k = 0;
  const double rho = es.eigenvalues().cwiseAbs().maxCoeff(&k);
  const Eigen::MatrixXcd V = es.eigenvectors();
  const Eigen::PartialPivLU<Eigen::MatrixXcd> lu(V);
  const Eigen::MatrixXcd W = lu.inverse();
  if (!W.allFinite() || !(rho > 0.0)) return rho;
  const std::complex<double> lambda = es.eigenvalues()[k];
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) grad(i, j) = (std::conj(lambda) * W(k, i) * V(j, k)).real() / rho;
  return rho;
}

const char* objective_name(LearnObjective o) { return learn_objective_name(o); }

// The final model's log-likelihood, parameter count, AIC and BIC (bomhe_learner.hpp, LearnResult).
void information_criteria(const Record& record, LearnObjective objective, int parameters,
                          LearnResult& result) {
  const double constant = log_likelihood_constant(record.y);
  result.objective_constant = objective == LearnObjective::likelihood ? constant : 0.0;
  result.log_likelihood = -(result.estimates.neg_log_likelihood + constant);
  result.parameters = parameters;
  result.observations = static_cast<int>(record.y.array().isFinite().colwise().any().count());
  result.aic = -2.0 * result.log_likelihood + 2.0 * parameters;
  result.bic = -2.0 * result.log_likelihood + parameters * std::log(static_cast<double>(result.observations));
}

// The record, once it is known to fit the model and to hold measurements.
const Record& checked_record(const Record& record, const LinearModel& base) {
  record.validate();
  if (record.ny() != base.ny() || record.nu() != base.nu())
    throw InvalidInput("learner: the record has " + std::to_string(record.nu()) + " inputs and " +
                       std::to_string(record.ny()) + " outputs, the model " + std::to_string(base.nu()) +
                       " and " + std::to_string(base.ny()));
  if (!record.y.array().isFinite().any())
    throw InvalidInput("learner: the record has no observed output (every y is missing)");
  return record;
}

// The linear learner's side of Algorithm 1 (algorithm1.hpp): θ the free entries of (A, B, C, c) and
// optionally noise log-variances, J(θ) by LinearMhePass (the CHOLMOD path; the paper's lines 6–11)
// or, with noise entries, by its Kalman form (KalmanObjective, equal to the pass), the stability of
// A as a known constraint, and the gradient refinement on the Kalman form's analytic gradients.
class LinearProblem final : public algorithm1::LearningProblem<LearnResult> {
 public:
  LinearProblem(const Record& record, const ModelParametrization& param, const LearnerOptions& options)
      : record_(checked_record(record, param.base())),
        param_(param),
        o_(options),
        passes_([this] { return std::make_unique<LinearMhePass>(record_, o_.mhe); }),  // validates Q, R, …
        kalman_([this] { return std::make_unique<KalmanObjective>(record_, o_.mhe, param_); }),
        limit_(o_.initial_theta.empty()
                   ? 1.0 - o_.stability_margin
                   : stability_limit(o_.stability_margin,
                                     spectral_radius(param_.model(o_.initial_theta[0]).A()))) {}

  std::string name() const override { return "learner"; }
  Vec lower() const override { return param_.lower(); }
  Vec upper() const override { return param_.upper(); }
  bool feasible(const Vec& theta) const override {
    return o_.allow_unstable || spectral_radius(param_.model(theta).A()) < limit_;
  }
  // An infeasible θ is not evaluated: +inf.
  double evaluate(const Vec& theta) const override {
    if (!feasible(theta)) return kInf;
    if (param_.has_noise())
      return kalman_.run([&](KalmanObjective& kf) {
        const KalmanObjectiveOutput& out = kf.evaluate(theta, false);
        return out.success ? out.nll : kNaN;
      });
    return passes_.run([&](LinearMhePass& pass) {
      const PassOutput& out = pass.evaluate(param_.model(theta));
      return !out.success                               ? kNaN
             : o_.objective == LearnObjective::mhe_cost ? out.total_cost
                                                        : out.neg_log_likelihood;
    });
  }
  // The GP sees an infeasible θ at the worst feasible value plus its excess spectral radius times the
  // spread of the feasible values: the surrogate slopes toward the stable set (most of a box can be
  // unstable: 99.995 % of the leak study's [0, 5]^9). The trust region proposes stable θ when it can.
  void configure(BayesOptOptions& bo) const override {
    if (o_.allow_unstable) return;
    bo.violation = [this](const Vec& theta) {
      return std::max(0.0, spectral_radius(param_.model(theta).A()) - limit_);
    };
    bo.known_feasible = [this](const Vec& theta) { return feasible(theta); };
  }
  void fingerprint(Fingerprint& fp, const std::function<void()>& shared) const override {
    const LinearModel& base = param_.base();
    for (const Mat* m : {&record_.y, &record_.u, &o_.mhe.Q, &o_.mhe.R, &o_.mhe.P0}) fp.add(*m);
    fp.add(o_.mhe.x0);
    fp.add_value(o_.mhe.horizon);
    for (const Mat* m : {&base.A(), &base.B(), &base.C()}) fp.add(*m);
    fp.add(base.c());
    for (const FreeEntry& e : param_.free_entries()) {
      fp.add_value(e.matrix);
      fp.add_value(e.row);
      fp.add_value(e.col);
      fp.add_value(e.lo);
      fp.add_value(e.hi);
    }
    fp.add_value(static_cast<int>(o_.objective));
    shared();
    fp.add_value(o_.stability_margin);
    fp.add_value(o_.allow_unstable);
  }
  std::string no_finite_value(const std::vector<LearnEvaluation>& history) const override {
    int infeasible = 0;
    for (const LearnEvaluation& e : history) infeasible += !e.feasible;
    return "learner: no θ in the search box gave a finite " + std::string(objective_name(o_.objective)) +
           " (" + std::to_string(history.size()) + " evaluations, " + std::to_string(infeasible) +
           " of them infeasible: spectral radius of A >= 1 - stability_margin); give an initial θ, "
           "a box with stable models, a larger budget, or allow_unstable";
  }
  std::string refine_method() const override {
    if (o_.refine_method == RefineMethod::bobyqa) return "BOBYQA";
    return o_.allow_unstable ? "L-BFGS (analytic gradient)"
                             : "SLSQP with the stability constraint, L-BFGS polish (analytic gradients)";
  }
  std::vector<algorithm1::LocalEvaluation> local_search(const Vec& start, int evaluations,
                                                        double step_fraction, bool polish) const override;
  void local_minimum_check(LearnResult& result) const override;
  void estimates(LearnResult& result) const override;

 private:
  // f and ∇f at θ from the Kalman form (equal to the pass); +inf (∇f = 0) when infeasible.
  double value_and_gradient(KalmanObjective& kf, const Vec& x, Vec& g) const {
    g = Vec::Zero(param_.dimension());
    if (!feasible(x)) return kInf;
    const KalmanObjectiveOutput& out = kf.evaluate(x, true);
    if (!out.success) return kNaN;
    g = o_.objective == LearnObjective::mhe_cost ? out.dJ : out.dnll;
    return o_.objective == LearnObjective::mhe_cost ? out.J : out.nll;
  }
  // ρ(A) at θ and its gradient with respect to θ (zero for the entries outside A).
  double rho_and_gradient(const Vec& x, Vec& g) const {
    Mat gA;
    const double rho = spectral_radius_gradient(param_.model(x).A(), gA);
    const auto& fe = param_.free_entries();
    g = Vec::Zero(param_.dimension());
    for (int i = 0; i < param_.dimension(); ++i) {
      const auto& e = fe[static_cast<std::size_t>(i)];
      if (e.matrix == 'A') g[i] = gA(e.row, e.col);
    }
    return rho;
  }

  const Record& record_;
  const ModelParametrization& param_;
  const LearnerOptions& o_;
  Pool<LinearMhePass> passes_;
  Pool<KalmanObjective> kalman_;
  // ρ(A) < limit_: 1 − margin, or what admits the start (prediction_error.hpp, stability_limit).
  double limit_;
};

// One bounded local run; every evaluation is returned. The gradient method: L-BFGS when unstable
// models are allowed, else SLSQP with the stability constraint ρ(A) <= 1 − margin and its gradient
// (SLSQP may evaluate the Kalman-form objective at an infeasible θ on its way; such points are
// recorded as infeasible and never kept). A polish from a point away from the constraint runs
// L-BFGS: SLSQP stops with a loose stationarity when its quadratic model is poor, and from an
// interior point (constraint inactive) L-BFGS polishes to a tight local minimum.
std::vector<algorithm1::LocalEvaluation> LinearProblem::local_search(const Vec& start, int evaluations,
                                                                     double step_fraction,
                                                                     bool polish) const {
  const int d = param_.dimension();
  const Vec lo = param_.lower(), hi = param_.upper();
  const bool lbfgs = o_.refine_method == RefineMethod::lbfgs;
  Mat unused;
  const bool constrained =
      lbfgs && !o_.allow_unstable &&
      (!polish || spectral_radius_gradient(param_.model(start).A(), unused) > limit_ - 1e-3);
  KalmanObjective kf(record_, o_.mhe, param_);  // this search's own workspace
  std::vector<algorithm1::LocalEvaluation> out;
  auto note = [&](const Vec& x, double v, double secs) {
    out.push_back({x, v, secs, v != kInf || feasible(x)});
  };
  learner_support::LocalRunOptions run;
  run.algorithm = !lbfgs ? nlopt::LN_BOBYQA : constrained ? nlopt::LD_SLSQP : nlopt::LD_LBFGS;
  run.budget = evaluations;
  run.xtol_rel = lbfgs ? 1e-10 : 1e-8;
  run.ftol_rel = 1e-12;
  if (!lbfgs) run.initial_step = step_fraction * (hi - lo);
  const learner_support::LocalFunction objective = [&](const std::vector<double>& xv,
                                                       std::vector<double>& grad) {
    const Vec x = Eigen::Map<const Vec>(xv.data(), d);
    const auto t0 = Clock::now();
    double v;
    if (constrained) {
      // The objective without the feasibility wall; the constraint keeps SLSQP feasible.
      const KalmanObjectiveOutput& r = kf.evaluate(x, !grad.empty());
      v = !r.success ? kNaN : o_.objective == LearnObjective::mhe_cost ? r.J : r.nll;
      if (!grad.empty())
        Eigen::Map<Vec>(grad.data(), d) =
            r.success ? (o_.objective == LearnObjective::mhe_cost ? r.dJ : r.dnll) : Vec::Zero(d);
      if (!feasible(x)) {
        note(x, kInf, seconds_since(t0));
        return std::isfinite(v) ? v : 1e300;
      }
    } else if (lbfgs) {
      Vec g;
      v = value_and_gradient(kf, x, g);
      if (!grad.empty()) Eigen::Map<Vec>(grad.data(), d) = std::isfinite(v) ? g : Vec::Zero(d);
    } else {
      v = evaluate(x);
    }
    note(x, v, seconds_since(t0));
    // The local solvers need finite values; an infeasible or diverging θ is pushed away by a large one.
    return std::isfinite(v) ? v : 1e300;
  };
  const learner_support::LocalFunction stability = [&](const std::vector<double>& xv,
                                                       std::vector<double>& grad) {
    Vec g;
    const double rho = rho_and_gradient(Eigen::Map<const Vec>(xv.data(), d), g);
    if (!grad.empty()) std::copy(g.data(), g.data() + d, grad.begin());
    // A small safety margin inside the feasible set: SLSQP's iterates may overshoot slightly.
    return std::isfinite(rho) ? rho - limit_ + 1e-9 : 1.0;
  };
  learner_support::run_local(run, objective, start, lo, hi, constrained ? &stability : nullptr);
  return out;
}

// The local-minimum check at the final θ: the projected gradient on the box, of the Lagrangian
// ∇f + μ∇ρ with the stability constraint linearised, ρ + ∇ρ·s <= 1 − margin. μ >= 0 is what puts
// the step −(∇f + μ∇ρ) on the linearised constraint when the plain step −∇f would cross it (on
// the entries strictly inside their bounds; on the constraint it is the least-squares multiplier),
// so a minimum on the constraint reads small, and a point just inside it reads its distance to it.
void LinearProblem::local_minimum_check(LearnResult& result) const {
  const Vec lo = param_.lower(), hi = param_.upper();
  KalmanObjective kf(record_, o_.mhe, param_);
  Vec g;
  const double v = value_and_gradient(kf, result.theta, g);
  Vec grho;
  if (!o_.allow_unstable && std::isfinite(v)) {
    const double slack = limit_ - rho_and_gradient(result.theta, grho);
    double num = 0.0, den = 0.0;
    for (int i = 0; i < param_.dimension(); ++i) {
      const double tol = 1e-12 * (hi[i] - lo[i]);
      if (result.theta[i] > lo[i] + tol && result.theta[i] < hi[i] - tol) {
        num += g[i] * grho[i];
        den += grho[i] * grho[i];
      }
    }
    if (den > 0.0 && std::isfinite(slack)) g += std::max(0.0, -(num + slack) / den) * grho;
  }
  const Vec step = (result.theta - g).cwiseMax(lo).cwiseMin(hi);
  result.projected_gradient = std::isfinite(v) ? (result.theta - step).cwiseAbs().maxCoeff() : kNaN;
}

// The estimator the learned model gives (the data-driven MHE), and the paper-faithful BO one.
void LinearProblem::estimates(LearnResult& result) const {
  result.model = std::make_shared<LinearModel>(param_.model(result.theta));
  result.spectral_radius = spectral_radius(result.model->A());
  result.similarity_freedom = param_.has_similarity_freedom();
  result.Q = param_.noise_Q(result.theta, o_.mhe.Q);
  result.R = param_.noise_R(result.theta, o_.mhe.R);
  MheOptions mhe = o_.mhe;
  mhe.Q = result.Q;
  mhe.R = result.R;
  mhe.bounds = Bounds();
  mhe.arrival = ArrivalUpdate::filtering;
  result.estimates = MovingHorizonEstimator(result.model, mhe).run(record_);
  MheOptions mhe_bo = mhe;
  mhe_bo.Q = param_.noise_Q(result.bo_theta, o_.mhe.Q);
  mhe_bo.R = param_.noise_R(result.bo_theta, o_.mhe.R);
  result.bo_estimates =
      MovingHorizonEstimator(std::make_shared<LinearModel>(param_.model(result.bo_theta)), mhe_bo)
          .run(record_);
  information_criteria(record_, o_.objective, param_.dimension(), result);
  if (!o_.initial_theta.empty())
    for (const LearnEvaluation& e : result.history)
      if (e.theta == o_.initial_theta[0]) {
        result.start_value = e.value;
        break;
      }
  const Vec lo = param_.lower(), hi = param_.upper();
  for (int i = 0; i < param_.dimension(); ++i) {
    const double tol = 1e-9 * (hi[i] - lo[i]);
    if (result.theta[i] <= lo[i] + tol) result.on_bound.push_back(param_.describe(i) + " (lower)");
    if (result.theta[i] >= hi[i] - tol) result.on_bound.push_back(param_.describe(i) + " (upper)");
  }
}

}  // namespace

BomheLearner::BomheLearner(ModelParametrization parametrization, LearnerOptions options)
    : param_(std::move(parametrization)), options_(std::move(options)) {
  algorithm1::check_options(options_, "learner", param_.lower(), param_.upper(),
                            [this](int i) { return param_.describe(i); });
  if (!(options_.stability_margin >= 0.0 && options_.stability_margin < 1.0))
    throw InvalidInput("learner: stability_margin must be in [0, 1)");
  if (param_.has_noise() && options_.objective != LearnObjective::likelihood)
    throw InvalidInput(
        "learner: noise log-variances in θ need the likelihood objective (J(θ) only decreases as the "
        "variances grow)");
  if (param_.has_gain() && options_.objective != LearnObjective::prediction_error)
    throw InvalidInput("learner: predictor-gain entries (K) in θ need the prediction-error objective");
  if (error_objective() && (!options_.checkpoint.empty() || options_.resume))
    throw InvalidInput(
        "learner: checkpoint and resume belong to the BO phase; the prediction-error and simulation "
        "objectives run Levenberg–Marquardt from their start");
}

void BomheLearner::on_progress(std::function<void(const LearnEvaluation&, double)> callback) {
  progress_ = std::move(callback);
}

bool BomheLearner::error_objective() const {
  return options_.objective == LearnObjective::prediction_error ||
         options_.objective == LearnObjective::simulation;
}

LearnResult BomheLearner::learn(const Record& record) {
  if (error_objective()) {
    LearnResult result = learn_by_error(checked_record(record, param_.base()), param_, options_);
    if (progress_) {
      double best = std::numeric_limits<double>::infinity();
      for (const LearnEvaluation& e : result.history) {
        if (e.finite) best = std::min(best, e.value);
        progress_(e, best);
      }
    }
    return result;
  }
  const LinearProblem problem(record, param_, options_);  // checks the record, builds J(θ)
  return algorithm1::run(problem, options_, progress_);
}

int BomheLearner::refinement_budget() const {
  return algorithm1::refinement_budget(options_, param_.dimension());
}

std::string LearnResult::brief_report() const {
  std::ostringstream os;
  if (objective == LearnObjective::prediction_error || objective == LearnObjective::simulation) {
    os << "BOMHE (" << objective_name(objective)
       << ", −log L with Σ̂ concentrated out, ½ log 2π included): start " << std::setprecision(8)
       << start_value + objective_constant << " -> result " << value + objective_constant << " ("
       << refine_method << ", " << history.size() << " evaluations, " << std::setprecision(3)
       << bo_seconds + refine_seconds << " s)";
    if (refine_infeasible > 0) os << "; " << refine_infeasible << " steps rejected (unstable A or A − K C)";
    if (similarity_freedom) os << "; states defined only up to a change of coordinates";
    for (const std::string& b : on_bound) os << "\nwarning: " << b << " ends on its bound";
    os << "\nfinal model: log-likelihood " << std::setprecision(10) << log_likelihood << " (full Gaussian), "
       << parameters << " parameters (x0 included), AIC " << aic << ", BIC " << bic
       << " (N = " << observations << ")";
    return os.str();
  }
  const auto bo_evals =
      std::count_if(history.begin(), history.end(), [](const LearnEvaluation& e) { return !e.refinement; });
  os << "BOMHE (" << objective_name(objective)
     << (objective == LearnObjective::likelihood ? ", −log L with ½ log 2π" : "") << "): BO best "
     << std::setprecision(6) << bo_value + objective_constant << " after " << bo_evals << " evaluations ("
     << std::setprecision(3) << bo_seconds << " s";
  if (trust_region)
    os << ", trust region, " << trust_region_restarts
       << (trust_region_restarts == 1 ? " restart" : " restarts");
  os << "); refined " << std::setprecision(6) << value + objective_constant << " ("
     << (history.size() - static_cast<std::size_t>(bo_evals)) << " evaluations, " << std::setprecision(3)
     << refine_seconds << " s)";
  if (bo_infeasible + refine_infeasible > 0)
    os << "; " << bo_infeasible << " BO proposals and " << refine_infeasible
       << " refinement points infeasible (unstable A)";
  if (similarity_freedom) os << "; states defined only up to a change of coordinates";
  if (std::isfinite(start_value))
    os << "\nstart -> result: " << std::setprecision(8) << start_value + objective_constant << " -> "
       << value + objective_constant;
  for (const std::string& b : on_bound) os << "\nwarning: " << b << " ends on its bound";
  os << "\nfinal model: log-likelihood " << std::setprecision(10) << log_likelihood << " (full Gaussian), "
     << parameters << " parameters, AIC " << aic << ", BIC " << bic << " (N = " << observations << ")";
  return os.str();
}

std::string LearnResult::full_report() const {
  std::ostringstream os;
  double fit = 0, acq = 0, eval = 0;
  int non_finite = 0;
  for (const auto& e : history) {
    fit += e.fit_seconds;
    acq += e.acquisition_seconds;
    eval += e.evaluation_seconds;
    non_finite += !e.finite;
  }
  os << "BOMHE learner summary\n"
     << "  objective               " << objective_name(objective) << "\n"
     << std::setprecision(8) << "  BO best value           " << bo_value + objective_constant << "\n"
     << "  final value             " << value + objective_constant
     << (value < bo_value ? " (refined)" : " (refinement found no better)") << "\n"
     << "  evaluations             " << history.size() << " (" << non_finite << " non-finite)\n"
     << "  infeasible (unstable A) " << bo_infeasible << " BO proposals, " << refine_infeasible
     << " refinement evaluations (not evaluated)\n"
     << "  final spectral radius   " << spectral_radius << "\n"
     << "  final log-likelihood    " << log_likelihood << " (full Gaussian), " << parameters
     << " parameters, AIC " << aic << ", BIC " << bic << " (N = " << observations << ")\n"
     << "  refinement              " << (refine_method.empty() ? std::string("off") : refine_method)
     << ", projected gradient " << projected_gradient << "\n"
     << std::setprecision(4) << "  time: GP fit            " << fit << " s\n"
     << "        acquisition       " << acq << " s\n"
     << (objective == LearnObjective::likelihood ? "        −log L evaluations"
                                                 : "        J(θ) evaluations  ")
     << eval << " s\n"
     << "        BO phase / refine " << bo_seconds << " / " << refine_seconds << " s\n"
     << "  final estimator         " << estimates.summary.brief_report() << "\n";
  if (similarity_freedom)
    os << "  note: this parametrization leaves a change of state coordinates free: the learned states\n"
          "        are defined only up to x -> T x (the input-output behaviour is what was learned);\n"
          "        physical states need a structured (grey-box) parametrization, unique ones\n"
          "        \"free\": \"observable-canonical\".\n";
  return os.str();
}

}  // namespace bomhe
