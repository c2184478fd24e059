// bomhe identify: subspace identification (SLICOT) of a linear model from a record, written as a
// model file that `bomhe estimate` reads and `bomhe learn` accepts as its base.
#include <Eigen/Eigenvalues>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

#include "bomhe/solvers/identification/subspace_identification.hpp"
#include "commands.hpp"
#include "io/atomic_file.hpp"
#include "io/model_json.hpp"
#include "io/plot.hpp"
#include "io/record_csv.hpp"
#include "io/run_files.hpp"
#include "support.hpp"

namespace bomhe::cli {

namespace {
struct IdentifyArgs {
  std::string record, columns, order = "auto", method = "combined", output, figure;
  int block_rows = 0;
  bool no_detrend = false;
};

int parse_order(const std::string& text) {
  if (text == "auto") return 0;
  std::size_t used = 0;
  int n = 0;
  try {
    n = std::stoi(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || n < 1)
    throw InvalidInput("--order: expected auto or a positive integer, got \"" + text + "\"");
  return n;
}

// Symmetric part with eigenvalues raised to at least 1e-6 of the largest (1e-12 when all vanish):
// SLICOT's covariances are positive semi-definite, a model file's must be definite.
Mat make_spd(const Mat& M) {
  const Mat S = 0.5 * (M + M.transpose());
  Eigen::SelfAdjointEigenSolver<Mat> eig(S);
  const Vec lambda = eig.eigenvalues();
  const double floor = std::max(1e-6 * lambda.cwiseAbs().maxCoeff(), 1e-12);
  const Vec clamped = lambda.cwiseMax(floor);
  return eig.eigenvectors() * clamped.asDiagonal() * eig.eigenvectors().transpose();
}

double spectral_radius(const Mat& A) { return A.eigenvalues().cwiseAbs().maxCoeff(); }
}  // namespace

Command add_identify(CLI::App& parent) {
  auto a = std::make_shared<IdentifyArgs>();
  CLI::App* app = parent.add_subcommand(
      "identify", "Identify a linear model from a record by subspace identification (SLICOT MOESP / N4SID)");
  app->add_option("--record", a->record, "CSV record (t,u1..,y1..; no missing y)")->required();
  app->add_option("--columns", a->columns,
                  "Record columns by role, e.g. t=t_s,u=u_V,y=y_V (repeat u=, y=, x=)");
  app->add_option("--order", a->order, "Model order n, or auto (largest gap of the singular values)")
      ->capture_default_str();
  app->add_option("--method", a->method, "moesp, n4sid, or combined (MOESP for A, C; N4SID for B)")
      ->check(CLI::IsMember({"moesp", "n4sid", "combined"}))
      ->capture_default_str();
  app->add_option("--block-rows", a->block_rows, "Block rows s (default: min(15, T / (2 (m + l + 1))))")
      ->check(CLI::Range(2, 10000));
  app->add_flag("--no-detrend", a->no_detrend,
                "Identify on the raw data (default: remove the means of u and y and write the offset c)");
  app->add_option("-o,--output", a->output, "Model file to write (JSON)")->required();
  app->add_option("--figure", a->figure, "Singular values figure (e.g. sv.svg; a .png is written beside it)");

  return {
      app, [a]() {
        const Record record = read_record(a->record, a->columns);
        SubspaceOptions opt;
        opt.order = parse_order(a->order);
        opt.block_rows = a->block_rows;
        opt.method = a->method == "moesp"   ? SubspaceMethod::moesp
                     : a->method == "n4sid" ? SubspaceMethod::n4sid
                                            : SubspaceMethod::combined;
        io::claim_output(a->output, "-o");

        const int nu = record.nu(), ny = record.ny();
        const Vec u_mean = nu > 0 && !a->no_detrend ? Vec(record.u.rowwise().mean()) : Vec::Zero(nu);
        Vec y_mean = Vec::Zero(ny);
        if (!a->no_detrend) {  // the mean of the outputs (NaN stays NaN: the identification refuses it)
          for (int i = 0; i < ny; ++i) y_mean(i) = record.y.row(i).mean();
          if (!y_mean.allFinite()) y_mean = Vec::Zero(ny);
        }
        const Mat u = record.u.colwise() - u_mean;
        const Mat y = record.y.colwise() - y_mean;
        SubspaceResult r;
        try {
          r = identify_subspace(u, y, opt);
        } catch (const InvalidInput& e) {
          throw InvalidInput(a->record + ": " + e.what());
        } catch (const std::runtime_error& e) {  // a SLICOT routine failed on these data
          throw InvalidInput(a->record + ": " + e.what() +
                             " (try another --order, --method or --block-rows)");
        }
        const int n = r.order;

        // The model file's form: x+ = A x + B u + c, y = C x with the deviation model
        // z = x - x_s, C x_s = ybar (x_s = C^+ ybar), c = (I - A) x_s - B ubar.
        Vec xs = Vec::Zero(n), c = Vec::Zero(n);
        if (!a->no_detrend) {
          xs = r.C.completeOrthogonalDecomposition().solve(y_mean);
          c = xs - r.A * xs - r.B * u_mean;
          if ((r.C * xs - y_mean).norm() > 1e-8 * std::max(1.0, y_mean.norm()))
            r.warnings.push_back(
                "the output mean is not in the range of C: the offset reproduces it only in part");
        }
        MheOptions mhe;
        mhe.Q = make_spd(r.Q);
        mhe.R = make_spd(r.R);
        mhe.x0 = r.x0 + xs;
        // P0: the steady-state prediction covariance of the written model (Q, R; S dropped),
        // what the Kalman filter on this model converges to.
        double gain_difference = NAN;
        try {
          mhe.P0 = make_spd(steady_state_prediction_covariance(r.A, r.C, mhe.Q, mhe.R, Mat::Zero(n, ny)));
          const Mat Kw = r.A * mhe.P0 * r.C.transpose() * (r.C * mhe.P0 * r.C.transpose() + mhe.R).inverse();
          gain_difference = (Kw - r.K).norm() / std::max(r.K.norm(), 1e-300);
        } catch (const InvalidInput&) {
          mhe.P0 = Mat::Identity(n, n) * std::max(100.0 * mhe.Q.trace() / n, 1e-6);
          r.warnings.push_back(
              "the Riccati recursion of the written model did not converge: P0 = 100 tr(Q)/n I");
        }
        const LinearModel model(r.A, r.B, r.C, c);
        io::write_model_json(a->output, model, mhe);

        std::printf(
            "subspace identification (%s), %d samples, %d input(s), %d output(s), block rows s = %d\n",
            a->method.c_str(), record.samples(), nu, ny, r.block_rows);
        std::printf("singular values:");
        for (Eigen::Index i = 0; i < r.singular_values.size(); ++i)
          std::printf(" %.6g", r.singular_values(i));
        std::printf("\norder n = %d (%s)\n", n,
                    opt.order > 0 ? "given" : "auto: largest gap sv(n) / sv(n+1), n < s");
        std::printf("spectral radius of A %.6g%s\n", spectral_radius(r.A),
                    spectral_radius(r.A) >= 1.0 ? " (UNSTABLE)" : "");
        if (std::isfinite(gain_difference))
          std::printf(
              "Kalman gain of the written Q, R (S dropped) vs the identified K: relative difference %.3g\n",
              gain_difference);
        for (const std::string& w : r.warnings) std::cerr << "bomhe identify: warning: " << w << "\n";
        std::cout << "model -> " << a->output << "\n";

        if (!a->figure.empty()) {
          std::string stem = a->figure;
          for (const char* ext : {".svg", ".png"})
            if (stem.size() > 4 && stem.compare(stem.size() - 4, 4, ext) == 0) stem.resize(stem.size() - 4);
          try {
            for (const std::string& f :
                 io::plot_singular_values(r.singular_values, n, "Singular values (" + a->method + ")", stem))
              std::cout << "figure -> " << f << "\n";
          } catch (const io::PlotError& e) {
            std::cerr << "bomhe identify: warning: no figure: " << e.what() << "\n";
          }
        }
        return 0;
      }};
}

}  // namespace bomhe::cli
