#include "bomhe/engine/grey_box_learner.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <limits>
#include <set>
#include <sstream>

#include "algorithm1.hpp"

namespace bomhe {

namespace {

using Clock = std::chrono::steady_clock;
using algorithm1::Fingerprint;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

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

std::string number(double v, int digits = 3) {
  std::ostringstream os;
  os << std::setprecision(digits) << v;
  return os.str();
}

// What more excitation would mean for this record (the advice of a warning).
std::string excitation_advice(const Record& record) {
  if (record.nu() == 0)
    return "a record with more excitation (it has no input: one that starts further from equilibrium, or "
           "a plant driven by inputs)";
  bool varies = false;
  for (int i = 0; i < record.nu() && !varies; ++i)
    varies = record.u.row(i).maxCoeff() > record.u.row(i).minCoeff();
  return varies ? "more excitation (larger or more varied input moves that act on the dynamics it governs)"
                : "more excitation (the inputs are constant over the record: steps or a varying input)";
}

// The poorly determined constants at θ (grey_box_learner.hpp, GreyBoxWarning).
std::vector<GreyBoxWarning> poorly_determined(const GreyBoxResult& r, const GreyBoxParametrization& param,
                                              const Record& record) {
  using Kind = GreyBoxWarning::Kind;
  std::vector<GreyBoxWarning> out;
  const int d = param.dimension();
  const std::string excite = excitation_advice(record);
  const int observed = static_cast<int>((record.y.array().isFinite().colwise().any()).count());
  auto name = [&](int i) { return param.free_parameters()[static_cast<std::size_t>(i)].name; };
  for (int i = 0; i < d; ++i) {
    const double v = r.theta[i], sd = r.std_dev[i];
    if (std::isfinite(sd) && sd > kPoorlyDeterminedFraction * std::abs(v)) {
      const double longer = std::ceil(observed * (sd / (kPoorlyDeterminedFraction * std::abs(v))) *
                                      (sd / (kPoorlyDeterminedFraction * std::abs(v))));
      GreyBoxWarning w;
      w.kind = Kind::large_std_dev;
      w.name = name(i);
      w.message = name(i) + " = " + number(v, 6) + " ± " + number(sd) + ": the standard deviation is " +
                  number(100.0 * sd / std::abs(v), 3) + " % of the value (over " +
                  number(100.0 * kPoorlyDeterminedFraction, 3) + " %): the record determines it poorly";
      w.advice = "what would help: " + excite + "; a longer record (the standard deviation falls about as " +
                 "1/√T: about " + number(longer, 6) + " observed samples instead of " +
                 std::to_string(observed) + " for 25 %" + "); or fixing " + name(i) + " at a known value";
      out.push_back(std::move(w));
    }
    const FreeParameter& f = param.free_parameters()[static_cast<std::size_t>(i)];
    const double margin = 1e-3 * (f.hi - f.lo);
    if (v <= f.lo + margin || v >= f.hi - margin) {
      const bool lower = v <= f.lo + margin;
      GreyBoxWarning w;
      w.kind = Kind::on_bound;
      w.name = f.name;
      w.message = f.name + " = " + number(v, 6) + " ended on the " + (lower ? "lower" : "upper") +
                  " bound of its box [" + number(f.lo, 6) + ", " + number(f.hi, 6) +
                  "]: the best value may lie beyond it, or the objective is flat there";
      w.advice = "what would help: widening the box if the bound is not physical; else " + excite +
                 " or a longer record, so that the record can tell values near the bound apart";
      out.push_back(std::move(w));
    }
  }
  if (!r.hessian.allFinite()) return out;
  const Mat H = 0.5 * (r.hessian + r.hessian.transpose());
  const Vec diag = H.diagonal();
  std::string why;
  Vec direction;
  if ((diag.array() > 0.0).all()) {
    const Vec s = diag.cwiseSqrt().cwiseInverse();
    const Eigen::SelfAdjointEigenSolver<Mat> eig(s.asDiagonal() * H * s.asDiagonal());
    const Vec ev = eig.eigenvalues();  // ascending
    const double rcond = ev[0] / ev[d - 1];
    if (!(rcond >= 1e-6)) {
      why = ev[0] <= 0.0 ? "is not positive definite"
                         : "is near-singular (reciprocal condition " + number(rcond) + " of its scaled form)";
      direction = eig.eigenvectors().col(0);
    }
  } else {
    why = "is not positive definite (a non-positive curvature along a constant's own axis)";
    direction = (diag.array() > 0.0).select(Vec::Zero(d), Vec::Ones(d));
    direction.normalize();
  }
  if (why.empty()) return out;
  std::string names;
  for (int i = 0; i < d; ++i)
    if (std::abs(direction[i]) >= 0.3) names += (names.empty() ? "" : ", ") + name(i);
  for (int i = 0; i < d; ++i) {
    if (std::abs(direction[i]) < 0.3) continue;
    GreyBoxWarning w;
    w.kind = Kind::near_singular;
    w.name = name(i);
    w.message =
        "the Hessian of the objective " + why + "; the direction the record does not see involves " + names;
    w.advice = "what would help: " + excite + " that acts on " + names +
               " differently; a longer record; or fixing one of them at a known value";
    out.push_back(std::move(w));
  }
  return out;
}

}  // namespace

const char* grey_box_warning_name(GreyBoxWarning::Kind kind) {
  switch (kind) {
    case GreyBoxWarning::Kind::large_std_dev:
      return "large-std-dev";
    case GreyBoxWarning::Kind::on_bound:
      return "on-bound";
    case GreyBoxWarning::Kind::near_singular:
      return "near-singular";
  }
  return "?";
}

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
  algorithm1::check_options(options_, "grey-box learner", param_.lower(), param_.upper(), [this](int i) {
    return param_.free_parameters()[static_cast<std::size_t>(i)].name;
  });
  if (!(options_.refine_xtol > 0.0 && options_.refine_xtol < 1.0))
    throw InvalidInput("grey-box learner: refine_xtol must be in (0, 1)");
  if (!(options_.hessian_step > 0.0 && options_.hessian_step <= 0.1))
    throw InvalidInput("grey-box learner: hessian_step must be in (0, 0.1] (a fraction of the box width)");
}

