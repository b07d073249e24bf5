// Job-spec boundary: defaults, unit conversion, and one JSON pointer per violation.
#include <gtest/gtest.h>

#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "colonsim/jobs/spec.hpp"
#include "colonsim/scenario.hpp"

using colonsim::jobs::parse_job_spec;
using colonsim::jobs::parse_json_body;
using nlohmann::json;

namespace {
bool has_pointer(const colonsim::jobs::SpecParse& r, const std::string& p) {
  for (const auto& e : r.errors) {
    if (e.pointer == p) return true;
  }
  return false;
}
}  // namespace

TEST(JobSpec, SmallestValidJobTakesDocumentedDefaults) {
  auto r = parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30, "material": "he2019"})"));
  ASSERT_TRUE(r.ok()) << r.errors.front().message;
  EXPECT_DOUBLE_EQ(r.spec.scope.diameter_m, 9.2e-3);
  EXPECT_NEAR(r.spec.beta_rad, 30.0 * std::numbers::pi / 180.0, 1e-15);
  EXPECT_DOUBLE_EQ(r.spec.material.c01_pa, 42.8e3);
  EXPECT_DOUBLE_EQ(r.spec.colon.inner_diameter_m, 0.05);
  EXPECT_DOUBLE_EQ(r.spec.release_time_s, 0.6);
  EXPECT_FALSE(r.spec.motion.empty());
}

TEST(JobSpec, CustomScopeAndMaterialConvertToSi) {
  auto r = parse_job_spec(json::parse(R"({"scope": {"diameter_mm": 10}, "beta_deg": 0,
      "material": {"c10_pa": 1000, "c01_pa": 2000, "c11_pa": 0}, "mesh": {"element_size_mm": 4},
      "motion": [{"t_s": 0, "velocity_mm_s": 600}, {"t_s": 0.5, "velocity_mm_s": 0}]})"));
  ASSERT_TRUE(r.ok());
  EXPECT_DOUBLE_EQ(r.spec.scope.diameter_m, 10e-3);
  EXPECT_DOUBLE_EQ(r.spec.mesh.element_size_m, 4e-3);
  EXPECT_DOUBLE_EQ(r.spec.motion[0].velocity_m_s, 0.6);
  EXPECT_EQ(r.spec.material.name, "custom");
}

TEST(JobSpec, EachViolationCarriesItsPointer) {
  auto r = parse_job_spec(json::parse(R"({"scope": "XYZ", "beta_deg": 75, "material": "steel",
      "colour": 1, "motion": [{"t_s": 1, "velocity_mm_s": 1}, {"t_s": 0.5, "velocity_mm_s": "x"}]})"));
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(has_pointer(r, "/scope"));
  EXPECT_TRUE(has_pointer(r, "/beta_deg"));
  EXPECT_TRUE(has_pointer(r, "/material"));
  EXPECT_TRUE(has_pointer(r, "/colour"));
  EXPECT_TRUE(has_pointer(r, "/motion/1/t_s"));
  EXPECT_TRUE(has_pointer(r, "/motion/1/velocity_mm_s"));
}

TEST(JobSpec, MissingRequiredFieldsAndWrongTypesAreRejected) {
  EXPECT_TRUE(has_pointer(parse_job_spec(json::parse(R"({"beta_deg": "30"})")), "/beta_deg"));
  EXPECT_TRUE(has_pointer(parse_job_spec(json::parse(R"({"beta_deg": 30})")), "/scope"));
  EXPECT_TRUE(has_pointer(parse_job_spec(json::parse(R"([1,2])")), ""));
  EXPECT_TRUE(has_pointer(parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30,
      "material": "he2019", "contact": {"friction_law": "sticky"}})")),
                          "/contact/friction_law"));
  const auto d =
      parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30, "material": "he2019"})"));
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d.spec.contact.friction_law, "stick");  // the default: regularized creeps
}

TEST(JobSpec, SpecToJsonRoundTrips) {
  auto r = parse_job_spec(json::parse(R"({"scope": {"diameter_mm": 12}, "beta_deg": 45,
      "material": "he2019-initial", "mesh": "coarse",
      "contact": {"friction": 0.1, "friction_law": "stick"}})"));
  ASSERT_TRUE(r.ok());
  auto again = parse_job_spec(colonsim::jobs::spec_to_json(r.spec));
  ASSERT_TRUE(again.ok()) << again.errors.front().pointer << " " << again.errors.front().message;
  EXPECT_NEAR(again.spec.beta_rad, r.spec.beta_rad, 1e-15);
  EXPECT_DOUBLE_EQ(again.spec.scope.diameter_m, 12e-3);
  EXPECT_DOUBLE_EQ(again.spec.material.c11_pa, 1.25e6);
  EXPECT_DOUBLE_EQ(again.spec.contact.friction, 0.1);
  EXPECT_EQ(again.spec.contact.friction_law, "stick");
  EXPECT_EQ(again.spec.mesh.preset, "coarse");
}

