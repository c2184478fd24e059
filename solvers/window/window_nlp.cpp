#include "solvers/window/window_nlp.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "bomhe/models/validation.hpp"

namespace bomhe::detail {

using Ipopt::Index;
using Ipopt::Number;
using ConstMap = Eigen::Map<const Vec>;
using MutMap = Eigen::Map<Vec>;

namespace {

std::string str(long long v) { return std::to_string(v); }

// Ipopt treats a callback returning false as an evaluation error (it cuts the step or stops);
// an exception escaping into Ipopt's C++ core must not happen, so model exceptions become false.
// Non-finite output is an error too: Ipopt 3.11 hands NaN Jacobian or Hessian entries straight
// to MUMPS, whose analysis phase then crashes.
template <class F>
bool guarded(F&& f, const Number* out, Index count) {
  try {
    f();
  } catch (...) {
    return false;
  }
  for (Index i = 0; i < count; ++i)
    if (!std::isfinite(out[i])) return false;
  return true;
}

// For g and ∇f, which Ipopt 3.11 reads through Nrm2 before it looks at the return value: a false
// return leaves its vector unallocated and Nrm2 dereferences null (a crash when a model throws or
// returns NaN in a line-search trial point). A failure is written as NaN instead, which Ipopt
// reports as its own evaluation error (the step is cut, or the solve fails cleanly).
template <class F>
bool guarded_vector(F&& f, Number* out, Index count) {
  if (!guarded(std::forward<F>(f), out, count)) std::fill(out, out + count, std::nan(""));
  return true;
}

double ipopt_bound(double v) {
  if (std::isinf(v)) return v > 0 ? kIpoptInfinity : -kIpoptInfinity;
  return v;
}

}  // namespace

WindowStructure WindowStructure::build(int length, int nx) {
  if (length < 1) throw InvalidInput("window structure: length must be >= 1, got " + str(length));
  if (nx < 1) throw InvalidInput("window structure: nx must be >= 1, got " + str(nx));
  WindowStructure s;
  s.length = length;
  s.nx = nx;
  s.n = (2 * length - 1) * nx;
  s.m = (length - 1) * nx;
  const std::size_t nnz_jac = static_cast<std::size_t>(length - 1) * nx * (nx + 2);
  s.jac_row.reserve(nnz_jac);
  s.jac_col.reserve(nnz_jac);
  // Row i of stage j: −∂f/∂x_j (dense), −I on w_j, +I on x_{j+1}.
  for (int j = 0; j + 1 < length; ++j) {
    for (int i = 0; i < nx; ++i) {
      const Index row = j * nx + i;
      for (int c = 0; c < nx; ++c) {
        s.jac_row.push_back(row);
        s.jac_col.push_back(s.x_offset(j) + c);
      }
      s.jac_row.push_back(row);
      s.jac_col.push_back(s.w_offset(j) + i);
      s.jac_row.push_back(row);
      s.jac_col.push_back(s.x_offset(j + 1) + i);
    }
  }
  const int blocks = 2 * length - 1;
  const std::size_t nnz_h = static_cast<std::size_t>(blocks) * nx * (nx + 1) / 2;
  s.hess_row.reserve(nnz_h);
  s.hess_col.reserve(nnz_h);
  for (int b = 0; b < blocks; ++b) {
    const int off = b * nx;
    for (int r = 0; r < nx; ++r) {
      for (int c = 0; c <= r; ++c) {
        s.hess_row.push_back(off + r);
        s.hess_col.push_back(off + c);
      }
    }
  }
  return s;
}

void validate_window(const WindowProblem& p) {
  const std::string w = "window problem: ";
  if (p.model == nullptr) throw InvalidInput(w + "model is null");
  if (p.meas == nullptr) throw InvalidInput(w + "measurement data (meas) is null");
  if (p.Q_inv == nullptr) throw InvalidInput(w + "process weight Q_inv is null");
  const Model& model = *p.model;
  const int nx = model.nx(), nu = model.nu(), ny = model.ny();
  if (nx < 1 || nu < 0 || ny < 0) {
    throw InvalidInput(w + "model dimensions invalid (nx = " + str(nx) + ", nu = " + str(nu) +
                       ", ny = " + str(ny) + ")");
  }
  if (p.s < 0 || p.t < p.s)
    throw InvalidInput(w + "need 0 <= s <= t, got s = " + str(p.s) + ", t = " + str(p.t));
  const MeasurementData& d = *p.meas;
  if (d.y.rows() != ny)
    throw InvalidInput(w + "measurements y have " + str(d.y.rows()) + " rows, model has ny = " + str(ny));
  if (p.t >= d.y.cols()) {
    throw InvalidInput(w + "window end t = " + str(p.t) + " is past the last measurement sample " +
                       str(d.y.cols() - 1));
  }
  if (static_cast<Eigen::Index>(d.weight_of.size()) < d.y.cols()) {
    throw InvalidInput(w + "measurement data has " + str(static_cast<long long>(d.weight_of.size())) +
                       " weight indices for " + str(d.y.cols()) + " samples");
  }
  if (!d.y.middleCols(p.s, p.length()).allFinite())
    throw InvalidInput(w + "measurement data y holds a non-finite value inside the window");
  for (int k = p.s; k <= p.t; ++k) {
    const int idx = d.weight_of[static_cast<std::size_t>(k)];
    if (idx < 0 || idx >= static_cast<int>(d.weights.size()))
      throw InvalidInput(w + "measurement weight index of sample " + str(k) + " is out of range");
    require_size(d.weights[static_cast<std::size_t>(idx)], ny, ny,
                 w + "measurement weight of sample " + str(k));
  }
  if (p.u != nullptr && p.u->rows() != nu)
    throw InvalidInput(w + "inputs u have " + str(p.u->rows()) + " rows, model has nu = " + str(nu));
  if (nu > 0 && p.length() > 1) {
    if (p.u == nullptr) throw InvalidInput(w + "inputs u are null but the model has nu = " + str(nu));
    if (p.u->cols() < p.t) {
      throw InvalidInput(w + "inputs u have " + str(p.u->cols()) +
                         " columns, the window needs u up to sample " + str(p.t - 1));
    }
    if (!p.u->middleCols(p.s, p.length() - 1).allFinite())
      throw InvalidInput(w + "inputs u hold a non-finite value inside the window");
  }
  require_size(p.x_prior, nx, w + "prior mean x_prior");
  require_finite(p.x_prior, w + "prior mean x_prior");
  require_size(p.P_prior_inv, nx, nx, w + "arrival weight P_prior_inv");
  require_finite(p.P_prior_inv, w + "arrival weight P_prior_inv");
  require_size(*p.Q_inv, nx, nx, w + "process weight Q_inv");
  require_finite(*p.Q_inv, w + "process weight Q_inv");
  require_bounds(p.bounds.x_lo, p.bounds.x_hi, nx, w + "state bounds");
  require_bounds(p.bounds.w_lo, p.bounds.w_hi, nx, w + "noise bounds");
}

void pack_window(const WindowStructure& s, const Mat& x, const Mat& w, Vec& z) {
  z.resize(s.n);
  for (int j = 0; j < s.length; ++j) z.segment(s.x_offset(j), s.nx) = x.col(j);
  for (int j = 0; j + 1 < s.length; ++j) z.segment(s.w_offset(j), s.nx) = w.col(j);
}

void unpack_window(const WindowStructure& s, const Vec& z, Mat& x, Mat& w) {
  x.resize(s.nx, s.length);
  w.resize(s.nx, s.length - 1);
  for (int j = 0; j < s.length; ++j) x.col(j) = z.segment(s.x_offset(j), s.nx);
  for (int j = 0; j + 1 < s.length; ++j) w.col(j) = z.segment(s.w_offset(j), s.nx);
}

void WindowNlp::bind(const WindowProblem& problem, const WindowStructure& structure) {
  const int nx = problem.model->nx();
  if (structure.length != problem.length() || structure.nx != nx)
    throw InvalidInput("window NLP: structure does not match the problem's length or nx");
  p_ = &problem;
  s_ = &structure;
  linear_ = problem.model->as_linear() != nullptr;
  xj_.resize(nx);
  uj_.resize(problem.model->nu());
  r_.resize(problem.model->ny());
  wr_.resize(problem.model->ny());
  tmp_.resize(nx);
  block_.resize(nx, nx);
  sym_q_ = *problem.Q_inv + problem.Q_inv->transpose();
  sym_p_ = problem.P_prior_inv + problem.P_prior_inv.transpose();
  result_.finalized = false;
}

bool WindowNlp::bound_ok(Index n, Index m) const { return p_ != nullptr && n == s_->n && m == s_->m; }

const Vec& WindowNlp::load_x(const Number* z, int j) {
  xj_ = ConstMap(z + s_->x_offset(j), s_->nx);
  return xj_;
}

const Vec& WindowNlp::load_u(int j) {
  if (uj_.size() > 0) uj_ = p_->u->col(p_->s + j);
  return uj_;
}

double WindowNlp::objective(const Vec& z) {
  if (p_ == nullptr || z.size() != s_->n)
    throw InvalidInput("window NLP: objective needs a bound problem and z of size n");
  return objective_raw(z.data());
}

double WindowNlp::objective_raw(const Number* z) {
  const Model& model = *p_->model;
  const MeasurementData& d = *p_->meas;
  double cost = 0.0;
  for (int j = 0; j < s_->length; ++j) {
    const int k = p_->s + j;
    r_ = d.y.col(k) - model.h(load_x(z, j));
    wr_.noalias() = d.weight(k) * r_;
    cost += r_.dot(wr_);
  }
  tmp_ = ConstMap(z, s_->nx) - p_->x_prior;
  cost += tmp_.dot(p_->P_prior_inv * tmp_);
  for (int j = 0; j + 1 < s_->length; ++j) {
    const ConstMap wj(z + s_->w_offset(j), s_->nx);
    cost += wj.dot(*p_->Q_inv * wj);
  }
  return cost;
}

bool WindowNlp::get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag,
                             IndexStyleEnum& index_style) {
  if (p_ == nullptr) return false;
  n = s_->n;
  m = s_->m;
  nnz_jac_g = static_cast<Index>(s_->jac_row.size());
  nnz_h_lag = static_cast<Index>(s_->hess_row.size());
  index_style = C_STYLE;
  return true;
}

