// Issue 10 ("nothing lost: files, checkpoints and hostile input"), end to end through the built
// binary: one test per defect of the issue (its number in the test name), plus the same-file rule
// through every spelling, outputs onto a FIFO and a device, and two runs on one checkpoint.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "io/atomic_file.hpp"
#include "support/cli_test.hpp"

namespace {

namespace fs = std::filesystem;

std::string read(const std::string& name) { return slurp(work_dir() / name); }
bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
int lines_of(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

// A result file without its timings (every line naming seconds), for bit-for-bit comparisons.
std::string without_timings(const std::string& json) {
  std::istringstream in(json);
  std::string out;
  for (std::string l; std::getline(in, l);)
    if (!contains(l, "seconds")) out += l + "\n";
  return out;
}

// The files of the work directory whose names start with `.` (temporaries) or match `part`.
int temporaries() {
  int n = 0;
  for (const auto& e : fs::directory_iterator(work_dir()))
    n += e.path().filename().string().rfind(".", 0) == 0;
  return n;
}

const char* kSpec =
    R"({"base": "model.json", "free": [{"matrix":"A","row":1,"col":1,"lo":0,"hi":1},)"
    R"({"matrix":"A","row":2,"col":2,"lo":0,"hi":1}], "budget": 20, "seed": 3, "refine_evaluations": 20})";

class Robust : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cli_missing()) GTEST_SKIP() << "the bomhe binary is not built";
    ASSERT_EQ(bomhe("simulate --system leak --steps 60 --seed 2 -o rec.csv --model-out model.json").status,
              0);
    write("spec.json", kSpec);
  }
  // Runs `args` and expects exit 2, a one-line message holding every `parts`, and `files` unchanged.
  void refused(const std::string& args, std::initializer_list<const char*> parts,
               std::initializer_list<const char*> files = {"rec.csv", "model.json", "spec.json"}) {
    std::vector<std::string> before;
    for (const char* f : files) before.push_back(read(f));
    const Outcome r = bomhe(args);
    EXPECT_EQ(r.status, 2) << args << "\n" << r.err;
    EXPECT_EQ(lines_of(r.err), 1) << args << "\n" << r.err;
    for (const char* p : parts) EXPECT_TRUE(contains(r.err, p)) << args << ": no '" << p << "' in " << r.err;
    std::size_t i = 0;
    for (const char* f : files) EXPECT_EQ(read(f), before[i++]) << args << " changed " << f;
    EXPECT_EQ(temporaries(), 0) << args << " left a temporary file";
  }
};

// 1. Inputs are read completely or not at all: a record too large for the memory limit is exit 1
// with a message, never a shorter record (nor a false "ragged row").
TEST_F(Robust, ReadIsCompleteOrFails) {
  if (bomhe("--version", "ulimit -v 600000;").status != 0)
    GTEST_SKIP() << "bomhe does not start under ulimit -v 600000";
  fs::copy_file(work_dir() / "rec.csv", work_dir() / "big.csv");
  fs::resize_file(work_dir() / "big.csv", 1ull << 30);  // sparse: 1 GiB of NUL after the rows
  const Outcome r = bomhe("estimate --record big.csv --model model.json -o e.csv", "ulimit -v 600000;");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_TRUE(contains(r.err, "big.csv: cannot read: out of memory")) << r.err;
  EXPECT_FALSE(fs::exists(work_dir() / "e.csv"));
  fs::remove(work_dir() / "big.csv");
  // A readable file with a NUL in it is bad input with the line, not a partial read.
  write("nul.csv", read("rec.csv").substr(0, 200) + std::string(1, '\0') + "\n");
  refused("estimate --record nul.csv --model model.json -o e.csv", {"nul.csv:", "NUL byte"});
}

