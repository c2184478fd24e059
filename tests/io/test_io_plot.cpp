// gnuplot figures (io/plot): files exist, are SVG / PNG and non-empty; a missing gnuplot is a
// clear PlotError, not a crash.
#include <gtest/gtest.h>
#include <stdlib.h>

#include <filesystem>
#include <fstream>
#include <limits>

#include "io/plot.hpp"

namespace bomhe::io {
namespace {

namespace fs = std::filesystem;

fs::path plot_dir(const std::string& name) {
  const fs::path dir = fs::path(BOMHE_BINARY_DIR) / "test_io_plot" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string head(const std::string& path, std::size_t n) {
  std::ifstream in(path, std::ios::binary);
  std::string s(n, '\0');
  in.read(s.data(), static_cast<std::streamsize>(n));
  s.resize(static_cast<std::size_t>(in.gcount()));
  return s;
}

void expect_figure(const std::vector<std::string>& files, const fs::path& stem) {
  ASSERT_EQ(files.size(), 2u);
  EXPECT_EQ(files[0], stem.string() + ".svg");
  EXPECT_EQ(files[1], stem.string() + ".png");
  ASSERT_TRUE(fs::exists(files[0]));
  ASSERT_TRUE(fs::exists(files[1]));
  EXPECT_GT(fs::file_size(files[0]), 1000u);
  EXPECT_GT(fs::file_size(files[1]), 1000u);
  EXPECT_NE(head(files[0], 400).find("<svg"), std::string::npos);
  EXPECT_EQ(head(files[1], 4), "\x89PNG");
}

TrajectoryFigure figure() {
  TrajectoryFigure f;
  f.title = "leak \"test\"";
  const int T1 = 30;
  f.t = Vec::LinSpaced(T1, 0, T1 - 1);
  f.x_true.resize(2, T1);
  for (int k = 0; k < T1; ++k) {
    f.x_true(0, k) = std::sin(0.2 * k);
    f.x_true(1, k) = 0.1 * k;
  }
  f.C = Mat::Identity(1, 2);
  f.y = f.x_true.topRows(1).array() + 0.1;
  f.y(0, 4) = std::numeric_limits<double>::quiet_NaN();
  f.estimates = {{"MHE-TRUE", f.x_true.array() + 0.05}, {"BOMHE", f.x_true.array() - 0.05}};
  return f;
}

TEST(Plot, FiguresAreWritten) {
  if (!gnuplot_available()) GTEST_SKIP() << "gnuplot not installed";
  const fs::path dir = plot_dir("figures");
  const TrajectoryFigure f = figure();
  expect_figure(plot_trajectories(f, (dir / "estimates").string()), dir / "estimates");
  expect_figure(plot_errors(f, (dir / "error").string()), dir / "error");
  std::vector<double> J = {50, 40, std::numeric_limits<double>::quiet_NaN(), 45, 30, 31, 29.5};
  std::vector<bool> refine = {false, false, false, false, false, true, true};
  expect_figure(plot_cost_history(J, refine, "J", (dir / "cost").string()), dir / "cost");
  // Only the figures remain: the temporaries were renamed or removed.
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().filename().string()[0] == '.';
  EXPECT_EQ(n, 0);
}

TEST(Plot, MissingGnuplotIsAClearError) {
  const fs::path empty = plot_dir("empty_path");
  const char* old = std::getenv("PATH");
  const std::string saved = old ? old : "";
  ::setenv("PATH", empty.c_str(), 1);
  EXPECT_FALSE(gnuplot_available());
  try {
    plot_trajectories(figure(), (empty / "estimates").string());
    ADD_FAILURE() << "no error";
  } catch (const PlotError& e) {
    EXPECT_NE(std::string(e.what()).find("gnuplot was not found on PATH"), std::string::npos) << e.what();
  }
  ::setenv("PATH", saved.c_str(), 1);
  EXPECT_FALSE(fs::exists(empty / "estimates.svg"));
  int n = 0;
  for (const auto& e : fs::directory_iterator(empty)) n += static_cast<int>(e.is_regular_file());
  EXPECT_EQ(n, 0);
}

TEST(Plot, InconsistentDataIsRejected) {
  TrajectoryFigure f = figure();
  f.estimates[1].x_hat.resize(2, 3);
  EXPECT_THROW(plot_trajectories(f, "unused"), InvalidInput);
  f = figure();
  f.x_true.resize(0, 0);
  EXPECT_THROW(plot_errors(f, "unused"), InvalidInput);
  f = figure();
  f.states = {2};
  EXPECT_THROW(plot_trajectories(f, "unused"), InvalidInput);
  EXPECT_THROW(plot_cost_history({}, {}, "J", "unused"), InvalidInput);
}

}  // namespace
}  // namespace bomhe::io