TEST(JobSpec, NumericsTakeDefaultsConvertAndCarryPointers) {
  auto d = parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30, "material": "he2019"})"));
  ASSERT_TRUE(d.ok());
  const colonsim::NumericsSpec def;
  EXPECT_DOUBLE_EQ(d.spec.numerics.colon_damping_per_s, def.colon_damping_per_s);
  // API default: mass-scaling floor 2e-5 s × h / 8 mm; default mesh 5 mm -> 1.25e-5 s.
  EXPECT_NEAR(d.spec.numerics.mass_scaling_dt_s, 1.25e-5, 1e-18);
  auto c = parse_job_spec(
      json::parse(R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "mesh": "coarse"})"));
  EXPECT_NEAR(c.spec.numerics.mass_scaling_dt_s, def.mass_scaling_dt_s, 1e-18);
  auto r = parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30, "material": "he2019",
      "numerics": {"contact_skin_mm": 2, "rod_segment_mm": 4, "dt_safety": 0.5,
                   "mass_scaling_dt_s": 0, "contact_stiffness_scale": 40,
                   "contact_hardening_fraction": 0, "entry_tilt_deg": 5}})"));
  ASSERT_TRUE(r.ok()) << r.errors.front().pointer;
  EXPECT_DOUBLE_EQ(r.spec.numerics.contact_margin_m, 2e-3);
  EXPECT_DOUBLE_EQ(r.spec.numerics.rod_segment_m, 4e-3);
  EXPECT_DOUBLE_EQ(r.spec.numerics.dt_safety, 0.5);
  EXPECT_DOUBLE_EQ(r.spec.numerics.mass_scaling_dt_s, 0.0);
  auto again = parse_job_spec(colonsim::jobs::spec_to_json(r.spec));
  ASSERT_TRUE(again.ok());
  EXPECT_DOUBLE_EQ(again.spec.numerics.contact_margin_m, 2e-3);
  EXPECT_DOUBLE_EQ(again.spec.numerics.contact_stiffness_scale, 40.0);
  EXPECT_DOUBLE_EQ(again.spec.numerics.contact_hardening_fraction, 0.0);
  EXPECT_NEAR(again.spec.numerics.entry_tilt_rad, 5.0 * std::numbers::pi / 180.0, 1e-15);
  EXPECT_DOUBLE_EQ(d.spec.numerics.contact_hardening_fraction, 0.05);
  auto bad = parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30, "material": "he2019",
      "numerics": {"dt_safety": 2, "rod_segment_mm": 0.5, "colon_damping": 1,
                   "contact_hardening_fraction": -0.1}})"));
  EXPECT_TRUE(has_pointer(bad, "/numerics/contact_hardening_fraction"));
  // A hardening depth of nanometres would collapse the step: 0 or 0.01 to 1.
  EXPECT_TRUE(has_pointer(parse_job_spec(json::parse(
                              R"({"scope": "UTC", "beta_deg": 30, "material": "he2019",
                                  "numerics": {"contact_hardening_fraction": 1e-6}})")),
                          "/numerics/contact_hardening_fraction"));
  EXPECT_TRUE(has_pointer(bad, "/numerics/dt_safety"));
  EXPECT_TRUE(has_pointer(bad, "/numerics/rod_segment_mm"));
  EXPECT_TRUE(has_pointer(bad, "/numerics/colon_damping"));
  EXPECT_TRUE(has_pointer(parse_job_spec(json::parse(
                              R"({"scope": "UTC", "beta_deg": 30, "material": "he2019",
                                  "numerics": 3})")),
                          "/numerics"));
}

// A calibrated material's effect (docs/calibration.md §7) in an explicit material object, as
// the Slurm executor writes it for `colonsim run`; round-trips through spec_to_json.
TEST(JobSpec, MaterialObjectCarriesACalibratedEffectAndRoundTrips) {
  auto r = parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30, "material":
      {"c10_pa": 16903, "c01_pa": 25469, "c11_pa": 183731, "effect": "strain_stiffening",
       "k1_pa": 62373, "k2": 0.098, "jm": 0, "stiffening_form": "exponential"}})"));
  ASSERT_TRUE(r.ok()) << r.errors.front().pointer << " " << r.errors.front().message;
  EXPECT_EQ(r.spec.material.effects, std::vector<std::string>{"strain_stiffening"});
  EXPECT_DOUBLE_EQ(r.spec.material.k1_pa, 62373.0);
  EXPECT_DOUBLE_EQ(r.spec.material.k2, 0.098);
  auto again = parse_job_spec(colonsim::jobs::spec_to_json(r.spec));
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again.spec.material.effects, std::vector<std::string>{"strain_stiffening"});
  EXPECT_DOUBLE_EQ(again.spec.material.k1_pa, 62373.0);

  auto ve = parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30, "material":
      {"c10_pa": 650, "c01_pa": 42800, "c11_pa": 219100, "effect": "viscoelastic",
       "prony_g": [0.3, 0.2], "prony_tau_s": [0.5, 20]}})"));
  ASSERT_TRUE(ve.ok());
  EXPECT_EQ(ve.spec.material.prony_tau_s.size(), 2u);
  EXPECT_DOUBLE_EQ(
      parse_job_spec(colonsim::jobs::spec_to_json(ve.spec)).spec.material.prony_tau_s[1], 20.0);
}

