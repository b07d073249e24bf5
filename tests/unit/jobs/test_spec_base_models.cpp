// Job-spec materials of the other base models (docs/api.md "material"): each parses into the
// model's constants (SI), round-trips through spec_to_json, builds the shell material, and each
// error has its own JSON pointer. A calibration request takes base_model, fixed and weight.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "colonsim/calibration_shell.hpp"
#include "colonsim/geometry.hpp"
#include "colonsim/jobs/calibration_io.hpp"
#include "colonsim/jobs/spec.hpp"

using namespace colonsim::jobs;
using nlohmann::json;

namespace {

SpecParse parse_material(const json& m) {
  return parse_job_spec({{"scope", "SDC"}, {"beta_deg", 0}, {"material", m}});
}

bool has_error(const SpecParse& p, const std::string& pointer, const std::string& text = "") {
  for (const auto& e : p.errors)
    if (e.pointer == pointer && e.message.find(text) != std::string::npos) return true;
  return false;
}

std::string errors_of(const SpecParse& p) {
  std::string s;
  for (const auto& e : p.errors) s += e.pointer + ": " + e.message + "\n";
  return s;
}

}  // namespace

TEST(SpecBaseModels, EachModelParsesAndRoundTrips) {
  const std::vector<json> materials = {
      {{"model", "yeoh-3"}, {"c10_pa", 12000}, {"c20_pa", -1500}, {"c30_pa", 800}},
      {{"model", "ogden-1"}, {"mu1_pa", 20000}, {"alpha1", 5}},
      {{"model", "ogden-3"},
       {"mu1_pa", 409500},
       {"alpha1", 1.3},
       {"mu2_pa", 3000},
       {"alpha2", 5},
       {"mu3_pa", 10000},
       {"alpha3", -2}},
      {{"model", "gent"}, {"mu_pa", 20000}, {"jm_gent", 3}},
      {{"model", "hgo"},
       {"c10_pa", 1500},
       {"k1_fibre_pa", 2363.2},
       {"k2_fibre", 0.8393},
       {"fibre_angle_deg", 29}}};
  for (const auto& m : materials) {
    const auto p = parse_material(m);
    ASSERT_TRUE(p.ok()) << m.dump() << "\n" << errors_of(p);
    const auto& s = p.spec.material;
    EXPECT_EQ(s.model, m["model"]);
    EXPECT_EQ(s.name, "custom");
    EXPECT_EQ(s.c10_pa + s.c01_pa + s.c11_pa, 0.0);
    ASSERT_EQ(s.base_params.size(), m.size() - 1);
    auto shell = colonsim::calibration::shell_material(s);
    ASSERT_TRUE(shell.ok()) << m.dump();
    EXPECT_GT(colonsim::calibration::small_strain_modulus_pa(s), 1000.0);
    // Round trip: the stored spec parses to the same constants.
    const auto again = parse_job_spec(spec_to_json(p.spec));
    ASSERT_TRUE(again.ok()) << errors_of(again);
    EXPECT_EQ(again.spec.material.model, s.model);
    for (size_t i = 0; i < s.base_params.size(); ++i)
      EXPECT_NEAR(again.spec.material.base_params[i], s.base_params[i],
                  1e-12 * std::abs(s.base_params[i]));
  }
  // HGO's angle is SI inside.
  const auto h = parse_material(materials.back());
  EXPECT_NEAR(h.spec.material.base_params[3], 29.0 * 3.14159265358979323846 / 180.0, 1e-15);
}

TEST(SpecBaseModels, ErrorsHaveTheirOwnPointers) {
  auto p = parse_material({{"model", "neo-hooke"}, {"mu_pa", 1000}});
  EXPECT_TRUE(has_error(p, "/material/model", "must be one of")) << errors_of(p);

  p = parse_material({{"model", "ogden-2"}, {"mu1_pa", 20000}, {"alpha1", 0.001}, {"mu2_pa", 1}});
  EXPECT_TRUE(has_error(p, "/material/alpha1", "0.01")) << errors_of(p);
  EXPECT_TRUE(has_error(p, "/material/alpha2", "is required")) << errors_of(p);

  p = parse_material({{"model", "gent"}, {"mu_pa", 20000}, {"jm_gent", 3}, {"c01_pa", 5}});
  EXPECT_TRUE(has_error(p, "/material/c01_pa", "unknown field")) << errors_of(p);

  p = parse_material({{"model", "gent"},
                      {"mu_pa", 20000},
                      {"jm_gent", 3},
                      {"effect", "mullins"},
                      {"mullins_r", 2},
                      {"mullins_m_pa", 100}});
  EXPECT_TRUE(has_error(p, "/material/effect", "mooney-rivlin-3")) << errors_of(p);

  p = parse_material({{"model", "yeoh-3"}, {"c10_pa", 0.012}, {"c20_pa", 0}, {"c30_pa", 0}});
  EXPECT_TRUE(has_error(p, "/material/c10_pa", "look like MPa")) << errors_of(p);

  p = parse_material({{"model", "hgo"},
                      {"c10_pa", 1500},
                      {"k1_fibre_pa", 1},
                      {"k2_fibre", 1},
                      {"fibre_angle_deg", 120}});
  EXPECT_TRUE(has_error(p, "/material/fibre_angle_deg")) << errors_of(p);

  // MR3 keeps its form and its errors.
  p = parse_material({{"c10_pa", 652.01}, {"c01_pa", 42800}, {"c11_pa", 219100}});
  EXPECT_TRUE(p.ok()) << errors_of(p);
  EXPECT_EQ(p.spec.material.model, "mooney-rivlin-3");
}

