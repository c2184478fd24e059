// The learner's checkpoint reader and lock (issue 10): every record validated with file, line and
// field; only a torn last line without its newline dropped; one run per file; nothing written
// before the run's input is validated.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "bomhe/engine/bomhe_learner.hpp"
#include "bomhe/engine/checkpoint.hpp"
#include "bomhe/engine/reference_study.hpp"
#include "bomhe/models/reference_systems.hpp"
#include "bomhe/models/simulate.hpp"

using namespace bomhe;

namespace {

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("bomhe_ckpt_" + name + "_" + std::to_string(::getpid())))
      .string();
}

std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

const std::string kFp = "00112233aabbccdd";
const CheckpointBox kBox{Vec::Zero(2), Vec::Ones(2)};

// A format-1 line (no checksum), so that single fields can be changed.
std::string record(int iteration, const std::string& theta = "[0.5,0.25]", const std::string& value = "12.5",
                   const std::string& finite = "true", const std::string& hyper = "[]") {
  return "{\"acquisition_seconds\":0.0,\"evaluation_seconds\":0.001,\"finite\":" + finite +
         ",\"fit_seconds\":0.0,\"hyperparameters\":" + hyper + ",\"iteration\":" + std::to_string(iteration) +
         ",\"log_ei\":0.0,\"replaced_duplicate\":false,\"theta\":" + theta + ",\"value\":" + value + "}";
}
const std::string kHeader1 = "{\"bomhe_checkpoint\":1,\"fingerprint\":\"" + kFp + "\"}\n";

std::string error_of(const std::string& text) {
  try {
    parse_checkpoint(text, "c.jsonl", kFp, kBox);
  } catch (const InvalidInput& e) {
    return e.what();
  }
  return "";
}

TEST(Checkpoint, ValidRecordsAndTheTornLastLine) {
  const std::string two = kHeader1 + record(0) + "\n" + record(1) + "\n";
  std::size_t kept = 0;
  bool newline = false;
  EXPECT_EQ(parse_checkpoint(two, "c.jsonl", kFp, kBox, &kept, &newline).size(), 2u);
  EXPECT_EQ(kept, two.size());
  EXPECT_TRUE(newline);
  // A torn prefix without newline: dropped, the kept text ends before it.
  const std::string torn = two + record(2).substr(0, 40);
  EXPECT_EQ(parse_checkpoint(torn, "c.jsonl", kFp, kBox, &kept, &newline).size(), 2u);
  EXPECT_EQ(kept, two.size());
  // A complete last line without its newline is a record (and validated).
  const std::string whole = two + record(2);
  EXPECT_EQ(parse_checkpoint(whole, "c.jsonl", kFp, kBox, &kept, &newline).size(), 3u);
  EXPECT_FALSE(newline);
  // Empty text or a torn header: no records (a kill before the first write).
  EXPECT_TRUE(parse_checkpoint("", "c.jsonl", kFp, kBox).empty());
  EXPECT_TRUE(parse_checkpoint(kHeader1.substr(0, 10), "c.jsonl", kFp, kBox).empty());
}

TEST(Checkpoint, EveryInconsistentLineIsAnErrorNamingFileLineAndField) {
  const std::string ok = kHeader1 + record(0) + "\n";
  struct Case {
    std::string text, expected;
  };
  const std::vector<Case> cases = {
      {ok + "garbage\n", "checkpoint c.jsonl:3: not a JSON object"},
      {ok + "garbage", "checkpoint c.jsonl:3: not a JSON object"},  // not a prefix of JSON: not torn
      {ok + "\n" + record(1) + "\n", "checkpoint c.jsonl:3: not a JSON object"},
      {ok + record(2) + "\n", "c.jsonl:3: field 'iteration': 2 out of sequence (expected 1)"},
      {ok + record(2), "c.jsonl:3: field 'iteration': 2 out of sequence"},  // last line, no newline
      {ok + "{\"iteration\":1e20}\n", "c.jsonl:3: field 'iteration': expected an integer"},
      {ok + record(1, "[0.5]") + "\n", "c.jsonl:3: field 'theta': has 1 entries, the parametrization 2"},
      {ok + record(1, "[0.5,2.0]") + "\n", "c.jsonl:3: field 'theta': entry 2 lies outside the search box"},
      {ok + record(1, "[0.5,null]") + "\n", "c.jsonl:3: field 'theta': entry 2 is not a number"},
      {ok + record(1, "[0.5,0.5]", "\"nan\"", "true") + "\n", "c.jsonl:3: field 'finite': true disagrees"},
      {ok + record(1, "[0.5,0.5]", "3.0", "false") + "\n", "c.jsonl:3: field 'finite': false disagrees"},
      {ok + record(1, "[0.5,0.5]", "\"big\"") + "\n", "c.jsonl:3: field 'value': expected a number"},
      {ok + record(1, "[0.5,0.5]", "1", "true", "[1,2]") + "\n", "c.jsonl:3: field 'hyperparameters'"},
      {"{\"x\":1}\n", "c.jsonl:1: not a bomhe checkpoint"},
      // A number the parser cannot hold (nlohmann's out_of_range, not a parse_error; found by fuzzing).
      {"222222222222222222E2222:1\n", "c.jsonl:1: not a JSON object (a number out of range)"},
      {ok + record(1, "[0.5,0.5]", "1e2222") + "\n", "c.jsonl:3: not a JSON object (a number out of range)"},
      {"{\"bomhe_checkpoint\":7,\"fingerprint\":\"" + kFp + "\"}\n", "c.jsonl:1: field 'bomhe_checkpoint'"},
      {"{\"bomhe_checkpoint\":1,\"fingerprint\":\"ff\"}\n",
       "c.jsonl:1: field 'fingerprint': written for a different run"},
      {"{\"bomhe_checkpoint\":2,\"fingerprint\":\"" + kFp + "\"}\n" + record(0) + "\n",
       "c.jsonl:2: field 'check': missing"},
  };
  for (const auto& c : cases) {
    const std::string e = error_of(c.text);
    EXPECT_NE(e.find(c.expected), std::string::npos)
        << "expected '" << c.expected << "', got '" << e << "' for\n"
        << c.text;
  }
}

