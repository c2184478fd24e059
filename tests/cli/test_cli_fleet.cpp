// bomhe fleet in one process (the built binary): a row writes the very files `bomhe learn -o` and
// `bomhe validate --json` write, a bad row fails only itself, a second run skips complete rows and
// reruns a row whose input changed, shards plus --merge give the fleet's summary, and a bad manifest
// is bad input (exit 2). The MPI runs and kill -9 are tests/scripts/test_fleet_mpi.sh.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "support/cli_test.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The file without its timings (every key that names seconds), which no two runs share.
json untimed(const json& j) {
  if (j.is_object()) {
    json out = json::object();
    for (const auto& [k, v] : j.items())
      if (k.find("seconds") == std::string::npos) out[k] = untimed(v);
    return out;
  }
  if (j.is_array()) {
    json out = json::array();
    for (const auto& v : j) out.push_back(untimed(v));
    return out;
  }
  return j;
}
json read_json(const std::string& name) { return json::parse(slurp(work_dir() / name)); }

class CliFleet : public ::testing::Test {
 protected:
  void SetUp() override {
    if (cli_missing()) GTEST_SKIP() << "bomhe not built";
    for (int s = 1; s <= 3; ++s)
      ASSERT_EQ(bomhe("simulate --system leak --steps " + std::to_string(30 + 10 * s) + " --seed " +
                      std::to_string(s) + " -o rec" + std::to_string(s) + ".csv --model-out model.json")
                    .status,
                0);
    write("spec.json",
          R"({"base": "model.json", "seed": 5, "budget": 14, "refine_evaluations": 10, "batch": 2,
              "free": [{"matrix": "A", "row": 1, "col": 1, "lo": 0, "hi": 1},
                       {"matrix": "A", "row": 2, "col": 2, "lo": 0, "hi": 1}]})");
    write("bad.csv", "t,y1\n0,1\n1,nope\n");
    write("fleet.csv",
          "name,record,spec,validation\n"
          "a,rec1.csv,spec.json,rec2.csv\n"
          "bad,bad.csv,spec.json,\n"
          "b,rec2.csv,spec.json,\n"
          "c,rec3.csv,spec.json,\n");
  }
};

TEST_F(CliFleet, RowsWriteWhatLearnAndValidateWriteAndABadRowFailsAlone) {
  const Outcome r = bomhe("fleet --manifest fleet.csv --out out -q");
  EXPECT_EQ(r.status, 1) << r.err;  // one row failed
  EXPECT_NE(r.out.find("3 of 4 rows ok, 1 failed"), std::string::npos) << r.out;
  const json summary = read_json("out/summary.json");
  ASSERT_EQ(summary["rows"].size(), 4u);
  EXPECT_EQ(summary["rows"][1]["name"], "bad");
  EXPECT_EQ(summary["rows"][1]["status"], "failed");
  EXPECT_NE(summary["rows"][1]["message"].get<std::string>().find("bad.csv"), std::string::npos);
  for (int i : {0, 2, 3}) {
    EXPECT_EQ(summary["rows"][i]["status"], "ok") << summary["rows"][i].dump();
    EXPECT_EQ(summary["rows"][i]["fit_percent"].size(), 5u);
  }
  EXPECT_NE(slurp(work_dir() / "out/summary.csv").find("bad,failed"), std::string::npos);

  bomhe_ok("learn --record rec1.csv --spec spec.json -o a.json -q");
  EXPECT_TRUE(untimed(read_json("a.json")) == untimed(read_json("out/a.json")));
  bomhe_ok("validate --record rec2.csv --model out/a.json --json a.validation.json");
  EXPECT_EQ(slurp(work_dir() / "a.validation.json"), slurp(work_dir() / "out/a.validation.json"));
}

TEST_F(CliFleet, ResumeSkipsCompleteRowsAndRerunsChangedOnes) {
  bomhe("fleet --manifest fleet.csv --out out -q");
  const json first = untimed(read_json("out/summary.json"));
  const std::string b_before = slurp(work_dir() / "out/b.json");
  const Outcome again = bomhe("fleet --manifest fleet.csv --out out");
  EXPECT_NE(again.err.find("4 rows, 3 complete already, 1 to run"), std::string::npos) << again.err;
  EXPECT_EQ(slurp(work_dir() / "out/b.json"), b_before);  // not rewritten: not rerun
  EXPECT_TRUE(untimed(read_json("out/summary.json")) == first);
  // An input changed (the spec's base model is read by every row): every row runs again.
  write("model.json", slurp(work_dir() / "model.json") + "\n");
  const Outcome changed = bomhe("fleet --manifest fleet.csv --out out");
  EXPECT_NE(changed.err.find("4 rows, 0 complete already, 4 to run"), std::string::npos) << changed.err;
}

TEST_F(CliFleet, ShardsAndMergeGiveTheFleetsSummary) {
  bomhe("fleet --manifest fleet.csv --out whole -q");
  for (const char* shard : {"1/3", "2/3", "3/3"})
    bomhe("fleet --manifest fleet.csv --out parts -q --shard " + std::string(shard));
  EXPECT_FALSE(fs::exists(work_dir() / "parts/summary.json"));
  EXPECT_EQ(bomhe("fleet --merge parts").status, 1);  // the bad row
  EXPECT_TRUE(untimed(read_json("parts/summary.json")) == untimed(read_json("whole/summary.json")));
  for (const char* row : {"a", "b", "c"})
    EXPECT_TRUE(untimed(read_json("parts/" + std::string(row) + ".json")) ==
                untimed(read_json("whole/" + std::string(row) + ".json")))
        << row;
  // Only some shards ran: the others' rows are missing.
  bomhe("fleet --manifest fleet.csv --out half -q --shard 1/2");
  EXPECT_EQ(bomhe("fleet --merge half").status, 1);
  EXPECT_EQ(read_json("half/summary.json")["missing"], 2);
}

TEST_F(CliFleet, BadManifestIsBadInput) {
  write("dup.csv", "name,record,spec\na,rec1.csv,spec.json\na,rec2.csv,spec.json\n");
  write("noname.csv", "record,spec\nrec1.csv,spec.json\n");
  write("slash.csv", "name,record,spec\n../x,rec1.csv,spec.json\n");
  write("short.csv", "name,record,spec\na,rec1.csv\n");
  for (const char* m : {"dup.csv", "noname.csv", "slash.csv", "short.csv", "absent.csv"}) {
    const Outcome r = bomhe("fleet --manifest " + std::string(m) + " --out o");
    EXPECT_EQ(r.status, 2) << m << "\n" << r.err;
    EXPECT_NE(r.err.find(m), std::string::npos) << r.err;
  }
  EXPECT_EQ(bomhe("fleet --manifest fleet.csv --out o --shard 4/3").status, 2);
  EXPECT_EQ(bomhe("fleet --merge nowhere").status, 2);
  EXPECT_EQ(bomhe("fleet --out o").status, 2);
}

}  // namespace