bool WindowNlp::get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l, Number* g_u) {
  if (!bound_ok(n, m)) return false;
  const Bounds& b = p_->bounds;
  const int nx = s_->nx;
  for (int j = 0; j < s_->length; ++j) {
    for (int i = 0; i < nx; ++i) {
      const int xi = s_->x_offset(j) + i;
      x_l[xi] = b.x_lo.size() > 0 ? ipopt_bound(b.x_lo[i]) : -kIpoptInfinity;
      x_u[xi] = b.x_hi.size() > 0 ? ipopt_bound(b.x_hi[i]) : kIpoptInfinity;
      if (j + 1 < s_->length) {
        const int wi = s_->w_offset(j) + i;
        x_l[wi] = b.w_lo.size() > 0 ? ipopt_bound(b.w_lo[i]) : -kIpoptInfinity;
        x_u[wi] = b.w_hi.size() > 0 ? ipopt_bound(b.w_hi[i]) : kIpoptInfinity;
      }
    }
  }
  std::fill(g_l, g_l + m, 0.0);
  std::fill(g_u, g_u + m, 0.0);
  return true;
}

bool WindowNlp::get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L, Number* z_U,
                                   Index m, bool init_lambda, Number* lambda) {
  if (!bound_ok(n, m) || start_.z.size() != n) return false;
  if (init_x) MutMap(x, n) = start_.z;
  if (init_z) {
    if (start_.z_lo.size() == n)
      MutMap(z_L, n) = start_.z_lo;
    else
      std::fill(z_L, z_L + n, 0.0);
    if (start_.z_hi.size() == n)
      MutMap(z_U, n) = start_.z_hi;
    else
      std::fill(z_U, z_U + n, 0.0);
  }
  if (init_lambda) {
    if (start_.lambda.size() == m)
      MutMap(lambda, m) = start_.lambda;
    else
      std::fill(lambda, lambda + m, 0.0);
  }
  return true;
}

