// `colonsim compare DIR DIR... [--ref DIR] [--json]` (server/src/cli_compare.cpp) as a script
// sees it: the differences against the reference run equal the difference of the two
// result.json values, the spec fields that differ are listed, and bad input is exit 2.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"

using colonsim::test_support::run_cli;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

/// A fresh directory under the test temp dir, named after the running test.
fs::path temp_dir(const std::string& leaf) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path d = fs::path(::testing::TempDir()) /
                     (std::string("compare_") + info->test_suite_name() + "_" + info->name()) /
                     leaf;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

/// `colonsim run --fake-runner` (synthetic, labelled) of a short coarse job into root/name.
fs::path fake_run(const fs::path& root, const std::string& name, const json& scope,
                  double beta_deg) {
  const fs::path spec = root / (name + ".json");
  fs::create_directories(spec.parent_path());
  std::ofstream(spec) << json{{"scope", scope},   {"beta_deg", beta_deg}, {"material", "he2019"},
                              {"mesh", "coarse"}, {"end_time_s", 0.3},    {"release_time_s", 0.1}}
                             .dump();
  const fs::path out = root / name;
  const auto o = run_cli("run --fake-runner --spec " + spec.string() + " --out " + out.string());
  EXPECT_EQ(o.status, 0) << name;
  return out;
}

json read_json(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

}  // namespace

TEST(CompareCli, JsonDifferencesAreTheResultDifferencesAndTheSpecDifferencesAreListed) {
  const fs::path root = temp_dir("runs");
  const fs::path utc = fake_run(root, "utc30", "UTC", 30);
  const fs::path sdc = fake_run(root, "sdc45", "SDC", 45);
  const auto o = run_cli("compare " + utc.string() + " " + sdc.string() + " --ref " + sdc.string() +
                         " --json");
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  const json j = json::parse(o.stdout_text);
  EXPECT_EQ(j["reference"], sdc.string());
  ASSERT_EQ(j["runs"].size(), 2u);
  EXPECT_TRUE(j["runs"][1]["difference"].is_null());  // the reference
  const json a = read_json(utc / "result.json");
  const json b = read_json(sdc / "result.json");
  // The synthetic runner's deformation depends on the calibre and on beta, so they differ.
  const double want =
      a["final_deformation_mm"].get<double>() - b["final_deformation_mm"].get<double>();
  ASSERT_GT(std::abs(want), 1e-6);
  EXPECT_DOUBLE_EQ(j["runs"][0]["difference"]["final_deformation_mm"].get<double>(), want);
  EXPECT_EQ(j["runs"][0]["result"], a);
  // Spec differences, presets written out: the scope's name and diameter (docs/reproduction.md:
  // UTC 9.2 mm, SDC 13.3 mm) and beta, nothing else.
  std::map<std::string, json> diffs;
  for (const auto& d : j["spec_differences"]) diffs[d["pointer"].get<std::string>()] = d["values"];
  EXPECT_EQ(diffs.size(), 3u) << j["spec_differences"].dump();
  EXPECT_EQ(diffs["/scope/preset"], json::array({"UTC", "SDC"}));
  EXPECT_EQ(diffs["/scope/diameter_mm"], json::array({9.2, 13.3}));
  EXPECT_EQ(diffs["/beta_deg"], json::array({30.0, 45.0}));
}

TEST(CompareCli, ACustomCalibreMeetsThePresetsDiameter) {
  const fs::path root = temp_dir("runs");
  const fs::path d10 = fake_run(root, "d10", json{{"diameter_mm", 10}}, 30);
  const fs::path pdc = fake_run(root, "pdc", "PDC", 30);
  const auto o = run_cli("compare " + d10.string() + " " + pdc.string() + " --json");
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  const json j = json::parse(o.stdout_text);
  std::map<std::string, json> diffs;
  for (const auto& d : j["spec_differences"]) diffs[d["pointer"].get<std::string>()] = d["values"];
  EXPECT_EQ(diffs.size(), 2u) << o.stdout_text;  // not length, E, density: they are the same
  EXPECT_EQ(diffs["/scope/diameter_mm"], json::array({10.0, 11.1}));
  EXPECT_EQ(diffs["/scope/preset"], json::array({"custom", "PDC"}));
}

