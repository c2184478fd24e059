// Subspace identification on SLICOT IB01AD / IB01BD / IB01CD (libslicot, Fortran 77).
#include "bomhe/solvers/identification/subspace_identification.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "bomhe/solvers/identification/identified_model.hpp"

// SLICOT has no C header: the prototypes follow the routines' documented argument lists, with
// gfortran's calling convention (every argument by reference, trailing underscore, one hidden
// string length per CHARACTER argument appended at the end, of type size_t since gfortran 8).
extern "C" {
void ib01ad_(const char* meth, const char* alg, const char* jobd, const char* batch, const char* conct,
             const char* ctrl, const int* nobr, const int* m, const int* l, const int* nsmp, const double* u,
             const int* ldu, const double* y, const int* ldy, int* n, double* r, const int* ldr, double* sv,
             const double* rcond, const double* tol, int* iwork, double* dwork, const int* ldwork, int* iwarn,
             int* info, std::size_t, std::size_t, std::size_t, std::size_t, std::size_t, std::size_t);
void ib01bd_(const char* meth, const char* job, const char* jobck, const int* nobr, const int* n,
             const int* m, const int* l, const int* nsmpl, double* r, const int* ldr, double* a,
             const int* lda, double* c, const int* ldc, double* b, const int* ldb, double* d, const int* ldd,
             double* q, const int* ldq, double* ry, const int* ldry, double* s, const int* lds, double* k,
             const int* ldk, const double* tol, int* iwork, double* dwork, const int* ldwork, int* bwork,
             int* iwarn, int* info, std::size_t, std::size_t, std::size_t);
void ib01cd_(const char* jobx0, const char* comuse, const char* job, const int* n, const int* m, const int* l,
             const int* nsmp, const double* a, const int* lda, double* b, const int* ldb, const double* c,
             const int* ldc, double* d, const int* ldd, double* u, const int* ldu, const double* y,
             const int* ldy, double* x0, double* v, const int* ldv, const double* tol, int* iwork,
             double* dwork, const int* ldwork, int* iwarn, int* info, std::size_t, std::size_t, std::size_t);
}

