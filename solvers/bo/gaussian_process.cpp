#include "bomhe/solvers/bo/gaussian_process.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <nlopt.hpp>
#include <sstream>
#include <vector>

#include "bomhe/solvers/bo/cholesky_inverse.hpp"

namespace bomhe {

namespace {

constexpr double kMinNoise = 1e-8;      // docs/conventions.md, "Bayesian optimisation": σ_n² ≥ 1e−8
constexpr double kFirstJitter = 1e-10;  // relative to σ²
constexpr int kJitterRetries = 9;       // 1e−10 σ² … 1e−2 σ², ×10 per retry
const double kLog2Pi = std::log(2.0 * M_PI);

// Index of the pair (a, b), a > b, in the packed strict lower triangle, row by row: appending a point
// appends its pairs at the end.
inline Eigen::Index pair_index(Eigen::Index a, Eigen::Index b) { return a * (a - 1) / 2 + b; }

// D (n(n−1)/2 x d): row pair_index(a, b) holds (X_ia − X_ib)² for every i.
void packed_squared_differences(const Mat& X, Mat& D) {
  const Eigen::Index n = X.cols(), d = X.rows();
  D.resize(n * (n - 1) / 2, d);
  for (Eigen::Index i = 0; i < d; ++i)
    for (Eigen::Index a = 1; a < n; ++a) {
      const Eigen::Index t0 = pair_index(a, 0);
      const double xa = X(i, a);
      for (Eigen::Index b = 0; b < a; ++b) {
        const double diff = xa - X(i, b);
        D(t0 + b, i) = diff * diff;
      }
    }
}

// kp_t = σ² exp(−½ Σ_i w_i D_ti): the off-diagonal kernel entries, one matrix-vector product and one
// vectorised exp (no per-entry loop over d).
void packed_kernel(const Mat& D, const Vec& w, double s2, Vec& kp) {
  kp.noalias() = D * w;
  kp = s2 * (-0.5 * kp.array()).exp();
}

// L := the lower triangle of Kf + diag I, Kf from its packed off-diagonal part and σ² on the diagonal.
void fill_lower(const Vec& kp, double s2, double diag, Eigen::Index n, Mat& L) {
  L.resize(n, n);
  for (Eigen::Index a = 0; a < n; ++a) {
    const Eigen::Index t0 = pair_index(a, 0);
    for (Eigen::Index b = 0; b < a; ++b) L(a, b) = kp[t0 + b];
    L(a, a) = s2 + diag;
  }
}

// L := chol(Kf + (noise + jitter) I) in the lower triangle, retrying with jitter ×10 (relative to σ²).
// Returns false when even the largest jitter fails.
bool factorise_with_jitter(const Vec& kp, Eigen::Index n, double noise, double signal, Mat& L,
                           double& jitter) {
  jitter = 0.0;
  for (int attempt = 0; attempt <= kJitterRetries; ++attempt) {
    fill_lower(kp, signal, noise + jitter, n, L);
    Eigen::LLT<Eigen::Ref<Mat>> llt(L);
    if (llt.info() == Eigen::Success && L.diagonal().allFinite() && (L.diagonal().array() > 0.0).all())
      return true;
    jitter = attempt == 0 ? kFirstJitter * signal : 10.0 * jitter;
  }
  return false;
}

Vec clamp_noise(const Vec& p, int dim) {
  Vec q = p;
  q[dim + 1] = std::max(q[dim + 1], std::log(kMinNoise));
  return q;
}

}  // namespace

struct GaussianProcess::Workspace {
  // prediction and append
  Vec k, v;
  Mat dk;
  // likelihood: every buffer keeps its size between evaluations of one fit (no allocation per call)
  Mat L, Kinv, M;
  Vec alpha, kp, m, w, traces;
  Mat sqdiff;  // packed squared differences (pair_index rows x d), shared by every evaluation of a fit
  Eigen::Index sqdiff_n = -1;
};

GaussianProcess::GaussianProcess(int dim, GpTargetOptions targets)
    : kernel_(dim), targets_(targets), ws_(std::make_unique<Workspace>()) {
  if (!std::isfinite(targets.mean)) throw InvalidInput("GpTargetOptions.mean must be finite");
  kernel_.set_log_parameters(default_log_parameters(dim));
  X_.resize(dim, 0);
  Xt_.resize(0, dim);
}
GaussianProcess::~GaussianProcess() = default;
GaussianProcess::GaussianProcess(const GaussianProcess& o)
    : kernel_(o.kernel_),
      targets_(o.targets_),
      X_(o.X_),
      Xt_(o.Xt_),
      y_raw_(o.y_raw_),
      y_std_(o.y_std_),
      y_mean_(o.y_mean_),
      y_scale_(o.y_scale_),
      L_(o.L_),
      alpha_(o.alpha_),
      jitter_(o.jitter_),
      lml_(o.lml_),
      ws_(std::make_unique<Workspace>()) {}
GaussianProcess& GaussianProcess::operator=(const GaussianProcess& o) {
  if (this != &o) {
    GaussianProcess copy(o);
    *this = std::move(copy);
  }
  return *this;
}
GaussianProcess::GaussianProcess(GaussianProcess&&) noexcept = default;
GaussianProcess& GaussianProcess::operator=(GaussianProcess&&) noexcept = default;

Vec GaussianProcess::default_log_parameters(int dim) {
  Vec p(SquaredExponentialArd::parameter_count(dim));
  p[0] = 0.0;                                                     // σ² = 1 on standardised targets
  p.segment(1, dim).setConstant(std::log(0.3 * std::sqrt(dim)));  // a few correlation lengths per cube
  p[dim + 1] = std::log(1e-4);
  return p;
}

void GaussianProcess::parameter_bounds(int dim, const GpFitOptions& o, Vec& lo, Vec& hi) {
  if (!(o.min_signal_variance > 0 && o.min_signal_variance < o.max_signal_variance &&
        o.min_length_scale > 0 && o.min_length_scale < o.max_length_scale && o.min_noise_variance > 0 &&
        o.min_noise_variance < o.max_noise_variance))
    throw InvalidInput("GpFitOptions: each hyperparameter range must satisfy 0 < min < max");
  const int m = SquaredExponentialArd::parameter_count(dim);
  const double root_d = std::sqrt(static_cast<double>(dim));
  lo.resize(m);
  hi.resize(m);
  lo[0] = std::log(o.min_signal_variance);
  hi[0] = std::log(o.max_signal_variance);
  lo.segment(1, dim).setConstant(std::log(o.min_length_scale * root_d));
  hi.segment(1, dim).setConstant(std::log(o.max_length_scale * root_d));
  lo[dim + 1] = std::log(std::max(o.min_noise_variance, kMinNoise));
  hi[dim + 1] = std::log(std::max(o.max_noise_variance, 2.0 * kMinNoise));
}

void GaussianProcess::set_log_parameters(const Vec& p) {
  // Checked before clamp_noise indexes p (ASan found the out-of-bounds read on a short p).
  if (p.size() != dim() + 2)
    throw InvalidInput("GaussianProcess::set_log_parameters: expected " + std::to_string(dim() + 2) +
                       " log-parameters (log σ², log ℓ_1..ℓ_d, log σ_n²), got " + std::to_string(p.size()));
  kernel_.set_log_parameters(clamp_noise(p, dim()));
  if (size() > 0) factorise();
}

void GaussianProcess::set_data(const Mat& X, const Vec& y) {
  if (X.rows() != dim())
    throw InvalidInput("GaussianProcess::set_data: X must have d = " + std::to_string(dim()) + " rows, got " +
                       std::to_string(X.rows()));
  if (y.size() != X.cols())
    throw InvalidInput("GaussianProcess::set_data: y has " + std::to_string(y.size()) + " entries for " +
                       std::to_string(X.cols()) + " inputs");
  if (!X.allFinite()) throw InvalidInput("GaussianProcess::set_data: X must be finite");
  if (!y.allFinite()) throw InvalidInput("GaussianProcess::set_data: y must be finite");
  X_ = X;
  Xt_ = X.transpose();
  y_raw_ = y;
  ws_->sqdiff_n = -1;
  standardise();
  if (size() > 0) factorise();
}

void GaussianProcess::set_targets(const Vec& y) {
  if (y.size() != size())
    throw InvalidInput("GaussianProcess::set_targets: y has " + std::to_string(y.size()) + " entries for " +
                       std::to_string(size()) + " inputs");
  if (!y.allFinite()) throw InvalidInput("GaussianProcess::set_targets: y must be finite");
  y_raw_ = y;
  standardise();
  if (size() > 0) solve_targets();
}

void GaussianProcess::solve_targets() {
  alpha_ = L_.triangularView<Eigen::Lower>().solve(y_std_);
  L_.triangularView<Eigen::Lower>().transpose().solveInPlace(alpha_);
  lml_ = -0.5 * y_std_.dot(alpha_) - L_.diagonal().array().log().sum() - 0.5 * size() * kLog2Pi;
}

double GaussianProcess::standardised_residual(const Vec& x, double y) const {
  const GpPrediction p = predict(x);
  const double y_std = (y - y_mean_) / y_scale_;
  return (y_std - p.mean) / std::sqrt(p.variance + kernel_.noise_variance() + jitter_);
}

void GaussianProcess::standardise() {
  const Eigen::Index n = y_raw_.size();
  if (targets_.mode == GpTargetOptions::Mode::fixed_mean) {
    y_mean_ = targets_.mean;
    y_scale_ = 1.0;
    y_std_ = y_raw_.array() - y_mean_;
    return;
  }
  y_mean_ = n > 0 ? y_raw_.mean() : 0.0;
  y_scale_ = 1.0;
  if (n > 1) {
    const double sd = std::sqrt((y_raw_.array() - y_mean_).square().sum() / static_cast<double>(n - 1));
    // A constant record has no scale; keep 1 so the GP stays well defined.
    if (sd > 1e-12 * std::max(1.0, std::abs(y_mean_))) y_scale_ = sd;
  }
  y_std_ = (y_raw_.array() - y_mean_) / y_scale_;
}

void GaussianProcess::factorise() {
  ensure_squared_differences();
  packed_kernel(ws_->sqdiff, kernel_.inverse_squared_length_scales(), kernel_.signal_variance(), ws_->kp);
  if (!factorise_with_jitter(ws_->kp, size(), kernel_.noise_variance(), kernel_.signal_variance(), L_,
                             jitter_)) {
    std::ostringstream msg;
    msg << "GaussianProcess: Cholesky factorisation of the " << size() << " x " << size()
        << " kernel matrix failed even with jitter " << jitter_ / 10.0 << " (log-parameters "
        << kernel_.log_parameters().transpose() << ")";
    throw GpFactorizationError(msg.str());
  }
  L_.triangularView<Eigen::StrictlyUpper>().setZero();
  solve_targets();
}

void GaussianProcess::add_point(const Vec& x, double y) {
  if (x.size() != dim())
    throw InvalidInput("GaussianProcess::add_point: x has size " + std::to_string(x.size()) + ", expected " +
                       std::to_string(dim()));
  if (!x.allFinite() || !std::isfinite(y))
    throw InvalidInput("GaussianProcess::add_point: x and y must be finite");
  const Eigen::Index n = size();
  if (n == 0) {
    set_data(x, Vec::Constant(1, y));
    return;
  }
  // Rank-1 extension: L_new = [L 0; lᵀ λ] with l = L⁻¹k, λ² = k(x,x) + σ_n² + jitter − lᵀl.
  Workspace& w = *ws_;
  kernel_.cross_rows(x, Xt_, w.k);
  w.v = w.k;
  L_.triangularView<Eigen::Lower>().solveInPlace(w.v);
  const Vec& l = w.v;
  const double diag = kernel_.signal_variance() + kernel_.noise_variance() + jitter_;
  const double lambda2 = diag - l.squaredNorm();
  X_.conservativeResize(Eigen::NoChange, n + 1);
  X_.col(n) = x;
  Xt_.conservativeResize(n + 1, Eigen::NoChange);
  Xt_.row(n) = x.transpose();
  y_raw_.conservativeResize(n + 1);
  y_raw_[n] = y;
  standardise();
  if (lambda2 > 1e-12 * diag) {
    L_.conservativeResize(n + 1, n + 1);
    L_.row(n).head(n) = l.transpose();
    L_.col(n).head(n).setZero();
    L_(n, n) = std::sqrt(lambda2);
    solve_targets();
  } else {
    factorise();  // the extension lost positivity (near-duplicate input): refactorise with jitter retries
  }
}

double GaussianProcess::best_standardised_target() const { return size() > 0 ? y_std_.minCoeff() : 0.0; }

GpPrediction GaussianProcess::predict(const Vec& x, bool gradients) const {
  if (x.size() != dim())
    throw InvalidInput("GaussianProcess::predict: x has size " + std::to_string(x.size()) + ", expected " +
                       std::to_string(dim()));
  GpPrediction out;
  const double s2 = kernel_.signal_variance();
  if (size() == 0) {
    out.variance = s2;
    if (gradients) {
      out.mean_gradient = Vec::Zero(dim());
      out.variance_gradient = Vec::Zero(dim());
    }
    return out;
  }
  Workspace& w = *ws_;
  kernel_.cross_rows(x, Xt_, w.k, gradients ? &w.dk : nullptr);
  out.mean = w.k.dot(alpha_);  // μ = k*ᵀ (K + σ_n² I)⁻¹ y   (eq. 13)
  w.v = w.k;
  L_.triangularView<Eigen::Lower>().solveInPlace(w.v);  // v = L⁻¹ k*
  const double var = s2 - w.v.squaredNorm();            // σ² − k*ᵀ (K + σ_n² I)⁻¹ k*   (eq. 13)
  out.variance = std::max(var, 0.0);
  if (gradients) {
    out.mean_gradient = w.dk * alpha_;
    L_.triangularView<Eigen::Lower>().transpose().solveInPlace(w.v);  // β = (K + σ_n² I)⁻¹ k*
    out.variance_gradient = var > 0.0 ? Vec(-2.0 * (w.dk * w.v)) : Vec(Vec::Zero(dim()));
  }
  return out;
}

double GaussianProcess::predict_raw_mean(const Vec& x) const { return y_mean_ + y_scale_ * predict(x).mean; }

void GaussianProcess::ensure_squared_differences() const {
  Workspace& w = *ws_;
  if (w.sqdiff_n == size()) return;
  packed_squared_differences(X_, w.sqdiff);
  w.sqdiff_n = size();
}

double GaussianProcess::log_marginal_likelihood(const Vec& p, Vec* gradient) const {
  const int d = dim();
  if (p.size() != d + 2 || !p.allFinite())
    throw InvalidInput("GaussianProcess::log_marginal_likelihood: expected d + 2 finite log-parameters");
  const Eigen::Index n = size();
  if (gradient != nullptr) gradient->setZero(p.size());
  if (n == 0) return 0.0;
  Workspace& w = *ws_;
  const double s2 = std::exp(p[0]);
  const double noise = std::exp(p[d + 1]);
  w.w = (-2.0 * p.segment(1, d).array()).exp();  // 1/ℓ_i²
  ensure_squared_differences();
  packed_kernel(w.sqdiff, w.w, s2, w.kp);
  double jitter = 0.0;
  if (!factorise_with_jitter(w.kp, n, noise, s2, w.L, jitter))
    return -std::numeric_limits<double>::infinity();
  w.alpha = y_std_;
  w.L.triangularView<Eigen::Lower>().solveInPlace(w.alpha);
  w.L.triangularView<Eigen::Lower>().transpose().solveInPlace(w.alpha);
  const double lml = -0.5 * y_std_.dot(w.alpha) - w.L.diagonal().array().log().sum() - 0.5 * n * kLog2Pi;
  if (gradient == nullptr) return lml;

  // ∂lml/∂p_j = ½ tr((ααᵀ − K⁻¹) ∂K/∂p_j)  (Rasmussen & Williams eq. 5.9). K⁻¹ = L⁻ᵀL⁻¹ is formed only
  // here, for the traces; predictions never use it. W = ααᵀ − K⁻¹ is symmetric: the off-diagonal sums
  // run over the packed lower triangle and count twice.
  inverse_from_cholesky(w.L, w.Kinv, w.M);  // lower triangle of L⁻ᵀL⁻¹, about n³ · 2/3 flops
  double trace_W = 0.0;
  w.m.resize(w.kp.size());
  for (Eigen::Index a = 0; a < n; ++a) {
    const Eigen::Index t0 = pair_index(a, 0);
    const double alpha_a = w.alpha[a];
    for (Eigen::Index b = 0; b < a; ++b) w.m[t0 + b] = (alpha_a * w.alpha[b] - w.Kinv(a, b)) * w.kp[t0 + b];
    trace_W += alpha_a * alpha_a - w.Kinv(a, a);
  }
  Vec& g = *gradient;
  g[0] = w.m.sum() + 0.5 * s2 * trace_W;  // ∂K/∂log σ² = Kf: ½ (2 Σ_{a>b} M_ab + Σ_a W_aa σ²)
  w.traces.noalias() = w.sqdiff.transpose() * w.m;  // Σ_{a>b} M_ab (x_ai − x_bi)²
  g.segment(1, d) = w.traces.cwiseProduct(w.w);     // ∂K/∂log ℓ_i = Kf∘D_i/ℓ_i²: ½·2 Σ_{a>b}
  g[d + 1] = 0.5 * noise * trace_W;                 // ∂K/∂log σ_n² = σ_n² I
  return lml;
}

namespace {

struct FitState {
  const GaussianProcess* gp;
  Vec p, grad;
  Vec best_p;
  double best = -std::numeric_limits<double>::infinity();
  int evaluations = 0;
};

double negative_lml(const std::vector<double>& x, std::vector<double>& grad, void* data) {
  auto* s = static_cast<FitState*>(data);
  for (std::size_t i = 0; i < x.size(); ++i) s->p[static_cast<Eigen::Index>(i)] = x[i];
  const bool want_grad = !grad.empty();
  const double lml = s->gp->log_marginal_likelihood(s->p, want_grad ? &s->grad : nullptr);
  ++s->evaluations;
  if (!std::isfinite(lml)) throw nlopt::forced_stop();  // factorisation failed: abandon this start
  if (lml > s->best) {
    s->best = lml;
    s->best_p = s->p;
  }
  if (want_grad)
    for (std::size_t i = 0; i < grad.size(); ++i) grad[i] = -s->grad[static_cast<Eigen::Index>(i)];
  return -lml;
}

}  // namespace

GpFitResult GaussianProcess::fit(const GpFitOptions& options, const Vec& warm_start, Rng& rng) {
  if (size() == 0) throw InvalidInput("GaussianProcess::fit: no data");
  if (options.random_starts < 0 || options.max_evaluations < 1)
    throw InvalidInput("GpFitOptions: random_starts must be >= 0 and max_evaluations >= 1");
  const int d = dim();
  const int m = SquaredExponentialArd::parameter_count(d);
  Vec lo, hi;
  parameter_bounds(d, options, lo, hi);
  if (warm_start.size() != 0 && (warm_start.size() != m || !warm_start.allFinite()))
    throw InvalidInput("GaussianProcess::fit: warm start must be empty or hold d + 2 finite log-parameters");

  std::vector<Vec> starts;
  starts.push_back(
      (warm_start.size() == m ? warm_start : default_log_parameters(d)).cwiseMax(lo).cwiseMin(hi));
  // Random starts from the central half of each log range: the edges of the box are rarely optimal.
  for (int r = 0; r < options.random_starts; ++r) {
    Vec s(m);
    for (int j = 0; j < m; ++j) {
      const double width = hi[j] - lo[j];
      s[j] = rng.uniform(lo[j] + 0.25 * width, hi[j] - 0.25 * width);
    }
    starts.push_back(s);
  }

  FitState state;
  state.gp = this;
  state.p.resize(m);
  state.grad.resize(m);
  nlopt::opt opt(nlopt::LD_LBFGS, static_cast<unsigned>(m));
  opt.set_lower_bounds(std::vector<double>(lo.data(), lo.data() + m));
  opt.set_upper_bounds(std::vector<double>(hi.data(), hi.data() + m));
  opt.set_min_objective(negative_lml, &state);
  opt.set_maxeval(options.max_evaluations);
  opt.set_ftol_rel(1e-9);
  opt.set_xtol_rel(1e-6);
  for (const Vec& s : starts) {
    std::vector<double> x(s.data(), s.data() + m);
    double f = 0.0;
    try {
      opt.optimize(x, f);
    } catch (const std::exception&) {
      // Round-off limits, forced stops and the like: the best point seen so far is kept in `state`.
    }
  }
  if (!std::isfinite(state.best))
    throw GpFactorizationError(
        "GaussianProcess::fit: the kernel matrix could not be factorised at any start");
  set_log_parameters(state.best_p);
  GpFitResult result;
  result.log_parameters = kernel_.log_parameters();
  result.log_marginal_likelihood = lml_;
  result.evaluations = state.evaluations;
  result.starts = static_cast<int>(starts.size());
  return result;
}

Vec posterior_sample(const GaussianProcess& gp, const Mat& points, Rng& rng, int features) {
  const int d = gp.dim();
  if (points.rows() != d)
    throw InvalidInput("posterior_sample: points must have d = " + std::to_string(d) + " rows");
  if (features < 1) throw InvalidInput("posterior_sample: features must be >= 1");
  const SquaredExponentialArd& k = gp.kernel();
  // Prior sample f(x) = √(2σ²/M) Σ_j w_j cos(ω_jᵀx + b_j): E f(x)f(x') = k(x, x') over the draws.
  Mat W(features, d);
  Vec b(features), w(features);
  for (int j = 0; j < features; ++j) {
    for (int i = 0; i < d; ++i) W(j, i) = rng.normal() / k.length_scales()[i];
    b[j] = rng.uniform(0.0, 2.0 * M_PI);
    w[j] = rng.normal();
  }
  const double scale = std::sqrt(2.0 * k.signal_variance() / features);
  Mat Z;
  auto prior = [&](const Mat& P) {  // in blocks of 128 points: the feature matrix stays small
    Vec out(P.cols());
    for (Eigen::Index c0 = 0; c0 < P.cols(); c0 += 128) {
      const Eigen::Index m = std::min<Eigen::Index>(128, P.cols() - c0);
      Z.noalias() = W * P.middleCols(c0, m);
      Z.colwise() += b;
      Z = Z.array().cos();
      out.segment(c0, m).noalias() = scale * (Z.transpose() * w);
    }
    return out;
  };
  Vec f = prior(points);
  const int n = gp.size();
  if (n == 0) return f;
  // Matheron's update through the factor of K + (σ_n² + jitter) I.
  Vec r = gp.standardised_targets() - prior(gp.inputs());
  const double noise_sd = std::sqrt(k.noise_variance() + gp.jitter());
  for (int i = 0; i < n; ++i) r[i] -= noise_sd * rng.normal();
  const Mat& L = gp.cholesky_factor();
  L.triangularView<Eigen::Lower>().solveInPlace(r);
  L.triangularView<Eigen::Lower>().transpose().solveInPlace(r);
  const Mat Xt = gp.inputs().transpose();
  Vec kv;
  for (Eigen::Index c = 0; c < points.cols(); ++c) {
    k.cross_rows(points.col(c), Xt, kv, nullptr);
    f[c] += kv.dot(r);
  }
  return f;
}

}  // namespace bomhe
