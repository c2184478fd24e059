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
  app->add_option("--record", a->record, "CSV record (t,u1..,y1..; no missing y)")->required();
  app->add_option("--columns", a->columns,
                  "Record columns by role, e.g. t=t_s,u=u_V,y=y_V (repeat u=, y=, x=)");
  app->add_option("--order", a->order,
                  "Model order n, or auto (smallest BIC of the one-step prediction errors over n = 1..s-1)")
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
        const Record record = io::read_record(a->record, a->columns);
        SubspaceOptions opt;
        opt.order = parse_order(a->order);
        opt.block_rows = a->block_rows;
        opt.method = a->method == "moesp"   ? SubspaceMethod::moesp
                     : a->method == "n4sid" ? SubspaceMethod::n4sid
                                            : SubspaceMethod::combined;
        io::claim_output(a->output, "-o");

        const int nu = record.nu(), ny = record.ny();
        IdentifiedModel im;
        try {
          im = identify_model(record.u, record.y, opt, !a->no_detrend);
        } catch (const InvalidInput& e) {
          throw InvalidInput(a->record + ": " + e.what());
        } catch (const std::runtime_error& e) {  // a SLICOT routine failed on these data
          throw InvalidInput(a->record + ": " + e.what() +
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
        if (r.order_bic.size()) {
          std::printf("BIC of the one-step prediction errors by order:");
          bool skipped = false;
          for (Eigen::Index i = 0; i < r.order_bic.size(); ++i) {
            const double b = r.order_bic(i);
            skipped = skipped || std::isnan(b);
            if (std::isnan(b))
              std::printf(" %d: -", static_cast<int>(i + 1));
            else
              std::printf(" %d: %.6g", static_cast<int>(i + 1), b);
          }
          std::printf("\n");
          if (skipped)
            std::printf(
                "(-: SLICOT could not identify a model of that order from these data; not a candidate)\n");
        }
        std::printf("order n = %d (%s)\n", n, opt.order > 0 ? "given" : "auto: smallest BIC, n < s");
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
