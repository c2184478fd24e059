#include "support.hpp"

#include <charconv>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <sstream>
#include <system_error>

#include "io/arguments.hpp"
#include "io/file_error.hpp"
#include "io/number_format.hpp"

namespace bomhe::cli {

namespace {
std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> parts;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) parts.push_back(std::string(io::trim(item)));
  if (!text.empty() && text.back() == ',') parts.emplace_back();
  return parts;
}
}  // namespace

std::vector<int> parse_states(const std::string& text, int nx, const std::string& option) {
  std::vector<int> states;
  for (const auto& p : split(text)) {
    const auto v = io::parse_number(p);
    if (!v || *v != static_cast<int>(*v) || *v < 1 || *v > nx)
      throw InvalidInput(option + ": \"" + p + "\" is not a state number in 1.." + std::to_string(nx));
    states.push_back(static_cast<int>(*v) - 1);
  }
  if (states.empty()) throw InvalidInput(option + ": no state given");
  return states;
}

void parse_state_bounds(const std::string& text, int nx, const std::string& option, Vec& lo, Vec& hi) {
  const auto parts = split(text);
  std::vector<double> v;
  for (const auto& p : parts) {
    const auto x = io::parse_number(p);
    if (!x || std::isnan(*x))
      throw InvalidInput(option + ": \"" + p + "\" is not a number (inf and -inf are allowed)");
    v.push_back(*x);
  }
  if (v.size() != 2 && v.size() != 2 * static_cast<std::size_t>(nx))
    throw InvalidInput(option + ": expected lo,hi or one lo,hi pair per state (" + std::to_string(2 * nx) +
                       " numbers), got " + std::to_string(v.size()));
  lo.resize(nx);
  hi.resize(nx);
  for (int i = 0; i < nx; ++i) {
    const std::size_t k = v.size() == 2 ? 0 : 2 * static_cast<std::size_t>(i);
    lo[i] = v[k];
    hi[i] = v[k + 1];
    if (lo[i] > hi[i])
      throw InvalidInput(option + ": state " + std::to_string(i + 1) + ": lower bound " +
                         io::format_number(lo[i]) + " exceeds upper bound " + io::format_number(hi[i]));
    if (std::isinf(lo[i]) && lo[i] > 0)
      throw InvalidInput(option + ": state " + std::to_string(i + 1) +
                         ": a lower bound of inf leaves no feasible value");
    if (std::isinf(hi[i]) && hi[i] < 0)
      throw InvalidInput(option + ": state " + std::to_string(i + 1) +
                         ": an upper bound of -inf leaves no feasible value");
  }
}

std::vector<std::string> figure_stems(const std::string& dir, bool truth, bool values) {
  std::vector<std::string> stems = {dir + "/estimates"};
  if (truth) stems.push_back(dir + "/error");
  if (values) stems.push_back(dir + "/cost");
  return stems;
}

void claim_figures(const std::string& dir, const io::TrajectoryFigure& trajectory,
                   const std::vector<double>& values, const std::string& option) {
  for (const std::string& stem : figure_stems(dir, trajectory.x_true.size() > 0, !values.empty()))
    io::claim_figure(stem, option);
}

bool write_figures(const std::string& dir, const io::TrajectoryFigure& trajectory,
                   const std::vector<double>& values, const std::vector<bool>& refinement, bool required,
                   const std::string& value_label) {
  const std::vector<std::string> stems = figure_stems(dir, trajectory.x_true.size() > 0, !values.empty());
  try {
    std::vector<std::string> files = io::plot_trajectories(trajectory, stems[0]);
    if (trajectory.x_true.size()) {
      const auto e = io::plot_errors(trajectory, stems[1]);
      files.insert(files.end(), e.begin(), e.end());
    }
    if (!values.empty()) {
      const auto j = io::plot_cost_history(values, refinement, value_label + " per evaluation", stems.back(),
                                           value_label);
      files.insert(files.end(), j.begin(), j.end());
    }
    std::cout << "figures:";
    for (const auto& f : files) std::cout << " " << f;
    std::cout << "\n";
    return true;
  } catch (const io::PlotError& e) {
    if (required) throw;
    std::cerr << "bomhe: warning: no figures: " << e.what() << "\n";
    return false;
  }
}

std::uint64_t parse_seed(const std::string& text, const std::string& option) {
  return io::parse_seed(text, option);
}

OutputDirectory::OutputDirectory(const std::string& dir, const std::string& option) {
  namespace fs = std::filesystem;
  if (dir == "-")
    throw io::FileError(dir, 0, "",
                        option + ": names a directory of files; '-' (standard output) is not one");
  std::error_code ec;
  for (fs::path p = fs::path(dir); !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
    created_.insert(created_.begin(), p.string());
    if (p == p.parent_path()) break;
  }
  fs::create_directories(dir, ec);
  if (ec) {
    created_.clear();
    throw io::FileError(dir, 0, "", option + ": cannot create the directory: " + ec.message());
  }
  if (!fs::is_directory(dir, ec)) {
    created_.clear();
    throw io::FileError(dir, 0, "", option + ": not a directory");
  }
}

OutputDirectory::~OutputDirectory() {
  std::error_code ec;
  for (auto it = created_.rbegin(); it != created_.rend(); ++it)
    if (std::filesystem::is_empty(*it, ec)) std::filesystem::remove(*it, ec);
}

}  // namespace bomhe::cli
