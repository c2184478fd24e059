#include "bomhe/solvers/window/window_problem.hpp"

#include <Eigen/Cholesky>
#include <cmath>
#include <string>

#include "bomhe/models/linear_model.hpp"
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

[[noreturn]] void bad_window(const char* who, const std::string& msg) {
  throw InvalidInput(std::string(who) + ": " + msg);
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

const LinearModel& require_linear_window(const WindowProblem& pb, const char* who) {
  if (pb.model == nullptr) bad_window(who, "problem.model is null");
  const LinearModel* lin = pb.model->as_linear();
  if (lin == nullptr) bad_window(who, "the model is not linear (use the Ipopt window solver)");
  const int nx = lin->nx(), nu = lin->nu(), ny = lin->ny();
  if (pb.meas == nullptr) bad_window(who, "problem.meas is null");
  if (pb.Q_inv == nullptr) bad_window(who, "problem.Q_inv is null");
  if (pb.s < 0 || pb.t < pb.s)
    bad_window(who,
               "window s = " + std::to_string(pb.s) + ", t = " + std::to_string(pb.t) + " needs 0 <= s <= t");
  const MeasurementData& md = *pb.meas;
  if (md.y.rows() != ny)
    bad_window(who, "measurements have " + std::to_string(md.y.rows()) +
                        " rows, the model ny = " + std::to_string(ny));
  if (pb.t >= md.y.cols() || static_cast<std::size_t>(pb.t) >= md.weight_of.size())
    bad_window(who, "window end t = " + std::to_string(pb.t) + " is past the record (" +
                        std::to_string(md.y.cols()) + " samples)");
  if (nu > 0) {
    if (pb.u == nullptr)
      bad_window(who, "problem.u is null but the model has " + std::to_string(nu) + " inputs");
    if (pb.u->rows() != nu || pb.u->cols() < pb.t)
      bad_window(who, "inputs u must be " + std::to_string(nu) + " x (at least " + std::to_string(pb.t) +
                          "), got " + std::to_string(pb.u->rows()) + "x" + std::to_string(pb.u->cols()));
  }
  if (pb.x_prior.size() != nx || !pb.x_prior.allFinite())
    bad_window(who, "x_prior must be a finite vector of size " + std::to_string(nx));
  if (pb.P_prior_inv.rows() != nx || pb.P_prior_inv.cols() != nx || !pb.P_prior_inv.allFinite())
    bad_window(who,
               "P_prior_inv must be a finite " + std::to_string(nx) + "x" + std::to_string(nx) + " matrix");
  if (pb.Q_inv->rows() != nx || pb.Q_inv->cols() != nx || !pb.Q_inv->allFinite())
    bad_window(who, "Q_inv must be a finite " + std::to_string(nx) + "x" + std::to_string(nx) + " matrix");
  return *lin;
}

}  // namespace bomhe
