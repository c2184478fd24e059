#pragma once
// bomhe::Model implemented by Python callables (bomhe.Model in Python).
//
// f(x, u) -> x_next and h(x) -> y are called once per sample, with 1-D float64 arrays (x of size nx,
// u of size nu; u is an empty array when nu = 0), and must return 1-D arrays of size nx / ny.
// Jacobians: jacobian_f(x, u) -> (nx, nx) and jacobian_h(x) -> (ny, nx) when given, else central
// finite differences, 2 nx calls of f (or h) per Jacobian. Second derivatives for Ipopt's exact
// Hessian: "gauss-newton" (zero, the default: Ipopt then sees the Gauss-Newton Hessian of the
// window cost) or "finite-difference" (central differences of the Jacobian contracted with the
// multipliers: 2 nx Jacobian evaluations per Hessian).
//
// Every callback re-acquires the GIL. The first Python exception raised inside a callback (or a
// wrong-shaped return value, as ValueError) is kept in error(); the callback then throws
// CallbackFailed, and every later callback of that run throws it at once, so the run stops (Ipopt
// turns it into a failed window, other paths unwind). The caller rethrows error() after the run
// with the GIL held. Errors are kept per thread: two threads estimating with one model each see
// their own. A callback that returns NaN or ±inf gives a RuntimeWarning (once per model): the
// windows that see it fail, and the estimates there are predictions.

#include <pybind11/pybind11.h>

#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "bomhe/models/model.hpp"

namespace bomhe::python {

namespace py = pybind11;

struct CallbackFailed : std::runtime_error {
  CallbackFailed() : std::runtime_error("a Python callback raised an exception") {}
};

// The first Python error of a run, shared by the callbacks that may raise it; one per thread.
class CallbackError {
 public:
  void store(py::error_already_set&& e);
  bool set() const;
  // With the GIL held: rethrows and clears the stored error of this thread, if any.
  void rethrow_if_set();

 private:
  mutable std::mutex mutex_;
  std::vector<std::pair<std::thread::id, py::error_already_set>> errors_;
};

enum class HessianMode { gauss_newton, finite_difference };
// "gauss-newton" or "finite-difference" (InvalidInput naming `hessian` otherwise).
HessianMode parse_hessian_mode(const std::string& text);

class PythonModel final : public Model {
 public:
  PythonModel(py::object f, py::object h, int nx, int nu, int ny, py::object jacobian_f,
              py::object jacobian_h, HessianMode hessian);
  ~PythonModel() override;

  int nx() const override { return nx_; }
  int nu() const override { return nu_; }
  int ny() const override { return ny_; }
  Vec f(const Vec& x, const Vec& u) const override;
  Vec h(const Vec& x) const override;
  Mat f_jacobian(const Vec& x, const Vec& u) const override;
  Mat h_jacobian(const Vec& x) const override;
  Mat f_hessian(const Vec& x, const Vec& u, const Vec& lambda) const override;
  Mat h_hessian(const Vec& x, const Vec& mu) const override;

  CallbackError& error() const { return *error_; }
  HessianMode hessian() const { return hessian_; }
  bool analytic_f_jacobian() const { return !jf_.is_none(); }
  bool analytic_h_jacobian() const { return !jh_.is_none(); }
  // The callables (with the GIL held), for pickling.
  const py::object& f_callable() const { return f_; }
  const py::object& h_callable() const { return h_; }
  const py::object& jacobian_f_callable() const { return jf_; }
  const py::object& jacobian_h_callable() const { return jh_; }

 private:
  Vec call_vector(const py::object& fn, const char* name, const Vec& x, const Vec* u, int n) const;
  Mat call_matrix(const py::object& fn, const char* name, const Vec& x, const Vec* u, int rows) const;
  // With the GIL held: a RuntimeWarning the first time a callback returns a non-finite value.
  void warn_non_finite(const char* name) const;

  py::object f_, h_, jf_, jh_;
  int nx_, nu_, ny_;
  HessianMode hessian_;
  std::shared_ptr<CallbackError> error_ = std::make_shared<CallbackError>();
  mutable std::atomic<bool> warned_{false};
};

}  // namespace bomhe::python