bool WindowNlp::eval_f(Index n, const Number* x, bool, Number& obj_value) {
  if (!bound_ok(n, s_ ? s_->m : 0)) return false;
  return guarded([&] { obj_value = objective_raw(x); }, &obj_value, 1);
}

// ∇ of ‖y − h(x_j)‖²_W is −Hᵀ(W + Wᵀ) r; the quadratic terms give (M + Mᵀ) v (= 2 M v for
// symmetric M, and exact even when a weight is not symmetric to the last bit).
bool WindowNlp::eval_grad_f(Index n, const Number* x, bool, Number* grad_f) {
  if (!bound_ok(n, s_ ? s_->m : 0)) return false;
  return guarded_vector(
      [&] {
        const Model& model = *p_->model;
        const MeasurementData& d = *p_->meas;
        const int nx = s_->nx;
        for (int j = 0; j < s_->length; ++j) {
          const int k = p_->s + j;
          const Vec& xj = load_x(x, j);
          const Mat& W = d.weight(k);
          r_ = d.y.col(k) - model.h(xj);
          wr_.noalias() = W * r_;
          wr_.noalias() += W.transpose() * r_;
          MutMap(grad_f + s_->x_offset(j), nx).noalias() = -(model.h_jacobian(xj).transpose() * wr_);
        }
        tmp_ = ConstMap(x, nx) - p_->x_prior;
        MutMap(grad_f, nx).noalias() += sym_p_ * tmp_;
        for (int j = 0; j + 1 < s_->length; ++j)
          MutMap(grad_f + s_->w_offset(j), nx).noalias() = sym_q_ * ConstMap(x + s_->w_offset(j), nx);
      },
      grad_f, n);
}

