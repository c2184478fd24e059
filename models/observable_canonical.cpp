#include "bomhe/models/observable_canonical.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

namespace bomhe {

namespace {

// ν_ij: how many of output j's rows c_j A^k enter c_i A^{ν_i}.
int coupling(const std::vector<int>& nu, int i, int j) {
  return j < i ? std::min(nu[static_cast<std::size_t>(i)] + 1, nu[static_cast<std::size_t>(j)])
               : std::min(nu[static_cast<std::size_t>(i)], nu[static_cast<std::size_t>(j)]);
}

std::vector<int> block_starts(const std::vector<int>& nu) {
  std::vector<int> b(nu.size(), 0);
  for (std::size_t i = 1; i < nu.size(); ++i) b[i] = b[i - 1] + nu[i - 1];
  return b;
}

}  // namespace

std::vector<std::pair<int, int>> ObservableCanonical::free_A() const {
  std::vector<std::pair<int, int>> out;
  const std::vector<int> b = block_starts(indices);
  const int p = static_cast<int>(indices.size());
  for (int i = 0; i < p; ++i) {
    if (indices[static_cast<std::size_t>(i)] == 0) continue;
    const int row = b[static_cast<std::size_t>(i)] + indices[static_cast<std::size_t>(i)] - 1;
    for (int j = 0; j < p; ++j)
      for (int k = 0; k < coupling(indices, i, j); ++k)
        out.emplace_back(row, b[static_cast<std::size_t>(j)] + k);
  }
  return out;
}

ObservableCanonical observable_canonical(const LinearModel& m) {
  const int nx = m.nx(), p = m.ny();
  const Mat& A = m.A();
  const Mat& C = m.C();
  // Crate order c_1, …, c_p, c_1 A, …: keep a row when it is independent of those kept before.
  std::vector<int> nu(static_cast<std::size_t>(p), 0);
  std::vector<bool> active(static_cast<std::size_t>(p), true);
  Mat basis(nx, 0);  // orthonormal columns spanning the kept rows
  Mat rows = C;      // c_i A^k for the current k
  int kept = 0;
  for (int k = 0; k < nx && kept < nx; ++k) {
    for (int i = 0; i < p && kept < nx; ++i) {
      if (!active[static_cast<std::size_t>(i)]) continue;
      Vec r = rows.row(i).transpose();
      const double norm = r.norm();
      for (int pass = 0; pass < 2; ++pass) r -= basis * (basis.transpose() * r);  // re-orthogonalised
      if (!(norm > 0.0) || r.norm() <= 1e-10 * norm) {
        active[static_cast<std::size_t>(i)] = false;
        continue;
      }
      basis.conservativeResize(nx, kept + 1);
      basis.col(kept) = r / r.norm();
      ++kept;
      ++nu[static_cast<std::size_t>(i)];
    }
    rows = rows * A;
  }
  if (kept < nx)
    throw InvalidInput(
        "observable canonical form: the model is not observable (rank of the observability "
        "matrix " +
        std::to_string(kept) + " < nx = " + std::to_string(nx) + ")");
  const std::vector<int> b = block_starts(nu);
  Mat T(nx, nx);
  for (int i = 0; i < p; ++i) {
    Vec r = C.row(i).transpose();
    for (int k = 0; k < nu[static_cast<std::size_t>(i)]; ++k) {
      T.row(b[static_cast<std::size_t>(i)] + k) = r.transpose();
      r = A.transpose() * r;
    }
  }
  const Eigen::FullPivLU<Mat> lu(T);
  const Mat Tinv = lu.inverse();
  Mat An = T * A * Tinv, Cn = C * Tinv;
  const Mat Bn = T * m.B();
  const Vec cn = T * m.c();
  ObservableCanonical out{LinearModel(Mat::Identity(1, 1), Mat::Zero(1, 0), Mat::Identity(1, 1)), T, nu};
  // Exact structure: shifts, zeros outside the α, unit rows of C.
  Mat As = Mat::Zero(nx, nx);
  for (int i = 0; i < p; ++i)
    for (int k = 0; k + 1 < nu[static_cast<std::size_t>(i)]; ++k)
      As(b[static_cast<std::size_t>(i)] + k, b[static_cast<std::size_t>(i)] + k + 1) = 1.0;
  for (const auto& rc : out.free_A()) As(rc.first, rc.second) = An(rc.first, rc.second);
  Mat Cs = Mat::Zero(p, nx);
  for (int i = 0; i < p; ++i) {
    if (nu[static_cast<std::size_t>(i)] > 0) {
      Cs(i, b[static_cast<std::size_t>(i)]) = 1.0;
    } else {  // an output that adds no state: a combination of the earlier outputs' first states
      for (int j = 0; j < i; ++j)
        if (nu[static_cast<std::size_t>(j)] > 0)
          Cs(i, b[static_cast<std::size_t>(j)]) = Cn(i, b[static_cast<std::size_t>(j)]);
    }
  }
  out.model = LinearModel(As, Bn, Cs, cn);
  return out;
}

}  // namespace bomhe