TEST(Checkpoint, WrittenLinesCarryAChecksum) {
  const std::string path = temp_path("sum.jsonl");
  {
    Checkpoint c(path, false);
    c.start(kFp, false);
    BayesOptEvaluation e;
    e.x = Vec::Constant(2, 0.5);
    e.value = 3.0;
    c.write(e);
  }
  std::string text = slurp(path);
  EXPECT_EQ(parse_checkpoint(text, path, kFp, kBox).size(), 1u);
  text.replace(text.find("\"value\":3.0"), 11, "\"value\":3.5");  // a consistent but changed value
  try {
    parse_checkpoint(text, path, kFp, kBox);
    ADD_FAILURE() << "a changed line was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find(":2: field 'check': checksum mismatch"), std::string::npos)
        << e.what();
  }
  std::filesystem::remove(path);
}

TEST(Checkpoint, OneHolderAtATime) {
  const std::string path = temp_path("lock.jsonl");
  {
    Checkpoint first(path, false);
    // No file beside the checkpoint: the PID is published by a record lock (a sidecar could be a
    // user's file).
    EXPECT_FALSE(std::filesystem::exists(path + ".pid"));
    try {
      Checkpoint second(path, true);
      ADD_FAILURE() << "a second holder got the lock";
    } catch (const InvalidInput& e) {
      const std::string m = e.what();
      EXPECT_NE(
          m.find("checkpoint " + path + ": in use by another bomhe run (PID " + std::to_string(::getpid())),
          std::string::npos)
          << m;
    }
  }
  Checkpoint again(path, true);  // released with its holder
  std::filesystem::remove(path);
  // Resume of a missing file does not create it.
  EXPECT_THROW(Checkpoint(path, true), InvalidInput);
  EXPECT_FALSE(std::filesystem::exists(path));
  EXPECT_THROW(Checkpoint(std::filesystem::temp_directory_path().string(), false), InvalidInput);
}

// Issue 10, defect 5: bounds whose width overflows are refused before the checkpoint is touched.
TEST(Checkpoint, BadInputLeavesAnExistingCheckpointUntouched) {
  const ReferenceSystem sys = leak_system();
  const Record rec = simulate(sys, 4);
  const std::string path = temp_path("untouched.jsonl");
  const std::string before = kHeader1 + record(0) + "\n";
  std::ofstream(path, std::ios::binary) << before;
  LearnerOptions o;
  o.mhe = estimator_options(sys);
  o.budget = 5;
  o.checkpoint = path;
  for (const bool resume : {false, true}) {
    o.resume = resume;
    const ModelParametrization p(*sys.linear, {{'A', 0, 0, -1e308, 1e308}});
    try {
      BomheLearner(p, o).learn(rec);
      ADD_FAILURE() << "bounds [-1e308, 1e308] accepted";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("finite width"), std::string::npos) << e.what();
    }
    EXPECT_EQ(slurp(path), before);
  }
  // No observed output at all.
  Record blind = rec;
  blind.y.setConstant(std::numeric_limits<double>::quiet_NaN());
  o.resume = false;
  EXPECT_THROW(BomheLearner(ModelParametrization::nonzeros_of_A(*sys.linear, 0, 5), o).learn(blind),
               InvalidInput);
  EXPECT_EQ(slurp(path), before);
  std::filesystem::remove(path);
}

}  // namespace
