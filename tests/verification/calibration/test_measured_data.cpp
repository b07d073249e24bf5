// Calibration of the measured data sets read as they are from a local copy
// (COLONSIM_SHARED_DIR/data/measured; sources and commits in docs/calibration.md §4), to the error
// levels stated in docs/calibration.md. The data are not shipped with the repository
// (docs/calibration.md §4).
#include <cmath>
#include <cstdio>
#include <limits>
#include <fstream>
#include <sstream>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "colonsim/calibration.hpp"
#include "colonsim/jobs/calibration_io.hpp"

using nlohmann::json;

namespace {

/// The measured data sets are not shipped with the repository (their sources and licences:
/// docs/calibration.md §4); without them these tests are skipped, with the path they looked for.
bool measured_data_present() {
  return std::ifstream(std::string(COLONSIM_SHARED_DIR) + "/data/measured/README.md").good();
}

#define SKIP_WITHOUT_MEASURED_DATA() \
  if (!measured_data_present())      \
  GTEST_SKIP() << "measured data not found: " << COLONSIM_SHARED_DIR << "/data/measured"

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
  SKIP_WITHOUT_MEASURED_DATA();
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
  // Regression level, not an outside reference: our run gave x9.63 (docs/calibration.md §4.1,
  // 53108d6); 5 keeps the claim "about an order of magnitude" with room for solver changes.
  EXPECT_GT(r["improvement_factor"].get<double>(), 5.0);
}

namespace {

/// SSE (Pa²) of the exact bounded least-squares MR3 fit: the stress is linear in (C10, C01,
/// C11), so every active set (each constant free, on 0 or on its upper bound) is solved by QR
/// and the best feasible one kept.
double exact_mr3_sse(const std::vector<colonsim::calibration::TestData>& tests,
                     const double (&upper)[3]) {
  namespace cal = colonsim::calibration;
  std::vector<double> y;
  std::vector<Eigen::Vector3d> rows;
  for (const auto& t : tests) {
    for (size_t i = 0; i < t.stretch.size(); ++i) {
      const double l = t.stretch[i], l2 = cal::lateral_stretch(t.mode, l);
      Eigen::Vector3d a;
      for (int k = 0; k < 3; ++k) {
        cal::Model m;
        m.c10_pa = k == 0 ? 1.0 : 0.0;
        m.c01_pa = k == 1 ? 1.0 : 0.0;
        m.c11_pa = k == 2 ? 1.0 : 0.0;
        a(k) = cal::nominal_stress(m, l, l2, false);
      }
      rows.push_back(a);
      y.push_back(t.stress_pa[i]);
    }
  }
  double best = std::numeric_limits<double>::infinity();
  for (int code = 0; code < 27; ++code) {
    const int state[3] = {code % 3, (code / 3) % 3, code / 9};  // 0 free, 1 on 0, 2 on upper
    std::vector<int> free;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      if (state[k] == 0) free.push_back(k);
      if (state[k] == 2) c(k) = upper[k];
    }
    Eigen::MatrixXd a(rows.size(), free.size());
    Eigen::VectorXd b(rows.size());
    for (size_t i = 0; i < rows.size(); ++i) {
      b(i) = y[i] - rows[i].dot(c);
      for (size_t k = 0; k < free.size(); ++k) a(i, k) = rows[i](free[k]);
    }
    if (!free.empty()) {
      const Eigen::VectorXd x = a.colPivHouseholderQr().solve(b);
      for (size_t k = 0; k < free.size(); ++k) c(free[k]) = x(k);
    }
    bool feasible = true;
    for (int k = 0; k < 3; ++k) feasible &= c(k) >= 0.0 && c(k) <= upper[k];
    if (!feasible) continue;
    double sse = 0;
    for (size_t i = 0; i < rows.size(); ++i) sse += std::pow(y[i] - rows[i].dot(c), 2);
    best = std::min(best, sse);
  }
  return best;
}

}  // namespace

TEST(MeasuredData, BaseFitReachesTheExactBoundedLeastSquaresOptimum) {
  SKIP_WITHOUT_MEASURED_DATA();
  // Reference: exact_mr3_sse (above). Data: Treloar 1944 uniaxial + pure shear with C10 ≤
  // 0.6 MPa (its widened bound in the three-mode fit), and the VHB 4910 relaxation to λ 2 alone
  // (README). Ceres' projected steps stalled on both from the initial guess until the
  // active-set polish of fit_space: SSE 3.9 % high with C01 on 0, and ×100 on the corner
  // C01 = 0.06 MPa, C10 = C11 = 0.
  namespace cal = colonsim::calibration;
  const json mpa = {{"stress", "MPa"}};
  const json treloar = {
      {"tests",
       {test("uniaxial", "uniaxial", "treloar1944/treloar1944_20C_uniaxial.csv",
             {{"stretch", "stretch"}, {"stress", "nominal_stress_MPa(=kgf/cm2*0.0980665)"}}, mpa),
        test("pure_shear", "pure_shear", "treloar1944/treloar1944_20C_pureshear.csv",
             {{"stretch", "stretch"}, {"stress", "nominal_stress_MPa(=kgf/cm2*0.0980665)"}},
             mpa)}}};
  const json relax = {{"tests", {vhb("single-step-relaxation_2d0")}}};
  for (const auto& [body, c10_upper] : {std::pair{treloar, 0.6e6}, std::pair{relax, 0.06e6}}) {
    auto p = colonsim::jobs::parse_calibration_request(body);
    ASSERT_TRUE(p.ok());
    cal::Options o;
    o.bounds["c10_pa"] = {0.0, c10_upper};
    auto f = cal::fit_model(p.request.tests, "none", o);
    ASSERT_TRUE(f) << f.error().message;
    const double exact = exact_mr3_sse(p.request.tests, {c10_upper, 0.06e6, 2.5e6});
    std::printf("%s: SSE fit %.8g, exact %.8g Pa²\n", p.request.tests[0].name.c_str(),
                f.value().stats.sse_pa2, exact);
    EXPECT_LT(f.value().stats.sse_pa2, exact * (1.0 + 1e-6)) << p.request.tests[0].name;
  }
}

TEST(MeasuredData, MouseLargeIntestineSlackIsTriedButDoesNotExplainTheCurve) {
  SKIP_WITHOUT_MEASURED_DATA();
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
  SKIP_WITHOUT_MEASURED_DATA();
  // Fit 0.01 /s cycle + relaxation to λ = 2; predict the 0.05 /s cycle that was left out.
  json body = {
      {"tests", {vhb("uniaxial-loading-unloading_0d01_2d0"), vhb("single-step-relaxation_2d0")}},
      {"effects", "auto"}};
  const json r = calibrate(body);
  ASSERT_TRUE(r.contains("selected_effect"));
  EXPECT_EQ(r["selected_effect"], "viscoelastic");
  // Regression level from our own runs (docs/calibration.md §4.2: x9.86 on six tests, x9.54 /
  // 0.96 kPa on the four slow ones); 4 is under half of either.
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
  // Regression levels from our run (docs/calibration.md §4.2: NRMSE 0.033 against 0.264 for the
  // base): the prediction error at most about twice that, and under a third of the base's.
  EXPECT_LT(nrmse_sel, 0.08);
  EXPECT_LT(nrmse_sel, 0.3 * nrmse_base);
}