void GreyBoxLearner::on_progress(std::function<void(const LearnEvaluation&, double)> callback) {
  progress_ = std::move(callback);
}

int GreyBoxLearner::refinement_budget() const {
  return algorithm1::refinement_budget(options_, param_.dimension());
}

namespace {

// The nominal model checks the record's sizes and, through a first estimator, the MHE options.
MheOptions checked_mhe_options(const Record& record, const GreyBoxParametrization& param,
                               const GreyBoxOptions& options) {
  record.validate();
  const ModelFamily& family = param.family();
  const std::shared_ptr<const Model> nominal = family.model(family.nominal);
  if (record.ny() != nominal->ny() || record.nu() != nominal->nu())
    throw InvalidInput("grey-box learner: the record has " + std::to_string(record.nu()) + " inputs and " +
                       std::to_string(record.ny()) + " outputs, the model " + family.name + " " +
                       std::to_string(nominal->nu()) + " and " + std::to_string(nominal->ny()));
  if (!record.y.array().isFinite().any())
    throw InvalidInput("grey-box learner: the record has no observed output (every y is missing)");
  MheOptions mhe = options.mhe;
  mhe.solver = "automatic";                        // nonlinear windows: Gauss–Newton SQP, Ipopt as fallback
  { MovingHorizonEstimator check(nominal, mhe); }  // validates Q, R, P0, x0, N, bounds
  return mhe;
}

// The grey-box learner's side of Algorithm 1 (algorithm1.hpp): θ the free constants of a family,
// J(θ) the summed window cost (or −log L) of one nonlinear MHE pass, the refinement BOBYQA, the
// local-minimum check the curvature (the covariance of θ).
class GreyBoxProblem final : public algorithm1::LearningProblem<GreyBoxResult> {
 public:
  GreyBoxProblem(const Record& record, const GreyBoxParametrization& param, const GreyBoxOptions& options)
      : mhe_(checked_mhe_options(record, param, options)), record_(record), param_(param), o_(options) {}