// 2. An output that is also an input is refused before anything is written, whatever the spelling.
TEST_F(Robust, OutputOntoAnInputIsRefused) {
  refused("estimate --record rec.csv --model model.json -o rec.csv", {"rec.csv", "-o", "also an input"});
  refused("estimate --record rec.csv --model model.json -o model.json",
          {"model.json", "-o", "also an input"});
  refused("estimate --record rec.csv --model model.json -o ./rec.csv", {"-o", "also an input"});
  fs::create_symlink("rec.csv", work_dir() / "link.csv");
  refused("estimate --record link.csv --model model.json -o rec.csv", {"-o", "also an input"});
  refused("estimate --record rec.csv --model model.json -o link.csv", {"-o", "also an input"});
  fs::create_hard_link(work_dir() / "model.json", work_dir() / "hard.json");
  refused("estimate --record rec.csv --model model.json -o hard.json", {"-o", "also an input"});
  EXPECT_TRUE(fs::is_symlink(work_dir() / "link.csv"));
  refused("learn --record rec.csv --spec spec.json -o r.json --checkpoint rec.csv",
          {"--checkpoint", "also an input"});
  refused("learn --record rec.csv --spec spec.json -o r.json --checkpoint spec.json", {"--checkpoint"});
  refused("learn --record rec.csv --spec spec.json -o r.json --checkpoint ./model.json",
          {"--checkpoint"});  // the base
  refused("learn --record rec.csv --spec spec.json -o rec.csv", {"-o", "also an input"});
  refused("learn --record rec.csv --spec spec.json -o x.json --checkpoint x.json", {"-o", "--checkpoint"});
  refused("simulate -o x.csv --model-out ./x.csv", {"--model-out", "already the output of -o"});
  EXPECT_FALSE(fs::exists(work_dir() / "x.csv"));
  EXPECT_FALSE(fs::exists(work_dir() / "x.json"));
  // A symlink to a file that is not an input: the file it points to is replaced, the link stays.
  write("target.csv", "old");
  fs::create_symlink("target.csv", work_dir() / "out-link.csv");
  ASSERT_EQ(bomhe("estimate --record rec.csv --model model.json -o out-link.csv").status, 0);
  EXPECT_TRUE(fs::is_symlink(work_dir() / "out-link.csv"));
  EXPECT_TRUE(contains(read("target.csv"), "xhat1"));
}

// 3. An output onto a FIFO or a device is written straight: the device stays a device.
TEST_F(Robust, OutputOntoAFifoOrADeviceIsWrittenStraight) {
  const fs::path fifo = work_dir() / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::string received;
  std::thread reader([&] { received = slurp(fifo); });
  const Outcome r = bomhe("estimate --record rec.csv --model model.json -o pipe");
  reader.join();
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(contains(received, "xhat1"));
  struct stat st;
  ASSERT_EQ(::stat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode));
  EXPECT_EQ(temporaries(), 0);
  // stdout
  const Outcome s = bomhe("estimate --record rec.csv --model model.json -o -");
  EXPECT_EQ(s.status, 0);
  EXPECT_TRUE(contains(s.out, "t,xhat1"));

  if (::geteuid() != 0) {
    std::cout << "[  SKIPPED ] the mknod part needs root\n";
    return;
  }
  const fs::path dev = work_dir() / "null";
  ASSERT_EQ(::mknod(dev.c_str(), S_IFCHR | 0666, ::makedev(1, 3)), 0);  // a copy of /dev/null
  const Outcome d = bomhe("estimate --record rec.csv --model model.json -o null");
  EXPECT_EQ(d.status, 0) << d.err;
  ASSERT_EQ(::stat(dev.c_str(), &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode)) << "the device was replaced";
  EXPECT_EQ(st.st_rdev, ::makedev(1, 3));
  EXPECT_EQ(temporaries(), 0);
}

