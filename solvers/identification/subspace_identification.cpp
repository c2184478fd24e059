// Subspace identification on SLICOT IB01AD / IB01BD / IB01CD (libslicot, Fortran 77).
#include "bomhe/solvers/identification/subspace_identification.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <sstream>
#include <stdexcept>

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
  throw std::runtime_error(os.str());
}

std::string illegal_argument(int info) {
  return "argument " + std::to_string(-info) +
         " had an illegal value (a bug in bomhe's call; please report it)";
}

void check_finite(const Mat& m, const char* name) {
  for (Eigen::Index k = 0; k < m.cols(); ++k)
    for (Eigen::Index i = 0; i < m.rows(); ++i)
      if (!std::isfinite(m(i, k))) {
        std::ostringstream os;
        os << "subspace identification: " << name << " component " << i + 1 << " at sample " << k << " is "
           << (std::isnan(m(i, k)) ? "NaN" : "infinite");
        if (name[0] == 'y') os << " (missing outputs are not supported by subspace identification)";
        throw InvalidInput(os.str());
      }
}

// A constant input or two proportional (linearly dependent) inputs make B unidentifiable: an
// error. An input that is only weakly exciting over 2s lags (a band-limited multisine, as in the
// Cascaded Tanks benchmark) is legitimate data: a warning.
// BIC of the innovation model x+ = A x + B u + K e, y = C x + e (from x0): N log det Σ + p log N,
// Σ the covariance of the one-step prediction errors over samples burn_in..T−1 (N of them; the first
// samples, where the predictor forgets x0, are left out) and p = n (2l + m + 1) the free parameters of
// (A, B, C, K, x0) up to a change of state coordinates. +inf when the predictor diverges.
double prediction_error_bic(const SubspaceResult& r, const Mat& u, const Mat& y, int burn_in) {
  const int n = static_cast<int>(r.A.rows()), l = static_cast<int>(y.rows()), m = static_cast<int>(u.rows());
  const int T = static_cast<int>(y.cols());
  const int N = T - burn_in;
  if (N <= 0) return std::numeric_limits<double>::infinity();
  Vec x = r.x0;
  Mat sigma = Mat::Zero(l, l);
  for (int k = 0; k < T; ++k) {
    const Vec e = y.col(k) - r.C * x;
    if (k >= burn_in) sigma.noalias() += e * e.transpose();
    x = r.A * x + r.K * e;
    if (m > 0) x.noalias() += r.B * u.col(k);
  }
  sigma /= N;
  const Eigen::LLT<Mat> llt(sigma);
  if (!sigma.allFinite() || llt.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  const double log_det = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
  if (!std::isfinite(log_det)) return std::numeric_limits<double>::infinity();
  return N * log_det + static_cast<double>(n) * (2 * l + m + 1) * std::log(static_cast<double>(N));
}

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

SubspaceResult identify_subspace(const Mat& u, const Mat& y, const SubspaceOptions& options) {
  // ---- checks before SLICOT sees the data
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
  int s = options.block_rows;
  if (s == 0) s = std::max(2, std::min(15, (T + 1) / (2 * (m + l + 1))));
  const long needed = 2L * (m + l + 1) * s - 1;
  if (T < needed) {
    std::ostringstream os;
    os << "subspace identification: too few samples for " << s << " block rows: " << T
       << " samples, SLICOT IB01AD needs at least 2 (m + l + 1) s - 1 = " << needed << " (m = " << m
       << " inputs, l = " << l << " outputs)";
    throw InvalidInput(os.str());
  }
  if (options.order > 0 && options.order >= s) {
    std::ostringstream os;
    os << "subspace identification: order " << options.order << " is too large for " << s
       << " block rows (the order must be < s; use more block rows)";
    throw InvalidInput(os.str());
  }
  for (int i = 0; i < l; ++i) {
    const double mean = y.row(i).mean();
    if (!((y.row(i).array() - mean).abs().maxCoeff() > 1e-12 * std::max(1.0, std::abs(mean)))) {
      std::ostringstream os;
      os << "subspace identification: output y" << i + 1 << " is constant (" << mean
         << "): nothing to identify";
      throw InvalidInput(os.str());
    }
  }

  SubspaceResult base;
  base.block_rows = s;
  if (m > 0) check_inputs_exciting(u, s, base.warnings);
  const char meth_a = options.method == SubspaceMethod::n4sid ? 'N' : 'M';
  const char jobd = options.method == SubspaceMethod::moesp ? 'M' : 'N';
  const char meth_b =
      options.method == SubspaceMethod::moesp ? 'M' : (options.method == SubspaceMethod::n4sid ? 'N' : 'C');

  // SLICOT wants t x m and t x l column-major arrays: the transposes of the record's matrices.
  Mat U = m > 0 ? Mat(u.transpose()) : Mat::Zero(1, 1);
  Mat Y = y.transpose();
  const int ldu = m > 0 ? T : 1;
  const int ldy = T;

  // ---- IB01AD: QR compression of the block-Hankel data matrix and the singular values.
  const int nr = 2 * (m + l) * s;
  const int ldr = (meth_a == 'M' && jobd == 'M') ? std::max(nr, 3 * m * s) : nr;
  Mat Rf = Mat::Zero(ldr, nr);
  Vec sv = Vec::Zero(l * s);
  {
    const long ns = T - 2L * s + 1;
    const long ldw = std::max<long>({(ns + 2) * nr, 6L * (m + l) * s, 5L * (m + l) * s + 1, 5L * l * s});
    // Near-optimal workspace, capped (about 400 MB) for very long records: SLICOT then processes
    // the QR factorisation in pieces.
    Workspace w(std::min<long>(ldw, 50'000'000L), (m + l) * s);
    const char alg = 'Q', batch = 'O', conct = 'N', ctrl = 'N';
    const double rcond = 0.0, tol = 0.0;
    int n_est = 0, iwarn = 0, info = 0;
    for (int attempt = 0; attempt < 2; ++attempt) {
      const int ldwork = w.ldwork();
      ib01ad_(&meth_a, &alg, &jobd, &batch, &conct, &ctrl, &s, &m, &l, &T, U.data(), &ldu, Y.data(), &ldy,
              &n_est, Rf.data(), &ldr, sv.data(), &rcond, &tol, w.iwork.data(), w.dwork.data(), &ldwork,
              &iwarn, &info, 1, 1, 1, 1, 1, 1);
      if (!w.grow_if_asked(info, 23)) break;
    }
    if (info < 0) fail("IB01AD", info, illegal_argument(info));
    if (info == 2) fail("IB01AD", info, "the SVD that reveals the order did not converge");
    if (info != 0) fail("IB01AD", info, "unexpected error");
    if (iwarn == 3)
      throw InvalidInput(
          "subspace identification: all singular values are zero (input and output identically zero)");
    if (iwarn == 2) base.warnings.push_back("IB01AD: the fast algorithm failed; the QR algorithm was used");
    // IWARN 4 and 5 (rank-deficient U_f / r_1 in the N4SID oblique projection) have no
    // significance for the identification problem (IB01AD documentation).
  }
  base.singular_values = sv;

  // ---- order: given, or chosen by BIC below among the orders the singular values support.
  // Singular values below 1e-10 sv(1) (or SLICOT's own s * eps * sv(1), if larger) are rounding
  // level: noise-free data of order n have sv(n+1..) there, noisy data never do.
  const double eps = std::numeric_limits<double>::epsilon();
  const double rank_tol = std::max(s * eps, 1e-10) * sv(0);
  int significant = 0;
  while (significant < sv.size() && sv(significant) > rank_tol) ++significant;
  if (significant == 0)
    throw InvalidInput(
        "subspace identification: all singular values are at rounding level: nothing to identify");
  const int n_given = options.order;
  if (n_given > significant) {
    std::ostringstream os;
    os << "subspace identification: order " << n_given << " is not supported by the data: only "
       << significant << " singular value(s) exceed the rank tolerance 1e-10 sv(1) = " << rank_tol;
    throw InvalidInput(os.str());
  }
  const Mat R_compressed = Rf;  // IB01BD overwrites R: every order starts from the compressed data

  // ---- One order: IB01BD (A, C, covariances, K) and IB01CD (B with D = 0, x0).
  const auto fit = [&](const int n) {
    SubspaceResult res = base;
    res.order = n;
    Rf = R_compressed;

    // ---- IB01BD: A and C (and B, D from R), the covariances Q, Ry, S and the Kalman gain.
    Mat A = Mat::Zero(n, n), C = Mat::Zero(l, n), B = Mat::Zero(std::max(n, 1), std::max(m, 1)),
        D = Mat::Zero(l, std::max(m, 1));
    Mat Q = Mat::Zero(n, n), Ry = Mat::Zero(l, l), S = Mat::Zero(n, l), K = Mat::Zero(n, l);
    {
      const char job = m > 0 ? 'A' : 'C';
      char jobck = 'K';
      const long L1 = l * (s - 1);
      // The documented LDW1, LDW2, LDW3 bounds (IB01BD example program), taken for all methods.
      const long ldw1 = std::max<long>(
          {L1 * n + n + std::max(6L * m, 4L * l) * s,
           l * s * n + std::max<long>({L1 * n + 3L * n + l + (2L * m + l) * s, 2 * L1 * n + n * n + 8L * n,
                                       n + 4L * (m * s + n) + 1})});
      const long ldw2 = l * s * n + m * s * (n + l) * (m * (n + l) + 1) +
                        std::max<long>((n + l) * (n + l), 4L * m * (n + l) + 1);
      const long ldw3 = std::max<long>(4L * n * n + 2L * n * l + l * l + std::max<long>(3L * l, n * l),
                                       14L * n * n + 12L * n + 5);
      const long liw = std::max<long>({(m + l) * s, m * s + n, l * s, m * (n + l), n * n, 1});
      Workspace w(std::max<long>({ldw1, ldw2, ldw3}) * 2, liw, 2L * n);
      const int ldb = std::max(n, 1), ldd = l, lda = std::max(n, 1), ldc = l, ldq = std::max(n, 1), ldry = l,
                lds = std::max(n, 1), ldk = std::max(n, 1);
      const double tol = 0.0;
      int iwarn = 0, info = 0;
      const Mat R0 = Rf;  // IB01BD overwrites R: keep the original for a retry
      static const char* sb02rd[] = {
          "the Hamiltonian or symplectic matrix could not be reduced to Schur form",
          "the Schur form could not be reordered",
          "the Schur form has fewer than n stable eigenvalues",
          "the Riccati solution's linear system is singular",
          "the symplectic matrix is singular (A - S Ry^-1 C singular)",
          "the Riccati solution could not be computed accurately"};
      for (int attempt = 0; attempt < 4; ++attempt) {
        Rf = R0;
        const int ldwork = w.ldwork();
        ib01bd_(&meth_b, &job, &jobck, &s, &n, &m, &l, &T, Rf.data(), &ldr, A.data(), &lda, C.data(), &ldc,
                B.data(), &ldb, D.data(), &ldd, Q.data(), &ldq, Ry.data(), &ldry, S.data(), &lds, K.data(),
                &ldk, &tol, w.iwork.data(), w.dwork.data(), &ldwork, w.bwork.data(), &iwarn, &info, 1, 1, 1);
        if (w.grow_if_asked(info, 30)) continue;
        if (info >= 4 && info <= 9 && jobck == 'K') {
          // SLICOT's Riccati solver (SB02RD) failed: keep the covariances, K from the Riccati
          // recursion below.
          res.warnings.push_back(std::string("IB01BD: the Kalman gain's Riccati equation could not be solved "
                                             "by SB02RD (INFO = ") +
                                 std::to_string(info - 3) + ": " + sb02rd[info - 4] +
                                 "); K from the Riccati recursion instead");
          jobck = 'C';
          continue;
        }
        break;
      }
      if (info < 0) fail("IB01BD", info, illegal_argument(info));
      if (info == 2) fail("IB01BD", info, "the SVD did not converge");
      if (info == 3)
        fail("IB01BD", info,
             "a singular upper triangular matrix was found (the data do not determine the model: try another "
             "order or fewer block rows)");
      if (info >= 4 && info <= 9)
        fail("IB01BD", info,
             std::string("the Kalman gain's Riccati equation could not be solved (SB02RD INFO = ") +
                 std::to_string(info - 3) + ": " + sb02rd[info - 4] + ")");
      if (info == 0 && jobck == 'C') {
        try {
          const Mat X = steady_state_prediction_covariance(A, C, Q, Ry, S);
          K = (A * X * C.transpose() + S) * (C * X * C.transpose() + Ry).inverse();
        } catch (const InvalidInput& e) {
          K.setZero();
          res.warnings.push_back(std::string("the Kalman gain is set to zero: ") + e.what());
        }
      }
      if (info == 10) fail("IB01BD", info, "the QR algorithm for the eigenvalues did not converge");
      if (info != 0) fail("IB01BD", info, "unexpected error");
      if (iwarn == 4)
        res.warnings.push_back("IB01BD: a least-squares problem had a rank-deficient coefficient matrix");
      if (iwarn == 5)
        res.warnings.push_back(
            "IB01BD: the computed noise covariances are too small: the data look deterministic; the Kalman "
            "gain is "
            "zero");
    }
    if (m > 0) {
      const double dmax = D.cwiseAbs().maxCoeff();
      Vec ypeak = (y.colwise() - y.rowwise().mean()).cwiseAbs().rowwise().maxCoeff();
      Vec upeak = (u.colwise() - u.rowwise().mean()).cwiseAbs().rowwise().maxCoeff();
      double feed =
          0.0;  // largest |D_ij| * peak u_j / peak y_i: the share of y a direct feedthrough would explain
      for (int i = 0; i < l; ++i)
        for (int j = 0; j < m; ++j) feed = std::max(feed, std::abs(D(i, j)) * upeak(j) / ypeak(i));
      if (feed > 0.1) {
        std::ostringstream os;
        os << "IB01BD estimated a direct feedthrough D (max |D| = " << dmax << ", up to "
           << std::round(100 * feed)
           << " % of the output range); the model y = C x has none: B was re-estimated with D = 0";
        res.warnings.push_back(os.str());
      }
    }

    if (!A.allFinite() || !C.allFinite())
      fail("IB01BD", 0,
           "returned non-finite A or C (the data do not determine a model of order " + std::to_string(n) +
               ")");

    {
      // IB01CD simulates A over the whole record: with a strongly unstable A its powers overflow and
      // LAPACK's least squares (DGELSS) does not return. Refuse before that.
      const double rho = Eigen::EigenSolver<Mat>(A, false).eigenvalues().cwiseAbs().maxCoeff();
      if (!(rho < 1.0 || T * std::log(rho) < 200.0)) {
        std::ostringstream os;
        os << "subspace identification: the identified A (order " << n << ") is unstable (spectral radius "
           << rho << "): B and x0 cannot be estimated over " << T << " samples";
        throw std::runtime_error(os.str());
      }
    }

    // ---- IB01CD: B with D = 0 and the record's initial state, for the final A and C.
    Vec x0 = Vec::Zero(std::max(n, 1));
    {
      const char jobx0 = 'X', comuse = m > 0 ? 'C' : 'N', job = 'B';
      const long r = static_cast<long>(n) * m + n;
      const long d = 2L * n * n + n, f = 2 * r;
      const long ldwa = static_cast<long>(T) * l * (r + 1) + std::max(n + std::max(d, f), 6 * r);
      const long ldwork = 2 + static_cast<long>(n) * (n + m + l) + std::max<long>({5L * n, 2, ldwa});
      Workspace w(std::min<long>(ldwork, 50'000'000L), std::max<long>(r, m));
      Mat V = Mat::Zero(std::max(n, 1), std::max(n, 1));
      Mat Dz = Mat::Zero(1, 1);
      const int lda = std::max(n, 1), ldb = std::max(n, 1), ldc = l, ldd = 1, ldv = std::max(n, 1);
      const double tol = 0.0;
      int iwarn = 0, info = 0;
      for (int attempt = 0; attempt < 2; ++attempt) {
        const int ldw = w.ldwork();
        ib01cd_(&jobx0, &comuse, &job, &n, &m, &l, &T, A.data(), &lda, B.data(), &ldb, C.data(), &ldc,
                Dz.data(), &ldd, U.data(), &ldu, Y.data(), &ldy, x0.data(), V.data(), &ldv, &tol,
                w.iwork.data(), w.dwork.data(), &ldw, &iwarn, &info, 1, 1, 1);
        if (!w.grow_if_asked(info, 26)) break;
      }
      if (info < 0) fail("IB01CD", info, illegal_argument(info));
      if (info == 1) fail("IB01CD", info, "the QR algorithm failed to compute the eigenvalues of A");
      if (info == 2) fail("IB01CD", info, "the SVD did not converge");
      if (info != 0) fail("IB01CD", info, "unexpected error");
      if (iwarn == 6)
        res.warnings.push_back("IB01CD: the identified A is unstable; x0 and B may be inaccurate");
      // IWARN 4 (rank-deficient least squares) has no significance for identification (IB01CD docs).
    }

    res.A = A;
    res.C = C;
    res.B = m > 0 ? Mat(B.topRows(n)) : Mat::Zero(n, 0);
    res.K = K;
    res.Q = Q;
    res.R = Ry;
    res.S = S;
    res.x0 = x0.head(n);
    if (!res.A.allFinite() || !res.B.allFinite() || !res.C.allFinite() || !res.K.allFinite())
      throw std::runtime_error("subspace identification (" + method_name(options.method) +
                               "): SLICOT returned non-finite matrices");
    return res;
  };

  if (n_given > 0) return fit(n_given);

  // ---- Automatic order: BIC of the identified innovation model's one-step prediction errors.
  const int nmax = std::min(s - 1, significant);
  SubspaceResult best;
  double best_bic = std::numeric_limits<double>::infinity();
  Vec bic = Vec::Constant(nmax, std::numeric_limits<double>::quiet_NaN());
  std::string last_error;
  for (int n = 1; n <= nmax; ++n) {
    SubspaceResult r;
    try {
      r = fit(n);
    } catch (const std::exception& e) {  // an order the data do not support: not a candidate
      last_error = e.what();
      continue;
    }
    bic(n - 1) = prediction_error_bic(r, u, y, r.block_rows);
    if (bic(n - 1) < best_bic) {
      best_bic = bic(n - 1);
      best = std::move(r);
    }
  }
  if (!std::isfinite(best_bic))
    throw std::runtime_error("subspace identification: no order in 1.." + std::to_string(nmax) +
                             " gave a usable model" + (last_error.empty() ? "" : " (" + last_error + ")"));
  best.order_bic = bic;
  return best;
}

}  // namespace bomhe
