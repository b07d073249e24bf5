// `colonsim study he2019 --robustness`: the he2019-robustness inputs (a --vary replacing one
// range), one directory per sample, every scope of a sample with the sample's inputs, and the
// table's "robustness" object in --json, table.json and table.csv; bad input exits 2 naming the
// option (server/src/cli_study_robustness.cpp).
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

struct Err {
  int status;
  std::string text;
};
/// `colonsim ARGS` with stdout discarded: exit status and stderr.
Err run_stderr(const std::string& args) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path err = fs::path(::testing::TempDir()) / (std::string(info->name()) + ".err");
  const std::string cmd =
      std::string(COLONSIM_BINARY) + " " + args + " > /dev/null 2> " + err.string();
  const int rc = std::system(cmd.c_str());
  std::ifstream in(err);
  std::stringstream ss;
  ss << in.rdbuf();
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, ss.str()};
}

json read_json(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

}  // namespace

TEST(RobustnessCli, BadInputExitsTwoNamingTheOptionBeforeAnyRun) {
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_robustness_bad";
  fs::remove_all(dir);
  const std::string tail = " --out " + dir.string();
  const Err np = run_stderr("study he2019 --robustness --vary /mesh=1:2" + tail);
  EXPECT_EQ(np.status, 2);
  EXPECT_NE(np.text.find("--vary /mesh (/robustness/vary/6/pointer): /mesh is not a numeric field"),
            std::string::npos)
      << np.text;
  const Err mm =
      run_stderr("study he2019 --robustness --vary /colon/wall_thickness_mm=3:1.5" + tail);
  EXPECT_EQ(mm.status, 2);
  EXPECT_NE(
      mm.text.find("--vary /colon/wall_thickness_mm (/robustness/vary/0/max): must be greater"),
      std::string::npos)
      << mm.text;
  const Err nf = run_stderr("study he2019 --robustness --vary /colon/nope=1:2" + tail);
  EXPECT_EQ(nf.status, 2);
  EXPECT_NE(nf.text.find("is not a field of the job spec"), std::string::npos) << nf.text;
  EXPECT_EQ(run_stderr("study he2019 --robustness --vary /colon/wall_thickness_mm" + tail).status,
            2);
  EXPECT_EQ(run_stderr("study he2019 --robustness --samples 1" + tail).status, 2);
  EXPECT_EQ(run_stderr("study he2019 --robustness --samples 65" + tail).status, 2);
  const Err rep = run_stderr("study he2019 --robustness --replicas 2" + tail);
  EXPECT_EQ(rep.status, 2);
  EXPECT_NE(rep.text.find("--robustness: not together with --replicas"), std::string::npos)
      << rep.text;
  EXPECT_FALSE(fs::exists(dir / "table.json"));
}

TEST(RobustnessCli, EverySampleRunsItsInputsInEveryScopeAndTheTableGivesTheBands) {
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_robustness";
  fs::remove_all(dir);
  // 20 ms of free flight at coarse: 4 short runs.
  const auto o = colonsim::test_support::run_cli(
      "study he2019 --robustness --samples 2 --seed 3 --mesh coarse --end-time 0.02 --betas 30 "
      "--scopes UTC SDC --vary /colon/wall_thickness_mm=2.5:3 --workers 2 --json --out " +
      dir.string());
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  const json t = json::parse(o.stdout_text);
  ASSERT_TRUE(t.contains("robustness")) << t.dump();
  const json& r = t["robustness"];
  EXPECT_EQ(r["samples"], 2);
  EXPECT_EQ(r["seed"], 3);
  EXPECT_TRUE(r["complete"]);
  // The preset's six inputs, the wall's range replaced by --vary.
  ASSERT_EQ(r["inputs"].size(), 6u);
  EXPECT_EQ(r["inputs"][0]["pointer"], "/colon/wall_thickness_mm");
  EXPECT_EQ(r["inputs"][0]["min"], 2.5);
  for (int k = 0; k < 2; ++k) {
    const double wall = r["inputs"][0]["values"][k].get<double>();
    EXPECT_GE(wall, 2.5);
    EXPECT_LE(wall, 3.0);
    // Both scopes of sample k ran with its inputs (paired).
    const json u = read_json(dir / ("sample" + std::to_string(k)) / "UTC_beta30" / "spec.json");
    const json s = read_json(dir / ("sample" + std::to_string(k)) / "SDC_beta30" / "spec.json");
    EXPECT_DOUBLE_EQ(u["colon"]["wall_thickness_mm"].get<double>(), wall);
    EXPECT_EQ(u["colon"], s["colon"]);
    EXPECT_EQ(u["contact"], s["contact"]);
    EXPECT_EQ(u["numerics"]["dt_safety"], s["numerics"]["dt_safety"]);
    EXPECT_NEAR(u["numerics"]["dt_safety"].get<double>(),
                0.8 * r["inputs"][5]["values"][k].get<double>(), 1e-12);
    // The band's values are the runs' own results.
    const json res_u =
        read_json(dir / ("sample" + std::to_string(k)) / "UTC_beta30" / "result.json");
    EXPECT_EQ(r["rows"][0]["final_deformation_mm"]["UTC"]["values"][k],
              res_u["final_deformation_mm"]);
  }
  EXPECT_EQ(r["rows"][0]["difference_mm"]["UTC"]["n"], 2);
  ASSERT_EQ(r["rows"][0]["sensitivity"]["difference_mm"]["UTC"].size(), 6u);
  EXPECT_EQ(r["warned"]["runs"], 4);
  // table.json and table.csv carry the same.
  EXPECT_EQ(read_json(dir / "table.json")["robustness"], r);
  std::ifstream csv(dir / "table.csv");
  std::stringstream ss;
  ss << csv.rdbuf();
  EXPECT_NE(ss.str().find("difference_mm_median"), std::string::npos) << ss.str();
  // The same seed gives the same design.
  const fs::path dir2 = fs::path(::testing::TempDir()) / "cli_robustness2";
  fs::remove_all(dir2);
  const auto o2 = colonsim::test_support::run_cli(
      "study he2019 --robustness --samples 2 --seed 3 --mesh coarse --end-time 0.02 --betas 30 "
      "--scopes UTC SDC --vary /colon/wall_thickness_mm=2.5:3 --workers 2 --json --out " +
      dir2.string());
  ASSERT_EQ(o2.status, 0);
  EXPECT_EQ(json::parse(o2.stdout_text)["robustness"]["inputs"], r["inputs"]);
}
