// The files of examples/ stay valid: the job spec and the study body pass the API's own parsers
// and run, the calibration request calibrates, and its tension data set is what
// examples/README.md says it is (every row recomputed from the stated Mooney-Rivlin law).
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"
#include "colonsim/jobs/spec.hpp"
#include "colonsim/jobs/study.hpp"

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

const fs::path kExamples = fs::path(COLONSIM_SOURCE_DIR) / "examples";

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

json read_json(const fs::path& p) {
  std::string err;
  const auto j = colonsim::jobs::parse_json_body(slurp(p), err);
  EXPECT_TRUE(j.has_value()) << p << ": " << err;
  return j ? *j : json();
}

}  // namespace

TEST(Examples, TheJobSpecParsesWithoutWarningsAndRuns) {
  const json body = read_json(kExamples / "job.json");
  const auto parsed = colonsim::jobs::parse_job_spec(body);
  ASSERT_TRUE(parsed.ok()) << parsed.errors.front().pointer << ": "
                           << parsed.errors.front().message;
  EXPECT_TRUE(colonsim::jobs::spec_warnings(parsed.spec).empty());
  // colonsim run reads it as the README says (the synthetic runner: the spec, not the physics).
  const fs::path out = fs::path(::testing::TempDir()) / "examples_job";
  fs::remove_all(out);
  const auto o = colonsim::test_support::run_cli(
      "run --fake-runner --spec " + (kExamples / "job.json").string() + " --out " + out.string());
  EXPECT_EQ(o.status, 0);
  EXPECT_TRUE(fs::exists(out / "result.json"));
}

TEST(Examples, TheStudyBodyIsThePapersNineJobs) {
  const auto p = colonsim::jobs::parse_study_request(read_json(kExamples / "study.json"));
  ASSERT_TRUE(p.ok()) << p.errors.front().pointer << ": " << p.errors.front().message;
  EXPECT_EQ(p.job_specs.size(), 9u);
  EXPECT_EQ(p.reference, "SDC");
  for (const auto& s : p.job_specs) EXPECT_EQ(s["mesh"], "coarse") << s.dump();
}

TEST(Examples, TheTensionDataSetIsTheStatedMooneyRivlinLaw) {
  // examples/README.md: the he2019 constants (He, Bai & Zhou 2019), Pa.
  const double c10 = 652.01, c01 = 42.8e3, c11 = 219.1e3;
  std::istringstream in(slurp(kExamples / "data" / "uniaxial_tension_mr3.csv"));
  int rows = 0;
  bool header = false;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    if (!header) {
      EXPECT_EQ(line, "stretch,nominal_stress_kPa");
      header = true;
      continue;
    }
    const double l = std::stod(line.substr(0, line.find(',')));
    const double kpa = std::stod(line.substr(line.find(',') + 1));
    const double i1 = l * l + 2 / l, i2 = 2 * l + 1 / (l * l);
    const double p = 2 * (l - 1 / (l * l)) * (c10 + c11 * (i2 - 3) + (c01 + c11 * (i1 - 3)) / l);
    EXPECT_NEAR(kpa * 1e3, p, 1e-5 * std::max(1.0, p)) << line;
    ++rows;
  }
  EXPECT_EQ(rows, 17);
}

TEST(Examples, TheCalibrationRequestCarriesTheDataSetAndRecoversItsConstants) {
  const json req = read_json(kExamples / "calibration_request.json");
  ASSERT_EQ(req["tests"].size(), 1u);
  EXPECT_EQ(req["tests"][0]["csv"].get<std::string>(),
            slurp(kExamples / "data" / "uniaxial_tension_mr3.csv"));
  const auto o = colonsim::test_support::run_cli("calibrate --json --request " +
                                                 (kExamples / "calibration_request.json").string());
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  const json rep = json::parse(o.stdout_text);
  const json& base = rep["base"]["params"];
  EXPECT_NEAR(base["c10_pa"].get<double>(), 652.01, 0.01 * 652.01) << base.dump();
  EXPECT_NEAR(base["c01_pa"].get<double>(), 42.8e3, 0.001 * 42.8e3) << base.dump();
  EXPECT_NEAR(base["c11_pa"].get<double>(), 219.1e3, 0.001 * 219.1e3) << base.dump();
  // One uniaxial curve does not separate C10 from C01 (their correlation is near -1): the only
  // warning is that identifiability warning, which is true of these data.
  ASSERT_EQ(rep["warnings"].size(), 1u) << rep["warnings"].dump();
  EXPECT_EQ(rep["warnings"][0].get<std::string>().rfind("identifiability: c10_pa and c01_pa", 0),
            0u)
      << rep["warnings"].dump();
}
