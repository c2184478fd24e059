#include "python_model.hpp"

#include <pybind11/numpy.h>

#include <cmath>
#include <limits>

#include "convert.hpp"

namespace bomhe::python {

void CallbackError::store(py::error_already_set&& e) {
  const std::thread::id me = std::this_thread::get_id();
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& entry : errors_)
    if (entry.first == me) return;
  errors_.emplace_back(me, std::move(e));
}

bool CallbackError::set() const {
  const std::thread::id me = std::this_thread::get_id();
  std::lock_guard<std::mutex> lock(mutex_);
  for (const auto& entry : errors_)
    if (entry.first == me) return true;
  return false;
}

void CallbackError::rethrow_if_set() {
  const std::thread::id me = std::this_thread::get_id();
  std::optional<py::error_already_set> e;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = errors_.begin(); it != errors_.end(); ++it)
      if (it->first == me) {
        e.emplace(std::move(it->second));
        errors_.erase(it);
        break;
      }
  }
  if (e) throw py::error_already_set(*e);
}

HessianMode parse_hessian_mode(const std::string& text) {
  if (text == "gauss-newton") return HessianMode::gauss_newton;
  if (text == "finite-difference") return HessianMode::finite_difference;
  throw InvalidInput("hessian: expected \"gauss-newton\" or \"finite-difference\", got \"" + text + "\"");
}

namespace {

// Central-difference step for component x_i (cube root of the machine epsilon, scaled).
double fd_step(double xi) {
  return std::cbrt(std::numeric_limits<double>::epsilon()) * std::max(1.0, std::abs(xi));
}

py::array copy_to_numpy(const Vec& v) {
  py::array_t<double> a(v.size());
  std::copy(v.data(), v.data() + v.size(), a.mutable_data());
  return std::move(a);
}

// Σ_i w_i ∇² g_i by central differences of the gradient x -> J(x)ᵀ w, symmetrised.
template <class Jacobian>
Mat fd_contracted_hessian(const Vec& x, const Vec& w, Jacobian jacobian) {
  const Eigen::Index n = x.size();
  Mat H(n, n);
  Vec xp = x, xm = x;
  for (Eigen::Index j = 0; j < n; ++j) {
    const double step = fd_step(x[j]);
    xp[j] = x[j] + step;
    xm[j] = x[j] - step;
    H.col(j) = (jacobian(xp).transpose() * w - jacobian(xm).transpose() * w) / (2 * step);
    xp[j] = xm[j] = x[j];
  }
  return 0.5 * (H + H.transpose());
}

}  // namespace

PythonModel::PythonModel(py::object f, py::object h, int nx, int nu, int ny, py::object jacobian_f,
                         py::object jacobian_h, HessianMode hessian)
    : f_(std::move(f)),
      h_(std::move(h)),
      jf_(std::move(jacobian_f)),
      jh_(std::move(jacobian_h)),
      nx_(nx),
      nu_(nu),
      ny_(ny),
      hessian_(hessian) {
  if (nx < 1) throw InvalidInput("nx: must be at least 1, got " + std::to_string(nx));
  if (nu < 0) throw InvalidInput("nu: must be at least 0, got " + std::to_string(nu));
  if (ny < 1) throw InvalidInput("ny: must be at least 1, got " + std::to_string(ny));
  if (!PyCallable_Check(f_.ptr())) throw InvalidInput("f: must be callable");
  if (!PyCallable_Check(h_.ptr())) throw InvalidInput("h: must be callable");
  if (!jf_.is_none() && !PyCallable_Check(jf_.ptr()))
    throw InvalidInput("jacobian_f: must be callable or None");
  if (!jh_.is_none() && !PyCallable_Check(jh_.ptr()))
    throw InvalidInput("jacobian_h: must be callable or None");
}

PythonModel::~PythonModel() {
  // The last reference may go from C++ code that released the GIL.
  py::gil_scoped_acquire gil;
  f_ = py::object();
  h_ = py::object();
  jf_ = py::object();
  jh_ = py::object();
}