namespace bomhe {
namespace {

// Owns the workspace of one SLICOT call; grows it when the routine reports (INFO = -index of
// LDWORK) that more is needed, with the minimum it returns in DWORK(1).
struct Workspace {
  std::vector<double> dwork;
  std::vector<int> iwork;
  std::vector<int> bwork;
  Workspace(long ldwork, long liwork, long lbwork = 0)
      : dwork(static_cast<std::size_t>(std::max(1L, ldwork))),
        iwork(static_cast<std::size_t>(std::max(1L, liwork))),
        bwork(static_cast<std::size_t>(std::max(1L, lbwork))) {}
  int ldwork() const { return static_cast<int>(dwork.size()); }
  // Returns true when the call should be repeated with the enlarged workspace.
  bool grow_if_asked(int info, int ldwork_index) {
    if (info != -ldwork_index) return false;
    const double wanted = dwork[0];
    if (!(wanted > static_cast<double>(dwork.size()))) return false;
    dwork.assign(static_cast<std::size_t>(wanted) + 1, 0.0);
    return true;
  }
};

std::string method_name(SubspaceMethod m) {
  switch (m) {
    case SubspaceMethod::moesp:
      return "moesp";
    case SubspaceMethod::n4sid:
      return "n4sid";
    case SubspaceMethod::combined:
      return "combined";
  }
  return "?";
}

[[noreturn]] void fail(const std::string& routine, int info, const std::string& meaning) {
  std::ostringstream os;
  os << "SLICOT " << routine << " failed (INFO = " << info << "): " << meaning;
  throw NumericalFailure(os.str());
}

std::string illegal_argument(int info) {
  return "argument " + std::to_string(-info) +
         " had an illegal value (a bug in bomhe's call; please report it)";
}

// Components are named as the record's columns (u1.., y1..) and samples counted from 1, as the rows
// of a record file after its header. NaN in y is a missing sample (accepted); NaN in u is not.
void check_finite(const Mat& m, const char* name) {
  for (Eigen::Index k = 0; k < m.cols(); ++k)
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
      const bool missing_output = name[0] == 'y' && std::isnan(m(i, k));
      if (std::isfinite(m(i, k)) || missing_output) continue;
      std::ostringstream os;
      os << "subspace identification: " << name << i + 1 << " is "
         << (std::isnan(m(i, k)) ? "NaN" : "infinite") << " at sample " << k + 1 << " of " << m.cols()
         << " (counted from 1)";
      if (name[0] == 'y') os << " (a missing output is NaN)";
      throw InvalidInput(os.str());
    }
}

// A constant input or two proportional (linearly dependent) inputs make B unidentifiable: an
// error. An input that is only weakly exciting over 2s lags (a band-limited multisine, as in the
// Cascaded Tanks benchmark) is legitimate data: a warning.
void check_inputs_exciting(const Mat& u, int s, std::vector<std::string>& warnings) {
  const int m = static_cast<int>(u.rows());
  const int T = static_cast<int>(u.cols());
  for (int i = 0; i < m; ++i) {
    const double mean = u.row(i).mean();
    const double spread = (u.row(i).array() - mean).abs().maxCoeff();
    if (!(spread > 1e-12 * std::max(1.0, std::abs(mean)))) {
      std::ostringstream os;
      os << "subspace identification: input u" << i + 1 << " is constant (" << mean
         << "): its effect cannot be told from the initial state; B is not identifiable";
      throw InvalidInput(os.str());
    }
  }
  const Mat centred = u.colwise() - u.rowwise().mean();
  const auto condition_of = [](const Mat& G) {
    Eigen::SelfAdjointEigenSolver<Mat> eig(G, Eigen::EigenvaluesOnly);
    const double lo = eig.eigenvalues()(0), hi = eig.eigenvalues()(G.rows() - 1);
    return lo > 0 ? hi / lo : INFINITY;
  };
  if (m > 1) {
    // Correlation matrix of the inputs (scale free).
    const Vec scale = centred.rowwise().norm().cwiseInverse();
    const Mat N = scale.asDiagonal() * centred;
    const double cond = condition_of(N * N.transpose());
    if (!(cond < 1e10)) {
      std::ostringstream os;
      os << "subspace identification: the inputs are linearly dependent (correlation matrix condition "
         << cond << "): B is not identifiable; drop a redundant input";
      throw InvalidInput(os.str());
    }
  }
  // Gram matrix of the 2s-block-row Hankel matrix of the mean-removed input.
  const int rows = 2 * s * m, cols = T - 2 * s + 1;
  Mat H(rows, cols);
  for (int b = 0; b < 2 * s; ++b) H.middleRows(b * m, m) = centred.middleCols(b, cols);
  Mat G = Mat::Zero(rows, rows);
  G.selfadjointView<Eigen::Lower>().rankUpdate(H);
  G = G.selfadjointView<Eigen::Lower>();
  const double cond = condition_of(G);
  if (!(cond < 1e12)) {
    std::ostringstream os;
    os << "the input is weakly exciting over 2s = " << 2 * s << " lags (block-Hankel condition ";
    if (std::isfinite(cond))
      os << cond;
    else
      os << "beyond rounding";
    os << ", e.g. band-limited): B and the order may be poorly determined; fewer block rows may help";
    warnings.push_back(os.str());
  }
}

}  // namespace

Mat steady_state_prediction_covariance(const Mat& A, const Mat& C, const Mat& Q, const Mat& R, const Mat& S) {
  const Eigen::Index n = A.rows(), l = C.rows();
  if (A.cols() != n || C.cols() != n || Q.rows() != n || Q.cols() != n || R.rows() != l || R.cols() != l ||
      S.rows() != n || S.cols() != l)
    throw InvalidInput("steady_state_prediction_covariance: dimensions of A, C, Q, R, S do not agree");
  Eigen::LLT<Mat> llt_r(R);
  if (llt_r.info() != Eigen::Success)
    throw InvalidInput("steady_state_prediction_covariance: R is not positive definite");
  Mat X = Q;
  for (int it = 0; it < 200000; ++it) {
    const Mat G = A * X * C.transpose() + S;
    const Mat Re = C * X * C.transpose() + R;
    Mat Xn = A * X * A.transpose() + Q - G * Re.ldlt().solve(G.transpose());
    Xn = 0.5 * (Xn + Xn.transpose()).eval();
    if (!Xn.allFinite()) break;
    const double change = (Xn - X).norm();
    X = Xn;
    if (change <= 1e-13 * std::max(1.0, X.norm())) return X;
  }
  throw InvalidInput(
      "steady_state_prediction_covariance: the Riccati recursion did not converge (is (A, C) detectable?)");
}

