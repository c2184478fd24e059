#include "bomhe/solvers/window/window_problem.hpp"

#include <Eigen/Cholesky>
#include <cmath>

#include "bomhe/models/validation.hpp"

namespace bomhe {

namespace {

// E_oᵀ (R_oo)⁻¹ E_o for the observed components given by mask.
Mat masked_inverse(const Mat& R, const std::vector<bool>& observed) {
  const int ny = static_cast<int>(R.rows());
  std::vector<int> idx;
  for (int i = 0; i < ny; ++i)
    if (observed[static_cast<std::size_t>(i)]) idx.push_back(i);
  Mat W = Mat::Zero(ny, ny);
  if (idx.empty()) return W;
  const int m = static_cast<int>(idx.size());
  Mat Roo(m, m);
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b) Roo(a, b) = R(idx[a], idx[b]);
  Mat inv = Roo.llt().solve(Mat::Identity(m, m));
  for (int a = 0; a < m; ++a)
    for (int b = 0; b < m; ++b) W(idx[a], idx[b]) = inv(a, b);
  return W;
}

}  // namespace

MeasurementData MeasurementData::build(const Mat& y_raw, const Mat& R) {
  require_spd(R, "measurement covariance R", static_cast<int>(y_raw.rows()));
  MeasurementData d;
  d.y.resize(y_raw.rows(), y_raw.cols());
  d.weight_of.reserve(static_cast<std::size_t>(y_raw.cols()));
  d.observed.reserve(static_cast<std::size_t>(y_raw.cols()));
  for (Eigen::Index k = 0; k < y_raw.cols(); ++k) d.add_sample(y_raw.col(k), R, k);
  return d;
}

void MeasurementData::append(const Vec& y_raw, const Mat& R) {
  const Eigen::Index k = y.cols();
  y.conservativeResize(y_raw.size(), k + 1);
  add_sample(y_raw, R, k);
}

void MeasurementData::add_sample(const Vec& y_raw, const Mat& R, Eigen::Index k) {
  const int ny = static_cast<int>(y_raw.size());
  if (weights.empty())
    weights.push_back(masked_inverse(R, std::vector<bool>(static_cast<std::size_t>(ny), true)));
  int count = 0;
  for (int i = 0; i < ny; ++i) {
    const bool ok = std::isfinite(y_raw[i]);
    y(i, k) = ok ? y_raw[i] : 0.0;
    count += ok;
  }
  observed.push_back(count);
  if (count == ny) {  // the common case: no mask, no allocation
    weight_of.push_back(0);
    return;
  }
  std::vector<bool> mask(static_cast<std::size_t>(ny));
  for (int i = 0; i < ny; ++i) mask[static_cast<std::size_t>(i)] = std::isfinite(y_raw[i]);
  Mat W = masked_inverse(R, mask);
  for (std::size_t j = 1; j < weights.size(); ++j) {
    if (weights[j] == W) {
      weight_of.push_back(static_cast<int>(j));
      return;
    }
  }
  weights.push_back(std::move(W));
  weight_of.push_back(static_cast<int>(weights.size() - 1));
}

}  // namespace bomhe

namespace bomhe {

double window_cost(const WindowProblem& p, const Mat& x, const Mat& w) {
  const Model& m = *p.model;
  double cost = 0.0;
  const Vec d0 = x.col(0) - p.x_prior;
  cost += d0.dot(p.P_prior_inv * d0);
  for (int j = 0; j < p.length(); ++j) {
    const int k = p.s + j;
    const Vec r = p.meas->y.col(k) - m.h(x.col(j));
    cost += r.dot(p.meas->weight(k) * r);
  }
  for (int j = 0; j + 1 < p.length(); ++j) cost += w.col(j).dot(*p.Q_inv * w.col(j));
  return cost;
}

}  // namespace bomhe
