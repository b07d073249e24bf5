// `colonsim calibrate`: exit status 0 / 2 and the JSON on stdout (docs/calibration.md §6).
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"

#include "colonsim/calibration.hpp"

namespace cal = colonsim::calibration;
using nlohmann::json;

namespace {

using Out = colonsim::test_support::CliOut;
Out run(const std::string& args) {
  return colonsim::test_support::run_cli(args);
}

std::string write(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

}  // namespace

TEST(CalibrateCli, RequestPredictAndBadInputExitCodes) {
  cal::Model he;
  std::string csv = "stretch,stress_Pa\n";
  for (int i = 0; i <= 15; ++i) {
    const double l = 1.0 + 0.04 * i;
    csv += std::to_string(l) + "," +
           std::to_string(
               cal::nominal_stress(he, l, cal::lateral_stretch(cal::Mode::uniaxial, l), false)) +
           "\n";
  }
  const json req = {{"tests",
                     {{{"name", "u"},
                       {"mode", "uniaxial"},
                       {"csv", csv},
                       {"columns", {{"stretch", "stretch"}, {"stress", "stress_Pa"}}}}}},
                    {"effects", json::array()}};
  const std::string req_path = write("cli_req.json", req.dump());
  const Out ok = run("calibrate --request " + req_path + " --json");
  ASSERT_EQ(ok.status, 0);
  const json rep = json::parse(ok.stdout_text);
  EXPECT_EQ(rep["selected_effect"], "none");
  EXPECT_LT(rep["error_after_pa"].get<double>(), 1.0);

  const std::string rep_path = write("cli_report.json", rep.dump());
  const std::string prot = write("cli_prot.json", R"({"mode": "uniaxial", "stretch": [1.0, 1.2]})");
  const Out p = run("calibrate --predict " + rep_path + " --protocol " + prot + " --json");
  ASSERT_EQ(p.status, 0);
  const json pj = json::parse(p.stdout_text);
  ASSERT_EQ(pj["nominal_stress_pa"].size(), 2u);
  const double expect =
      cal::nominal_stress(he, 1.2, cal::lateral_stretch(cal::Mode::uniaxial, 1.2), false);
  EXPECT_NEAR(pj["nominal_stress_pa"][1].get<double>(), expect, 1e-3 * expect);

  // docs/calibration.md §6: both print their JSON on stdout without --json too (the summary goes to
  // stderr), so `colonsim calibrate --request R | jq` works either way.
  const Out plain = run("calibrate --request " + req_path);
  ASSERT_EQ(plain.status, 0);
  EXPECT_EQ(json::parse(plain.stdout_text)["selected_effect"], "none");
  const Out plain_p = run("calibrate --predict " + rep_path + " --protocol " + prot);
  ASSERT_EQ(plain_p.status, 0);
  EXPECT_EQ(json::parse(plain_p.stdout_text), pj);

  const std::string bad = write("cli_bad.json", R"({"tests": [{"mode": "twist"}]})");
  EXPECT_EQ(run("calibrate --request " + bad).status, 2);
  EXPECT_EQ(run("calibrate --request /nonexistent/req.json").status, 2);
  const std::string bad_prot = write("cli_bad_prot.json", R"({"mode": "uniaxial", "stretch": []})");
  EXPECT_EQ(run("calibrate --predict " + rep_path + " --protocol " + bad_prot).status, 2);

  // Only the true errors reach stderr: no length comparison beside a bad or empty stretch.
  for (const auto& [prot_text, expect_error] :
       {std::pair<std::string, std::string>{
            R"({"mode": "uniaxial", "t_s": [0, 1], "stretch": [1, "2"]})",
            "/stretch/1: must be a finite number"},
        {R"({"mode": "uniaxial", "t_s": [0, 1], "stretch": []})", "/stretch: is empty"}}) {
    const std::string path = write("cli_bad_prot2.json", prot_text);
    const std::string err = ::testing::TempDir() + "cli_bad_prot2.err";
    std::string cmd = COLONSIM_BINARY;
    cmd.append(" calibrate --predict ").append(rep_path).append(" --protocol ").append(path);
    cmd.append(" > /dev/null 2> ").append(err);
    const int rc = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(rc));
    EXPECT_EQ(WEXITSTATUS(rc), 2);
    std::ifstream in(err);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_NE(text.find(expect_error), std::string::npos) << text;
    EXPECT_EQ(text.find("as many entries"), std::string::npos) << text;
  }
}

TEST(CalibrateCli, BaseModelOptionOverridesTheRequest) {
  std::string csv = "stretch,stress_Pa\n";
  cal::Model gent;
  gent.base_model = "gent";
  gent.base_params = {20e3, 3.0};
  for (int i = 0; i <= 15; ++i) {
    const double l = 1.0 + 0.04 * i;
    csv += std::to_string(l) + "," +
           std::to_string(
               cal::nominal_stress(gent, l, cal::lateral_stretch(cal::Mode::uniaxial, l), false)) +
           "\n";
  }
  const json req = {{"tests",
                     {{{"name", "u"},
                       {"mode", "uniaxial"},
                       {"csv", csv},
                       {"columns", {{"stretch", "stretch"}, {"stress", "stress_Pa"}}}}}},
                    {"effects", json::array()}};
  const std::string req_path = write("cli_req_base.json", req.dump());
  const Out ok = run("calibrate --request " + req_path + " --base-model gent --json");
  ASSERT_EQ(ok.status, 0);
  const json rep = json::parse(ok.stdout_text);
  EXPECT_EQ(rep["material"]["model"], "gent");
  EXPECT_NEAR(rep["material"]["mu_pa"].get<double>(), 20e3, 200.0);
  const Out bad = run("calibrate --request " + req_path + " --base-model ogden-9 --json");
  EXPECT_EQ(bad.status, 2);
}
