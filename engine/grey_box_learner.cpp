#include "bomhe/engine/grey_box_learner.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <set>
#include <sstream>

#include "learner_support.hpp"

namespace bomhe {

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr long long kAutomaticRefineCap = 20000;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::string valid_names(const ModelFamily& family) {
  std::string s;
  for (const std::string& n : family.parameter_names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

// m̄: the mean, over the samples with a measurement, of the number of windows holding the sample
// (sample k is in the windows t = k..min(T, k + N)).
double windows_per_observed_sample(const Record& record, int horizon) {
  const int T = record.samples() - 1;
  double sum = 0.0;
  int observed = 0;
  for (int k = 0; k <= T; ++k) {
    if (!record.y.col(k).array().isFinite().any()) continue;
    sum += std::min(horizon, T - k) + 1;
    ++observed;
  }
  return observed > 0 ? sum / observed : kNaN;
}

}  // namespace

GreyBoxParametrization::GreyBoxParametrization(ModelFamily family, std::vector<FreeParameter> free)
    : family_(std::move(family)), free_(std::move(free)) {
  if (!family_.make || family_.nominal.size() != family_.parameters())
    throw InvalidInput("grey-box parametrization: the model family '" + family_.name +
                       "' needs a model maker and one nominal value per parameter");
  if (free_.empty())
    throw InvalidInput("grey-box parametrization: no free parameter (valid names: " + valid_names(family_) +
                       ")");
  std::set<std::string> seen;
  for (const FreeParameter& f : free_) {
    const auto it = std::find(family_.parameter_names.begin(), family_.parameter_names.end(), f.name);
    if (it == family_.parameter_names.end())
      throw InvalidInput("grey-box parametrization: '" + f.name + "' is not a parameter of " + family_.name +
                         " (valid names: " + valid_names(family_) + ")");
    if (!seen.insert(f.name).second)
      throw InvalidInput("grey-box parametrization: '" + f.name + "' is listed twice");
    if (!std::isfinite(f.lo) || !std::isfinite(f.hi) || !(f.lo < f.hi) || !std::isfinite(f.hi - f.lo))
      throw InvalidInput("grey-box parametrization: the box of '" + f.name +
                         "' must be finite with lo < hi and a finite width hi - lo");
    index_.push_back(static_cast<int>(it - family_.parameter_names.begin()));
  }
}

Vec GreyBoxParametrization::lower() const {
  Vec v(dimension());
  for (int i = 0; i < dimension(); ++i) v[i] = free_[static_cast<std::size_t>(i)].lo;
  return v;
}

Vec GreyBoxParametrization::upper() const {
  Vec v(dimension());
  for (int i = 0; i < dimension(); ++i) v[i] = free_[static_cast<std::size_t>(i)].hi;
  return v;
}

Vec GreyBoxParametrization::parameters(const Vec& theta) const {
  if (theta.size() != dimension())
    throw InvalidInput("grey-box parametrization: θ has " + std::to_string(theta.size()) +
                       " entries, expected " + std::to_string(dimension()));
  Vec p = family_.nominal;
  for (int i = 0; i < dimension(); ++i) p[index_[static_cast<std::size_t>(i)]] = theta[i];
  return p;
}

Vec GreyBoxParametrization::nominal_theta() const {
  Vec t(dimension());
  for (int i = 0; i < dimension(); ++i) t[i] = family_.nominal[index_[static_cast<std::size_t>(i)]];
  return t;
}

GreyBoxLearner::GreyBoxLearner(GreyBoxParametrization parametrization, GreyBoxOptions options)
    : param_(std::move(parametrization)), options_(std::move(options)) {
  if (options_.budget < 1) throw InvalidInput("grey-box learner: budget must be >= 1");
  if (options_.threads < 1 || options_.threads > kMaxThreads)
    throw InvalidInput("grey-box learner: threads must be in 1.." + std::to_string(kMaxThreads));
  if (options_.refine_starts < 1) throw InvalidInput("grey-box learner: refine_starts must be >= 1");
  if (options_.refine_evaluations < 0)
    throw InvalidInput("grey-box learner: refine_evaluations must be >= 0 (0: automatic)");
  if (!(options_.refine_xtol > 0.0 && options_.refine_xtol < 1.0))
    throw InvalidInput("grey-box learner: refine_xtol must be in (0, 1)");
  if (!(options_.hessian_step > 0.0 && options_.hessian_step <= 0.1))
    throw InvalidInput("grey-box learner: hessian_step must be in (0, 0.1] (a fraction of the box width)");
  if (options_.resume && options_.checkpoint.empty())
    throw InvalidInput("grey-box learner: resume needs a checkpoint file");
  if (!std::isfinite(options_.xi) || options_.xi < 0)
    throw InvalidInput("grey-box learner: xi must be finite and >= 0");
  if (static_cast<int>(options_.initial_theta.size()) > options_.budget)
    throw InvalidInput("grey-box learner: initial_theta holds more points than the budget");
  for (const Vec& t : options_.initial_theta)
    if (t.size() != param_.dimension() || !t.allFinite())
      throw InvalidInput("grey-box learner: every initial_theta point needs " +
                         std::to_string(param_.dimension()) + " finite numbers");
}

void GreyBoxLearner::on_progress(std::function<void(const LearnEvaluation&, double)> callback) {
  progress_ = std::move(callback);
}

int GreyBoxLearner::refinement_budget() const {
  const int d = param_.dimension();
  if (!options_.refine) return 0;
  return options_.refine_evaluations > 0
             ? options_.refine_evaluations
             : static_cast<int>(std::min<long long>(100LL * d * d, kAutomaticRefineCap));
}

GreyBoxResult GreyBoxLearner::learn(const Record& record) {
  const auto total_start = Clock::now();
  record.validate();
  const ModelFamily& family = param_.family();
  // The nominal model checks the record's sizes and, through a first estimator, the MHE options.
  const std::shared_ptr<const Model> nominal = family.model(family.nominal);
  if (record.ny() != nominal->ny() || record.nu() != nominal->nu())
    throw InvalidInput("grey-box learner: the record has " + std::to_string(record.nu()) + " inputs and " +
                       std::to_string(record.ny()) + " outputs, the model " + family.name + " " +
                       std::to_string(nominal->nu()) + " and " + std::to_string(nominal->ny()));
  if (!record.y.array().isFinite().any())
    throw InvalidInput("grey-box learner: the record has no observed output (every y is missing)");
  MheOptions mhe = options_.mhe;
  mhe.solver = "automatic";                        // nonlinear windows: Gauss–Newton SQP, Ipopt as fallback
  { MovingHorizonEstimator check(nominal, mhe); }  // validates Q, R, P0, x0, N, bounds

  // J(θ): the summed window cost of one nonlinear MHE pass; NaN when a window failed (the BO sees a
  // non-finite value at the worst one, SPEC §4). Thread-safe: each call has its own estimator.
  auto evaluate = [&](const Vec& theta) -> double {
    const MheResult r = MovingHorizonEstimator(param_.model(theta), mhe).run(record);
    const double v = options_.objective == LearnObjective::mhe_cost ? r.total_cost : r.neg_log_likelihood;
    return std::isfinite(r.total_cost) && std::isfinite(v) ? v : kNaN;
  };

  GreyBoxResult result;
  result.objective = options_.objective;
  for (const FreeParameter& f : param_.free_parameters()) result.names.push_back(f.name);
  double best = std::numeric_limits<double>::infinity();
  auto report = [&](const LearnEvaluation& e) {
    if (e.finite) best = std::min(best, e.value);
    if (progress_) progress_(e, best);
  };
  auto to_learn = [](const BayesOptEvaluation& b) {
    return learner_support::learn_evaluation<LearnEvaluation>(b);
  };

  BayesOptOptions bo = learner_support::bo_options(options_, options_.threads);

  // The run a checkpoint belongs to: the record, the estimator settings, the family at its nominal
  // values, the free parameters and boxes, and the BO settings.
  learner_support::Fingerprint fp;
  fp.add(std::string("grey-box"));
  fp.add(record.y);
  fp.add(record.u);
  fp.add(mhe.Q);
  fp.add(mhe.R);
  fp.add(mhe.P0);
  fp.add(mhe.x0);
  fp.add(mhe.bounds.x_lo);
  fp.add(mhe.bounds.x_hi);
  fp.add_value(mhe.horizon);
  fp.add(family.name);
  fp.add(family.nominal);
  for (const FreeParameter& f : param_.free_parameters()) {
    fp.add(f.name);
    fp.add_value(f.lo);
    fp.add_value(f.hi);
  }
  fp.add_value(options_.initial_points);
  for (const Vec& v : options_.initial_theta) fp.add(v);
  fp.add_value(options_.xi);
  fp.add_value(options_.log_transform);
  if (runs_trust_region(bo, param_.dimension())) fp.add(std::string("trust-region"));  // as BomheLearner
  fp.add_value(options_.seed);
  fp.add_value(options_.threads);
  fp.add_value(static_cast<int>(options_.objective));

  const Vec lo = param_.lower(), hi = param_.upper(), width = hi - lo;
  const learner_support::CheckpointedBo bo_phase =
      learner_support::run_checkpointed_bo(bo, evaluate, lo, hi, options_.checkpoint, options_.resume,
                                           fp.hex(), [&](const BayesOptEvaluation& b, bool resumed) {
                                             LearnEvaluation e = to_learn(b);
                                             e.resumed = resumed;
                                             report(e);
                                           });
  const BayesOptResult& bo_result = bo_phase.result;
  result.bo_seconds = bo_phase.seconds;
  result.gp_fits = bo_result.fits;
  result.trust_region = bo_result.trust_region;
  result.trust_region_restarts = bo_result.trust_region_restarts;
  for (const BayesOptEvaluation& b : bo_result.history) result.history.push_back(to_learn(b));
  if (bo_result.best_x.size() == 0)
    throw InvalidInput("grey-box learner: no θ in the box gave a finite J (" +
                       std::to_string(result.history.size()) +
                       " evaluations, every pass had a failed window); check the box and the record");
  result.bo_theta = result.theta = bo_result.best_x;
  result.bo_value = result.value = bo_result.best_value;

  // BOBYQA from the best distinct BO points (the linear learner's derivative-free refinement).
  const int d = param_.dimension();
  if (options_.refine) {
    const auto refine_start = Clock::now();
    int iteration = static_cast<int>(result.history.size());
    const learner_support::LocalFunction objective = [&](const std::vector<double>& xv,
                                                         std::vector<double>&) {
      const Vec x = Eigen::Map<const Vec>(xv.data(), d);
      const auto t0 = Clock::now();
      const double v = evaluate(x);
      LearnEvaluation e;
      e.iteration = iteration++;
      e.theta = x;
      e.value = v;
      e.finite = std::isfinite(v);
      e.evaluation_seconds = seconds_since(t0);
      e.refinement = true;
      result.history.push_back(e);
      report(e);
      if (e.finite && v < result.value) {
        result.value = v;
        result.theta = x;
      }
      return std::isfinite(v) ? v : 1e300;  // BOBYQA needs finite values
    };
    auto search = [&](const Vec& start, int evaluations, double step_fraction) {
      learner_support::LocalRunOptions run;
      run.algorithm = nlopt::LN_BOBYQA;
      run.budget = evaluations;
      run.xtol_rel = options_.refine_xtol;
      run.initial_step = step_fraction * width;
      learner_support::run_local(run, objective, start, lo, hi);
    };
    learner_support::refinement_schedule(
        learner_support::refinement_starts(bo_result.history, width, options_.refine_starts),
        refinement_budget(), d, search, [&] { return std::make_pair(result.theta, result.value); });
    result.refine_seconds = seconds_since(refine_start);
  }

  // Curvature at θ: H of the objective by central differences, cov ≈ c H⁻¹ (header comment).
  const auto hessian_start = Clock::now();
  result.windows_per_sample = windows_per_observed_sample(record, mhe.horizon);
  result.covariance_scale =
      options_.objective == LearnObjective::mhe_cost ? 2.0 * result.windows_per_sample : 1.0;
  result.hessian = central_difference_hessian(evaluate, result.theta, options_.hessian_step * width);
  result.covariance = Mat::Constant(d, d, kNaN);
  result.std_dev = Vec::Constant(d, kNaN);
  if (!result.hessian.allFinite()) {
    result.hessian_note = "J is not finite at every difference point";
  } else {
    const Mat H = 0.5 * (result.hessian + result.hessian.transpose());
    const Eigen::LLT<Mat> llt(H);
    result.hessian_spd = llt.info() == Eigen::Success;
    if (!result.hessian_spd) {
      result.hessian_note = "the Hessian of J is not positive definite (θ on a bound or in a flat valley?)";
    } else {
      result.covariance = result.covariance_scale * llt.solve(Mat::Identity(d, d));
      result.std_dev = result.covariance.diagonal().cwiseSqrt();
    }
  }
  result.hessian_seconds = seconds_since(hessian_start);

  result.parameters = param_.parameters(result.theta);
  result.model = param_.model(result.theta);
  result.estimates = MovingHorizonEstimator(result.model, mhe).run(record);
  result.total_seconds = seconds_since(total_start);
  return result;
}

Mat central_difference_hessian(const std::function<double(const Vec&)>& f, const Vec& x, const Vec& h) {
  const int d = static_cast<int>(x.size());
  if (h.size() != d || !(h.array() > 0.0).all() || !h.allFinite())
    throw InvalidInput("central_difference_hessian: need one positive finite step per coordinate");
  auto at = [&](int i, double si, int j, double sj) {
    Vec y = x;
    if (i >= 0) y[i] += si * h[i];
    if (j >= 0) y[j] += sj * h[j];
    return f(y);
  };
  const double f0 = f(x);
  Mat H(d, d);
  for (int i = 0; i < d; ++i) {
    H(i, i) = (at(i, 1, -1, 0) - 2.0 * f0 + at(i, -1, -1, 0)) / (h[i] * h[i]);
    for (int j = 0; j < i; ++j) {
      H(i, j) = H(j, i) =
          (at(i, 1, j, 1) - at(i, 1, j, -1) - at(i, -1, j, 1) + at(i, -1, j, -1)) / (4.0 * h[i] * h[j]);
    }
  }
  return H;
}

std::string GreyBoxResult::brief_report() const {
  std::ostringstream os;
  os << "grey-box learner: " << (objective == LearnObjective::likelihood ? "−log L " : "J ")
     << std::setprecision(8) << value << " (BO " << bo_value << "), " << history.size() << " evaluations, "
     << std::setprecision(3) << total_seconds << " s;";
  for (std::size_t i = 0; i < names.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    os << " " << names[i] << " = " << std::setprecision(6) << theta[k];
    if (std::isfinite(std_dev[k])) os << " ± " << std::setprecision(3) << std_dev[k];
  }
  if (!hessian_spd) os << " (no uncertainty: " << hessian_note << ")";
  return os.str();
}

std::string GreyBoxResult::full_report() const {
  std::ostringstream os;
  int non_finite = 0, refinement = 0;
  for (const auto& e : history) {
    non_finite += !e.finite;
    refinement += e.refinement;
  }
  const bool likelihood = objective == LearnObjective::likelihood;
  os << "Grey-box learner summary\n"
     << "  objective               " << (likelihood ? "likelihood (−log L)" : "mhe-cost (J)") << "\n"
     << std::setprecision(8) << "  BO best value           " << bo_value
     << (trust_region ? " (trust region, " + std::to_string(trust_region_restarts) +
                            (trust_region_restarts == 1 ? " restart)" : " restarts)")
                      : std::string(" (global GP-EI)"))
     << "\n"
     << "  final value             " << value << (value < bo_value ? " (refined, BOBYQA)" : "") << "\n"
     << "  evaluations             " << history.size() << " (" << refinement << " refinement, " << non_finite
     << " non-finite)\n"
     << "  parameter        value        std dev";
  if (likelihood)
    os << " (cov ≈ H⁻¹)\n";
  else
    os << " (cov ≈ 2 m̄ H⁻¹, m̄ = " << std::setprecision(4) << windows_per_sample << " windows per sample)\n";
  for (std::size_t i = 0; i < names.size(); ++i) {
    const auto k = static_cast<Eigen::Index>(i);
    os << "  " << std::left << std::setw(16) << names[i] << std::right << std::setw(12)
       << std::setprecision(6) << theta[k] << "  " << std::setw(12) << std_dev[k] << "\n";
  }
  if (!hessian_spd) os << "  no covariance: " << hessian_note << "\n";
  os << std::setprecision(4) << "  time: BO " << bo_seconds << " s, refinement " << refine_seconds
     << " s, Hessian " << hessian_seconds << " s, total " << total_seconds << " s\n"
     << "  final estimator         " << estimates.summary.brief_report() << "\n";
  return os.str();
}

}  // namespace bomhe