TEST(JobSpec, MaterialEffectViolationsCarryTheirPointers) {
  auto bad = [](const char* material) {
    return parse_job_spec(json::parse(std::string(R"({"scope": "UTC", "beta_deg": 30, "material":
        {"c10_pa": 650, "c01_pa": 42800, "c11_pa": 219100, )") +
                                      material + "}}"));
  };
  EXPECT_TRUE(has_pointer(bad(R"("effect": "plasticity")"), "/material/effect"));
  EXPECT_TRUE(has_pointer(bad(R"("effect": "strain_stiffening", "k2": 1)"), "/material/k1_pa"));
  EXPECT_TRUE(has_pointer(bad(R"("effect": "viscoelastic", "prony_g": [0.6, 0.5],
      "prony_tau_s": [1, 2])"),
                          "/material/prony_g"));
  EXPECT_TRUE(has_pointer(bad(R"("effect": "viscoelastic", "prony_g": [0.3],
      "prony_tau_s": [1, 2])"),
                          "/material/prony_tau_s"));
  EXPECT_TRUE(has_pointer(bad(R"("effect": "viscoelastic", "prony_g": [0.3],
      "prony_tau_s": [-1])"),
                          "/material/prony_tau_s/0"));
  EXPECT_TRUE(has_pointer(bad(R"("effect": "anisotropy", "k1_pa": 1, "k2": 1,
      "fibre_axis": "radial")"),
                          "/material/fibre_axis"));
  EXPECT_TRUE(has_pointer(bad(R"("effect": "mullins", "mullins_r": 2)"), "/material/mullins_m_pa"));
  EXPECT_TRUE(has_pointer(bad(R"("effect": "strain_stiffening", "k1_pa": 1, "k2": 1,
      "stiffening_form": "gent")"),
                          "/material/stiffening_form"));
}

// A chain of effects (a calibration's selected_effects): "effects" as a list, or "effect" as a
// report's "a+b", or both when they agree; every effect's fields are read and checked; the spec
// JSON writes a chain as "effects" and one effect as "effect" (as before), and reads back.
TEST(JobSpec, MaterialObjectCarriesAChainOfEffects) {
  auto parse = [](const std::string& material) {
    return parse_job_spec(json::parse(std::string(R"({"scope": "UTC", "beta_deg": 30,
        "material": {"c10_pa": 650, "c01_pa": 42800, "c11_pa": 219100, )") +
                                      material + "}}"));
  };
  const std::string fields = R"("prony_g": [0.3, 0.2], "prony_tau_s": [0.5, 20],
      "mullins_r": 2, "mullins_m_pa": 1000)";
  const std::vector<std::string> chain = {"mullins", "viscoelastic"};
  for (const std::string& form :
       {std::string(R"("effects": ["mullins", "viscoelastic"])"),
        std::string(R"("effect": "mullins+viscoelastic")"),
        std::string(
            R"("effect": "mullins+viscoelastic", "effects": ["mullins", "viscoelastic"])")}) {
    auto r = parse(form + ", " + fields);
    ASSERT_TRUE(r.ok()) << form << ": " << r.errors.front().pointer << " "
                        << r.errors.front().message;
    EXPECT_EQ(r.spec.material.effects, chain) << form;
    EXPECT_DOUBLE_EQ(r.spec.material.mullins_m_pa, 1000.0);
    EXPECT_EQ(r.spec.material.prony_tau_s, (std::vector<double>{0.5, 20.0}));
    const json out = colonsim::jobs::spec_to_json(r.spec)["material"];
    EXPECT_EQ(out["effects"], json(chain)) << out.dump();
    EXPECT_FALSE(out.contains("effect")) << out.dump();
    auto again = parse_job_spec(colonsim::jobs::spec_to_json(r.spec));
    ASSERT_TRUE(again.ok());
    EXPECT_EQ(again.spec.material.effects, chain);
    EXPECT_EQ(again.spec.material.prony_g, r.spec.material.prony_g);
    EXPECT_EQ(again.spec.material.mullins_r, 2.0);
  }
  // One effect keeps the one-name form on output.
  auto one = parse(R"("effects": ["mullins"], "mullins_r": 2, "mullins_m_pa": 1000)");
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(colonsim::jobs::spec_to_json(one.spec)["material"]["effect"], "mullins");
  EXPECT_TRUE(parse(R"("effects": [])").ok());
  // Faults, each at its pointer.
  EXPECT_TRUE(has_pointer(parse(R"("effects": ["mullins", "offset"], "mullins_r": 2,
      "mullins_m_pa": 1000)"),
                          "/material/effects/1"));
  EXPECT_TRUE(has_pointer(parse(R"("effect": "mullins+plasticity")"), "/material/effect"));
  EXPECT_TRUE(has_pointer(parse(R"("effects": ["mullins", "mullins"], "mullins_r": 2,
      "mullins_m_pa": 1000)"),
                          "/material/effects"));
  EXPECT_TRUE(has_pointer(parse(R"("effects": ["strain_stiffening", "anisotropy"], "k1_pa": 1,
      "k2": 1, "fibre_axis": "axial")"),
                          "/material/effects"));
  EXPECT_TRUE(has_pointer(parse(R"("effect": "mullins", "effects": ["mullins", "viscoelastic"],
      )" + fields),
                          "/material/effects"));
  // A field of an effect outside the chain, and a missing field of an effect in it.
  EXPECT_TRUE(has_pointer(parse(R"("effects": ["mullins", "viscoelastic"], "k2": 1, )" + fields),
                          "/material/k2"));
  EXPECT_TRUE(has_pointer(parse(R"("effects": ["mullins", "viscoelastic"], "mullins_r": 2,
      "mullins_m_pa": 1000, "prony_g": [0.3])"),
                          "/material/prony_tau_s"));
}

// Ogden-Roxburgh needs r >= 1 (material_effects.cpp); a fit may pin one Prony term at 0.
TEST(JobSpec, MaterialEffectBoundsMatchTheSolverAndTheFit) {
  auto parse = [](const char* material) {
    return parse_job_spec(json::parse(std::string(R"({"scope": "UTC", "beta_deg": 30,
        "material": {"c10_pa": 650, "c01_pa": 42800, "c11_pa": 219100, )") +
                                      material + "}}"));
  };
  EXPECT_TRUE(has_pointer(parse(R"("effect": "mullins", "mullins_r": 0.5, "mullins_m_pa": 10)"),
                          "/material/mullins_r"));
  EXPECT_TRUE(
      parse(R"("effect": "viscoelastic", "prony_g": [0.4, 0], "prony_tau_s": [1, 10])").ok());
}

// Without a job store (colonsim run) a calibration id cannot be looked up: the error says what
// to give instead; with one, an unknown id is named.
TEST(JobSpec, CalibrationMaterialWithoutAStoreSaysToPasteTheMaterial) {
  const json body = json::parse(R"({"scope": "UTC", "beta_deg": 0, "material": "calibration:7"})");
  const auto cli = parse_job_spec(body);
  ASSERT_TRUE(has_pointer(cli, "/material"));
  EXPECT_NE(cli.errors.front().message.find("\"material\" object"), std::string::npos)
      << cli.errors.front().message;
  const auto api = parse_job_spec(
      body,
      [](const std::string&) -> std::optional<colonsim::MaterialSpec> { return std::nullopt; });
  ASSERT_TRUE(has_pointer(api, "/material"));
  EXPECT_NE(api.errors.front().message.find("no finished calibration with id '7'"),
            std::string::npos)
      << api.errors.front().message;
}

// calibration:<id> takes the id as decimal digits. Leading zeros name the same calibration (as
// /calibrations/042 does) and the stored spec says calibration:42; a sign, a space, a hex prefix
// or nothing is refused with the same message by the API (resolver) and colonsim run (none),
// before any lookup: "calibration:+42" or "calibration: 42" is malformed, not an unknown id.
TEST(JobSpec, CalibrationIdsAreDecimalDigitsAndLeadingZerosAreDropped) {
  auto body = [](const std::string& material) {
    return json{{"scope", "UTC"}, {"beta_deg", 0}, {"material", material}};
  };
  std::vector<std::string> asked;
  const colonsim::jobs::CalibrationResolver resolver =
      [&](const std::string& id) -> std::optional<colonsim::MaterialSpec> {
    asked.push_back(id);
    auto m = colonsim::jobs::material_preset("he2019");
    m->name = "calibration:" + id;  // as material_from_report names it
    return m;
  };
  for (const char* given : {"calibration:42", "calibration:042", "calibration:0000042"}) {
    asked.clear();
    const auto r = parse_job_spec(body(given), resolver);
    ASSERT_TRUE(r.ok()) << given << ": " << r.errors.front().message;
    ASSERT_EQ(asked, std::vector<std::string>{"42"}) << given;
    EXPECT_EQ(colonsim::jobs::spec_to_json(r.spec)["material"], "calibration:42") << given;
  }
  asked.clear();
  ASSERT_TRUE(parse_job_spec(body("calibration:000"), resolver).ok());
  EXPECT_EQ(asked, std::vector<std::string>{"0"});
  asked.clear();
  for (const char* given :
       {"calibration:+42", "calibration: 42", "calibration:42 ", "calibration:-1",
        "calibration:0x2a", "calibration:", "calibration:4.2", "calibration:4e1"}) {
    const auto api = parse_job_spec(body(given), resolver);
    const auto cli = parse_job_spec(body(given));
    ASSERT_TRUE(has_pointer(api, "/material")) << given;
    ASSERT_EQ(api.errors.size(), 1u) << given;
    ASSERT_EQ(cli.errors.size(), 1u) << given;
    EXPECT_EQ(api.errors.front().message, cli.errors.front().message) << given;
    EXPECT_NE(api.errors.front().message.find("decimal digits"), std::string::npos)
        << given << ": " << api.errors.front().message;
  }
  EXPECT_TRUE(asked.empty());  // a malformed id is never looked up
}

// "material": "calibration:<id>" gets the checks of an explicit material: a calibration with
// c10_pa = 6e8 is refused as the same constants pasted as an object are (and as colonsim run
// refuses the object written out under Slurm). The checks are at /material, naming the
// calibration; a resolver's refusal is reported as such.
TEST(JobSpec, ACalibrationsMaterialGetsTheChecksOfAMaterialObject) {
  auto body = [](const std::string& material) {
    return json{{"scope", "UTC"}, {"beta_deg", 0}, {"material", material}};
  };
  colonsim::MaterialSpec metres = *colonsim::jobs::material_preset("he2019");
  metres.name = "calibration:7";
  metres.c10_pa = metres.c01_pa = 6e8;
  metres.c11_pa = 2.5e10;
  const auto r = parse_job_spec(
      body("calibration:7"),
      [&](const std::string&) -> std::optional<colonsim::MaterialSpec> { return metres; });
  ASSERT_FALSE(r.ok());
  ASSERT_EQ(r.errors.size(), 3u);  // c10_pa, c01_pa, c11_pa
  for (const auto& e : r.errors) {
    EXPECT_EQ(e.pointer, "/material");
    EXPECT_NE(e.message.find("calibration:7"), std::string::npos) << e.message;
  }
  EXPECT_NE(r.errors[0].message.find("c10_pa = 600000000.0: must be between 0.0 and "
                                     "100000000.0 Pa"),
            std::string::npos)
      << r.errors[0].message;
  // The same constants as an object: the same verdicts, at the fields.
  auto object = body("");
  object["material"] = colonsim::jobs::material_to_json(metres);
  EXPECT_TRUE(has_pointer(parse_job_spec(object), "/material/c10_pa"));
  // In MPa: the plausibility floor, as for an object.
  colonsim::MaterialSpec mpa = metres;
  mpa.c10_pa = 0.00065201;
  mpa.c01_pa = 0.0428;
  mpa.c11_pa = 0.2191;
  const auto m = parse_job_spec(
      body("calibration:7"),
      [&](const std::string&) -> std::optional<colonsim::MaterialSpec> { return mpa; });
  ASSERT_EQ(m.errors.size(), 1u);
  EXPECT_NE(m.errors[0].message.find("look like MPa"), std::string::npos) << m.errors[0].message;
  // A material within the ranges resolves as before.
  colonsim::MaterialSpec fine = *colonsim::jobs::material_preset("he2019");
  fine.name = "calibration:7";
  const auto ok = parse_job_spec(
      body("calibration:7"),
      [&](const std::string&) -> std::optional<colonsim::MaterialSpec> { return fine; });
  ASSERT_TRUE(ok.ok()) << ok.errors.front().message;
  EXPECT_EQ(ok.spec.material.name, "calibration:7");
  // A refusal (a report whose fit ends on its bounds) names the calibration and says why.
  const auto refused = parse_job_spec(body("calibration:7"), [](const std::string&) {
    colonsim::jobs::CalibrationLookup l;
    l.refusal = "its report warns \"the base fit ends on its bounds\"";
    return l;
  });
  ASSERT_EQ(refused.errors.size(), 1u);
  EXPECT_EQ(refused.errors[0].pointer, "/material");
  EXPECT_EQ(refused.errors[0].message,
            "calibration:7 cannot be used: its report warns \"the base fit ends on its bounds\"");
}

// Constants in MPa are refused as such (read as Pa they make a colon of 0.26 Pa): the
// small-strain modulus 6 (c10_pa + c01_pa) has a floor of 100 Pa.
TEST(JobSpec, MaterialConstantsInMpaAreRefusedAsSuch) {
  auto material = [](double c10, double c01, double c11) {
    return json{{"scope", "UTC"},
                {"beta_deg", 0},
                {"material", {{"c10_pa", c10}, {"c01_pa", c01}, {"c11_pa", c11}}}};
  };
  const auto r = parse_job_spec(material(0.00065201, 0.0428, 0.2191));
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_EQ(r.errors[0].pointer, "/material/c10_pa");
  EXPECT_NE(r.errors[0].message.find("look like MPa; the fields are in Pa"), std::string::npos)
      << r.errors[0].message;
  EXPECT_NE(r.errors[0].message.find("0.261 Pa"), std::string::npos) << r.errors[0].message;
  // At the floor and above it: accepted (100 Pa = 6 x 16.67 Pa); zero keeps its own message.
  EXPECT_TRUE(parse_job_spec(material(0.0, 100.0 / 6.0, 0.0)).ok());
  EXPECT_FALSE(parse_job_spec(material(0.0, 16.0, 0.0)).ok());
  const auto zero = parse_job_spec(material(0.0, 0.0, 1e5));
  ASSERT_EQ(zero.errors.size(), 1u);
  EXPECT_NE(zero.errors[0].message.find("must be positive"), std::string::npos);
  EXPECT_EQ(colonsim::jobs::kMinSmallStrainModulusPa, 100.0);
}

// A range message ends with the unit of the field's name: "must be between 2.0 and 30.0 mm" for
// /scope/diameter_mm, not a bare range.
TEST(JobSpec, RangeMessagesCarryTheUnitOfTheFieldName) {
  auto message = [](const json& body, const std::string& pointer) {
    for (const auto& e : parse_job_spec(body).errors)
      if (e.pointer == pointer) return e.message;
    return std::string("(no error at ") + pointer + ")";
  };
  const json base = {{"scope", "UTC"}, {"beta_deg", 0}, {"material", "he2019"}};
  json b = base;
  b["scope"] = {{"diameter_mm", 40}};
  EXPECT_EQ(message(b, "/scope/diameter_mm"), "must be between 2.0 and 30.0 mm");
  b = base;
  b["beta_deg"] = 75;
  EXPECT_EQ(message(b, "/beta_deg"), "must be between 0.0 and 60.0 deg");
  b = base;
  b["end_time_s"] = 1000;
  EXPECT_EQ(message(b, "/end_time_s"), "must be between 0.0001 and 100.0 s");
  b = base;
  b["motion"] = {{{"t_s", 0}, {"velocity_mm_s", 9000}}};
  EXPECT_EQ(message(b, "/motion/0/velocity_mm_s"), "must be between -5000.0 and 5000.0 mm/s");
  b = base;
  b["scope"] = {{"diameter_mm", 9}, {"density_kg_m3", 1}, {"poisson_ratio", 0.6}};
  EXPECT_EQ(message(b, "/scope/density_kg_m3"), "must be between 100.0 and 20000.0 kg/m^3");
  EXPECT_EQ(message(b, "/scope/poisson_ratio"), "must be between 0.0 and 0.49");  // no unit
  b = base;
  b["numerics"] = {{"colon_damping_per_s", -1}};
  EXPECT_EQ(message(b, "/numerics/colon_damping_per_s"), "must be between 0.0 and 10000.0 1/s");
  b = base;
  b["material"] = {{"c10_pa", 650},    {"c01_pa", 42800},
                   {"c11_pa", 219100}, {"effect", "viscoelastic"},
                   {"prony_g", {0.2}}, {"prony_tau_s", {-1}}};
  EXPECT_EQ(message(b, "/material/prony_tau_s/0"), "must be a number in (0.0, 1000000.0] s");
}

// numerics.mass_scaling_dt_s is at most 1e-4 s, 5 x the coarse default 2e-5 s: 1e-3 s, without
// the solver's guard, adds 57 kg to a 0.15 kg colon. numerics.max_added_mass_fraction (1, in (0,
// 10], default 1.0) reaches the solver's guard (NumericsSpec::max_added_mass_fraction): more mass
// scaling is asked for explicitly.
TEST(JobSpec, MassScalingBoundsAtEachEndWithTheirUnits) {
  auto numerics = [](const json& n) {
    return parse_job_spec(
        json{{"scope", "UTC"}, {"beta_deg", 0}, {"material", "he2019"}, {"numerics", n}});
  };
  auto message_at = [](const colonsim::jobs::SpecParse& r, const std::string& pointer) {
    for (const auto& e : r.errors)
      if (e.pointer == pointer) return e.message;
    return std::string("(no error at ") + pointer + ")";
  };
  const auto top = numerics({{"mass_scaling_dt_s", 1e-4}});
  ASSERT_TRUE(top.ok()) << top.errors.front().message;
  EXPECT_DOUBLE_EQ(top.spec.numerics.mass_scaling_dt_s, 1e-4);
  const auto over = numerics({{"mass_scaling_dt_s", 1.0001e-4}});
  ASSERT_EQ(over.errors.size(), 1u);
  EXPECT_EQ(over.errors[0].pointer, "/numerics/mass_scaling_dt_s");
  EXPECT_NE(over.errors[0].message.find("must be between 0.0 and 0.0001 s"), std::string::npos)
      << over.errors[0].message;
  EXPECT_NE(over.errors[0].message.find("1.25e-05 s default"), std::string::npos)
      << over.errors[0].message;
  EXPECT_FALSE(numerics({{"mass_scaling_dt_s", 2e-4}}).ok());
  EXPECT_FALSE(numerics({{"mass_scaling_dt_s", 1e-3}}).ok());  // allowed before
  EXPECT_TRUE(numerics({{"mass_scaling_dt_s", 0}}).ok());      // off
  EXPECT_EQ(message_at(numerics({{"mass_scaling_dt_s", -1e-9}}), "/numerics/mass_scaling_dt_s"),
            "must be between 0.0 and 0.0001 s");

  // Default 1.0; the bounds (0, 10] with the unit 1 and what the fraction is of.
  const auto def = numerics(json::object());
  ASSERT_TRUE(def.ok());
  EXPECT_DOUBLE_EQ(def.spec.numerics.max_added_mass_fraction, 1.0);
  for (double ok : {1e-9, 0.5, 10.0}) {
    const auto r = numerics({{"max_added_mass_fraction", ok}});
    ASSERT_TRUE(r.ok()) << ok << ": " << r.errors.front().message;
    EXPECT_DOUBLE_EQ(r.spec.numerics.max_added_mass_fraction, ok);
    // GET /jobs/{id} echoes it, and it reads back.
    const json echoed = colonsim::jobs::spec_to_json(r.spec);
    EXPECT_DOUBLE_EQ(echoed["numerics"]["max_added_mass_fraction"].get<double>(), ok);
    EXPECT_DOUBLE_EQ(parse_job_spec(echoed).spec.numerics.max_added_mass_fraction, ok);
  }
  for (const json& bad : {json(0.0), json(-1.0), json(10.000001), json("1")}) {
    const auto r = numerics({{"max_added_mass_fraction", bad}});
    ASSERT_EQ(r.errors.size(), 1u) << bad;
    EXPECT_EQ(r.errors[0].pointer, "/numerics/max_added_mass_fraction") << bad;
    EXPECT_EQ(r.errors[0].message,
              "must be a number in (0.0, 10.0]: the added mass allowed per body, as a fraction "
              "of its own mass (1; 1.0 = its own mass)")
        << bad;
  }
}

TEST(JobSpec, AScopeThatDoesNotFitTheLumenIsRefused) {
  // A custom 30 mm scope in a 25 mm colon cannot run: it is refused at submission.
  auto r = parse_job_spec(json::parse(R"({"scope": {"diameter_mm": 30}, "beta_deg": 30,
      "material": "he2019", "colon": {"inner_diameter_mm": 25}})"));
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(has_pointer(r, "/scope/diameter_mm"));
  auto preset = parse_job_spec(json::parse(R"({"scope": "SDC", "beta_deg": 30,
      "material": "he2019", "colon": {"inner_diameter_mm": 20}})"));
  EXPECT_TRUE(preset.ok());  // 13.3 mm in 20 mm fits
  auto tight = parse_job_spec(json::parse(R"({"scope": {"diameter_mm": 20}, "beta_deg": 30,
      "material": "he2019", "colon": {"inner_diameter_mm": 20}})"));
  EXPECT_TRUE(has_pointer(tight, "/scope/diameter_mm"));
  EXPECT_TRUE(
      parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 0, "material": "he2019"})")).ok());
}

TEST(JobSpec, AColonTheSolverCannotBuildIsRefusedAtItsField) {
  // solver/src/geometry/centerline.cpp build_centerline: the apex radius must exceed the tube's
  // mid-surface radius (20 + 10) / 2 = 15 mm; at β = 60° a 200 mm apex trims more than the
  // 100 mm / cos 60° = 200 mm legs (200 tan 60° = 346 mm); the flexure radius (50 mm) must exceed
  // the mid-surface radius (100 + 10) / 2 = 55 mm. Each field is in its own range. All three
  // are refused at submission rather than failing in the solver.
  auto small_apex = parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30,
      "material": "he2019",
      "colon": {"inner_diameter_mm": 20, "wall_thickness_mm": 10, "apex_radius_mm": 10}})"));
  EXPECT_TRUE(has_pointer(small_apex, "/colon/apex_radius_mm"));
  auto long_apex = parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 60,
      "material": "he2019", "colon": {"apex_radius_mm": 200}})"));
  EXPECT_TRUE(has_pointer(long_apex, "/colon/apex_radius_mm"));
  auto wide = parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30,
      "material": "he2019", "colon": {"inner_diameter_mm": 100, "wall_thickness_mm": 10}})"));
  EXPECT_TRUE(has_pointer(wide, "/colon/inner_diameter_mm"));
  // The same apex is fine where the legs are long enough (β = 30°: 50 tan 30° = 29 mm < 115 mm).
  EXPECT_TRUE(parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30,
      "material": "he2019", "colon": {"apex_radius_mm": 50}})"))
                  .ok());
  // β = 0 has no apex: a 10 mm apex in a thick-walled tube is not an error there.
  EXPECT_TRUE(parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 0,
      "material": "he2019",
      "colon": {"inner_diameter_mm": 20, "wall_thickness_mm": 10, "apex_radius_mm": 10}})"))
                  .ok());
}

