// `colonsim verify`, `colonsim bench` and `colonsim run --fake-runner` as a script sees them: the
// JSON keys of
// docs/api.md ("Command line"), the exit status, and bad input (server/src/cli_verify.cpp,
// server/src/cli_bench.cpp).
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"

using colonsim::test_support::run_cli;
using nlohmann::json;

TEST(VerifyCli, JsonListsEveryCaseWithItsReferenceAndExitsZero) {
  // The calibration suite is the quickest (closed forms and a small least-squares fit).
  const auto o = run_cli("verify --json --module calibration");
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  const json j = json::parse(o.stdout_text);
  EXPECT_EQ(j["passed"], true);
  ASSERT_EQ(j["cases"].size(), 11u);
  for (const auto& c : j["cases"]) {
    for (const char* k : {"name", "quantity", "value", "reference", "reference_source", "error",
                          "tolerance", "passed"})
      EXPECT_TRUE(c.contains(k)) << k;
    EXPECT_EQ(c["module"], "calibration");
    EXPECT_EQ(c["passed"], c["error"].get<double>() <= c["tolerance"].get<double>());
  }
}

TEST(VerifyCli, UnknownModuleIsBadInput) {
  EXPECT_EQ(run_cli("verify --module nosuch").status, 2);
}

TEST(BenchCli, QuickTable1RunsTheNineCoarseCellsAndReportsTheWallTime) {
  const auto o = run_cli("bench --quick --json --module table1");
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  const json j = json::parse(o.stdout_text);
  for (const char* k : {"machine", "commit", "table1_coarse_wall_s", "ok"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_GT(j["table1_coarse_wall_s"].get<double>(), 0.0);
  EXPECT_FALSE(j.contains("table1_ok"));  // --quick does not assert the 10-minute target
  const json& runs = j["table1_coarse"]["runs"];
  ASSERT_EQ(runs.size(), 9u);
  std::set<std::pair<std::string, double>> cells;
  for (const auto& r : runs) {
    EXPECT_TRUE(r.contains("final_deformation_mm")) << r.dump();
    EXPECT_LE(r["wall_s"].get<double>(), j["table1_coarse_wall_s"].get<double>());
    cells.insert({r["scope"].get<std::string>(), r["beta_deg"].get<double>()});
  }
  EXPECT_EQ(cells.size(), 9u);  // UTC / PDC / SDC × 0 / 30 / 45°
}

TEST(BenchCli, UnknownModuleIsBadInput) {
  EXPECT_EQ(run_cli("bench --module nosuch").status, 2);
}

TEST(RunCli, FakeRunnerLabelsItsResultAsTheDaemonDoes) {
  // api.md: fake-runner results carry "runner": "fake …", so they cannot pass for physics.
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(::testing::TempDir()) / "run_cli_fake";
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "spec.json") << R"({"scope": "UTC", "beta_deg": 30, "material": "he2019",
                                          "end_time_s": 0.05})";
  const std::string args = "run --fake-runner --spec " + (dir / "spec.json").string() + " --out " +
                           (dir / "out").string();
  ASSERT_EQ(run_cli(args).status, 0);
  std::ifstream in(dir / "out" / "result.json");
  const json r = json::parse(in);
  ASSERT_TRUE(r.contains("runner")) << r.dump();
  EXPECT_EQ(r["runner"].get<std::string>().rfind("fake", 0), 0u) << r["runner"];
  EXPECT_TRUE(r.contains("final_deformation_mm"));
  fs::remove_all(dir);
}

// `colonsim run --spec` reads its file as the API reads a body: a key given twice (the API's
// 400) or a NUL byte is bad input (exit 2), not a run with the last value. Before, both ran.
TEST(RunCli, ASpecFileIsReadAsTheApiReadsABody) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(::testing::TempDir()) / "run_cli_strict";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string good = R"({"scope": "UTC", "beta_deg": 0, "material": "he2019",
                               "end_time_s": 0.05})";
  const std::vector<std::string> bad = {
      R"({"scope": "UTC", "beta_deg": 0, "beta_deg": 45, "material": "he2019",
          "end_time_s": 0.05})",
      good + std::string(1, '\0') + "trailing", R"({"scope": "UTC", "beta_deg": 0,
          "material": "calibration:+4", "end_time_s": 0.05})"};
  auto run = [&](const std::string& text) {
    std::ofstream(dir / "spec.json", std::ios::binary | std::ios::trunc) << text;
    return run_cli("run --fake-runner --spec " + (dir / "spec.json").string() + " --out " +
                   (dir / "out").string())
        .status;
  };
  EXPECT_EQ(run(good), 0);
  for (const auto& text : bad) EXPECT_EQ(run(text), 2) << text;
  fs::remove_all(dir);
}

TEST(Cli, NoSubcommandIsBadInputAndPrintsNothingOnStdout) {
  // docs/api.md: status 2 for bad input with a one-line reason (on stderr); `--help` is 0.
  const auto o = run_cli("");
  EXPECT_EQ(o.status, 2);
  EXPECT_EQ(o.stdout_text, "");
  EXPECT_EQ(run_cli("--help").status, 0);
}