bool WindowNlp::eval_g(Index n, const Number* x, bool, Index m, Number* g) {
  if (!bound_ok(n, m)) return false;
  return guarded_vector(
      [&] {
        const Model& model = *p_->model;
        const int nx = s_->nx;
        for (int j = 0; j + 1 < s_->length; ++j) {
          MutMap(g + j * nx, nx) = ConstMap(x + s_->x_offset(j + 1), nx) - model.f(load_x(x, j), load_u(j)) -
                                   ConstMap(x + s_->w_offset(j), nx);
        }
      },
      g, m);
}

bool WindowNlp::eval_jac_g(Index n, const Number* x, bool, Index m, Index nele_jac, Index* iRow, Index* jCol,
                           Number* values) {
  if (!bound_ok(n, m) || nele_jac != static_cast<Index>(s_->jac_row.size())) return false;
  if (values == nullptr) {
    std::copy(s_->jac_row.begin(), s_->jac_row.end(), iRow);
    std::copy(s_->jac_col.begin(), s_->jac_col.end(), jCol);
    return true;
  }
  return guarded(
      [&] {
        const Model& model = *p_->model;
        const int nx = s_->nx;
        Index pos = 0;
        for (int j = 0; j + 1 < s_->length; ++j) {
          const Mat F = model.f_jacobian(load_x(x, j), load_u(j));
          for (int i = 0; i < nx; ++i) {
            for (int c = 0; c < nx; ++c) values[pos++] = -F(i, c);
            values[pos++] = -1.0;
            values[pos++] = 1.0;
          }
        }
      },
      values, nele_jac);
}

// Lagrangian Hessian σ∇²J + Σ_j λ_jᵀ∇²g_j, block diagonal. Stage block of x_j:
//   σ [Hᵀ(W+Wᵀ)H + Σ_i μ_i ∇²h_i] (μ = −(W+Wᵀ) r)  + σ (P+Pᵀ) for j = 0  − Σ_i λ_{j,i} ∇²f_i(x_j, u_j);
// block of w_j: σ (Q+Qᵀ). For linear models the curvature terms of f and h vanish.
bool WindowNlp::eval_h(Index n, const Number* x, bool, Number obj_factor, Index m, const Number* lambda, bool,
                       Index nele_hess, Index* iRow, Index* jCol, Number* values) {
  if (!bound_ok(n, m) || nele_hess != static_cast<Index>(s_->hess_row.size())) return false;
  if (values == nullptr) {
    std::copy(s_->hess_row.begin(), s_->hess_row.end(), iRow);
    std::copy(s_->hess_col.begin(), s_->hess_col.end(), jCol);
    return true;
  }
  return guarded(
      [&] {
        const Model& model = *p_->model;
        const MeasurementData& d = *p_->meas;
        const int nx = s_->nx;
        Index pos = 0;
        auto write_lower = [&](const Mat& B) {
          for (int r = 0; r < nx; ++r)
            for (int c = 0; c <= r; ++c) values[pos++] = B(r, c);
        };
        for (int j = 0; j < s_->length; ++j) {
          const int k = p_->s + j;
          const Vec& xj = load_x(x, j);
          block_.setZero();
          if (obj_factor != 0.0) {
            const Mat& W = d.weight(k);
            const Mat H = model.h_jacobian(xj);
            const Mat Wsym = W + W.transpose();
            block_.noalias() = obj_factor * (H.transpose() * Wsym * H);
            if (!linear_) {
              r_ = d.y.col(k) - model.h(xj);
              wr_.noalias() = -(Wsym * r_);
              block_ += obj_factor * model.h_hessian(xj, wr_);
            }
            if (j == 0) block_ += obj_factor * sym_p_;
          }
          if (j + 1 < s_->length && !linear_ && lambda != nullptr) {
            tmp_ = ConstMap(lambda + j * nx, nx);
            block_ -= model.f_hessian(xj, load_u(j), tmp_);
          }
          write_lower(block_);
          if (j + 1 < s_->length) write_lower(obj_factor * sym_q_);
        }
      },
      values, nele_hess);
}

void WindowNlp::finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number* z_L,
                                  const Number* z_U, Index m, const Number*, const Number* lambda,
                                  Number obj_value, const Ipopt::IpoptData*,
                                  Ipopt::IpoptCalculatedQuantities*) {
  result_.z = ConstMap(x, n);
  result_.z_lo = ConstMap(z_L, n);
  result_.z_hi = ConstMap(z_U, n);
  result_.lambda = ConstMap(lambda, m);
  result_.objective = obj_value;
  result_.finalized = true;
}

}  // namespace bomhe::detail