TEST(JobSpec, AnEffectParameterWithoutItsEffectIsRefused) {
  // Prony terms without "effect": "viscoelastic" were dropped, so the job ran elastic.
  auto r = parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30,
      "material": {"c10_pa": 652, "c01_pa": 42800, "c11_pa": 219100,
                   "prony_g": [0.5], "prony_tau_s": [0.1]}})"));
  EXPECT_TRUE(has_pointer(r, "/material/prony_g"));
  EXPECT_TRUE(has_pointer(r, "/material/prony_tau_s"));
  auto other = parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30,
      "material": {"c10_pa": 652, "c01_pa": 42800, "c11_pa": 219100, "effect": "mullins",
                   "mullins_r": 2, "mullins_m_pa": 1000, "fibre_orientation": "banana"}})"));
  EXPECT_TRUE(has_pointer(other, "/material/fibre_orientation"));
  EXPECT_FALSE(has_pointer(other, "/material/mullins_r"));
  auto ok = parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30,
      "material": {"c10_pa": 652, "c01_pa": 42800, "c11_pa": 219100, "effect": "viscoelastic",
                   "prony_g": [0.5], "prony_tau_s": [0.1]}})"));
  EXPECT_TRUE(ok.ok());
}

TEST(JobSpec, OutputIntervalsAreBoundedByWhatOneJobMayStore) {
  // A 1e-4 s frame interval over 1.7 s is 17000 whole-mesh frames (GB in SQLite; API review).
  auto frames = parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30,
      "material": "he2019", "output": {"frame_interval_s": 1e-4}})"));
  EXPECT_TRUE(has_pointer(frames, "/output/frame_interval_s"));
  // 1.7 s / 1e-3 s = 1700 frames, under kMaxFrames = 5000.
  EXPECT_TRUE(parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30,
      "material": "he2019", "output": {"frame_interval_s": 1e-3, "sample_interval_s": 1e-5}})"))
                  .ok());
  // 100 s / 1e-5 s = 1e7 samples, over kMaxSamples = 1e6.
  auto samples = parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30,
      "material": "he2019", "end_time_s": 100, "output": {"sample_interval_s": 1e-5}})"));
  EXPECT_TRUE(has_pointer(samples, "/output/sample_interval_s"));
  // The defaults (0.02 s, 1e-3 s) pass at the longest end time: 5000 frames, 1e5 samples.
  EXPECT_TRUE(parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30,
      "material": "he2019", "end_time_s": 100})"))
                  .ok());
}