  std::string name() const override { return "grey-box learner"; }
  Vec lower() const override { return param_.lower(); }
  Vec upper() const override { return param_.upper(); }
  // NaN when a window failed (the BO sees a non-finite value at the worst one). Thread-safe: each call
  // has its own estimator.
  double evaluate(const Vec& theta) const override {
    const MheResult r = MovingHorizonEstimator(param_.model(theta), mhe_).run(record_);
    const double v = o_.objective == LearnObjective::mhe_cost ? r.total_cost : r.neg_log_likelihood;
    return std::isfinite(r.total_cost) && std::isfinite(v) ? v : kNaN;
  }
  // The run a checkpoint belongs to: the record, the estimator settings, the family at its nominal
  // values, the free parameters and boxes, and the BO settings.
  void fingerprint(Fingerprint& fp, const std::function<void()>& shared) const override {
    const ModelFamily& family = param_.family();
    fp.add(std::string("grey-box"));
    for (const Mat* m : {&record_.y, &record_.u, &mhe_.Q, &mhe_.R, &mhe_.P0}) fp.add(*m);
    for (const Vec* v : {&mhe_.x0, &mhe_.bounds.x_lo, &mhe_.bounds.x_hi}) fp.add(*v);
    fp.add_value(mhe_.horizon);
    fp.add(family.name);
    if (!family.structure.empty()) fp.add(family.structure);  // a symbolic model's expressions
    fp.add(family.nominal);
    for (const FreeParameter& f : param_.free_parameters()) {
      fp.add(f.name);
      fp.add_value(f.lo);
      fp.add_value(f.hi);
    }
    shared();
    fp.add_value(static_cast<int>(o_.objective));
  }
  std::string no_finite_value(const std::vector<LearnEvaluation>& history) const override {
    return "grey-box learner: no θ in the box gave a finite J (" + std::to_string(history.size()) +
           " evaluations, every pass had a failed window); check the box and the record";
  }
  std::string refine_method() const override { return "BOBYQA"; }
  // BOBYQA from `start` (the linear learner's derivative-free refinement).
  std::vector<algorithm1::LocalEvaluation> local_search(const Vec& start, int evaluations,
                                                        double step_fraction, bool) const override {
    const int d = param_.dimension();
    std::vector<algorithm1::LocalEvaluation> out;
    const learner_support::LocalFunction objective = [&](const std::vector<double>& xv,
                                                         std::vector<double>&) {
      const Vec x = Eigen::Map<const Vec>(xv.data(), d);
      const auto t0 = Clock::now();
      const double v = evaluate(x);
      out.push_back({x, v, seconds_since(t0), true});
      return std::isfinite(v) ? v : 1e300;  // BOBYQA needs finite values
    };
    learner_support::LocalRunOptions run;
    run.algorithm = nlopt::LN_BOBYQA;
    run.budget = evaluations;
    run.xtol_rel = o_.refine_xtol;
    run.initial_step = step_fraction * (upper() - lower());
    learner_support::run_local(run, objective, start, lower(), upper());
    return out;
  }
  void local_minimum_check(GreyBoxResult& result) const override;
  void estimates(GreyBoxResult& result) const override {
    result.names.clear();
    for (const FreeParameter& f : param_.free_parameters()) result.names.push_back(f.name);
    result.parameters = param_.parameters(result.theta);
    result.model = param_.model(result.theta);
    result.estimates = MovingHorizonEstimator(result.model, mhe_).run(record_);
  }

 private:
  MheOptions mhe_;
  const Record& record_;
  const GreyBoxParametrization& param_;
  const GreyBoxOptions& o_;
};

// Curvature at θ: H of the objective by central differences, cov ≈ c H⁻¹ (grey_box_learner.hpp).
void GreyBoxProblem::local_minimum_check(GreyBoxResult& result) const {
  const auto start = Clock::now();
  const int d = param_.dimension();
  result.windows_per_sample = windows_per_observed_sample(record_, mhe_.horizon);
  result.covariance_scale = o_.objective == LearnObjective::mhe_cost ? 2.0 * result.windows_per_sample : 1.0;
  result.hessian = central_difference_hessian([this](const Vec& x) { return evaluate(x); }, result.theta,
                                              o_.hessian_step * (upper() - lower()));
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
  result.correlation = Mat::Constant(d, d, kNaN);
  if (result.hessian_spd) {
    const Vec inv = result.std_dev.cwiseInverse();
    result.correlation = inv.asDiagonal() * result.covariance * inv.asDiagonal();
    result.correlation.diagonal().setOnes();
  }
  result.warnings = poorly_determined(result, param_, record_);
  result.hessian_seconds = seconds_since(start);
}

}  // namespace

GreyBoxResult GreyBoxLearner::learn(const Record& record) {
  const auto start = Clock::now();
  const GreyBoxProblem problem(record, param_, options_);  // checks the record, builds J(θ)
  GreyBoxResult result = algorithm1::run(problem, options_, progress_);
  result.total_seconds = seconds_since(start);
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
  if (!warnings.empty()) {
    std::set<std::string> poor;
    for (const GreyBoxWarning& w : warnings) poor.insert(w.name);
    std::string list;
    for (const std::string& n : poor) list += (list.empty() ? "" : ", ") + n;
    os << "; poorly determined: " << list;
  }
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
  if (hessian_spd && names.size() > 1) {
    os << "  correlations\n";
    for (std::size_t i = 0; i < names.size(); ++i) {
      os << "  " << std::left << std::setw(16) << names[i] << std::right;
      for (std::size_t j = 0; j <= i; ++j)
        os << std::setw(9) << std::fixed << std::setprecision(3)
           << correlation(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) << std::defaultfloat;
      os << "\n";
    }
  }
  for (const GreyBoxWarning& w : warnings) os << "  warning: " << w.message << "\n    " << w.advice << "\n";
  os << std::setprecision(4) << "  time: BO " << bo_seconds << " s, refinement " << refine_seconds
     << " s, Hessian " << hessian_seconds << " s, total " << total_seconds << " s\n"
     << "  final estimator         " << estimates.summary.brief_report() << "\n";
  return os.str();
}

}  // namespace bomhe
