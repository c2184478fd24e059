#include "io/plot.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "io/atomic_file.hpp"
#include "io/file_error.hpp"
#include "io/run_files.hpp"

extern char** environ;

namespace bomhe::io {

namespace {

// A file removed when this goes out of scope (unless released).
class TempFile {
 public:
  explicit TempFile(std::string path) : path_(std::move(path)) {}
  ~TempFile() {
    if (!path_.empty()) remove_temporary(path_);
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  const std::string& path() const { return path_; }
  void release() { path_.clear(); }

 private:
  std::string path_;
};

std::string temp_dir() {
  const char* d = std::getenv("TMPDIR");
  return d && *d ? d : "/tmp";
}

std::string make_temp(const std::string& stem) {
  std::string templ = temp_dir() + "/" + stem + ".XXXXXX";
  const int fd = ::mkstemp(templ.data());
  if (fd < 0)
    throw PlotError("cannot create a temporary file in " + temp_dir() + ": " + std::strerror(errno));
  ::close(fd);
  return templ;
}

// gnuplot double-quoted string.
std::string gp_string(const std::string& s) {
  std::string q = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') q += '\\';
    q += c;
  }
  return q + "\"";
}

std::string gp_number(double v) {
  if (!std::isfinite(v)) return "NaN";
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

// Runs `gnuplot script`; returns its exit status, or -1 (errno set) when it cannot be started.
int run_gnuplot(const std::string& script, std::string* errors) {
  TempFile err(make_temp("bomhe-gnuplot-err"));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err.path().c_str(), O_WRONLY | O_TRUNC, 0);
  std::string prog = "gnuplot";
  std::vector<char*> argv = {prog.data(), const_cast<char*>(script.c_str()), nullptr};
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, "gnuplot", &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    errno = rc;
    return -1;
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return -1;
  if (errors) {
    std::ifstream in(err.path());
    std::ostringstream os;
    os << in.rdbuf();
    *errors = os.str();
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

const char* kMissing =
    "gnuplot was not found on PATH; figures need it (Debian/Ubuntu: apt-get install gnuplot-nox)";

// Renders `body` (plot commands that use the datablocks in `data`) to <stem>.svg and <stem>.png.
std::vector<std::string> render(const std::string& data, const std::string& body, int width, int height,
                                const std::string& stem) {
  const std::vector<std::string> files = figure_files(stem);
  const std::string &svg = files[0], &png = files[1];
  // Outputs go to temporaries (beside the targets) and are committed only once gnuplot succeeded.
  TempFile svg_tmp(output_temporary(svg));
  TempFile png_tmp(output_temporary(png));
  std::ostringstream s;
  s << "set encoding utf8\nset datafile missing \"NaN\"\n" << data;
  s << "set terminal svg size " << width << "," << height
    << " dynamic noenhanced font \"Sans,11\" background rgb \"white\"\n";
  s << "set output " << gp_string(svg_tmp.path()) << "\n" << body << "unset output\n";
  s << "if (strstrt(GPVAL_TERMINALS, \"pngcairo\") > 0) {\n"
    << "  set terminal pngcairo size " << width << "," << height << " noenhanced font \"Sans,10\"\n"
    << "} else {\n  set terminal png size " << width << "," << height << " noenhanced\n}\n";
  s << "set output " << gp_string(png_tmp.path()) << "\n" << body << "unset output\n";

  TempFile script(make_temp("bomhe-plot"));
  {
    std::ofstream out(script.path());
    out << s.str();
    if (!out) throw PlotError("cannot write the gnuplot script " + script.path());
  }
  std::string errors;
  const int status = run_gnuplot(script.path(), &errors);
  if (status < 0) {
    if (errno == ENOENT) throw PlotError(kMissing);
    throw PlotError(std::string("cannot run gnuplot: ") + std::strerror(errno));
  }
  if (status != 0) {
    if (status == 127) throw PlotError(kMissing);
    throw PlotError("gnuplot failed (exit status " + std::to_string(status) + ") drawing " + stem + ": " +
                    errors.substr(0, 600));
  }
  struct stat st_svg, st_png;
  if (::stat(svg_tmp.path().c_str(), &st_svg) != 0 || st_svg.st_size == 0 ||
      ::stat(png_tmp.path().c_str(), &st_png) != 0 || st_png.st_size == 0)
    throw PlotError("gnuplot produced no output for " + stem + ": " + errors.substr(0, 600));
  const std::string svg_path = svg_tmp.path(), png_path = png_tmp.path();
  svg_tmp.release();
  commit_output(svg_path, svg);  // removes the temporary on failure
  png_tmp.release();
  commit_output(png_path, png);
  return files;
}

std::vector<int> states_of(const TrajectoryFigure& fig, int nx) {
  if (fig.states.empty()) {
    std::vector<int> all(static_cast<std::size_t>(nx));
    for (int i = 0; i < nx; ++i) all[static_cast<std::size_t>(i)] = i;
    return all;
  }
  for (int s : fig.states)
    if (s < 0 || s >= nx) throw InvalidInput("plot: state " + std::to_string(s + 1) + " out of range");
  return fig.states;
}

// The output that measures state i directly (row of C equal to e_i), or -1.
int measuring_output(const Mat& C, int i) {
  for (Eigen::Index j = 0; j < C.rows(); ++j) {
    bool unit = true;
    for (Eigen::Index k = 0; k < C.cols() && unit; ++k) unit = C(j, k) == (k == i ? 1.0 : 0.0);
    if (unit) return static_cast<int>(j);
  }
  return -1;
}

int check_figure(const TrajectoryFigure& fig) {
  if (fig.estimates.empty()) throw InvalidInput("plot: no estimate to draw");
  const Eigen::Index T1 = fig.t.size();
  const Eigen::Index nx = fig.estimates.front().x_hat.rows();
  if (T1 == 0 || nx == 0) throw InvalidInput("plot: empty trajectory");
  for (const auto& e : fig.estimates)
    if (e.x_hat.rows() != nx || e.x_hat.cols() != T1)
      throw InvalidInput("plot: estimate '" + e.label + "' has the wrong size");
  if (fig.x_true.size() && (fig.x_true.rows() != nx || fig.x_true.cols() != T1))
    throw InvalidInput("plot: the true state has the wrong size");
  if (fig.y.size() && (fig.y.cols() != T1 || fig.C.rows() != fig.y.rows() || fig.C.cols() != nx))
    throw InvalidInput("plot: measurements and C do not match the estimates");
  return static_cast<int>(nx);
}

// $D: column 1 t; then per state i: truth, each estimate, measurement (NaN when absent).
std::string trajectory_data(const TrajectoryFigure& fig, int nx) {
  std::ostringstream d;
  d << "$D << EOD\n";
  for (Eigen::Index k = 0; k < fig.t.size(); ++k) {
    d << gp_number(fig.t[k]);
    for (int i = 0; i < nx; ++i) {
      d << ' ' << (fig.x_true.size() ? gp_number(fig.x_true(i, k)) : "NaN");
      for (const auto& e : fig.estimates) d << ' ' << gp_number(e.x_hat(i, k));
      const int j = fig.y.size() ? measuring_output(fig.C, i) : -1;
      d << ' ' << (j >= 0 ? gp_number(fig.y(j, k)) : "NaN");
    }
    d << '\n';
  }
  d << "EOD\n";
  return d.str();
}

const char* kColors[] = {"#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9"};

}  // namespace

std::vector<std::string> figure_files(const std::string& stem) { return {stem + ".svg", stem + ".png"}; }

std::vector<std::string> claim_figure(const std::string& stem, const std::string& option) {
  if (stem == "-")
    throw FileError(stem, 0, "", option + ": a figure is two files (.svg and .png); give a name, not -");
  std::vector<std::string> files = figure_files(stem);
  for (const std::string& f : files) claim_output(f, option);
  return files;
}

std::string figure_stem(const std::string& name) {
  for (const char* ext : {".svg", ".png"})
    if (name.size() > 4 && name.compare(name.size() - 4, 4, ext) == 0) return name.substr(0, name.size() - 4);
  return name;
}

bool gnuplot_available() {
  std::string errors;
  TempFile script(make_temp("bomhe-probe"));
  {
    std::ofstream out(script.path());
    out << "exit\n";
  }
  return run_gnuplot(script.path(), &errors) == 0;
}

std::vector<std::string> plot_trajectories(const TrajectoryFigure& fig, const std::string& stem) {
  const int nx = check_figure(fig);
  const auto states = states_of(fig, nx);
  const int per_state = 2 + static_cast<int>(fig.estimates.size());
  std::ostringstream b;
  b << "set multiplot layout " << states.size() << ",1 title " << gp_string(fig.title) << "\n"
    << "set grid\nset key outside right top\nset xlabel 't'\n"
    << "set lmargin at screen 0.08\nset rmargin at screen 0.78\n";  // aligned panels whatever the key width
  for (int i : states) {
    const int base = 2 + i * per_state;  // truth column
    b << "set ylabel " << gp_string(fig.variable + std::to_string(i + 1)) << "\nplot ";
    std::string sep;
    if (fig.x_true.size()) {
      b << "$D using 1:" << base << " with lines lw 2 lc rgb 'black' title 'truth'";
      sep = ", ";
    }
    for (std::size_t e = 0; e < fig.estimates.size(); ++e) {
      b << sep << "$D using 1:" << base + 1 + static_cast<int>(e) << " with lines lw 1.5 lc rgb '"
        << kColors[e % 6] << "' title " << gp_string(fig.estimates[e].label);
      sep = ", ";
    }
    if (fig.y.size() && measuring_output(fig.C, i) >= 0)
      b << sep << "$D using 1:" << base + per_state - 1
        << " with points pt 7 ps 0.4 lc rgb '#888888' title 'measurement'";
    b << "\n";
  }
  b << "unset multiplot\n";
  return render(trajectory_data(fig, nx), b.str(), 900, 60 + 220 * static_cast<int>(states.size()), stem);
}

std::vector<std::string> plot_errors(const TrajectoryFigure& fig, const std::string& stem) {
  const int nx = check_figure(fig);
  if (fig.x_true.size() == 0) throw InvalidInput("plot: the estimation error needs the true state");
  const auto states = states_of(fig, nx);
  const int per_state = 2 + static_cast<int>(fig.estimates.size());
  std::ostringstream b;
  b << "set multiplot layout " << states.size() << ",1 title " << gp_string(fig.title) << "\n"
    << "set grid\nset key outside right top\nset xlabel 't'\n"
    << "set lmargin at screen 0.08\nset rmargin at screen 0.78\n";  // aligned panels whatever the key width
  for (int i : states) {
    const int base = 2 + i * per_state;
    b << "set ylabel " << gp_string("x" + std::to_string(i + 1) + " - x̂" + std::to_string(i + 1))
      << "\nplot ";
    for (std::size_t e = 0; e < fig.estimates.size(); ++e)
      b << (e ? ", " : "") << "$D using 1:($" << base << "-$" << base + 1 + static_cast<int>(e)
        << ") with lines lw 1.5 lc rgb '" << kColors[e % 6] << "' title "
        << gp_string(fig.estimates[e].label);
    b << ", 0 with lines lc rgb 'black' dt 2 notitle\n";
  }
  b << "unset multiplot\n";
  return render(trajectory_data(fig, nx), b.str(), 900, 60 + 200 * static_cast<int>(states.size()), stem);
}

std::vector<std::string> plot_cost_history(const std::vector<double>& values,
                                           const std::vector<bool>& refinement, const std::string& title,
                                           const std::string& stem, const std::string& value_label) {
  if (values.empty()) throw InvalidInput("plot: no evaluations to draw");
  if (refinement.size() != values.size())
    throw InvalidInput("plot: refinement flags and values differ in length");
  bool positive = true;
  std::ostringstream d;
  d << "$D << EOD\n";
  double best = INFINITY;
  bool any_refinement = false;
  for (std::size_t i = 0; i < values.size(); ++i) {
    const double v = values[i];
    if (std::isfinite(v)) {
      best = std::min(best, v);
      positive = positive && v > 0;
    }
    any_refinement = any_refinement || refinement[i];
    d << i + 1 << ' ' << (refinement[i] ? "NaN" : gp_number(v)) << ' '
      << (refinement[i] ? gp_number(v) : "NaN") << ' ' << gp_number(best) << '\n';
  }
  d << "EOD\n";
  std::ostringstream b;
  b << "set title " << gp_string(title) << "\nset grid\nset key top right\n"
    << "set xlabel 'iteration'\nset ylabel " << gp_string(value_label) << "\n";
  if (positive) b << "set logscale y\n";
  b << "plot $D using 1:2 with points pt 7 ps 0.6 lc rgb '" << kColors[0] << "' title "
    << gp_string(value_label + ", BO");
  if (any_refinement)
    b << ", $D using 1:3 with points pt 6 ps 0.5 lc rgb '" << kColors[2] << "' title "
      << gp_string(value_label + ", refinement");
  b << ", $D using 1:4 with steps lw 2 lc rgb '" << kColors[1] << "' title 'running best'\n";
  return render(d.str(), b.str(), 900, 500, stem);
}

std::vector<std::string> plot_singular_values(const Vec& singular_values, int order, const std::string& title,
                                              const std::string& stem) {
  if (singular_values.size() == 0) throw InvalidInput("plot: no singular values to draw");
  std::ostringstream d;
  d << "$D << EOD\n";
  for (Eigen::Index i = 0; i < singular_values.size(); ++i) {
    const double v = singular_values[i];
    d << i + 1 << ' ' << (v > 0 ? gp_number(v) : "NaN") << ' '
      << (i + 1 <= order && v > 0 ? gp_number(v) : "NaN") << '\n';
  }
  d << "EOD\n";
  std::ostringstream b;
  b << "set title " << gp_string(title) << "\nset grid\nset key top right\nset logscale y\n"
    << "set xlabel 'index'\nset ylabel 'singular value'\nset xrange [0.5:" << singular_values.size() + 0.5
    << "]\n"
    << "plot $D using 1:2 with linespoints pt 7 ps 0.8 lc rgb '" << kColors[0]
    << "' title 'singular values', "
    << "$D using 1:3 with points pt 7 ps 1.4 lc rgb '" << kColors[1] << "' title 'order n = " << order
    << "'\n";
  return render(d.str(), b.str(), 900, 500, stem);
}

}  // namespace bomhe::io