// 4. Two runs on one checkpoint: the second fails at once naming the file and the holder's PID;
// the file then resumes to the uninterrupted result.
TEST_F(Robust, SecondRunOnACheckpointIsLockedOut) {
  write("long.json",
        std::string(kSpec).replace(std::string(kSpec).find("\"budget\": 20"), 12, "\"budget\": 120"));
  ASSERT_EQ(bomhe("learn --record rec.csv --spec long.json -o ref.json --checkpoint ref.jsonl -q").status, 0);
  // An interrupted run: header + 10 evaluations.
  {
    std::istringstream in(read("ref.jsonl"));
    std::string part, l;
    for (int i = 0; i < 11 && std::getline(in, l); ++i) part += l + "\n";
    write("run.jsonl", part);
  }
  const fs::path dir = work_dir();
  const std::string first = "cd '" + dir.string() + "' && '" + kCli +
                            "' learn --record rec.csv --spec long.json -o a.json --checkpoint run.jsonl "
                            "--resume -q > a.out 2> a.err; echo $? > a.rc";
  std::thread runner([&] { (void)std::system(first.c_str()); });
  const auto start = std::chrono::steady_clock::now();
  // Wait until the first run holds the checkpoint (its record lock tells, without taking it: there
  // is no sidecar file).
  auto locked = [&] {
    const int fd = ::open((dir / "run.jsonl").c_str(), O_RDONLY);
    if (fd < 0) return false;
    struct flock probe {};
    probe.l_type = F_WRLCK;
    probe.l_whence = SEEK_SET;
    const bool busy = ::fcntl(fd, F_GETLK, &probe) == 0 && probe.l_type != F_UNLCK;
    ::close(fd);
    return busy;
  };
  while (!locked() && std::chrono::steady_clock::now() - start < std::chrono::seconds(20))
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const Outcome second =
      bomhe("learn --record rec.csv --spec long.json -o b.json --checkpoint run.jsonl --resume -q");
  runner.join();
  EXPECT_EQ(second.status, 2) << second.err;
  EXPECT_TRUE(contains(second.err, "checkpoint run.jsonl: in use by another bomhe run (PID ")) << second.err;
  EXPECT_FALSE(fs::exists(dir / "b.json"));
  EXPECT_EQ(read("a.rc"), "0\n") << read("a.err");
  EXPECT_EQ(without_timings(read("a.json")), without_timings(read("ref.json")));
  EXPECT_FALSE(fs::exists(dir / "run.jsonl.pid"));  // nothing beside the checkpoint
  ASSERT_EQ(
      bomhe("learn --record rec.csv --spec long.json -o c.json --checkpoint run.jsonl --resume -q").status,
      0);
  EXPECT_EQ(without_timings(read("c.json")), without_timings(read("ref.json")));
}

// 5. An exit-2 failure leaves an existing checkpoint untouched (bounds ±1e308: the width overflows).
TEST_F(Robust, BadInputLeavesTheCheckpointUntouched) {
  ASSERT_EQ(bomhe("learn --record rec.csv --spec spec.json -o r.json --checkpoint run.jsonl -q").status, 0);
  write("huge.json",
        R"({"base": "model.json", "free": [{"matrix":"A","row":1,"col":1,"lo":-1e308,"hi":1e308}]})");
  refused("learn --record rec.csv --spec huge.json -o h.json --checkpoint run.jsonl",
          {"huge.json", "free[0]", "width"}, {"run.jsonl", "r.json"});
  write("huge.json", R"({"base": "model.json", "free": "nonzeros_of_A", "bounds": [-1e308, 1e308]})");
  refused("learn --record rec.csv --spec huge.json -o h.json --checkpoint run.jsonl --resume",
          {"bounds", "width"}, {"run.jsonl", "r.json"});
}

// 6. Impossible bounds are bad input naming the option or field.
TEST_F(Robust, ImpossibleBoundsAreRefused) {
  refused("estimate --record rec.csv --model model.json -o e.csv --bounds inf,inf", {"--bounds", "state 1"});
  refused("estimate --record rec.csv --model model.json -o e.csv --bounds -inf,-inf", {"--bounds"});
  const std::string model = read("model.json");
  auto with = [&](const std::string& extra) { return "{" + extra + "," + model.substr(model.find('{') + 1); };
  write("m1.json", with(R"("x_lo": "inf")"));
  refused("estimate --record rec.csv --model m1.json -o e.csv", {"m1.json", "field 'x_lo[0]'"});
  write("m2.json", with(R"("x_hi": "-inf")"));
  refused("estimate --record rec.csv --model m2.json -o e.csv", {"m2.json", "field 'x_hi[0]'"});
  write("m3.json", with(R"("w_lo": "inf", "w_hi": "inf")"));
  refused("estimate --record rec.csv --model m3.json -o e.csv", {"m3.json", "field 'w_lo[0]'"});
  write("m4.json", with(R"("w_lo": 1, "w_hi": 2)"));
  refused("estimate --record rec.csv --model m4.json -o e.csv", {"m4.json", "field 'w_lo[0]'", "include 0"});
  EXPECT_FALSE(fs::exists(work_dir() / "e.csv"));
}

