// `colonsim bench --module convergence` (bench/src/convergence.cpp) on a short end time: the
// coarse SDC at β = 30° and 45°, each at the step × 1, 0.75, 0.5, with the verdict of the final
// deformation against max(2 % of |× 0.5|, 0.5 mm) and the exit status that follows from it.
#include <algorithm>
#include <cmath>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"

using colonsim::test_support::run_cli;
using nlohmann::json;

TEST(BenchCli, ConvergenceRunsTheSdcAtThreeStepsAndJudgesTheSpread) {
  const auto o = run_cli("bench --json --module convergence --end-time 0.02");
  const json j = json::parse(o.stdout_text);
  ASSERT_TRUE(j.contains("convergence_ok")) << o.stdout_text;
  // A cell that misses the tolerance fails the bench (exit 1).
  EXPECT_EQ(o.status, j["convergence_ok"] == true ? 0 : 1);
  const json& c = j["convergence_coarse_sdc"];
  EXPECT_EQ(c["end_time_s"], 0.02);
  EXPECT_EQ(c["threads_per_run"], 1);
  EXPECT_EQ(c["step_factor"], json({1.0, 0.75, 0.5}));
  ASSERT_EQ(c["cells"].size(), 2u);
  bool all = true;
  double cpu = 0.0;
  for (std::size_t i = 0; i < 2; ++i) {
    const json& cell = c["cells"][i];
    EXPECT_EQ(cell["scope"], "SDC");
    EXPECT_EQ(cell["beta_deg"], i == 0 ? 30.0 : 45.0);
    ASSERT_EQ(cell["runs"].size(), 3u);
    for (std::size_t k = 0; k < 3; ++k) {
      const json& r = cell["runs"][k];
      const double f = c["step_factor"][k].get<double>();
      ASSERT_TRUE(r.contains("final_deformation_mm")) << r.dump();
      // The study's scaling (jobs::apply_step_factor): dt_safety 0.8 and the coarse mass-scaling
      // floor 2e-5 s, both × f.
      EXPECT_DOUBLE_EQ(r["dt_safety"].get<double>(), 0.8 * f);
      EXPECT_DOUBLE_EQ(r["mass_scaling_dt_s"].get<double>(), 2e-5 * f);
      EXPECT_EQ(r["threads_used"], 1);
      EXPECT_GT(r["cpu_s"].get<double>(), 0.0);
      EXPECT_TRUE(r["max_deformation_mm"].is_number());
      EXPECT_EQ(cell["final_deformation_mm"]["values"][k], r["final_deformation_mm"]);
      cpu += r["cpu_s"].get<double>();
    }
    // Free flight: the stable step is the mesh's, so halving it doubles the steps (± 1).
    const double s1 = cell["runs"][0]["steps"].get<double>();
    const double s5 = cell["runs"][2]["steps"].get<double>();
    EXPECT_NEAR(s5 / s1, 2.0, 2.0 / s1 + 1e-9);
    const json& v = cell["final_deformation_mm"];
    const double a = v["values"][0].get<double>(), b = v["values"][2].get<double>();
    EXPECT_DOUBLE_EQ(v["spread_mm"].get<double>(), std::fabs(a - b));
    EXPECT_DOUBLE_EQ(v["tolerance_mm"].get<double>(), std::max(0.02 * std::fabs(b), 0.5));
    EXPECT_EQ(v["converged"], v["spread_mm"].get<double>() <= v["tolerance_mm"].get<double>());
    all = all && v["converged"] == true;
  }
  EXPECT_EQ(j["convergence_ok"], all);
  EXPECT_NEAR(j["convergence_cpu_s"].get<double>(), cpu, 1e-9);
  // The text output ends with the table.
  const auto t = run_cli("bench --module convergence --end-time 0.005");
  EXPECT_NE(t.stdout_text.find("Step convergence, coarse SDC, end time 0.005 s"), std::string::npos)
      << t.stdout_text;
  EXPECT_NE(t.stdout_text.find("final_deformation_mm spread |x1 - x0.5|"), std::string::npos)
      << t.stdout_text;
}

TEST(BenchCli, ConvergenceEndTimeOutOfRangeIsBadInput) {
  EXPECT_EQ(run_cli("bench --module convergence --end-time 0").status, 2);
  EXPECT_EQ(run_cli("bench --module convergence --end-time -1").status, 2);
}