TEST(JsonBody, AKeyGivenTwiceInOneObjectIsRefused) {
  // {"beta_deg": 0, "beta_deg": 45} is refused: a parser that keeps the last runs at 45°.
  std::string err;
  EXPECT_FALSE(parse_json_body(R"({"scope": "UTC", "beta_deg": 0, "beta_deg": 45})", err));
  EXPECT_NE(err.find("\"beta_deg\" appears twice"), std::string::npos) << err;
  err.clear();
  EXPECT_FALSE(
      parse_json_body(R"({"colon": {"wall_thickness_mm": 2, "wall_thickness_mm": 3}})", err));
  EXPECT_NE(err.find("wall_thickness_mm"), std::string::npos) << err;
  // The error's pointer is the key's (not "", the whole body), inside arrays too.
  std::string pointer;
  EXPECT_FALSE(parse_json_body(R"({"scope": "UTC", "scope": "PDC"})", err, pointer));
  EXPECT_EQ(pointer, "/scope");
  EXPECT_FALSE(parse_json_body(
      R"({"colon": {"inner_diameter_mm": 50, "wall_thickness_mm": 2, "inner_diameter_mm": 40}})",
      err, pointer));
  EXPECT_EQ(pointer, "/colon/inner_diameter_mm");
  EXPECT_NE(err.find("(at /colon/inner_diameter_mm)"), std::string::npos) << err;
  EXPECT_FALSE(parse_json_body(
      R"({"motion": [{"t_s": 0}, 7, [1, {"a": 1}], {"t_s": 1, "velocity_mm_s": 0, "t_s": 2}]})",
      err, pointer));
  EXPECT_EQ(pointer, "/motion/3/t_s");
  EXPECT_FALSE(
      parse_json_body(R"({"a/b~c": {"x": [{}, {"k": 1, "k": 2}]}, "a/b~c": 0})", err, pointer));
  EXPECT_EQ(pointer, "/a~1b~0c/x/1/k");  // RFC 6901 escapes; the first duplicate found
  EXPECT_FALSE(parse_json_body("{", err, pointer));
  EXPECT_EQ(pointer, "");  // no key to point at
  // The same key in sibling or nested objects is not a duplicate.
  err.clear();
  EXPECT_TRUE(parse_json_body(R"({"a": {"t_s": 0}, "b": [{"t_s": 1}, {"t_s": 2}], "t_s": 3})", err))
      << err;
}