// 7. A garbage last checkpoint line is an error with or without its newline; only a torn prefix
// without a newline is dropped.
TEST_F(Robust, GarbageLastCheckpointLineIsAnError) {
  ASSERT_EQ(bomhe("learn --record rec.csv --spec spec.json -o ref.json --checkpoint ref.jsonl -q").status, 0);
  const std::string full = read("ref.jsonl");
  std::string head;  // header + 5 records
  {
    std::istringstream in(full);
    std::string l;
    for (int i = 0; i < 6 && std::getline(in, l); ++i) head += l + "\n";
  }
  for (const std::string tail : {"garbage\n", "garbage", "{\"iteration\": 5}\n", "{\"iteration\": 5}"}) {
    write("bad.jsonl", head + tail);
    refused("learn --record rec.csv --spec spec.json -o r.json --checkpoint bad.jsonl --resume",
            {"checkpoint bad.jsonl:7:"}, {"bad.jsonl"});
  }
  // A torn prefix of the next record: dropped, and the run continues to the uninterrupted result.
  const std::size_t next = full.find('\n', head.size());
  write("torn.jsonl", full.substr(0, head.size() + (next - head.size()) / 2));
  ASSERT_EQ(
      bomhe("learn --record rec.csv --spec spec.json -o r.json --checkpoint torn.jsonl --resume -q").status,
      0);
  EXPECT_EQ(without_timings(read("r.json")), without_timings(read("ref.json")));
  ASSERT_EQ(
      bomhe("learn --record rec.csv --spec spec.json -o r2.json --checkpoint torn.jsonl --resume -q").status,
      0);
}

// 8. One huge record value: the windows that see it fail, the run says so and warns.
TEST_F(Robust, HugeRecordValueIsReported) {
  std::string rec = read("rec.csv");
  const std::size_t line3 = rec.find('\n', rec.find('\n', rec.find('\n') + 1) + 1) + 1;  // 4th line: sample 3
  const std::size_t comma = rec.find(',', rec.find(',', line3) + 1);  // t,y1,y2,..: the y2 cell
  rec.replace(comma + 1, rec.find(',', comma + 1) - comma - 1, "1e308");
  write("huge.csv", rec);
  const Outcome r = bomhe("estimate --record huge.csv --model model.json -o e.csv");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(contains(r.err, "warning: huge.csv: sample 3, column y2")) << r.err;
  EXPECT_TRUE(contains(r.err, "windows failed")) << r.err;
  EXPECT_FALSE(contains(r.out, " 0 failed")) << r.out;
  EXPECT_FALSE(contains(r.out, "-nan")) << r.out;
}

// 10. Seeds outside 0..2^64-1 are bad input, on the command line and in the spec.
TEST_F(Robust, OutOfRangeSeedsAreRefused) {
  refused("simulate -o s.csv --seed -1", {"--seed", "\"-1\""});
  refused("simulate -o s.csv --seed 18446744073709551616", {"--seed"});
  refused("learn --record rec.csv --spec spec.json -o r.json --seed -1", {"--seed"});
  refused("learn --record rec.csv --spec spec.json -o r.json --seed 1e3", {"--seed"});
  for (const char* seed : {"-1", "1e30", "18446744073709551616", "1.5"}) {
    write("s.json", std::string(kSpec).replace(std::string(kSpec).find("\"seed\": 3"), 9,
                                               std::string("\"seed\": ") + seed));
    refused("learn --record rec.csv --spec s.json -o r.json", {"s.json", "field 'seed'"});
  }
  EXPECT_EQ(bomhe("simulate -o s.csv --seed 18446744073709551615 --steps 5").status, 0);
}

