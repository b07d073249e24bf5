// Calibration of the measured data sets in ../shared/data/measured, read as they are, to the
// error levels stated in docs/calibration.md. Sources: README.md of that folder.
#include <cmath>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "colonsim/jobs/calibration_io.hpp"

using nlohmann::json;

namespace {

std::string slurp(const std::string& rel) {
  std::ifstream in(std::string(COLONSIM_SHARED_DIR) + "/data/measured/" + rel);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

json test(const std::string& name, const std::string& mode, const std::string& file, json columns,
          json units) {
  return {
      {"name", name}, {"mode", mode}, {"csv", slurp(file)}, {"columns", columns}, {"units", units}};
}

json vhb(const std::string& stem) {
  return test(stem, "uniaxial", "vhb4910/" + stem + ".csv",
              {{"time", "time_s"}, {"stretch", "stretch"}, {"stress", "nominal_stress_kPa"}},
              {{"time", "s"}, {"stress", "kPa"}});
}

json calibrate(const json& body) {
  auto p = colonsim::jobs::parse_calibration_request(body);
  EXPECT_TRUE(p.ok()) << (p.errors.empty() ? "" : p.errors[0].pointer + ": " + p.errors[0].message);
  auto r = colonsim::jobs::run_calibration(p.request);
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
  return r.ok() ? r.value() : json::object();
}

double nrmse_of(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0, mn = b[0], mx = b[0];
  for (size_t i = 0; i < a.size(); ++i) {
    s += (a[i] - b[i]) * (a[i] - b[i]);
    mn = std::min(mn, b[i]);
    mx = std::max(mx, b[i]);
  }
  return std::sqrt(s / a.size()) / (mx - mn);
}

}  // namespace

TEST(MeasuredData, Treloar1944ThreeModesNeedStrainStiffening) {
  // Treloar 1944 (README): MR3 leaves a wave-shaped residual; chains reach their limit near λ≈7.
  const json mpa = {{"stress", "MPa"}};
  json body = {
      {"tests",
       {test("uniaxial", "uniaxial", "treloar1944/treloar1944_20C_uniaxial.csv",
             {{"stretch", "stretch"}, {"stress", "nominal_stress_MPa(=kgf/cm2*0.0980665)"}}, mpa),
        test("equibiaxial", "equibiaxial", "treloar1944/treloar1944_20C_equibiaxial.csv",
             {{"stretch", "stretch"},
              {"stress", "nominal_stress_MPa_as_stored(=col*stretch*0.0980665)"}},
             mpa),
        test("pure_shear", "pure_shear", "treloar1944/treloar1944_20C_pureshear.csv",
             {{"stretch", "stretch"}, {"stress", "nominal_stress_MPa(=kgf/cm2*0.0980665)"}}, mpa)}},
      {"effects", "auto"}};
  const json r = calibrate(body);
  ASSERT_TRUE(r.contains("selected_effect"));
  EXPECT_EQ(r["selected_effect"], "strain_stiffening");
  EXPECT_TRUE(r["base"]["residual_diagnostics"]["structured"].get<bool>());
  EXPECT_GT(r["base"]["nrmse"].get<double>(), 0.05);  // the MR3 residual is real
  // Stated level: joint NRMSE below 1.5 % after, against a 1–2 % digitisation floor (README).
  double after_nrmse = 1;
  for (const auto& c : r["candidates"]) {
    if (c["effect"] == "strain_stiffening") after_nrmse = c["nrmse"];
  }
  EXPECT_LT(after_nrmse, 0.015);
  EXPECT_GT(r["improvement_factor"].get<double>(), 5.0);
}

TEST(MeasuredData, MouseLargeIntestineSlackIsTriedButDoesNotExplainTheCurve) {
  // Force ramp (README): the strain jumps to ~20 % at almost no stress, then a gap in the strain
  // from 72.8 to 92.5 %. Slack (λ0 ≈ 1.30) lowers the AIC by 139 but leaves the residual
  // structured (runs z −10.6): a correction stripped from the material must explain the residual
  // (docs/calibration.md §3, rule 6), so the answer is "none" with the base MR3 delivered.
  json body = {{"tests",
                {test("large_intestine", "uniaxial", "mouse_gi/large_intestine.csv",
                      {{"time", "Time"}, {"strain", "Strain"}, {"stress", "Stress"}},
                      {{"time", "s"}, {"strain", "%"}, {"stress", "MPa"}})}},
               {"effects", "auto"}};
  const json r = calibrate(body);
  ASSERT_TRUE(r.contains("selected_effect"));
  EXPECT_EQ(r["selected_effect"], "none");
  EXPECT_TRUE(r["residual_unexplained"].get<bool>());
  EXPECT_FALSE(r.contains("measurement"));
  EXPECT_NEAR(r["delivered_material_error_pa"].get<double>(), r["error_before_pa"].get<double>(),
              1e-6 * r["error_before_pa"].get<double>());
  bool slack = false;
  for (const auto& c : r["candidates"]) {
    if (c["effect"] != "slack") continue;
    slack = true;
    EXPECT_GT(c["params"]["slack_stretch"].get<double>(), 1.1);  // the toe is seen
    EXPECT_LT(c["delta_aic"].get<double>(), -100.0);
    EXPECT_FALSE(c["accepted"].get<bool>());
    EXPECT_NE(c["reason"].get<std::string>().find("residual is still structured"),
              std::string::npos);
  }
  EXPECT_TRUE(slack);
}

TEST(MeasuredData, Vhb4910ViscoelasticPredictsTheLeftOutRate) {
  // Fit 0.01 /s cycle + relaxation to λ = 2; predict the 0.05 /s cycle that was left out.
  json body = {
      {"tests", {vhb("uniaxial-loading-unloading_0d01_2d0"), vhb("single-step-relaxation_2d0")}},
      {"effects", "auto"}};
  const json r = calibrate(body);
  ASSERT_TRUE(r.contains("selected_effect"));
  EXPECT_EQ(r["selected_effect"], "viscoelastic");
  EXPECT_GT(r["improvement_factor"].get<double>(), 4.0);

  auto parsed = colonsim::jobs::parse_calibration_request(
      {{"tests", {vhb("uniaxial-loading-unloading_0d05_2d0")}}});
  ASSERT_TRUE(parsed.ok());
  const auto& t = parsed.request.tests[0];
  const json protocol = {{"mode", "uniaxial"}, {"t_s", t.t_s}, {"stretch", t.stretch}};
  auto pred = colonsim::jobs::predict(r, protocol);
  ASSERT_TRUE(pred.ok());
  const double nrmse_sel =
      nrmse_of(pred.body["nominal_stress_pa"].get<std::vector<double>>(), t.stress_pa);
  json base = r;
  base["material"] = {{"c10_pa", r["base"]["params"]["c10_pa"]},
                      {"c01_pa", r["base"]["params"]["c01_pa"]},
                      {"c11_pa", r["base"]["params"]["c11_pa"]}};
  auto pred_base = colonsim::jobs::predict(base, protocol);
  ASSERT_TRUE(pred_base.ok());
  const double nrmse_base =
      nrmse_of(pred_base.body["nominal_stress_pa"].get<std::vector<double>>(), t.stress_pa);
  std::printf("VHB 0.05/s left out: NRMSE selected %.4f, base %.4f\n", nrmse_sel, nrmse_base);
  EXPECT_LT(nrmse_sel, 0.08);
  EXPECT_LT(nrmse_sel, 0.3 * nrmse_base);
}
