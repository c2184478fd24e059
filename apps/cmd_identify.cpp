// bomhe identify: subspace identification (SLICOT) of a linear model from a record, written as a
// model file that `bomhe estimate` reads and `bomhe learn` accepts as its base.
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

#include "bomhe/solvers/identification/identified_model.hpp"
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

double spectral_radius(const Mat& A) { return A.eigenvalues().cwiseAbs().maxCoeff(); }
}  // namespace

Command add_identify(CLI::App& parent) {
  auto a = std::make_shared<IdentifyArgs>();
  CLI::App* app = parent.add_subcommand(
      "identify", "Identify a linear model from a record by subspace identification (SLICOT MOESP / N4SID)");
  app->add_option("--record", a->record, "CSV record (t,u1..,y1..; missing y allowed)")->required();
  app->add_option("--columns", a->columns,
                  "Record columns by role, e.g. t=t_s,u=u_V,y=y_V (repeat u=, y=, x=)");
  app->add_option("--order", a->order,
                  "Model order n, or auto (the free-run error on the held-out last third of the record, "
                  "over n = 1..s-1)")
      ->capture_default_str();
  app->add_option("--method", a->method,
                  "moesp, n4sid, or combined (MOESP for A, C; N4SID for B). SLICOT gives the three the same "
                  "A and C unless its rank decisions differ (docs/identification.md)")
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
        const Record record = io::read_record(a->record, a->columns);
        SubspaceOptions opt;
        opt.order = parse_order(a->order);
        opt.block_rows = a->block_rows;
        opt.method = a->method == "moesp"   ? SubspaceMethod::moesp
                     : a->method == "n4sid" ? SubspaceMethod::n4sid
                                            : SubspaceMethod::combined;
        io::claim_output(a->output, "-o");
        if (!a->figure.empty()) io::claim_figure(io::figure_stem(a->figure), "--figure");

        const int nu = record.nu(), ny = record.ny();
        IdentifiedModel im;
        try {
          im = identify_model(record.u, record.y, opt, !a->no_detrend);
        } catch (const InvalidInput& e) {
          throw InvalidInput(a->record + ": " + e.what());
        } catch (const NumericalFailure& e) {  // a SLICOT routine failed on these data: exit 1
          throw NumericalFailure(a->record + ": " + e.what() +
                                 " (try another --order, --method or --block-rows)");
        }
        SubspaceResult& r = im.subspace;
        const int n = r.order;
        MheOptions mhe;
        mhe.Q = im.Q;
        mhe.R = im.R;
        mhe.x0 = im.x0;
        mhe.P0 = im.P0;
        const double gain_difference = im.gain_difference;
        const LinearModel model = im.model();
        io::write_model_json(a->output, model, mhe);

        std::printf(
            "subspace identification (%s), %d samples, %d input(s), %d output(s), block rows s = %d\n",
            a->method.c_str(), record.samples(), nu, ny, r.block_rows);
        std::printf("singular values:");
        for (Eigen::Index i = 0; i < r.singular_values.size(); ++i)
          std::printf(" %.6g", r.singular_values(i));
        std::printf("\n");
        if (r.order_score.size()) {
          std::printf(
              "held-out free-run error by order (identified on samples 1..%d, RMS / std of y on the "
              "remaining %d):",
              r.held_out_from, record.samples() - r.held_out_from);
          bool skipped = false;
          for (Eigen::Index i = 0; i < r.order_score.size(); ++i) {
            const double b = r.order_score(i);
            skipped = skipped || !std::isfinite(b);
            if (!std::isfinite(b))
              std::printf(" %d: -", static_cast<int>(i + 1));
            else
              std::printf(" %d: %.4g", static_cast<int>(i + 1), b);
          }
          std::printf("\n");
          if (skipped)
            std::printf(
                "(-: SLICOT could not identify a usable model of that order from the first part; not a "
                "candidate)\n");
        }
        std::printf("order n = %d (%s)\n", n,
                    opt.order > 0 ? "given"
                    : r.order_score.size() == 0
                        ? "auto: the only candidate"
                        : "auto: the smallest stable order within 5 % of the best held-out error");
        std::printf("spectral radius of A %.6g%s\n", spectral_radius(r.A),
                    spectral_radius(r.A) >= 1.0 ? " (UNSTABLE)" : "");
        if (std::isfinite(gain_difference))
          std::printf(
              "Kalman gain of the written Q, R (S dropped) vs the identified K: relative difference %.3g\n",
              gain_difference);
        for (const std::string& w : r.warnings) std::cerr << "bomhe identify: warning: " << w << "\n";
        if (a->method != "combined")
          std::printf(
              "note: SLICOT weights its N4SID projection as MOESP does, so moesp, n4sid and combined give "
              "the "
              "same A and C (they differ only where SLICOT's rank decisions do, e.g. a band-limited input); "
              "B is re-estimated with D = 0 (docs/identification.md)\n");
        std::cout << "model -> " << a->output << "\n";

        if (!a->figure.empty()) {
          const std::string stem = io::figure_stem(a->figure);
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
