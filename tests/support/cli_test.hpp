#pragma once
// The adapter every test of the `bomhe` command uses: the binary, a work directory per test suite
// (inside this process's own folder: ctest runs each test in a process of its own, and a direct run
// of the binary keeps the suites' files apart) and one call that captures status, stdout and stderr.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "support/cli_run.hpp"

namespace bomhe::test {

// BOMHE_CLI in the environment runs the tests against another binary (e.g. an older build, to see
// them fail on the defects they cover).
inline const char* const kCli = std::getenv("BOMHE_CLI") ? std::getenv("BOMHE_CLI") : kCliPath;

inline bool cli_missing() { return std::string(kCli).empty() || !std::filesystem::exists(kCli); }

// The running test suite's folder (parameterised suites "Prefix/Suite" give "Prefix_Suite").
inline std::filesystem::path work_dir() {
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string suite = info ? info->test_suite_name() : "outside_tests";
  std::replace(suite.begin(), suite.end(), '/', '_');
  const std::filesystem::path dir = process_work_dir(BOMHE_BINARY_DIR, "cli_work") / suite;
  std::filesystem::create_directories(dir);
  return dir;
}

// Runs `bomhe <args>` in the work directory (`prefix` is a shell prefix, e.g. a ulimit).
inline CliOutcome bomhe(const std::string& args, const std::string& prefix = "") {
  return run_cli(kCli, work_dir(), args, prefix);
}

// The same, failing the test (with its stderr) on a non-zero exit; returns stdout.
inline std::string bomhe_ok(const std::string& args) {
  const CliOutcome r = bomhe(args);
  EXPECT_EQ(r.status, 0) << "bomhe " << args << "\n" << r.err;
  return r.out;
}

inline void write(const std::string& name, const std::string& text) {
  std::ofstream(work_dir() / name, std::ios::binary) << text;
}

}  // namespace bomhe::test

namespace {  // the names the test files call unqualified
using Outcome = bomhe::test::CliOutcome;
using bomhe::test::bomhe;
using bomhe::test::bomhe_ok;
using bomhe::test::cli_missing;
using bomhe::test::kCli;
using bomhe::test::slurp;
using bomhe::test::work_dir;
using bomhe::test::write;
}  // namespace
