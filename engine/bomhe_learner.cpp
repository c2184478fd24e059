#include "bomhe/engine/bomhe_learner.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <cstdio>
#include <iomanip>
#include <limits>
#include <mutex>
#include <nlopt.hpp>
#include <sstream>

#include "bomhe/engine/kalman_objective.hpp"
#include "bomhe/engine/linear_mhe_pass.hpp"
#include "bomhe/solvers/bo/bayesian_optimizer.hpp"
#include "bomhe/solvers/filter/kalman.hpp"
#include "learner_support.hpp"

namespace bomhe {

namespace {

using Clock = std::chrono::steady_clock;
using learner_support::Fingerprint;

// The automatic refinement budget is min(100·d², this): 4.41 M evaluations for d = 210 were
// never useful, the local runs stop on convergence long before.
constexpr long long kAutomaticRefineCap = 20000;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Each thread evaluating J(θ) needs its own pass workspace; a small pool hands them out.
template <class Pass>
class Pool {
 public:
  template <class... Args>
  Pool(int size, const Args&... args) {
    for (int i = 0; i < size; ++i) free_.push_back(std::make_unique<Pass>(args...));
  }
  std::unique_ptr<Pass> take() {
    std::lock_guard<std::mutex> lock(mutex_);
    auto p = std::move(free_.back());
    free_.pop_back();
    return p;
  }
  void give(std::unique_ptr<Pass> p) {
    std::lock_guard<std::mutex> lock(mutex_);
    free_.push_back(std::move(p));
  }

