// The output rule (io/run_files.hpp; docs/design.md, "The output rule") through the built bomhe:
//   * a property over a table of every command x output option x spelling of each input of the run
//     (same path, ./, symlink, hard link, figure sibling, the checkpoint's sidecar name): refused with
//     exit 2 and one line naming the option, before anything is written; every input unchanged byte
//     for byte and nothing new in the directory;
//   * `-` as the data alone on stdout for every option that writes a file, or exit 2;
//   * the writes' edge cases: a dangling symlink, a 250-character name, stdout on a full device, a
//     file size limit and a memory limit (exit 1, the previous file as it was).
// BOMHE_CLI in the environment runs the tests against another binary (an older build, to see them
// fail on the defects they cover).
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "support/cli_test.hpp"

namespace output_rule_tests {  // named: the folder is compiled in unity batches

namespace fs = std::filesystem;
using bomhe::test::CliOutcome;
using bomhe::test::slurp;

const char* cli() { return bomhe::test::kCli; }

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }
int lines_of(const std::string& s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

// This file's folder inside the process's work directory (support/cli_run.hpp).
fs::path root() {
  static const fs::path dir = [] {
    const fs::path d = bomhe::test::process_work_dir(BOMHE_BINARY_DIR, "cli_work") / "output_rule";
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

CliOutcome run(const fs::path& dir, const std::string& args, const std::string& prefix = "") {
  return bomhe::test::run_cli(cli(), dir, args, prefix);
}

void write(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

// The inputs every case draws on, made once: a leak record and its model, a heat record (with an
// input, for identify), a learn spec with its base model file, and a learn result.
const fs::path& seed_dir() {
  static const fs::path dir = [] {
    const fs::path d = root() / "seed";
    fs::create_directories(d);
    auto ok = [&](const std::string& args) {
      const CliOutcome r = run(d, args);
      if (r.status != 0) throw std::runtime_error("setup: bomhe " + args + ": " + r.err);
    };
    ok("simulate --system leak --steps 40 --seed 2 -o rec.csv --model-out model.json");
    ok("simulate --system heat --steps 60 --seed 2 -o heat.csv");
    fs::copy_file(d / "model.json", d / "base.json");
    write(d / "spec.json",
          R"({"base": "base.json", "free": [{"matrix":"A","row":1,"col":1,"lo":0,"hi":1},)"
          R"({"matrix":"A","row":2,"col":2,"lo":0,"hi":1}], "budget": 4, "refine": false, "seed": 3})");
    ok("learn --record rec.csv --spec spec.json -o result.json -q");
    // Inputs whose names an output's sibling or a directory's figure can take.
    fs::copy_file(d / "heat.csv", d / "fig.png");
    fs::copy_file(d / "rec.csv", d / "validation.svg");
    fs::copy_file(d / "result.json", d / "estimates.svg");
    fs::remove(d / "stdout.txt");
    fs::remove(d / "stderr.txt");
    return d;
  }();
  return dir;
}

// A fresh directory holding copies of the seed inputs.
fs::path fresh(const std::string& name) {
  static int n = 0;
  const fs::path d = root() / (name + "." + std::to_string(++n));
  fs::create_directories(d);
  for (const auto& e : fs::directory_iterator(seed_dir())) fs::copy_file(e.path(), d / e.path().filename());
  return d;
}

// Everything in `dir` (recursively): regular files by content, symlinks by target.
std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> s;
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator(); ++it) {
    const std::string name = fs::relative(it->path(), dir).string();
    if (name == "stdout.txt" || name == "stderr.txt") continue;
    if (it->is_symlink()) {
      s[name] = "symlink -> " + fs::read_symlink(it->path()).string();
      it.disable_recursion_pending();
    } else if (it->is_regular_file()) {
      s[name] = slurp(it->path());
    } else if (it->is_directory()) {
      s[name] = "directory";
    }
  }
  return s;
}

std::string extension_of(const std::string& name) {
  const auto dot = name.rfind('.');
  return dot == std::string::npos ? "" : name.substr(dot);
}

enum class Kind { file, appended, figure, directory };

struct Case {
  std::string command;  // what the case names in messages
  std::string option;   // the output option, named in the refusal
  std::string args;     // "{OUT}" is replaced by the output's spelling
  std::vector<std::string> inputs;
  Kind kind;
};

const std::vector<Case>& cases() {
  static const std::vector<Case> c = {
      {"estimate",
       "-o",
       "estimate --record rec.csv --model model.json -o {OUT}",
       {"rec.csv", "model.json"},
       Kind::file},
      {"estimate --method kf",
       "-o",
       "estimate --method kf --record rec.csv --model model.json -o {OUT}",
       {"rec.csv", "model.json"},
       Kind::file},
      {"simulate --model",
       "-o",
       "simulate --model model.json --record rec.csv -o {OUT}",
       {"model.json", "rec.csv"},
       Kind::file},
      {"learn",
       "-o",
       "learn --record rec.csv --spec spec.json -o {OUT} -q",
       {"rec.csv", "spec.json", "base.json"},
       Kind::file},
      {"learn",
       "--checkpoint",
       "learn --record rec.csv --spec spec.json -o out.json --checkpoint {OUT} -q",
       {"rec.csv", "spec.json", "base.json"},
       Kind::appended},
      {"identify", "-o", "identify --record heat.csv -o {OUT}", {"heat.csv"}, Kind::file},
      {"identify",
       "--figure",
       "identify --record fig.png -o m.json --figure {OUT}",
       {"fig.png"},
       Kind::figure},
      {"validate",
       "--json",
       "validate --record rec.csv --model model.json --json {OUT}",
       {"rec.csv", "model.json"},
       Kind::file},
      {"validate",
       "--figures",
       "validate --record validation.svg --model model.json --figures {OUT}",
       {"validation.svg"},
       Kind::directory},
      {"report", "--out", "report estimates.svg --out {OUT}", {"estimates.svg"}, Kind::directory},
  };
  return c;
}

// How an output can name an input: each makes what it needs in `dir` and returns the spelling.
struct Spelling {
  std::string name;
  bool refused;  // false: there is nothing to refuse, but the input must still be left alone
  std::vector<Kind> kinds;
  std::string (*make)(const fs::path& dir, const std::string& input);
};

const std::vector<Spelling>& spellings() {
  static const std::vector<Spelling> s = {
      {"the same path",
       true,
       {Kind::file, Kind::appended, Kind::figure},
       [](const fs::path&, const std::string& in) { return in; }},
      {"./ spelling",
       true,
       {Kind::file, Kind::appended, Kind::figure},
       [](const fs::path&, const std::string& in) { return "./" + in; }},
      {"a symlink",
       true,
       {Kind::file, Kind::appended, Kind::figure},
       [](const fs::path& dir, const std::string& in) {
         const std::string link = "via-link" + extension_of(in);
         fs::create_symlink(in, dir / link);
         return link;
       }},
      {"a hard link",
       true,
       {Kind::file, Kind::appended, Kind::figure},
       [](const fs::path& dir, const std::string& in) {
         const std::string link = "via-hard" + extension_of(in);
         fs::create_hard_link(dir / in, dir / link);
         return link;
       }},
      {"the figure's sibling",
       true,
       {Kind::figure},
       [](const fs::path&, const std::string& in) { return in.substr(0, in.size() - 4) + ".svg"; }},
      // The checkpoint has no file beside it (its PID comes from a lock): nothing named so is touched.
      {"the checkpoint's sidecar",
       false,
       {Kind::appended},
       [](const fs::path& dir, const std::string& in) {
         fs::create_hard_link(dir / in, dir / "ck.jsonl.pid");
         fs::create_symlink(in, dir / "ck.jsonl.lock");
         return std::string("ck.jsonl");
       }},
      // Directories of figures whose file is an input.
      {"the directory itself",
       true,
       {Kind::directory},
       [](const fs::path&, const std::string&) { return std::string("."); }},
      {"a symlink to the directory",
       true,
       {Kind::directory},
       [](const fs::path& dir, const std::string&) {
         fs::create_directory_symlink(".", dir / "dir-link");
         return std::string("dir-link");
       }},
      {"a directory with a hard link",
       true,
       {Kind::directory},
       [](const fs::path& dir, const std::string& in) {
         fs::create_directory(dir / "hard-dir");
         fs::create_hard_link(dir / in, dir / "hard-dir" / in);
         return std::string("hard-dir");
       }},
      {"a directory with a symlink",
       true,
       {Kind::directory},
       [](const fs::path& dir, const std::string& in) {
         fs::create_directory(dir / "link-dir");
         fs::create_symlink("../" + in, dir / "link-dir" / in);
         return std::string("link-dir");
       }},
  };
  return s;
}

std::string with_output(std::string args, const std::string& out) {
  args.replace(args.find("{OUT}"), 5, "'" + out + "'");
  return args;
}

class OutputRule : public ::testing::Test {
 protected:
  void SetUp() override {
    if (std::string(cli()).empty() || !fs::exists(cli())) GTEST_SKIP() << "the bomhe binary is not built";
  }
};

// The property: every output option of every command (one test per row of cases(), so that ctest
// runs them in parallel), spelled as any input of its run.
class OutputRuleProperty : public ::testing::TestWithParam<std::size_t> {
 protected:
  void SetUp() override {
    if (std::string(cli()).empty() || !fs::exists(cli())) GTEST_SKIP() << "the bomhe binary is not built";
  }
};

TEST_P(OutputRuleProperty, AnOutputSpelledAsAnInputIsRefusedAndEveryInputIsUnchanged) {
  const Case& c = cases()[GetParam()];
  int runs = 0;
  for (const std::string& input : c.inputs)
    for (const Spelling& s : spellings()) {
      if (std::find(s.kinds.begin(), s.kinds.end(), c.kind) == s.kinds.end()) continue;
      const fs::path dir = fresh("property");
      const std::string out = s.make(dir, input);
      const auto before = snapshot(dir);
      const std::string args = with_output(c.args, out);
      const CliOutcome r = run(dir, args);
      const std::string what =
          c.command + " " + c.option + " as " + s.name + " of " + input + " (bomhe " + args + ")";
      ++runs;
      if (s.refused) {
        EXPECT_EQ(r.status, 2) << what << "\n" << r.err;
        EXPECT_EQ(lines_of(r.err), 1) << what << "\n" << r.err;
        EXPECT_TRUE(contains(r.err, c.option + ": ")) << what << ": the option is not named: " << r.err;
        EXPECT_TRUE(contains(r.err, "also an input of this run")) << what << ": " << r.err;
        EXPECT_EQ(snapshot(dir), before) << what << ": the directory changed";
      } else {
        const auto after = snapshot(dir);
        for (const auto& [name, content] : before) {
          if (name == "out.json" || name == "ck.jsonl") continue;
          EXPECT_EQ(after.count(name) ? after.at(name) : "(gone)", content) << what << " changed " << name;
        }
        for (const auto& entry : after) {
          const std::string& name = entry.first;
          EXPECT_TRUE(before.count(name) || name == "out.json" || name == "ck.jsonl")
              << what << " wrote " << name;
        }
      }
      fs::remove_all(dir);
    }
  EXPECT_GE(runs, 4);
}

std::string case_name(const ::testing::TestParamInfo<std::size_t>& info) {
  const Case& c = cases()[info.param];
  std::string name = c.command + "_" + c.option;
  for (char& ch : name)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return std::to_string(info.param) + "_" + name;
}

INSTANTIATE_TEST_SUITE_P(EveryCommandAndOption, OutputRuleProperty,
                         ::testing::Range<std::size_t>(0, cases().size()), case_name);

// Two outputs of one run are one file however they are spelled: refused before either is written.
TEST_F(OutputRule, TwoOutputsSpelledAsOneFileAreRefused) {
  struct Pair {
    std::string args, option;
  };
  const fs::path dir = fresh("pairs");
  write(dir / "x.csv", "old");
  fs::create_symlink("x.csv", dir / "x-link.csv");
  fs::create_hard_link(dir / "x.csv", dir / "x-hard.csv");
  fs::create_symlink("new.json", dir / "dangling.json");  // both resolve to new.json
  const std::vector<Pair> pairs = {
      {"simulate --system leak --steps 5 -o x.csv --model-out ./x.csv", "--model-out"},
      {"simulate --system leak --steps 5 -o x.csv --model-out x-link.csv", "--model-out"},
      {"simulate --system leak --steps 5 -o x.csv --model-out x-hard.csv", "--model-out"},
      {"simulate --system leak --steps 5 -o new.json --model-out dangling.json", "--model-out"},
      {"learn --record rec.csv --spec spec.json -o x.csv --checkpoint x-hard.csv -q", "-o"},
      {"identify --record heat.csv -o m.png --figure m.svg", "--figure"},
  };
  for (const Pair& p : pairs) {
    const auto before = snapshot(dir);
    const CliOutcome r = run(dir, p.args);
    EXPECT_EQ(r.status, 2) << p.args << "\n" << r.err;
    EXPECT_TRUE(contains(r.err, ": is already the output of")) << p.args << "\n" << r.err;
    EXPECT_EQ(snapshot(dir), before) << p.args;
  }
  // stdout itself: `-o - >> rec.csv` is -o rec.csv.
  write(dir / "err.txt", "");
  const auto before = snapshot(dir);
  run(dir, "estimate --record rec.csv --model model.json -o - >> rec.csv 2> err.txt; true");
  const std::string err = slurp(dir / "err.txt");
  write(dir / "err.txt", "");
  EXPECT_EQ(snapshot(dir), before) << err;
  EXPECT_TRUE(contains(err, "-o: is also an input of this run")) << err;
}

// `report` without --out draws beside the result: a result named like a figure is refused.
TEST_F(OutputRule, ReportBesideItsResultNamedLikeAFigure) {
  const fs::path dir = fresh("report");
  const auto before = snapshot(dir);
  const CliOutcome r = run(dir, "report estimates.svg");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(contains(r.err, "estimates.svg: --out: is also an input of this run")) << r.err;
  EXPECT_EQ(snapshot(dir), before);
}

// `-` is the data alone on stdout (reports go to stderr), or it is refused with exit 2.
TEST_F(OutputRule, DashIsTheDataAloneOnStdoutOrRefused) {
  struct Dash {
    std::string to_dash, to_file;  // the same run, writing to - and to the file out.x
    bool accepted;
  };
  const std::vector<Dash> dashes = {
      {"simulate --system leak --steps 20 -o -", "simulate --system leak --steps 20 -o out.x", true},
      {"simulate --system leak --steps 20 -o r.csv --model-out -",
       "simulate --system leak --steps 20 -o r.csv --model-out out.x", true},
      {"simulate --model model.json --record rec.csv -o -",
       "simulate --model model.json --record rec.csv -o out.x", true},
      {"estimate --record rec.csv --model model.json -o -",
       "estimate --record rec.csv --model model.json -o out.x", true},
      {"estimate --record rec.csv --model model.json --method kf -o -",
       "estimate --record rec.csv --model model.json --method kf -o out.x", true},
      {"learn --record rec.csv --spec spec.json -o -", "learn --record rec.csv --spec spec.json -o out.x",
       true},
      {"learn --record rec.csv --spec spec.json -o - -q",
       "learn --record rec.csv --spec spec.json -o out.x -q", true},
      {"identify --record heat.csv -o -", "identify --record heat.csv -o out.x", true},
      {"validate --record rec.csv --model model.json --json -",
       "validate --record rec.csv --model model.json --json out.x", true},
      {"learn --record rec.csv --spec spec.json -o r.json --checkpoint -", "", false},
      {"identify --record heat.csv -o m.json --figure -", "", false},
      {"validate --record rec.csv --model model.json --figures -", "", false},
      {"report result.json --out -", "", false},
      {"demo --budget 2 --out - -q", "", false},
  };
  // Timings differ from run to run (a learn result's "seconds" lines).
  auto stable = [](const std::string& text) {
    std::istringstream in(text);
    std::string out;
    for (std::string l; std::getline(in, l);)
      if (!contains(l, "seconds")) out += l + "\n";
    return out;
  };
  for (const Dash& d : dashes) {
    const fs::path dir = fresh("dash");
    const CliOutcome r = run(dir, d.to_dash);
    if (!d.accepted) {
      EXPECT_EQ(r.status, 2) << d.to_dash << "\n" << r.err;
      EXPECT_EQ(lines_of(r.err), 1) << d.to_dash << "\n" << r.err;
      EXPECT_TRUE(r.out.empty()) << d.to_dash << "\n" << r.out;
      continue;
    }
    ASSERT_EQ(r.status, 0) << d.to_dash << "\n" << r.err;
    const CliOutcome f = run(dir, d.to_file);
    ASSERT_EQ(f.status, 0) << d.to_file << "\n" << f.err;
    EXPECT_EQ(stable(r.out), stable(slurp(dir / "out.x"))) << d.to_dash << ": stdout is not the data alone";
    EXPECT_FALSE(r.err.empty()) << d.to_dash << ": the report went nowhere";
  }
}

// A dangling symlink as the output: its target is created, the link kept.
TEST_F(OutputRule, DanglingSymlinkCreatesItsTarget) {
  const fs::path dir = fresh("dangling");
  fs::create_directory(dir / "sub");
  fs::create_symlink("sub/target.csv", dir / "link.csv");
  const CliOutcome r = run(dir, "estimate --record rec.csv --model model.json -o link.csv");
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::is_symlink(dir / "link.csv"));
  EXPECT_TRUE(contains(slurp(dir / "sub" / "target.csv"), "t,xhat1"));
}

// A name of 250 characters: its temporary is shortened to fit the name limit.
TEST_F(OutputRule, LongOutputNameWorks) {
  const fs::path dir = fresh("long");
  const std::string name = std::string(246, 'n') + ".csv";
  const CliOutcome r = run(dir, "estimate --record rec.csv --model model.json -o " + name);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(contains(slurp(dir / name), "t,xhat1"));
  for (const auto& e : fs::directory_iterator(dir)) EXPECT_NE(e.path().filename().string()[0], '.');
}

// Resource limits end in exit 1 with a message, and the previous output stays as it was.
TEST_F(OutputRule, ResourceLimitsAreExitOneAndKeepThePreviousFile) {
  const fs::path dir = fresh("limits");
  write(dir / "e.csv", "previous");
  // stdout on a full device: the report cannot be written, so nothing is replaced.
  CliOutcome r = run(
      dir,
      "estimate --record rec.csv --model model.json -o e.csv > /dev/full 2> err.txt; echo $? > rc.txt; true");
  EXPECT_EQ(slurp(dir / "rc.txt"), "1\n");
  EXPECT_TRUE(contains(slurp(dir / "err.txt"), "standard output: cannot write")) << slurp(dir / "err.txt");
  EXPECT_EQ(slurp(dir / "e.csv"), "previous");
  r = run(dir,
          "estimate --record rec.csv --model model.json -o - > /dev/full 2> err.txt; echo $? > rc.txt; true");
  EXPECT_EQ(slurp(dir / "rc.txt"), "1\n");
  EXPECT_TRUE(contains(slurp(dir / "err.txt"), "standard output: cannot write: No space left on device"))
      << slurp(dir / "err.txt");
  // A file size limit (4 KiB; the estimates are larger): exit 1 naming the file, no temporary left.
  r = run(dir, "estimate --record rec.csv --model model.json -o e.csv", "ulimit -f 8;");
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_TRUE(contains(r.err, "e.csv: cannot write: File too large")) << r.err;
  EXPECT_EQ(slurp(dir / "e.csv"), "previous");
  for (const auto& e : fs::directory_iterator(dir)) EXPECT_NE(e.path().filename().string()[0], '.');
  // A memory limit: a record of 10^7 samples does not fit in 400 MB.
  if (run(dir, "--version", "ulimit -v 400000;").status == 0) {
    write(dir / "s.csv", "previous");
    r = run(dir, "simulate --system leak --steps 10000000 -o s.csv", "ulimit -v 400000;");
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_TRUE(contains(r.err, "bomhe simulate: out of memory")) << r.err;
    EXPECT_FALSE(contains(r.err, "internal error")) << r.err;
    EXPECT_EQ(slurp(dir / "s.csv"), "previous");
  }
}

}  // namespace output_rule_tests