// nlohmann::json stops at a NUL byte outside a string, so `{...}\0garbage` would pass as
// `{...}`: any NUL byte is refused, with its offset; \u0000 is still a string character.
TEST(JsonBody, ANulByteIsRefusedWhereverItIs) {
  using namespace std::string_literals;
  for (const std::string& body :
       {R"({"scope": "UTC", "beta_deg": 0, "material": "he2019"})"s + '\0' + "garbage{{"s,
        R"({"scope": "UTC", "beta_deg": 0, "material": "he2019"})"s + '\0', "\0{}"s,
        R"({"scope": "U)"s + '\0' + R"(TC"})"s}) {
    std::string err;
    EXPECT_FALSE(parse_json_body(body, err)) << body.size();
    EXPECT_NE(err.find("NUL byte at byte " + std::to_string(body.find('\0'))), std::string::npos)
        << err;
  }
  std::string err;
  EXPECT_TRUE(parse_json_body(R"({"name": "a\u0000b"})", err)) << err;
}

// The duplicate-key check ran nlohmann's callback parser, which rescans the enclosing array at
// the end of each object: 200 000 `{}` (800 kB) took 8 s, 10^6 would take minutes. This body
// must parse (and a duplicate deep in it be found) in well under a second; there is no clock
// here, a regression shows as a test that runs for minutes.
TEST(JsonBody, ManySmallObjectsInOneArrayAreReadInOnePass) {
  std::string body = R"({"scope": "UTC", "zzz": [)";
  for (int i = 0; i < 1000000; ++i) body += i ? ",{}" : "{}";
  body += "]}";
  std::string err;
  const auto j = parse_json_body(body, err);
  ASSERT_TRUE(j) << err;
  EXPECT_EQ(j->at("zzz").size(), 1000000u);
  body.insert(body.size() - 2, R"(,{"a": 1, "b": {"a": 2}, "a": 3})");
  std::string pointer;
  EXPECT_FALSE(parse_json_body(body, err, pointer));
  EXPECT_NE(err.find("\"a\" appears twice"), std::string::npos) << err;
  EXPECT_EQ(pointer, "/zzz/1000000/a");
}