 private:
  std::mutex mutex_;
  std::vector<std::unique_ptr<Pass>> free_;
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

const char* objective_name(LearnObjective o) {
  return o == LearnObjective::mhe_cost ? "mhe-cost" : "likelihood";
}

// The final model's log-likelihood, parameter count, AIC and BIC (bomhe_learner.hpp, LearnResult).
void information_criteria(const Record& record, int parameters, LearnResult& result) {
  const double constant = log_likelihood_constant(record.y);
  result.objective_constant = result.objective == LearnObjective::likelihood ? constant : 0.0;
  result.log_likelihood = -(result.estimates.neg_log_likelihood + constant);
  result.parameters = parameters;
  result.observations = static_cast<int>(record.y.array().isFinite().colwise().any().count());
  result.aic = -2.0 * result.log_likelihood + 2.0 * parameters;
  result.bic = -2.0 * result.log_likelihood + parameters * std::log(static_cast<double>(result.observations));
}

}  // namespace

BomheLearner::BomheLearner(ModelParametrization parametrization, LearnerOptions options)
    : param_(std::move(parametrization)), options_(std::move(options)) {
  if (options_.budget < 1) throw InvalidInput("learner: budget must be >= 1");
  if (options_.threads < 1 || options_.threads > kMaxThreads)
    throw InvalidInput("learner: threads must be in 1.." + std::to_string(kMaxThreads));
  if (options_.refine_starts < 1) throw InvalidInput("learner: refine_starts must be >= 1");
  if (options_.refine_evaluations < 0)
    throw InvalidInput("learner: refine_evaluations must be >= 0 (0: automatic)");
  if (options_.resume && options_.checkpoint.empty())
    throw InvalidInput("learner: resume needs a checkpoint file");
  if (!(options_.stability_margin >= 0.0 && options_.stability_margin < 1.0))
    throw InvalidInput("learner: stability_margin must be in [0, 1)");
  if (param_.has_noise() && options_.objective != LearnObjective::likelihood)
    throw InvalidInput(
        "learner: noise log-variances in θ need the likelihood objective (J(θ) only decreases as the "
        "variances grow)");
}

void BomheLearner::on_progress(std::function<void(const LearnEvaluation&, double)> callback) {
  progress_ = std::move(callback);
}

LearnResult BomheLearner::learn(const Record& record) {
  record.validate();
  const LinearModel& base = param_.base();
  if (record.ny() != base.ny() || record.nu() != base.nu())
    throw InvalidInput("learner: the record has " + std::to_string(record.nu()) + " inputs and " +
                       std::to_string(record.ny()) + " outputs, the model " + std::to_string(base.nu()) +
                       " and " + std::to_string(base.ny()));
  if (!record.y.array().isFinite().any())
    throw InvalidInput("learner: the record has no observed output (every y is missing)");
  const int threads = options_.threads;
  Pool<LinearMhePass> pool(threads, record, options_.mhe);  // validates Q, R, P0, x0, N
  Pool<KalmanObjective> kf_pool(threads, record, options_.mhe, param_);
  const LearnObjective objective = options_.objective;
  const bool noise = param_.has_noise();
  const double inf = std::numeric_limits<double>::infinity();
  auto feasible = [&](const Vec& theta) {
    return options_.allow_unstable ||
           spectral_radius(param_.model(theta).A()) < 1.0 - options_.stability_margin;
  };

  // J(θ): one full MHE pass on the CHOLMOD path (the paper's Algorithm 1, lines 6–11). With noise
  // entries in θ the Kalman form of the same objective (equal to the pass, KalmanObjective). An
  // infeasible θ (stability constraint) is not evaluated: +inf.
  auto evaluate = [&](const Vec& theta) -> double {
    if (!feasible(theta)) return inf;
    if (noise) {
      auto kf = kf_pool.take();
      double v;
      try {
        const KalmanObjectiveOutput& out = kf->evaluate(theta, false);
        v = out.success ? out.nll : std::numeric_limits<double>::quiet_NaN();
      } catch (...) {
        kf_pool.give(std::move(kf));
        throw;
      }
      kf_pool.give(std::move(kf));
      return v;
    }
    auto pass = pool.take();
    double v;
    try {
      const PassOutput& out = pass->evaluate(param_.model(theta));
      v = !out.success                            ? std::numeric_limits<double>::quiet_NaN()
          : objective == LearnObjective::mhe_cost ? out.total_cost
                                                  : out.neg_log_likelihood;
    } catch (...) {
      pool.give(std::move(pass));
      throw;
    }
    pool.give(std::move(pass));
    return v;
  };

  LearnResult result;
  result.objective = objective;
  double best = std::numeric_limits<double>::infinity();
  auto report = [&](const LearnEvaluation& e) {
    if (e.finite) best = std::min(best, e.value);
    if (progress_) progress_(e, best);
  };
  auto to_learn = [&](const BayesOptEvaluation& b) {
    LearnEvaluation e = learner_support::learn_evaluation<LearnEvaluation>(b);
    e.feasible = feasible(b.x);
    return e;
  };

  // Bayesian optimisation (paper §3–4), checkpointed after every evaluation.
  BayesOptOptions bo = learner_support::bo_options(options_, threads);
  // The GP sees an infeasible θ at the worst feasible value plus its excess spectral radius times
  // the spread of the feasible values: the surrogate slopes toward the stable set (most of a box
  // can be unstable: 99.995 % of the leak study's [0, 5]^9).
  if (!options_.allow_unstable) {
    bo.violation = [&](const Vec& theta) {
      return std::max(0.0, spectral_radius(param_.model(theta).A()) - (1.0 - options_.stability_margin));
    };
    bo.known_feasible = feasible;  // the trust region proposes stable θ when it can
  }

  Fingerprint fp;
  fp.add(record.y);
  fp.add(record.u);
  fp.add(options_.mhe.Q);
  fp.add(options_.mhe.R);
  fp.add(options_.mhe.P0);
  fp.add(options_.mhe.x0);
  fp.add_value(options_.mhe.horizon);
  fp.add(base.A());
  fp.add(base.B());
  fp.add(base.C());
  fp.add(base.c());
  for (const FreeEntry& e : param_.free_entries()) {
    fp.add_value(e.matrix);
    fp.add_value(e.row);
    fp.add_value(e.col);
    fp.add_value(e.lo);
    fp.add_value(e.hi);
  }
  fp.add_value(static_cast<int>(objective));
  fp.add_value(options_.initial_points);
  for (const Vec& v : options_.initial_theta) fp.add(v);
  fp.add_value(options_.xi);
  fp.add_value(options_.log_transform);
  // The strategy only when the trust region runs: global runs keep the fingerprints they had before
  // the option existed, so their checkpoints still resume.
  if (runs_trust_region(bo, param_.dimension())) fp.add(std::string("trust-region"));
  fp.add_value(options_.seed);
  fp.add_value(threads);
  fp.add_value(options_.stability_margin);
  fp.add_value(options_.allow_unstable);

  // Everything that can be bad input is checked before the checkpoint is touched (issue 10): a run
  // that fails with exit 2 leaves an existing checkpoint as it was.
  const Vec box_lo = param_.lower(), box_hi = param_.upper();
  for (Eigen::Index i = 0; i < box_lo.size(); ++i)
    if (!std::isfinite(box_lo[i]) || !std::isfinite(box_hi[i]) || !(box_lo[i] < box_hi[i]) ||
        !std::isfinite(box_hi[i] - box_lo[i]))
      throw InvalidInput("learner: the bounds of " + param_.describe(static_cast<int>(i)) +
                         " must be finite with lo < hi and a finite width hi - lo");
  if (static_cast<int>(options_.initial_theta.size()) > options_.budget)
    throw InvalidInput("learner: initial_theta holds " + std::to_string(options_.initial_theta.size()) +
                       " points, more than the budget " + std::to_string(options_.budget));
  if (options_.initial_points > 0 &&
      options_.initial_points < static_cast<int>(options_.initial_theta.size()))
    throw InvalidInput("learner: initial_points is smaller than the number of initial_theta points");
  for (const Vec& t : options_.initial_theta)
    if (t.size() != box_lo.size() || !t.allFinite())
      throw InvalidInput("learner: every initial_theta point needs " + std::to_string(box_lo.size()) +
                         " finite numbers");
  if (!std::isfinite(options_.xi) || options_.xi < 0)
    throw InvalidInput("learner: xi must be finite and >= 0");

  const learner_support::CheckpointedBo bo_phase = learner_support::run_checkpointed_bo(
      bo, evaluate, param_.lower(), param_.upper(), options_.checkpoint, options_.resume, fp.hex(),
      [&](const BayesOptEvaluation& b, bool resumed) {
        LearnEvaluation e = to_learn(b);
        e.resumed = resumed;
        report(e);
      });
  const BayesOptResult& bo_result = bo_phase.result;
  result.bo_seconds = bo_phase.seconds;
  result.fit_seconds = bo_result.fit_seconds;
  result.acquisition_seconds = bo_result.acquisition_seconds;
  result.evaluation_seconds = bo_result.evaluation_seconds;
  result.gp_fits = bo_result.fits;
  result.trust_region = bo_result.trust_region;
  result.trust_region_restarts = bo_result.trust_region_restarts;
  for (const BayesOptEvaluation& b : bo_result.history) result.history.push_back(to_learn(b));
  if (bo_result.best_x.size() == 0) {
    int infeasible = 0;
    for (const LearnEvaluation& e : result.history) infeasible += !e.feasible;
    throw InvalidInput(
        "learner: no θ in the search box gave a finite " + std::string(objective_name(objective)) + " (" +
        std::to_string(result.history.size()) + " evaluations, " + std::to_string(infeasible) +
        " of them infeasible: spectral radius of A >= 1 - stability_margin); give an initial θ, "
        "a box with stable models, a larger budget, or allow_unstable");
  }
  result.bo_theta = bo_result.best_x;
  result.bo_value = bo_result.best_value;
  result.theta = result.bo_theta;
  result.value = result.bo_value;
  for (const LearnEvaluation& e : result.history) result.bo_infeasible += !e.feasible;

  // Local refinement from the best distinct BO points (SPEC §5) inside the box: L-BFGS with the
  // analytic gradient (default) or BOBYQA. Its evaluations are reported separately.
  const Vec lo = param_.lower(), hi = param_.upper();
  const int d = param_.dimension();
  KalmanObjective kf(record, options_.mhe, param_);
  // f and ∇f at θ from the Kalman form (equal to the pass); +inf (∇f = 0) when infeasible.
  auto value_and_gradient = [&](const Vec& x, Vec& g) -> double {
    g = Vec::Zero(d);
    if (!feasible(x)) return inf;
    const KalmanObjectiveOutput& out = kf.evaluate(x, true);
    if (!out.success) return std::numeric_limits<double>::quiet_NaN();
    g = objective == LearnObjective::mhe_cost ? out.dJ : out.dnll;
    return objective == LearnObjective::mhe_cost ? out.J : out.nll;
  };
  // ρ(A) at θ and its gradient with respect to θ (zero for the entries outside A).
  auto rho_and_gradient = [&](const Vec& x, Vec& g) -> double {
    Mat gA;
    const double rho = spectral_radius_gradient(param_.model(x).A(), gA);
    const auto& fe = param_.free_entries();
    g = Vec::Zero(d);
    for (int i = 0; i < d; ++i) {
      const auto& e = fe[static_cast<std::size_t>(i)];
      if (e.matrix == 'A') g[i] = gA(e.row, e.col);
    }
    return rho;
  };
  if (options_.refine) {
    const auto refine_start = Clock::now();
    result.refine_method =
        options_.refine_method == RefineMethod::lbfgs ? "L-BFGS (analytic gradient)" : "BOBYQA";
    const Vec width = hi - lo;
    const std::vector<Vec> starts =
        learner_support::refinement_starts(bo_result.history, width, options_.refine_starts);
    int iteration = static_cast<int>(result.history.size());
    auto record_evaluation = [&](const Vec& x, double v, double secs) {
      LearnEvaluation e;
      e.iteration = iteration++;
      e.theta = x;
      e.value = v;
      e.finite = std::isfinite(v);
      e.feasible = v != inf || feasible(x);
      e.evaluation_seconds = secs;
      e.refinement = true;
      result.history.push_back(e);
      result.refine_infeasible += !e.feasible;
      report(e);
      if (e.finite && v < result.value) {
        result.value = v;
        result.theta = x;
      }
    };
    // One bounded local run; every evaluation is recorded and the best point kept.
    // The gradient method: L-BFGS when unstable models are allowed, else SLSQP with the stability
    // constraint ρ(A) <= 1 − margin and its gradient (SLSQP may evaluate the Kalman-form objective
    // at an infeasible θ on its way; such points are recorded as infeasible and never kept).
    const bool gradient_method = options_.refine_method == RefineMethod::lbfgs;
    const bool constrained = gradient_method && !options_.allow_unstable;
    if (constrained)
      result.refine_method = "SLSQP with the stability constraint, L-BFGS polish (analytic gradients)";
    bool constrained_now = constrained;  // SLSQP with the constraint, or L-BFGS with the wall
    auto local_search = [&](const Vec& start, int budget, double step_fraction) {
      const bool lbfgs = gradient_method;
      learner_support::LocalRunOptions run;
      run.algorithm = !lbfgs ? nlopt::LN_BOBYQA : constrained_now ? nlopt::LD_SLSQP : nlopt::LD_LBFGS;
      run.budget = budget;
      run.xtol_rel = lbfgs ? 1e-10 : 1e-8;
      run.ftol_rel = 1e-12;
      if (!lbfgs) run.initial_step = step_fraction * width;
      const learner_support::LocalFunction objective_function = [&](const std::vector<double>& xv,
                                                                    std::vector<double>& grad) {
        const Vec x = Eigen::Map<const Vec>(xv.data(), d);
        const auto t0 = Clock::now();
        double v;
        if (constrained_now) {
          // The objective without the feasibility wall; the constraint keeps SLSQP feasible.
          const KalmanObjectiveOutput& out = kf.evaluate(x, !grad.empty());
          v = !out.success                            ? std::numeric_limits<double>::quiet_NaN()
              : objective == LearnObjective::mhe_cost ? out.J
                                                      : out.nll;
          if (!grad.empty())
            Eigen::Map<Vec>(grad.data(), d) =
                out.success ? (objective == LearnObjective::mhe_cost ? out.dJ : out.dnll) : Vec::Zero(d);
          if (!feasible(x)) {
            record_evaluation(x, inf, seconds_since(t0));
            return std::isfinite(v) ? v : 1e300;
          }
        } else if (lbfgs) {
          Vec g;
          v = value_and_gradient(x, g);
          if (!grad.empty()) Eigen::Map<Vec>(grad.data(), d) = std::isfinite(v) ? g : Vec::Zero(d);
        } else {
          v = evaluate(x);
        }
        record_evaluation(x, v, seconds_since(t0));
        // The local solvers need finite values; an infeasible or diverging θ is pushed away by a
        // large one.
        return std::isfinite(v) ? v : 1e300;
      };
      const learner_support::LocalFunction stability = [&](const std::vector<double>& xv,
                                                           std::vector<double>& grad) {
        Vec g;
        const double rho = rho_and_gradient(Eigen::Map<const Vec>(xv.data(), d), g);
        if (!grad.empty()) std::copy(g.data(), g.data() + d, grad.begin());
        // A small safety margin inside the feasible set: SLSQP's iterates may overshoot slightly.
        return std::isfinite(rho) ? rho - (1.0 - options_.stability_margin) + 1e-9 : 1.0;
      };
      learner_support::run_local(run, objective_function, start, lo, hi,
                                 constrained_now ? &stability : nullptr);
    };
    learner_support::refinement_schedule(
        starts, refinement_budget(), d, local_search,
        [&] { return std::make_pair(result.theta, result.value); },
        [&] {
          // SLSQP stops with a loose stationarity when its quadratic model is poor; from an interior
          // point (constraint inactive) L-BFGS polishes to a tight local minimum.
          Mat unused;
          constrained_now = constrained && spectral_radius_gradient(param_.model(result.theta).A(), unused) >
                                               1.0 - options_.stability_margin - 1e-3;
        });
    result.refine_seconds = seconds_since(refine_start);
  }
  // The local-minimum check at the final θ: the projected gradient on the box, of the Lagrangian
  // ∇f + μ∇ρ with the stability constraint linearised, ρ + ∇ρ·s <= 1 − margin. μ >= 0 is what puts
  // the step −(∇f + μ∇ρ) on the linearised constraint when the plain step −∇f would cross it (on
  // the entries strictly inside their bounds; on the constraint it is the least-squares multiplier),
  // so a minimum on the constraint reads small, and a point just inside it reads its distance to it.
  {
    Vec g;
    const double v = value_and_gradient(result.theta, g);
    Vec grho;
    if (!options_.allow_unstable && std::isfinite(v)) {
      const double slack = 1.0 - options_.stability_margin - rho_and_gradient(result.theta, grho);
      double num = 0.0, den = 0.0;
      for (int i = 0; i < d; ++i) {
        const double tol = 1e-12 * (hi[i] - lo[i]);
        if (result.theta[i] > lo[i] + tol && result.theta[i] < hi[i] - tol) {
          num += g[i] * grho[i];
          den += grho[i] * grho[i];
        }
      }
      if (den > 0.0 && std::isfinite(slack)) g += std::max(0.0, -(num + slack) / den) * grho;
    }
    const Vec step = (result.theta - g).cwiseMax(lo).cwiseMin(hi);
    result.projected_gradient = std::isfinite(v) ? (result.theta - step).cwiseAbs().maxCoeff()
                                                 : std::numeric_limits<double>::quiet_NaN();
  }

  // The estimator the learned model gives (the data-driven MHE), and the paper-faithful BO one.
  result.model = std::make_shared<LinearModel>(param_.model(result.theta));
  result.spectral_radius = spectral_radius(result.model->A());
  result.similarity_freedom = param_.has_similarity_freedom();
  result.Q = param_.noise_Q(result.theta, options_.mhe.Q);
  result.R = param_.noise_R(result.theta, options_.mhe.R);
  MheOptions mhe = options_.mhe;
  mhe.Q = result.Q;
  mhe.R = result.R;
  mhe.bounds = Bounds();
  mhe.arrival = ArrivalUpdate::filtering;
  result.estimates = MovingHorizonEstimator(result.model, mhe).run(record);
  MheOptions mhe_bo = mhe;
  mhe_bo.Q = param_.noise_Q(result.bo_theta, options_.mhe.Q);
  mhe_bo.R = param_.noise_R(result.bo_theta, options_.mhe.R);
  result.bo_estimates =
      MovingHorizonEstimator(std::make_shared<LinearModel>(param_.model(result.bo_theta)), mhe_bo)
          .run(record);
  information_criteria(record, d, result);
  return result;
}

int BomheLearner::refinement_budget() const {
  const int d = param_.dimension();
  if (!options_.refine) return 0;
  return options_.refine_evaluations > 0
             ? options_.refine_evaluations
             : static_cast<int>(std::min<long long>(100LL * d * d, kAutomaticRefineCap));
}

std::string LearnResult::brief_report() const {
  std::ostringstream os;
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