namespace {

// ---- Step 1: the checks before SLICOT sees the data, and the record's layout: the block rows s and
// the segments of samples whose outputs are all observed. A sample with a missing output breaks the
// record there: SLICOT builds its block-Hankel rows within each segment (sequential processing of
// unconnected batches), so no row spans a gap; segments shorter than 2s hold no row and are left out.
struct Layout {
  int s = 0, T = 0;
  std::vector<std::pair<int, int>> segments;  // [first, end) of the segments used
  int used = 0;                               // samples in them
  bool complete() const { return segments.size() == 1 && segments[0].first == 0 && segments[0].second == T; }
};

std::vector<std::pair<int, int>> complete_runs(const Mat& y) {
  std::vector<std::pair<int, int>> runs;
  const int T = static_cast<int>(y.cols());
  for (int k = 0; k < T;) {
    while (k < T && !y.col(k).allFinite()) ++k;
    const int first = k;
    while (k < T && y.col(k).allFinite()) ++k;
    if (k > first) runs.emplace_back(first, k);
  }
  return runs;
}

void check_outputs_vary(const Mat& y) {
  for (Eigen::Index i = 0; i < y.rows(); ++i) {
    double sum = 0.0, lo = INFINITY, hi = -INFINITY;
    int count = 0;
    for (Eigen::Index k = 0; k < y.cols(); ++k)
      if (std::isfinite(y(i, k))) {
        sum += y(i, k);
        lo = std::min(lo, y(i, k));
        hi = std::max(hi, y(i, k));
        ++count;
      }
    const double mean = count ? sum / count : 0.0;
    if (!(std::max(hi - mean, mean - lo) > 1e-12 * std::max(1.0, std::abs(mean)))) {
      std::ostringstream os;
      os << "subspace identification: output y" << i + 1 << " is constant (" << mean
         << "): nothing to identify";
      throw InvalidInput(os.str());
    }
  }
}

Layout check_record(const Mat& u, const Mat& y, const SubspaceOptions& options) {
  const int l = static_cast<int>(y.rows());
  const int T = static_cast<int>(y.cols());
  if (l == 0 || T == 0)
    throw InvalidInput("subspace identification: empty record (no outputs or no samples)");
  const int m = static_cast<int>(u.rows());
  if (m > 0 && u.cols() != y.cols()) {
    std::ostringstream os;
    os << "subspace identification: u has " << u.cols() << " samples but y has " << T;
    throw InvalidInput(os.str());
  }
  check_finite(u, "u");
  check_finite(y, "y");
  if (options.order < 0) throw InvalidInput("subspace identification: order must be >= 0 (0 = automatic)");
  if (options.block_rows < 0 || options.block_rows == 1)
    throw InvalidInput("subspace identification: block rows must be >= 2 (0 = automatic)");
  Layout layout;
  layout.T = T;
  const std::vector<std::pair<int, int>> runs = complete_runs(y);
  int complete = 0;
  for (const auto& r : runs) complete += r.second - r.first;
  int& s = layout.s;
  s = options.block_rows;
  if (s == 0) s = std::max(2, std::min(15, (complete + 1) / (2 * (m + l + 1))));
  for (const auto& r : runs)
    if (r.second - r.first >= 2 * s || runs.size() == 1) {
      layout.segments.push_back(r);
      layout.used += r.second - r.first;
    }
  const long needed = 2L * (m + l + 1) * s - 1;
  if (layout.used < needed) {
    std::ostringstream os;
    os << "subspace identification: too few samples for " << s << " block rows: " << layout.used
       << " samples";
    if (layout.used < T) os << " with every output observed, in runs of at least 2s = " << 2 * s;
    os << ", SLICOT IB01AD needs at least 2 (m + l + 1) s - 1 = " << needed << " (m = " << m
       << " inputs, l = " << l << " outputs)";
    throw InvalidInput(os.str());
  }
  if (options.order > 0 && options.order >= s) {
    std::ostringstream os;
    os << "subspace identification: order " << options.order << " is too large for " << s
       << " block rows (the order must be < s; use more block rows)";
    throw InvalidInput(os.str());
  }
  check_outputs_vary(y);
  return layout;
}

// The record in SLICOT's layout (t x m and t x l column-major arrays: the transposes of the record's
// matrices, one pair per segment) and the method's routine arguments.
struct SlicotData {
  std::vector<Mat> U, Y;  // per segment
  Mat u, y;               // the record (m x T, l x T), NaN = missing
  std::vector<std::pair<int, int>> segments;
  int m = 0, l = 0, T = 0, used = 0, s = 0;
  char meth_a = 'M', jobd = 'M', meth_b = 'M';
  bool complete = true;
};

SlicotData slicot_data(const Mat& u, const Mat& y, const Layout& layout, SubspaceMethod method) {
  SlicotData d;
  d.m = static_cast<int>(u.rows());
  d.l = static_cast<int>(y.rows());
  d.T = static_cast<int>(y.cols());
  d.s = layout.s;
  d.used = layout.used;
  d.segments = layout.segments;
  d.complete = layout.complete();
  d.u = u;
  d.y = y;
  d.meth_a = method == SubspaceMethod::n4sid ? 'N' : 'M';
  d.jobd = method == SubspaceMethod::moesp ? 'M' : 'N';
  d.meth_b = method == SubspaceMethod::moesp ? 'M' : (method == SubspaceMethod::n4sid ? 'N' : 'C');
  for (const auto& [first, end] : layout.segments) {
    d.U.push_back(d.m > 0 ? Mat(u.middleCols(first, end - first).transpose()) : Mat::Zero(1, 1));
    d.Y.push_back(y.middleCols(first, end - first).transpose());
  }
  return d;
}

// ---- Step 2: IB01AD, the QR compression of the block-Hankel data matrix and the singular values.
struct Compression {
  Mat R;  // the processed triangular factor IB01BD reads (IB01BD overwrites its copy)
  int ldr = 0;
  Vec sv;
};

Compression compress(SlicotData& d, std::vector<std::string>& warnings) {
  const int m = d.m, l = d.l, s = d.s;
  const int nr = 2 * (m + l) * s;
  Compression c;
  c.ldr = (d.meth_a == 'M' && d.jobd == 'M') ? std::max(nr, 3 * m * s) : nr;
  c.R = Mat::Zero(c.ldr, nr);
  c.sv = Vec::Zero(l * s);
  long longest = 0;
  for (const auto& seg : d.segments) longest = std::max<long>(longest, seg.second - seg.first);
  const long ns = longest - 2L * s + 1;
  const long ldw = std::max<long>({(ns + 2) * nr, 6L * (m + l) * s, 5L * (m + l) * s + 1, 5L * l * s});
  // Near-optimal workspace, capped (about 400 MB) for very long records: SLICOT then processes
  // the QR factorisation in pieces.
  Workspace w(std::min<long>(ldw, 50'000'000L), (m + l) * s);
  const char alg = 'Q', conct = 'N', ctrl = 'N';
  const double rcond = 0.0, tol = 0.0;
  int n_est = 0, iwarn = 0, info = 0;
  const std::size_t batches = d.segments.size();
  for (std::size_t b = 0; b < batches; ++b) {
    // One batch ('O'), or the segments as unconnected batches: first, intermediate ..., last.
    const char batch = batches == 1 ? 'O' : b == 0 ? 'F' : b + 1 == batches ? 'L' : 'I';
    const int nsmp = d.segments[b].second - d.segments[b].first;
    const int ldu = m > 0 ? nsmp : 1, ldy = nsmp;
    for (int attempt = 0; attempt < 2; ++attempt) {
      const int ldwork = w.ldwork();
      ib01ad_(&d.meth_a, &alg, &d.jobd, &batch, &conct, &ctrl, &s, &m, &l, &nsmp, d.U[b].data(), &ldu,
              d.Y[b].data(), &ldy, &n_est, c.R.data(), &c.ldr, c.sv.data(), &rcond, &tol, w.iwork.data(),
              w.dwork.data(), &ldwork, &iwarn, &info, 1, 1, 1, 1, 1, 1);
      if (!w.grow_if_asked(info, 23)) break;
    }
    if (info != 0) break;
  }
  if (info < 0) fail("IB01AD", info, illegal_argument(info));
  if (info == 2) fail("IB01AD", info, "the SVD that reveals the order did not converge");
  if (info != 0) fail("IB01AD", info, "unexpected error");
  if (iwarn == 3)
    throw InvalidInput(
        "subspace identification: all singular values are zero (input and output identically zero)");
  if (iwarn == 2) warnings.push_back("IB01AD: the fast algorithm failed; the QR algorithm was used");
  // IWARN 4 and 5 (rank-deficient U_f / r_1 in the N4SID oblique projection) have no
  // significance for the identification problem (IB01AD documentation).
  return c;
}

// ---- Step 3: the orders the singular values support. Singular values below 1e-10 sv(1) (or
// SLICOT's own s * eps * sv(1), if larger) are rounding level: noise-free data of order n have
// sv(n+1..) there, noisy data never do.
int supported_orders(const Vec& sv, int s, int n_given) {
  const double eps = std::numeric_limits<double>::epsilon();
  const double rank_tol = std::max(s * eps, 1e-10) * sv(0);
  int significant = 0;
  while (significant < sv.size() && sv(significant) > rank_tol) ++significant;
  if (significant == 0)
    throw InvalidInput(
        "subspace identification: all singular values are at rounding level: nothing to identify");
  if (n_given > significant) {
    std::ostringstream os;
    os << "subspace identification: order " << n_given << " is not supported by the data: only "
       << significant << " singular value(s) exceed the rank tolerance 1e-10 sv(1) = " << rank_tol;
    throw InvalidInput(os.str());
  }
  return significant;
}

// ---- Step 4: IB01BD, A and C (and B, D from R), the covariances Q, Ry, S and the Kalman gain.
struct SystemEstimate {
  Mat A, C, B, D, Q, Ry, S, K;
};

const char* const kSb02rdFailures[] = {
    "the Hamiltonian or symplectic matrix could not be reduced to Schur form",
    "the Schur form could not be reordered",
    "the Schur form has fewer than n stable eigenvalues",
    "the Riccati solution's linear system is singular",
    "the symplectic matrix is singular (A - S Ry^-1 C singular)",
    "the Riccati solution could not be computed accurately"};

// The documented LDW1, LDW2, LDW3 bounds (IB01BD example program), taken for all methods, doubled.
Workspace ib01bd_workspace(int n, int m, int l, int s) {
  const long L1 = l * (s - 1);
  const long ldw1 =
      std::max<long>({L1 * n + n + std::max(6L * m, 4L * l) * s,
                      l * s * n + std::max<long>({L1 * n + 3L * n + l + (2L * m + l) * s,
                                                  2 * L1 * n + n * n + 8L * n, n + 4L * (m * s + n) + 1})});
  const long ldw2 = l * s * n + m * s * (n + l) * (m * (n + l) + 1) +
                    std::max<long>((n + l) * (n + l), 4L * m * (n + l) + 1);
  const long ldw3 = std::max<long>(4L * n * n + 2L * n * l + l * l + std::max<long>(3L * l, n * l),
                                   14L * n * n + 12L * n + 5);
  const long liw = std::max<long>({(m + l) * s, m * s + n, l * s, m * (n + l), n * n, 1});
  return Workspace(std::max<long>({ldw1, ldw2, ldw3}) * 2, liw, 2L * n);
}

// Maps IB01BD's INFO (after the retries) to an exception; INFO = 0 returns.
void check_ib01bd_info(int info) {
  if (info < 0) fail("IB01BD", info, illegal_argument(info));
  if (info == 2) fail("IB01BD", info, "the SVD did not converge");
  if (info == 3)
    fail("IB01BD", info,
         "a singular upper triangular matrix was found (the data do not determine the model: try another "
         "order or fewer block rows)");
  if (info >= 4 && info <= 9)
    fail("IB01BD", info,
         std::string("the Kalman gain's Riccati equation could not be solved (SB02RD INFO = ") +
             std::to_string(info - 3) + ": " + kSb02rdFailures[info - 4] + ")");
  if (info == 10) fail("IB01BD", info, "the QR algorithm for the eigenvalues did not converge");
  if (info != 0) fail("IB01BD", info, "unexpected error");
}

SystemEstimate estimate_system(const SlicotData& d, const Compression& c, int n,
                               std::vector<std::string>& warnings) {
  const int m = d.m, l = d.l, s = d.s;
  SystemEstimate e;
  e.A = Mat::Zero(n, n);
  e.C = Mat::Zero(l, n);
  e.B = Mat::Zero(std::max(n, 1), std::max(m, 1));
  e.D = Mat::Zero(l, std::max(m, 1));
  e.Q = Mat::Zero(n, n);
  e.Ry = Mat::Zero(l, l);
  e.S = Mat::Zero(n, l);
  e.K = Mat::Zero(n, l);
  const char job = m > 0 ? 'A' : 'C';
  char jobck = 'K';
  Workspace w = ib01bd_workspace(n, m, l, s);
  const int ldb = std::max(n, 1), ldd = l, lda = std::max(n, 1), ldc = l, ldq = std::max(n, 1), ldry = l,
            lds = std::max(n, 1), ldk = std::max(n, 1);
  const double tol = 0.0;
  int iwarn = 0, info = 0;
  Mat R;  // IB01BD overwrites R: every attempt starts from the compressed data
  for (int attempt = 0; attempt < 4; ++attempt) {
    R = c.R;
    const int ldwork = w.ldwork();
    ib01bd_(&d.meth_b, &job, &jobck, &s, &n, &m, &l, &d.used, R.data(), &c.ldr, e.A.data(), &lda, e.C.data(),
            &ldc, e.B.data(), &ldb, e.D.data(), &ldd, e.Q.data(), &ldq, e.Ry.data(), &ldry, e.S.data(), &lds,
            e.K.data(), &ldk, &tol, w.iwork.data(), w.dwork.data(), &ldwork, w.bwork.data(), &iwarn, &info, 1,
            1, 1);
    if (w.grow_if_asked(info, 30)) continue;
    if (info >= 4 && info <= 9 && jobck == 'K') {
      // SLICOT's Riccati solver (SB02RD) failed: keep the covariances, K from the Riccati
      // recursion below.
      warnings.push_back(std::string("IB01BD: the Kalman gain's Riccati equation could not be solved "
                                     "by SB02RD (INFO = ") +
                         std::to_string(info - 3) + ": " + kSb02rdFailures[info - 4] +
                         "); K from the Riccati recursion instead");
      jobck = 'C';
      continue;
    }
    break;
  }
  check_ib01bd_info(info);
  if (jobck == 'C') {
    try {
      const Mat X = steady_state_prediction_covariance(e.A, e.C, e.Q, e.Ry, e.S);
      e.K = (e.A * X * e.C.transpose() + e.S) * (e.C * X * e.C.transpose() + e.Ry).inverse();
    } catch (const InvalidInput& ex) {
      e.K.setZero();
      warnings.push_back(std::string("the Kalman gain is set to zero: ") + ex.what());
    }
  }
  if (iwarn == 4)
    warnings.push_back("IB01BD: a least-squares problem had a rank-deficient coefficient matrix");
  if (iwarn == 5)
    warnings.push_back(
        "IB01BD: the computed noise covariances are too small: the data look deterministic; the Kalman "
        "gain is "
        "zero");
  return e;
}

// IB01CD simulates A over the whole record: with a strongly unstable A its powers overflow and
// LAPACK's least squares (DGELSS) does not return. Refuse before that.
void require_simulable(const Mat& A, int T, int n) {
  const double rho = Eigen::EigenSolver<Mat>(A, false).eigenvalues().cwiseAbs().maxCoeff();
  if (!(rho < 1.0 || T * std::log(rho) < 200.0)) {
    std::ostringstream os;
    os << "subspace identification: the identified A (order " << n << ") is unstable (spectral radius " << rho
       << "): B and x0 cannot be estimated over " << T << " samples";
    throw NumericalFailure(os.str());
  }
}

// ---- Step 5: B with D = 0 and the record's initial state, for the final A and C: IB01CD on a
// complete record; with missing outputs the free-run least squares of fit_free_run over the observed
// samples (IB01CD needs every sample).
void ib01cd_input_and_initial_state(SlicotData& d, const Mat& A, const Mat& C, Mat& B, Vec& x0,
                                    std::vector<std::string>& warnings) {
  const int n = static_cast<int>(A.rows()), m = d.m, l = d.l;
  x0 = Vec::Zero(std::max(n, 1));
  const char jobx0 = 'X', comuse = m > 0 ? 'C' : 'N', job = 'B';
  const long r = static_cast<long>(n) * m + n;
  const long dd = 2L * n * n + n, f = 2 * r;
  const long ldwa = static_cast<long>(d.T) * l * (r + 1) + std::max(n + std::max(dd, f), 6 * r);
  const long ldwork = 2 + static_cast<long>(n) * (n + m + l) + std::max<long>({5L * n, 2, ldwa});
  Workspace w(std::min<long>(ldwork, 50'000'000L), std::max<long>(r, m));
  Mat V = Mat::Zero(std::max(n, 1), std::max(n, 1));
  Mat Dz = Mat::Zero(1, 1);
  const int lda = std::max(n, 1), ldb = std::max(n, 1), ldc = l, ldd = 1, ldv = std::max(n, 1);
  const double tol = 0.0;
  int iwarn = 0, info = 0;
  for (int attempt = 0; attempt < 2; ++attempt) {
    const int ldw = w.ldwork();
    const int ldu = m > 0 ? d.T : 1, ldy = d.T;
    ib01cd_(&jobx0, &comuse, &job, &n, &m, &l, &d.T, A.data(), &lda, B.data(), &ldb, C.data(), &ldc,
            Dz.data(), &ldd, d.U[0].data(), &ldu, d.Y[0].data(), &ldy, x0.data(), V.data(), &ldv, &tol,
            w.iwork.data(), w.dwork.data(), &ldw, &iwarn, &info, 1, 1, 1);
    if (!w.grow_if_asked(info, 26)) break;
  }
  if (info < 0) fail("IB01CD", info, illegal_argument(info));
  if (info == 1) fail("IB01CD", info, "the QR algorithm failed to compute the eigenvalues of A");
  if (info == 2) fail("IB01CD", info, "the SVD did not converge");
  if (info != 0) fail("IB01CD", info, "unexpected error");
  if (iwarn == 6) warnings.push_back("IB01CD: the identified A is unstable; x0 and B may be inaccurate");
  // IWARN 4 (rank-deficient least squares) has no significance for identification (IB01CD docs).
}

void estimate_input_and_initial_state(SlicotData& d, const Mat& A, const Mat& C, Mat& B, Vec& x0,
                                      std::vector<std::string>& warnings) {
  if (d.complete) return ib01cd_input_and_initial_state(d, A, C, B, x0, warnings);
  const FreeRunFit fit = fit_free_run(A, C, d.u, d.y, false);
  B = d.m > 0 ? fit.B : Mat::Zero(std::max<Eigen::Index>(A.rows(), 1), 1);
  x0 = fit.x0;
}

// ---- One order: steps 4 and 5 from the compressed data.
SubspaceResult identify_order(SlicotData& d, const Compression& c, const SubspaceResult& base, int n,
                              SubspaceMethod method) {
  SubspaceResult res = base;
  res.order = n;
  SystemEstimate e = estimate_system(d, c, n, res.warnings);
  if (!e.A.allFinite() || !e.C.allFinite())
    fail("IB01BD", 0,
         "returned non-finite A or C (the data do not determine a model of order " + std::to_string(n) + ")");
  require_simulable(e.A, d.T, n);
  Vec x0;
  estimate_input_and_initial_state(d, e.A, e.C, e.B, x0, res.warnings);
  res.A = e.A;
  res.C = e.C;
  res.B = d.m > 0 ? Mat(e.B.topRows(n)) : Mat::Zero(n, 0);
  res.D = d.m > 0 ? e.D : Mat::Zero(d.l, 0);
  res.K = e.K;
  res.Q = e.Q;
  res.R = e.Ry;
  res.S = e.S;
  res.x0 = x0.head(n);
  if (!res.A.allFinite() || !res.B.allFinite() || !res.C.allFinite() || !res.K.allFinite())
    throw NumericalFailure("subspace identification (" + method_name(method) +
                           "): SLICOT returned non-finite matrices");
  return res;
}

// ---- Automatic order: the free-run simulation error on a held-out tail of the record
// (docs/identification.md). Every candidate order is identified on the first two thirds (A, C by
// SLICOT; B, an offset c and x0 by fit_free_run), simulated from that x0 over the whole record, and
// scored on the last third by its RMS error over the standard deviation of y there (the mean over
// the outputs). The smallest order within 5 % of the best score (a difference the finite tail cannot
// tell from noise) whose model of the whole record is stable is kept.
constexpr double kHeldOutFraction = 1.0 / 3.0;
constexpr double kScoreTolerance = 0.05;

// The held-out score of a model x+ = A x + B u + c, y = C x from x0, on samples tail..T−1.
double held_out_score(const Mat& A, const Mat& B, const Mat& C, const Vec& c, const Vec& x0, const Mat& u,
                      const Mat& y, int tail) {
  const int T = static_cast<int>(y.cols()), l = static_cast<int>(y.rows());
  Vec x = x0, sum = Vec::Zero(l), sum2 = Vec::Zero(l), err2 = Vec::Zero(l);
  Eigen::VectorXi count = Eigen::VectorXi::Zero(l);
  for (int k = 0; k < T; ++k) {
    if (k >= tail)
      for (int i = 0; i < l; ++i)
        if (std::isfinite(y(i, k))) {
          const double e = y(i, k) - C.row(i).dot(x);
          err2[i] += e * e;
          sum[i] += y(i, k);
          sum2[i] += y(i, k) * y(i, k);
          ++count[i];
        }
    x = A * x + c;
    if (u.rows() > 0) x.noalias() += B * u.col(k);
  }
  double score = 0.0;
  int outputs = 0;
  for (int i = 0; i < l; ++i) {
    if (count[i] == 0) continue;
    const double mean = sum[i] / count[i];
    const double sd = std::sqrt(std::max(0.0, sum2[i] / count[i] - mean * mean));
    score += std::sqrt(err2[i] / count[i]) / (sd > 0.0 ? sd : 1.0);
    ++outputs;
  }
  return outputs > 0 && std::isfinite(score) ? score / outputs : std::numeric_limits<double>::infinity();
}

// The held-out scores of orders 1..nmax (NaN where an order could not be identified on the head).
Vec held_out_scores(const Mat& u, const Mat& y, const SubspaceOptions& options, int nmax, int& tail) {
  const int T = static_cast<int>(y.cols());
  tail = T - static_cast<int>(std::floor(kHeldOutFraction * T));
  Vec scores = Vec::Constant(nmax, std::numeric_limits<double>::quiet_NaN());
  const Mat u_head = u.leftCols(u.rows() > 0 ? tail : 0), y_head = y.leftCols(tail);
  SubspaceOptions head_options = options;
  head_options.order = 0;
  Layout layout;
  try {
    layout = check_record(u_head, y_head, head_options);
  } catch (const InvalidInput&) {
    return scores;  // too short to identify on the head: no candidates
  }
  std::vector<std::string> ignored;
  SlicotData d = slicot_data(u_head, y_head, layout, options.method);
  Compression c;
  try {
    c = compress(d, ignored);
  } catch (const std::exception&) {
    return scores;
  }
  int n_head = 0;
  try {
    n_head = std::min({nmax, layout.s - 1, supported_orders(c.sv, layout.s, 0)});
  } catch (const InvalidInput&) {
    return scores;
  }
  SubspaceResult base;
  base.block_rows = layout.s;
  for (int n = 1; n <= n_head; ++n) {
    try {
      const SubspaceResult r = identify_order(d, c, base, n, options.method);
      const FreeRunFit fit = fit_free_run(r.A, r.C, u_head, y_head, true);
      scores[n - 1] = held_out_score(r.A, fit.B, r.C, fit.c, fit.x0, u, y, tail);
    } catch (const std::exception&) {  // an order the data do not support: not a candidate
    }
  }
  return scores;
}

// The candidates in the order they are tried on the whole record: the orders within the tolerance of
// the best score, smallest first, then the others by score; n = 1 when no order could be scored.
std::vector<int> candidate_orders(const Vec& scores) {
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < scores.size(); ++i)
    if (std::isfinite(scores[i])) best = std::min(best, scores[i]);
  std::vector<int> order;
  std::vector<std::pair<double, int>> others;
  for (Eigen::Index i = 0; i < scores.size(); ++i) {
    if (!std::isfinite(scores[i])) continue;
    if (scores[i] <= best * (1.0 + kScoreTolerance))
      order.push_back(static_cast<int>(i) + 1);
    else
      others.emplace_back(scores[i], static_cast<int>(i) + 1);
  }
  std::sort(others.begin(), others.end());
  for (const auto& o : others) order.push_back(o.second);
  if (order.empty()) order.push_back(1);
  return order;
}