// 11. Duplicate JSON keys are bad input, naming the field.
TEST_F(Robust, DuplicateJsonKeysAreRefused) {
  write("d.json", R"({"A": [[1]], "C": [[1]], "A": [[2]]})");
  refused("estimate --record rec.csv --model d.json -o e.csv", {"d.json", "field 'A'", "duplicate key"});
  write("s.json", std::string(kSpec).substr(0, std::string(kSpec).size() - 1) + R"(, "budget": 5})");
  refused("learn --record rec.csv --spec s.json -o r.json", {"s.json", "field 'budget'", "duplicate"});
  write("s.json", R"({"base": "model.json", "free": [{"matrix":"A","row":1,"col":1,"lo":0,"lo":1,"hi":1}]})");
  refused("learn --record rec.csv --spec s.json -o r.json", {"field 'free[0].lo'", "duplicate"});
}

// 12. Exit-2 messages name the file, line or field and the option.
TEST_F(Robust, MessagesNameTheirSource) {
  fs::create_directory(work_dir() / "c_dir");
  refused("learn --record rec.csv --spec spec.json -o r.json --checkpoint c_dir",
          {"c_dir", "is a directory"});
  write("t.json", std::string(kSpec).substr(0, std::string(kSpec).size() - 1) + R"(, "threads": 65})");
  refused("learn --record rec.csv --spec t.json -o r.json", {"t.json", "field 'threads'", "64"});
  refused("learn --record rec.csv --spec spec.json -o r.json --threads 65", {"--threads"});
  // An iteration of 1e20: no float->int conversion, the line and field are named.
  ASSERT_EQ(bomhe("learn --record rec.csv --spec spec.json -o r.json --checkpoint c.jsonl -q").status, 0);
  std::string c = read("c.jsonl");
  const std::size_t at = c.find("\"iteration\":0");
  ASSERT_NE(at, std::string::npos);
  c.replace(at, 13, "\"iteration\":1e20");
  c.replace(c.find("\"bomhe_checkpoint\":2"), 20,
            "\"bomhe_checkpoint\":1");  // format 1: no checksum to catch it first
  write("c.jsonl", c);
  refused("learn --record rec.csv --spec spec.json -o r.json --checkpoint c.jsonl --resume",
          {"checkpoint c.jsonl:2:", "field 'iteration'"}, {"c.jsonl"});
}

