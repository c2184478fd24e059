#pragma once
// Figures through gnuplot (the paper's Figs. 2–4): estimate vs truth vs measurement per state, the
// estimation error, and J(θ) per iteration with the running best. Each figure is written as
// <stem>.svg and <stem>.png (pngcairo when gnuplot has it, else png), by the output rule
// (io/run_files.hpp): atomically, or straight onto a device or FIFO.

#include <stdexcept>
#include <string>
#include <vector>

#include "bomhe/models/types.hpp"

namespace bomhe::io {

// gnuplot is missing or failed; the message says which and what to do.
class PlotError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The files a figure of stem `stem` is written as, in order: <stem>.svg, <stem>.png. Each is an output
// of the run (io/run_files.hpp): claim_figure claims them all before the work, so that a sibling
// (`f.png` beside `--figure f.svg`) is checked like the file named; "-" is refused (two files).
std::vector<std::string> figure_files(const std::string& stem);
std::vector<std::string> claim_figure(const std::string& stem, const std::string& option);
// `name` without a trailing .svg or .png (the stem `--figure f.svg` names).
std::string figure_stem(const std::string& name);

// True when a `gnuplot` executable is on PATH and runs.
bool gnuplot_available();

struct EstimateSeries {
  std::string label;  // e.g. "MHE-TRUE", "BOMHE"
  Mat x_hat;          // nx x (T+1)
};

struct TrajectoryFigure {
  std::string title;
  Vec t;       // T+1 time stamps
  Mat x_true;  // nx x (T+1), or 0 x 0 when unknown
  Mat y, C;    // measurements (NaN = missing) and the output matrix: y_j is drawn
               // on state i's panel when row j of C is the unit vector e_i
  std::vector<EstimateSeries> estimates;
  std::vector<int> states;     // 0-based states to draw; empty = all
  std::string variable = "x";  // panel label prefix ("y" when the rows are outputs)
};

// Each returns the files written; throws PlotError (gnuplot) or InvalidInput (inconsistent data).
std::vector<std::string> plot_trajectories(const TrajectoryFigure& fig, const std::string& stem);
std::vector<std::string> plot_errors(const TrajectoryFigure& fig, const std::string& stem);  // needs x_true
// values[i] is the objective at evaluation i+1 (NaN = failed); refinement[i] marks the local
// refinement's points; value_label names the objective on the axis and in the key ("J(theta)" for the
// MHE cost, "-log L" for the likelihood objective).
std::vector<std::string> plot_cost_history(const std::vector<double>& values,
                                           const std::vector<bool>& refinement, const std::string& title,
                                           const std::string& stem,
                                           const std::string& value_label = "J(theta)");

// Singular values of a subspace identification (log scale) with the chosen order marked.
std::vector<std::string> plot_singular_values(const Vec& singular_values, int order, const std::string& title,
                                              const std::string& stem);

}  // namespace bomhe::io
