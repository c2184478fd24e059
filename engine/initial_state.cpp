#include "bomhe/engine/initial_state.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>

#include "bomhe/models/validation.hpp"
#include "bomhe/solvers/filter/kalman.hpp"

namespace bomhe {

namespace {

void check_sizes(const LinearModel& model, const Mat& u, const Mat& y, const char* what) {
  if (y.rows() != model.ny() || y.cols() < 1)
    throw InvalidInput(std::string(what) + ": y must have " + std::to_string(model.ny()) +
                       " rows and at least one sample");
  if (model.nu() > 0)
    require_size(u, model.nu(), static_cast<int>(y.cols()), std::string(what) + ": input u");
  require_finite(u, std::string(what) + ": input u");
}

}  // namespace

double diffuse_kappa(const Mat& y) {
  double scale = 1.0;
  for (Eigen::Index i = 0; i < y.rows(); ++i) {
    double sum = 0.0;
    int n = 0;
    for (Eigen::Index k = 0; k < y.cols(); ++k)
      if (std::isfinite(y(i, k))) {
        sum += y(i, k) * y(i, k);
        ++n;
      }
    if (n > 0) scale = std::max(scale, sum / n);
  }
  return 1e7 * scale;
}

Mat diffuse_covariance(int nx, const Mat& y) { return diffuse_kappa(y) * Mat::Identity(nx, nx); }

Mat free_run_outputs(const LinearModel& model, const Mat& u, const Vec& x0, Eigen::Index samples) {
  require_size(x0, model.nx(), "free run: initial state x0");
  Mat y(model.ny(), samples);
  Vec x = x0;
  for (Eigen::Index k = 0; k < samples; ++k) {
    y.col(k) = model.C() * x;
    if (k + 1 < samples) x = model.A() * x + (model.nu() > 0 ? model.drive(u.col(k)) : model.c());
  }
  return y;
}

Vec free_run_initial_state(const LinearModel& model, const Mat& u, const Mat& y, const Mat& R) {
  check_sizes(model, u, y, "free-run initial state");
  require_spd(R, "free-run initial state: R", model.ny());
  const int nx = model.nx(), ny = model.ny();
  const Eigen::Index n = y.cols();
  // ŷ_k(x0) = C A^k x0 + C s_k: one weighted row per observed entry.
  const Mat s = free_run_outputs(model, u, Vec::Zero(nx), n);
  int rows = 0;
  for (Eigen::Index k = 0; k < n; ++k)
    for (int i = 0; i < ny; ++i)
      if (std::isfinite(y(i, k))) ++rows;
  if (rows == 0) throw InvalidInput("free-run initial state: no measurement is observed");
  Mat Phi(rows, nx);
  Vec rhs(rows);
  Mat CAk = model.C();
  int r = 0;
  for (Eigen::Index k = 0; k < n; ++k) {
    for (int i = 0; i < ny; ++i) {
      if (!std::isfinite(y(i, k))) continue;
      const double w = 1.0 / std::sqrt(R(i, i));
      Phi.row(r) = w * CAk.row(i);
      rhs[r] = w * (y(i, k) - s(i, k));
      ++r;
    }
    CAk = CAk * model.A();
  }
  if (!Phi.allFinite()) {
    // An unstable A overflows A^k on a long record: fit x0 on the samples before that.
    Eigen::Index last = 0;
    while (last < rows && Phi.row(last).allFinite()) ++last;
    Phi.conservativeResize(last, Eigen::NoChange);
    rhs.conservativeResize(last);
  }
  return Phi.colPivHouseholderQr().solve(rhs);
}

Vec smoothed_initial_state(const LinearModel& model, const Mat& u, const Mat& y, const Mat& Q, const Mat& R) {
  check_sizes(model, u, y, "smoothed initial state");
  require_spd(Q, "smoothed initial state: Q", model.nx());
  require_spd(R, "smoothed initial state: R", model.ny());
  const Mat uu = model.nu() > 0 ? u : Mat(0, y.cols());
  Vec x0;
  try {
    x0 = diffuse_initial_state(model, uu, y, Q, R);
  } catch (const NumericalFailure&) {
    // The inputs were checked above: a failure here is a filter that overflowed (an unstable,
    // undetectable model). Fall back as documented.
  }
  if (x0.size() == model.nx() && x0.allFinite()) return x0;
  x0 = free_run_initial_state(model, uu, y, R);
  return x0.allFinite() ? x0 : Vec(Vec::Zero(model.nx()));
}

}  // namespace bomhe