TEST(SpecBaseModels, CalibrationRequestTakesBaseModelFixedAndWeight) {
  const json test = {{"mode", "uniaxial"},
                     {"csv", "stretch,stress\n1.0,0\n1.1,10\n1.2,21\n1.3,33\n1.4,46\n1.5,60\n"},
                     {"columns", {{"stretch", "stretch"}, {"stress", "stress"}}},
                     {"units", {{"stress", "kPa"}}},
                     {"weight", 2.5}};
  auto ok = parse_calibration_request(
      {{"tests", {test}}, {"base_model", "ogden-2"}, {"options", {{"fixed", {{"alpha2", -2.0}}}}}});
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ(ok.request.options.base_model, "ogden-2");
  EXPECT_EQ(ok.request.options.fixed.at("alpha2"), -2.0);
  EXPECT_EQ(ok.request.tests[0].weight, 2.5);

  json bad = test;
  bad["weight"] = 0;
  auto b = parse_calibration_request(
      {{"tests", {bad}}, {"base_model", "ogden-4"}, {"options", {{"fixed", {{"alpha1", "x"}}}}}});
  std::set<std::string> ptrs;
  for (const auto& e : b.errors) ptrs.insert(e.pointer);
  EXPECT_TRUE(ptrs.count("/tests/0/weight"));
  EXPECT_TRUE(ptrs.count("/base_model"));
  EXPECT_TRUE(ptrs.count("/options/fixed/alpha1"));
}

TEST(SpecBaseModels, HgoRunsInTheShellAsTheFibreEffectAtItsAngle) {
  const auto p = parse_material({{"model", "hgo"},
                                 {"c10_pa", 1500},
                                 {"k1_fibre_pa", 2363.2},
                                 {"k2_fibre", 0.8393},
                                 {"fibre_angle_deg", 29}});
  ASSERT_TRUE(p.ok()) << errors_of(p);
  auto colon = colonsim::geometry::build_colon_mesh(p.spec.colon, 0.0, 0.012);
  ASSERT_TRUE(colon.ok());
  auto e = colonsim::calibration::shell_effect(p.spec.material, colon.value());
  ASSERT_TRUE(e.ok()) << e.error().message;
  ASSERT_TRUE(e.value().material.has_value());
  const auto& m = *e.value().material;
  EXPECT_EQ(m.effects,
            std::vector<colonsim::MaterialEffect>{colonsim::MaterialEffect::kAnisotropy});
  EXPECT_EQ(m.base.c10_pa, 1500.0);
  EXPECT_EQ(m.base.c01_pa + m.base.c11_pa, 0.0);
  EXPECT_EQ(m.k1_pa, 2363.2);
  EXPECT_EQ(m.k2, 0.8393);
  const auto axial =
      colonsim::calibration::colon_fibre_directions(colon.value(), colonsim::FibreAxis::kAxial);
  ASSERT_EQ(e.value().fibre_direction.size(), axial.size());
  for (size_t t = 0; t < axial.size(); t += 97) {
    EXPECT_NEAR(e.value().fibre_direction[t].norm(), 1.0, 1e-12);
    EXPECT_NEAR(e.value().fibre_direction[t].dot(axial[t]),
                std::cos(29.0 * 3.14159265358979323846 / 180.0), 1e-12);
  }
  // The shell's own material is the neo-Hookean matrix.
  auto base = colonsim::calibration::shell_material(p.spec.material);
  ASSERT_TRUE(base.ok());
  EXPECT_EQ(std::get<colonsim::MooneyRivlin3>(base.value()).c10_pa, 1500.0);
}