// The first candidate whose model of the whole record is stable (a free-run model must be); if none
// is, the first that SLICOT identifies, with a warning.
SubspaceResult choose_order(SlicotData& d, const Compression& c, const SubspaceResult& base, int nmax,
                            const Mat& u, const Mat& y, const SubspaceOptions& options) {
  int tail = 0;
  const Vec scores = nmax > 1 ? held_out_scores(u, y, options, nmax, tail) : Vec();
  std::string last_error;
  std::optional<SubspaceResult> fallback;
  for (int n : candidate_orders(scores)) {
    if (n > nmax) continue;
    try {
      SubspaceResult r = identify_order(d, c, base, n, options.method);
      r.order_score = scores;
      r.held_out_from = nmax > 1 ? tail : 0;
      if (nmax > 1 && !scores.array().isFinite().any())
        r.warnings.push_back(
            "the held-out order choice found no usable order on the first part of the record");
      if (Eigen::EigenSolver<Mat>(r.A, false).eigenvalues().cwiseAbs().maxCoeff() < 1.0) return r;
      if (!fallback) fallback = std::move(r);
    } catch (const std::exception& e) {
      last_error = e.what();
    }
  }
  if (fallback) {
    fallback->warnings.push_back(
        "no candidate order gave a stable A on the whole record: the first identified");
    return *fallback;
  }
  throw NumericalFailure("subspace identification: no order in 1.." + std::to_string(nmax) +
                         " gave a usable model" + (last_error.empty() ? "" : " (" + last_error + ")"));
}

}  // namespace

SubspaceResult identify_subspace(const Mat& u, const Mat& y, const SubspaceOptions& options) {
  const Layout layout = check_record(u, y, options);
  const int s = layout.s;
  SubspaceResult base;
  base.block_rows = s;
  if (u.rows() > 0) check_inputs_exciting(u, s, base.warnings);
  SlicotData d = slicot_data(u, y, layout, options.method);
  const Compression c = compress(d, base.warnings);
  base.singular_values = c.sv;
  const int significant = supported_orders(c.sv, s, options.order);
  if (options.order > 0) return identify_order(d, c, base, options.order, options.method);
  return choose_order(d, c, base, std::min(s - 1, significant), u, y, options);
}

}  // namespace bomhe
