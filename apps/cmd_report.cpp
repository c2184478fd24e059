// bomhe report: figures (and a short summary) from a `bomhe learn` result.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>

#include "commands.hpp"
#include "io/file_error.hpp"
#include "io/result_json.hpp"
#include "io/run_files.hpp"
#include "support.hpp"

namespace bomhe::cli {

namespace {
struct ReportArgs {
  std::string result, out;
};

std::string directory_of(const std::string& path) {
  const auto slash = path.find_last_of('/');
  return slash == std::string::npos ? "." : path.substr(0, slash == 0 ? 1 : slash);
}
}  // namespace

Command add_report(CLI::App& parent) {
  auto a = std::make_shared<ReportArgs>();
  CLI::App* app =
      parent.add_subcommand("report", "Figures from a learn result: estimates, error, J per iteration");
  app->add_option("result", a->result, "Result file written by `bomhe learn` or `bomhe demo`")->required();
  app->add_option("--out", a->out, "Directory for the figures (default: the result's directory)");

  return {app, [a]() {
            const io::LearnResultFile r = io::read_learn_result(a->result);
            // Every figure needs something to draw; check before anything is written (no partial set).
            if (std::none_of(r.values.begin(), r.values.end(), [](double v) { return std::isfinite(v); }))
              throw io::FileError(
                  a->result, 0, "history",
                  "nothing to draw: no finite J value (every evaluation failed or the history is empty)");
            if (r.x_hat.size() == 0 || !r.x_hat.array().isFinite().any())
              throw io::FileError(a->result, 0, "trajectory.x_hat", "nothing to draw: no finite estimate");
            const std::string dir = a->out.empty() ? directory_of(a->result) : a->out;
            io::TrajectoryFigure fig;
            fig.title = "Learned estimator: estimates vs truth vs measurement";
            fig.t = r.t;
            fig.x_true = r.x;
            fig.y = r.y;
            fig.C = r.C;
            fig.estimates = {{"BOMHE", r.x_hat}};
            OutputDirectory out(dir, "--out");
            claim_figures(dir, fig, r.values, "--out");
            out.keep();
            // The figures and this line name the objective as it is: J(θ) or the negative log-likelihood.
            const bool likelihood = r.objective == "likelihood";
            std::printf("objective %s, %zu evaluations; %s: BO %.6g, final %.6g\n", r.objective.c_str(),
                        r.values.size(), likelihood ? "-log L" : "J(θ)", r.bo_value, r.value);
            if (r.system.empty()) {
              for (std::size_t i = 0; i < r.theta_names.size(); ++i)
                std::printf("  %-10s %.6g\n", r.theta_names[i].c_str(),
                            r.theta[static_cast<Eigen::Index>(i)]);
            } else {
              // Grey box: the learned constants with their standard deviations (cov ≈ c·H⁻¹), then
              // the fixed ones.
              std::printf("grey box, system %s\n  %-10s %14s %14s\n", r.system.c_str(), "constant", "value",
                          "std dev");
              auto print = [](const io::GreyBoxConstant& c) {
                if (!c.free)
                  std::printf("  %-10s %14.6g %14s\n", c.name.c_str(), c.value, "(fixed)");
                else if (std::isfinite(c.std_dev))
                  std::printf("  %-10s %14.6g %14.6g\n", c.name.c_str(), c.value, c.std_dev);
                else
                  std::printf("  %-10s %14.6g %14s\n", c.name.c_str(), c.value, "n/a");
              };
              for (const std::string& name : r.theta_names)
                for (const io::GreyBoxConstant& c : r.constants)
                  if (c.free && c.name == name) print(c);
              for (const io::GreyBoxConstant& c : r.constants)
                if (!c.free) print(c);
            }
            if (r.metrics) {
              std::printf("MAE %.6g", r.metrics->mae);
              if (std::isfinite(r.metrics->bo_mae)) std::printf(" (BO phase %.6g)", r.metrics->bo_mae);
              std::printf("  RMSE %.6g", r.metrics->rmse);
              if (std::isfinite(r.metrics->output_mae))
                std::printf("  output MAE %.6g", r.metrics->output_mae);
              std::printf("\n");
            }
            // Figures are the point of this command: a missing gnuplot is an error here.
            try {
              write_figures(dir, fig, r.values, r.refinement, true, likelihood ? "-log L" : "J(theta)");
            } catch (const io::PlotError& e) {
              std::cerr << "bomhe report: " << e.what() << "\n";
              return 1;
            }
            return 0;
          }};
}

}  // namespace bomhe::cli