namespace {
std::vector<colonsim::jobs::FieldError> warnings_of(const std::string& body) {
  const auto r = parse_job_spec(json::parse(body));
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.errors.front().message);
  return colonsim::jobs::spec_warnings(r.spec);
}
std::string material_body(double c10, double c01) {
  return R"({"scope": "UTC", "beta_deg": 30, "material": {"model": "mooney-rivlin-3", "c10_pa": )" +
         std::to_string(c10) + R"(, "c01_pa": )" + std::to_string(c01) + R"(, "c11_pa": 219.1}})";
}
}  // namespace

// Plausible unit slips ran without a word (device review): the he2019 constants in kPa typed as
// Pa (6(C10+C01) = 260.7 Pa, above the 100 Pa refusal) and a push of 0.6 mm/s (m/s typed as
// mm/s) both "succeeded". They are accepted with a warning at the field's pointer.
TEST(SpecWarnings, KpaTypedAsPaWarnsAtC10UnderOneKilopascal) {
  const auto w = warnings_of(material_body(0.65201, 42.8));  // 6 (C10 + C01) = 260.7 Pa
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].pointer, "/material/c10_pa");
  EXPECT_NE(w[0].message.find("260.7 Pa"), std::string::npos) << w[0].message;
  EXPECT_NE(w[0].message.find("kPa"), std::string::npos) << w[0].message;
  EXPECT_EQ(warnings_of(material_body(0.0, 166.0)).size(), 1u);  // 996 Pa < 1000 Pa
  EXPECT_TRUE(warnings_of(material_body(0.0, 167.0)).empty());   // 1002 Pa
  EXPECT_TRUE(warnings_of(R"({"scope": "UTC", "beta_deg": 30, "material": "he2019"})").empty());
  // Under 100 Pa it stays a refusal ("looks like MPa").
  EXPECT_FALSE(parse_job_spec(json::parse(material_body(0.0, 16.0))).ok());
}