// 13. Non-printable bytes are escaped, never cut the message; a UTF-8 BOM is accepted in CSV as in JSON.
TEST_F(Robust, NonPrintableBytesAndTheBom) {
  std::string rec = read("rec.csv");
  std::string cell = rec;
  cell.replace(rec.find('\n') + 1, 1, std::string("\x01", 1));  // first data cell
  write("ctl.csv", cell);
  refused("estimate --record ctl.csv --model model.json -o e.csv", {"ctl.csv:2:", "\\x01"});
  // UTF-16 (little endian, with its BOM)
  std::string utf16 = "\xff\xfe";
  for (char ch : std::string("t,u1,y1\n0,1,2\n")) utf16 += std::string(1, ch) + std::string(1, '\0');
  write("u16.csv", utf16);
  refused("estimate --record u16.csv --model model.json -o e.csv", {"u16.csv:1:", "UTF-16"});
  write("u16.json", utf16);
  refused("estimate --record rec.csv --model u16.json -o e.csv", {"u16.json:1:", "UTF-16"});
  // The UTF-8 BOM: accepted by both readers, same estimates.
  write("bom.csv", "\xef\xbb\xbf" + rec);
  write("bom.json", "\xef\xbb\xbf" + read("model.json"));
  ASSERT_EQ(bomhe("estimate --record rec.csv --model model.json -o plain.csv").status, 0);
  const Outcome r = bomhe("estimate --record bom.csv --model bom.json -o bom-est.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(read("bom-est.csv"), read("plain.csv"));
}

// 14. A record with no observed output is bad input for learn.
TEST_F(Robust, LearnNeedsObservedOutputs) {
  std::istringstream in(read("rec.csv"));
  std::string out, l;
  std::getline(in, l);
  out = l + "\n";
  std::vector<std::string> header;
  {
    std::stringstream hs(l);
    for (std::string c; std::getline(hs, c, ',');) header.push_back(c);
  }
  while (std::getline(in, l)) {
    std::vector<std::string> cells;
    std::stringstream ss(l);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    for (std::size_t i = 0; i < cells.size(); ++i)
      if (header[i][0] == 'y') cells[i] = "";  // every y missing
    for (std::size_t i = 0; i < cells.size(); ++i) out += (i ? "," : "") + cells[i];
    out += "\n";
  }
  write("missing.csv", out);
  refused("learn --record missing.csv --spec spec.json -o nomeas.json",
          {"missing.csv", "no observed output"});
  EXPECT_FALSE(fs::exists(work_dir() / "nomeas.json"));
}

// 15. report with nothing to draw: exit 2, one line, no figures.
TEST_F(Robust, ReportWithNothingToDraw) {
  ASSERT_EQ(bomhe("learn --record rec.csv --spec spec.json -o r.json -q").status, 0);
  std::string r = read("r.json");
  // Every history value -> null.
  std::string out;
  std::istringstream in(r);
  bool history = false;
  for (std::string l; std::getline(in, l);) {
    if (contains(l, "\"history\"")) history = true;
    if (history && contains(l, "\"value\":"))
      l = l.substr(0, l.find("\"value\":")) + "\"value\": null" + (l.back() == ',' ? "," : "");
    out += l + "\n";
  }
  write("null.json", out);
  fs::create_directory(work_dir() / "figs");
  refused("report null.json --out figs", {"null.json", "history", "nothing to draw"}, {"null.json"});
  EXPECT_TRUE(fs::is_empty(work_dir() / "figs"));
}

// 16. The Kalman filter needs no horizon: a one-sample record works.
TEST_F(Robust, KalmanFilterOnOneSample) {
  const std::string rec = read("rec.csv");
  const std::size_t two = rec.find('\n', rec.find('\n') + 1) + 1;
  write("one.csv", rec.substr(0, two));
  const Outcome r = bomhe("estimate --record one.csv --model model.json --method kf -o e.csv");
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(lines_of(read("e.csv")), 2);
  refused("estimate --record one.csv --model model.json -o e2.csv", {"horizon"});  // MHE still needs one
}

// 17. A tampered checkpoint line is refused (checksum), naming the file and line.
TEST_F(Robust, TamperedCheckpointIsRefused) {
  ASSERT_EQ(bomhe("learn --record rec.csv --spec spec.json -o r.json --checkpoint c.jsonl -q").status, 0);
  std::string c = read("c.jsonl");
  const std::size_t line3 = c.find('\n', c.find('\n') + 1) + 1;
  const std::size_t v = c.find("\"value\":", line3);
  c.replace(v, c.find_first_of(",}", v) - v, "\"value\":\"nan\"");  // "finite" stays true
  write("c.jsonl", c);
  refused("learn --record rec.csv --spec spec.json -o r2.json --checkpoint c.jsonl --resume",
          {"checkpoint c.jsonl:3:"}, {"c.jsonl"});
}

// The rule "never a temporary left behind" also holds when a signal ends the run mid-write.
TEST(RobustFiles, TemporaryIsRemovedWhenASignalEndsTheRun) {
  const fs::path dir = work_dir() / "signal";
  fs::create_directories(dir);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    bomhe::io::make_temporary_beside((dir / "out.json").string());
    std::raise(SIGTERM);
    ::_exit(0);  // not reached
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGTERM);
  EXPECT_TRUE(fs::is_empty(dir)) << "a temporary file survived SIGTERM";
}

}  // namespace
