// Atomic output (SPEC §7): on any failure the existing file is untouched and no temporary is left.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "io/atomic_file.hpp"
#include "io/file_error.hpp"
#include "io/record_csv.hpp"

namespace bomhe::io {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::path(BOMHE_BINARY_DIR) / "test_io_atomic" / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

std::vector<std::string> entries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

TEST(AtomicFile, CreatesAndReplaces) {
  const fs::path dir = fresh_dir("replace");
  const std::string path = (dir / "out.txt").string();
  write_file_atomically(path, "first\n");
  EXPECT_EQ(slurp(path), "first\n");
  const mode_t mask = ::umask(0);
  ::umask(mask);
  EXPECT_EQ(fs::status(path).permissions(), static_cast<fs::perms>(0666 & ~mask));  // not mkstemp's 0600
  ::chmod(path.c_str(), 0640);
  write_file_atomically(path, std::string("second"));
  EXPECT_EQ(slurp(path), "second");
  EXPECT_EQ(fs::status(path).permissions(), static_cast<fs::perms>(0640));  // mode of the replaced file kept
  EXPECT_EQ(entries(dir), std::vector<std::string>{"out.txt"});
}

TEST(AtomicFile, ThrowingProducerLeavesOldFileAndNoTemporary) {
  const fs::path dir = fresh_dir("producer");
  const std::string path = (dir / "out.txt").string();
  write_file_atomically(path, "keep me");
  EXPECT_THROW(write_file_atomically(path,
                                     [](std::ostream& os) {
                                       os << "half written";
                                       throw std::runtime_error("boom");
                                     }),
               std::runtime_error);
  EXPECT_EQ(slurp(path), "keep me");
  EXPECT_EQ(entries(dir), std::vector<std::string>{"out.txt"});
}

TEST(AtomicFile, InvalidRecordLeavesOldFile) {
  const fs::path dir = fresh_dir("record");
  const std::string path = (dir / "r.csv").string();
  write_file_atomically(path, "old");
  Record bad;  // empty: validate() rejects it before anything is written
  EXPECT_THROW(write_record_csv(path, bad), InvalidInput);
  EXPECT_EQ(slurp(path), "old");
  EXPECT_EQ(entries(dir), std::vector<std::string>{"r.csv"});
}

TEST(AtomicFile, MissingDirectory) {
  const fs::path dir = fresh_dir("missing");
  const std::string path = (dir / "no" / "out.txt").string();
  try {
    write_file_atomically(path, "x");
    FAIL() << "no error";
  } catch (const FileError& e) {
    // Refused as an output is (io/run_files.hpp): before anything is written.
    EXPECT_EQ(std::string(e.what()), path + ": output: cannot write: directory " + (dir / "no").string() +
                                         ": No such file or directory");
  }
}

TEST(AtomicFile, TargetIsADirectoryNothingLeft) {
  const fs::path dir = fresh_dir("isdir");
  fs::create_directories(dir / "target");
  std::ofstream(dir / "target" / "inside") << "data";
  try {
    write_file_atomically((dir / "target").string(), "x");
    FAIL() << "no error";
  } catch (const FileError& e) {
    EXPECT_EQ(std::string(e.what()), (dir / "target").string() + ": output: is a directory");
  }
  EXPECT_EQ(entries(dir), std::vector<std::string>{"target"});
  EXPECT_EQ(slurp(dir / "target" / "inside"), "data");
}

TEST(AtomicFile, ReadOnlyDirectoryLeavesOldFile) {
  if (::geteuid() == 0) GTEST_SKIP() << "root ignores directory permissions";
  const fs::path dir = fresh_dir("readonly");
  const std::string path = (dir / "out.txt").string();
  write_file_atomically(path, "old");
  ::chmod(dir.c_str(), 0555);
  EXPECT_THROW(write_file_atomically(path, "new"), FileError);
  ::chmod(dir.c_str(), 0755);
  EXPECT_EQ(slurp(path), "old");
  EXPECT_EQ(entries(dir), std::vector<std::string>{"out.txt"});
}

TEST(AtomicFile, ReadTextFile) {
  const fs::path dir = fresh_dir("read");
  write_file_atomically((dir / "a").string(), std::string("line 1\nline 2\n"));
  EXPECT_EQ(read_text_file((dir / "a").string()), "line 1\nline 2\n");
  write_file_atomically((dir / "empty").string(), std::string());
  EXPECT_EQ(read_text_file((dir / "empty").string()), "");
  EXPECT_THROW(read_text_file((dir / "nope").string()), FileError);
}

}  // namespace
}  // namespace bomhe::io