TEST(SpecWarnings, MotionAdvancingLessThanTenMillimetresWarnsAtMotion) {
  // 0.6 mm/s over the default 1.7 s: 1.02 mm.
  const auto w = warnings_of(
      R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "motion": [{"t_s": 0, "velocity_mm_s": 0.6}]})");
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].pointer, "/motion");
  EXPECT_NE(w[0].message.find("1.02 mm"), std::string::npos) << w[0].message;
  // The advance of a ramp down and back up, with the time before the first point and after the
  // last (scenario::motion_advance, which spec.cpp calls): by hand, the trapezoids of the
  // piecewise-linear profile, 4 mm/s · 0.2 s + (4 − 1) / 2 mm/s · 0.4 s + (−1 + 3) / 2 mm/s ·
  // 0.4 s + 3 mm/s · 0.5 s = 0.8 + 0.6 + 0.4 + 1.5 = 3.3 mm.
  const auto r =
      parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30, "material": "he2019",
      "end_time_s": 1.5, "motion": [{"t_s": 0.2, "velocity_mm_s": 4}, {"t_s": 0.6, "velocity_mm_s": -1},
      {"t_s": 1.0, "velocity_mm_s": 3}]})"));
  ASSERT_TRUE(r.ok());
  const auto ramp = colonsim::jobs::spec_warnings(r.spec);
  ASSERT_EQ(ramp.size(), 1u);
  EXPECT_NE(ramp[0].message.find("by 3.3 mm"), std::string::npos) << ramp[0].message;
  EXPECT_NEAR(colonsim::scenario::motion_advance(r.spec.motion, 1.5), 3.3e-3, 1e-15);
  // 10 mm/s over 0.99 s: 9.9 mm; over 1.01 s: 10.1 mm.
  EXPECT_EQ(
      warnings_of(R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "end_time_s": 0.99,
      "motion": [{"t_s": 0, "velocity_mm_s": 10}]})")
          .size(),
      1u);
  EXPECT_TRUE(
      warnings_of(R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "end_time_s": 1.01,
      "motion": [{"t_s": 0, "velocity_mm_s": 10}]})")
          .empty());
}

// GET /jobs/{id} echoed "material": "calibration:1" and "scope": "PDC": an archived spec was not
// self-contained (colonsim run --spec of it exits 2 for calibration:N). resolved_spec_to_json
// writes both as objects; parsing it again, without a resolver, gives the same JobSpec values
// and the same resolved JSON.
TEST(ResolvedSpec, RoundTripsWithoutTheCalibrationStore) {
  colonsim::MaterialSpec cal = *colonsim::jobs::material_preset("he2019");
  cal.name = "calibration:1";
  cal.c10_pa = 700.0;
  cal.c01_pa = 40000.0;
  cal.c11_pa = 200000.0;
  cal.effects = {"viscoelastic"};
  cal.prony_g = {0.2};
  cal.prony_tau_s = {0.5};
  const auto resolver = [&](const std::string& id) -> colonsim::jobs::CalibrationLookup {
    if (id == "1") return std::optional<colonsim::MaterialSpec>(cal);
    return std::nullopt;
  };
  const auto first = parse_job_spec(
      json::parse(
          R"({"scope": "PDC", "beta_deg": 30, "material": "calibration:1", "mesh": "coarse"})"),
      resolver);
  ASSERT_TRUE(first.ok()) << first.errors.front().message;
  const json resolved = colonsim::jobs::resolved_spec_to_json(first.spec);
  ASSERT_TRUE(resolved["material"].is_object()) << resolved.dump();
  ASSERT_TRUE(resolved["scope"].is_object()) << resolved.dump();
  EXPECT_EQ(resolved["scope"]["diameter_mm"], 11.1);
  EXPECT_EQ(resolved["material"]["c10_pa"], 700.0);
  const auto again = parse_job_spec(resolved);  // as colonsim run --spec reads it
  ASSERT_TRUE(again.ok()) << again.errors.front().pointer << ": " << again.errors.front().message;
  EXPECT_EQ(colonsim::jobs::resolved_spec_to_json(again.spec), resolved);
  const auto& a = first.spec;
  const auto& b = again.spec;
  EXPECT_EQ(b.material.c10_pa, a.material.c10_pa);
  EXPECT_EQ(b.material.c01_pa, a.material.c01_pa);
  EXPECT_EQ(b.material.c11_pa, a.material.c11_pa);
  EXPECT_EQ(b.material.density_kg_m3, a.material.density_kg_m3);
  EXPECT_EQ(b.material.effects, a.material.effects);
  EXPECT_EQ(b.material.prony_g, a.material.prony_g);
  EXPECT_EQ(b.material.prony_tau_s, a.material.prony_tau_s);
  EXPECT_EQ(b.scope.diameter_m, a.scope.diameter_m);
  EXPECT_EQ(b.scope.length_m, a.scope.length_m);
  EXPECT_EQ(b.scope.youngs_modulus_pa, a.scope.youngs_modulus_pa);
  EXPECT_EQ(b.scope.poisson_ratio, a.scope.poisson_ratio);
  EXPECT_EQ(b.scope.density_kg_m3, a.scope.density_kg_m3);
  // Every other field as spec_to_json writes it.
  json sa = colonsim::jobs::spec_to_json(a), sb = colonsim::jobs::spec_to_json(b);
  for (json* s : {&sa, &sb}) {
    s->erase("material");
    s->erase("scope");
  }
  EXPECT_EQ(sa, sb);
}