TEST(CompareCli, ColumnsAreNamedByTheShortestUniquePathSuffix) {
  const fs::path root = temp_dir("runs");
  const fs::path a = fake_run(root / "study_a", "PDC_beta30", "PDC", 30);
  const fs::path b = fake_run(root / "study_b", "PDC_beta30", "PDC", 45);
  // A trailing slash, as shell completion adds it, does not empty the name.
  const auto o = run_cli("compare " + a.string() + "/ " + b.string() + "/ --json");
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  const json j = json::parse(o.stdout_text);
  EXPECT_EQ(j["runs"][0]["name"], "study_a/PDC_beta30");
  EXPECT_EQ(j["runs"][1]["name"], "study_b/PDC_beta30");
}

TEST(CompareCli, AFailedRunIsNamedAndAFailedReferenceIsBadInput) {
  const fs::path root = temp_dir("runs");
  const fs::path utc = fake_run(root, "utc30", "UTC", 30);
  fs::create_directories(root / "failed");
  std::ofstream(root / "failed" / "result.json")
      << R"({"error": {"code": "penetration", "message": "scope inside the wall"}})";
  const auto o = run_cli("compare " + utc.string() + " " + (root / "failed").string());
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  EXPECT_NE(o.stdout_text.find("failed failed: penetration: scope inside the wall"),
            std::string::npos)
      << o.stdout_text;
  EXPECT_EQ(run_cli("compare " + (root / "failed").string() + " " + utc.string()).status, 2);
}

TEST(CompareCli, TableMarksTheReferenceAndPrintsSignedDifferences) {
  const fs::path root = temp_dir("runs");
  const fs::path utc = fake_run(root, "utc30", "UTC", 30);
  const fs::path sdc = fake_run(root, "sdc30", "SDC", 30);
  const auto o = run_cli("compare " + sdc.string() + " " + utc.string());
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  EXPECT_NE(o.stdout_text.find("sdc30*"), std::string::npos) << o.stdout_text;
  const double d = read_json(utc / "result.json")["final_deformation_mm"].get<double>() -
                   read_json(sdc / "result.json")["final_deformation_mm"].get<double>();
  char buf[64];
  std::snprintf(buf, sizeof buf, "(%+.2f)", d);
  EXPECT_NE(o.stdout_text.find(buf), std::string::npos) << buf << "\n" << o.stdout_text;
  EXPECT_NE(
      o.stdout_text.find("spec fields that differ (presets written out):\n  /scope/diameter_mm"),
      std::string::npos)
      << o.stdout_text;
}

TEST(CompareCli, BadInputIsExitTwo) {
  const fs::path root = temp_dir("runs");
  const fs::path utc = fake_run(root, "utc30", "UTC", 30);
  const fs::path sdc = fake_run(root, "sdc30", "SDC", 30);
  EXPECT_EQ(run_cli("compare " + utc.string()).status, 2);  // one directory
  EXPECT_EQ(run_cli("compare " + utc.string() + " " + (root / "nope").string()).status, 2);
  EXPECT_EQ(run_cli("compare " + utc.string() + " " + root.string()).status, 2);  // no result
  EXPECT_EQ(
      run_cli("compare " + utc.string() + " " + sdc.string() + " --ref " + root.string()).status,
      2);  // --ref not among them
  fs::create_directories(root / "bad");
  std::ofstream(root / "bad" / "result.json") << "[1, 2";
  EXPECT_EQ(run_cli("compare " + utc.string() + " " + (root / "bad").string()).status, 2);
  // A study directory is named as such.
  fs::create_directories(root / "study");
  std::ofstream(root / "study" / "table.json") << "{}";
  EXPECT_EQ(run_cli("compare " + utc.string() + " " + (root / "study").string()).status, 2);
}