Vec PythonModel::call_vector(const py::object& fn, const char* name, const Vec& x, const Vec* u,
                             int n) const {
  if (error_->set()) throw CallbackFailed();
  py::gil_scoped_acquire gil;
  try {
    py::object r = u ? fn(copy_to_numpy(x), copy_to_numpy(*u)) : fn(copy_to_numpy(x));
    try {
      Vec v = vector(r, std::string(name) + " (return value)", n);
      if (!v.allFinite()) warn_non_finite(name);
      return v;
    } catch (const InvalidInput& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
      throw py::error_already_set();
    }
  } catch (py::error_already_set& e) {
    error_->store(std::move(e));
    throw CallbackFailed();
  }
}

Mat PythonModel::call_matrix(const py::object& fn, const char* name, const Vec& x, const Vec* u,
                             int rows) const {
  if (error_->set()) throw CallbackFailed();
  py::gil_scoped_acquire gil;
  try {
    py::object r = u ? fn(copy_to_numpy(x), copy_to_numpy(*u)) : fn(copy_to_numpy(x));
    try {
      Mat m = matrix(r, std::string(name) + " (return value)", rows, nx_);
      if (!m.allFinite()) warn_non_finite(name);
      return m;
    } catch (const InvalidInput& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
      throw py::error_already_set();
    }
  } catch (py::error_already_set& e) {
    error_->store(std::move(e));
    throw CallbackFailed();
  }
}

void PythonModel::warn_non_finite(const char* name) const {
  if (warned_.exchange(true)) return;
  const std::string text = std::string("bomhe.Model: ") + name +
                           " returned a NaN or infinite value; the windows that see it fail and their "
                           "estimates are the prediction (warned once per model)";
  if (PyErr_WarnEx(PyExc_RuntimeWarning, text.c_str(), 1) != 0) throw py::error_already_set();  // -W error
}

Vec PythonModel::f(const Vec& x, const Vec& u) const {
  const Vec u0 = u.size() ? u : Vec(Vec::Zero(nu_));
  return call_vector(f_, "f", x, &u0, nx_);
}

Vec PythonModel::h(const Vec& x) const { return call_vector(h_, "h", x, nullptr, ny_); }

Mat PythonModel::f_jacobian(const Vec& x, const Vec& u) const {
  const Vec u0 = u.size() ? u : Vec(Vec::Zero(nu_));
  if (!jf_.is_none()) return call_matrix(jf_, "jacobian_f", x, &u0, nx_);
  Mat J(nx_, nx_);
  Vec xp = x, xm = x;
  for (int j = 0; j < nx_; ++j) {
    const double step = fd_step(x[j]);
    xp[j] = x[j] + step;
    xm[j] = x[j] - step;
    J.col(j) = (f(xp, u0) - f(xm, u0)) / (2 * step);
    xp[j] = xm[j] = x[j];
  }
  return J;
}

Mat PythonModel::h_jacobian(const Vec& x) const {
  if (!jh_.is_none()) return call_matrix(jh_, "jacobian_h", x, nullptr, ny_);
  Mat J(ny_, nx_);
  Vec xp = x, xm = x;
  for (int j = 0; j < nx_; ++j) {
    const double step = fd_step(x[j]);
    xp[j] = x[j] + step;
    xm[j] = x[j] - step;
    J.col(j) = (h(xp) - h(xm)) / (2 * step);
    xp[j] = xm[j] = x[j];
  }
  return J;
}

Mat PythonModel::f_hessian(const Vec& x, const Vec& u, const Vec& lambda) const {
  if (hessian_ == HessianMode::gauss_newton) return Mat::Zero(nx_, nx_);
  return fd_contracted_hessian(x, lambda, [&](const Vec& z) { return f_jacobian(z, u); });
}

Mat PythonModel::h_hessian(const Vec& x, const Vec& mu) const {
  if (hessian_ == HessianMode::gauss_newton) return Mat::Zero(nx_, nx_);
  return fd_contracted_hessian(x, mu, [&](const Vec& z) { return h_jacobian(z); });
}

}  // namespace bomhe::python
