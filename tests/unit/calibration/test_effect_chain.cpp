// Effects that combine (docs/calibration.md, "Forward selection"): after the first effect is
// accepted the new residual is diagnosed and each remaining candidate is tried on top, with the
// same guards, until nothing passes. The report lists the chain and the error after each step.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "colonsim/calibration.hpp"
#include "colonsim/jobs/calibration_io.hpp"
#include "colonsim/jobs/calibration_jobs.hpp"
#include "colonsim/jobs/spec.hpp"
#include "colonsim/material_effects.hpp"
#include "unit/calibration/synthetic.hpp"

namespace cal = colonsim::calibration;
namespace syn = colonsim::calibration::synthetic;
using cal::Mode;

namespace {

double peak(const std::vector<cal::TestData>& tests) {
  double p = 0;
  for (const auto& t : tests) {
    for (double v : t.stress_pa) p = std::max(p, std::abs(v));
  }
  return p;
}

/// Load and unload to λ 1.5 at 0.01, 0.1 and 1 /s (30 steps per ramp) of model `m`, with relative
/// noise `noise` drawn from seed `seed`.
std::vector<cal::TestData> three_rate_tests(const cal::Model& m, double noise, unsigned seed) {
  syn::Rng rng(seed);
  std::vector<cal::TestData> tests;
  for (double rate : {0.01, 0.1, 1.0}) {
    syn::Protocol p;
    const double dt = 0.5 / rate / 30.0;
    p.ramp(1.5, rate, dt).ramp(1.0, rate, dt);
    tests.push_back(
        syn::make_test("rate " + std::to_string(rate), Mode::uniaxial, "", p, m, noise, rng));
  }
  return tests;
}

}  // namespace

// Checks: three uniaxial load-unload cycles at rates 0.01, 0.1 and 1 /s of a material with both
// viscoelasticity (QLV, g 0.3 / 0.2, τ 2 / 40 s) and Demiray strain stiffening (k1 50 kPa,
// k2 10), 0.5 % noise: the chain names both effects, the error after is within 1.5× the noise, and
// the error after each step falls. (Old code: viscoelastic alone, error after 3× the noise.)
TEST(EffectChain, TwoEffectsAreBothSelected) {
  cal::Model m = syn::he2019();
  m.effect = "viscoelastic";
  m.more_effects = {"strain_stiffening"};
  m.prony_g = {0.3, 0.2};
  m.prony_tau_s = {2.0, 40.0};
  m.k1_pa = 50e3;
  m.k2 = 10.0;
  const double noise = 0.005;
  const std::vector<cal::TestData> tests = three_rate_tests(m, noise, 21);
  auto r = cal::calibrate(tests, cal::Options{});
  ASSERT_TRUE(r) << r.error().message;
  const auto& rep = r.value();
  for (const auto& c : rep.candidates) {
    std::printf("%-32s %s RMSE %.4g Pa: %s\n", c.fit.effect.c_str(),
                c.accepted ? "accepted" : "rejected", c.fit.stats.rmse_pa, c.reason.c_str());
  }
  std::printf("noise estimate %.4g Pa, error after %.4g Pa\n", rep.noise_estimate_pa,
              rep.error_after_pa);
  ASSERT_EQ(rep.selected_effects.size(), 2u) << rep.selected_effect;
  EXPECT_EQ(rep.selected_effect, rep.selected_effects[0]);
  const bool both =
      (rep.selected_effects[0] == "viscoelastic" &&
       rep.selected_effects[1] == "strain_stiffening") ||
      (rep.selected_effects[1] == "viscoelastic" && rep.selected_effects[0] == "strain_stiffening");
  EXPECT_TRUE(both) << rep.selected_effects[0] << " + " << rep.selected_effects[1];
  ASSERT_EQ(rep.steps.size(), 2u);
  EXPECT_LT(rep.steps[1].error_after_pa, rep.steps[0].error_after_pa);
  EXPECT_DOUBLE_EQ(rep.steps[1].error_after_pa, rep.error_after_pa);
  // Noise: 1 % of each test's own peak; the largest is the bound used here.
  const double sigma = noise * peak(tests);
  EXPECT_LT(rep.error_after_pa, 1.5 * sigma) << "noise " << sigma;
  EXPECT_FALSE(rep.residual_unexplained);
  // The delivered material carries both effects.
  EXPECT_TRUE(cal::has_effect(rep.material, "viscoelastic"));
  EXPECT_TRUE(cal::has_effect(rep.material, "strain_stiffening"));
  EXPECT_NEAR(rep.delivered_material_error_pa, rep.error_after_pa, 1e-9 * rep.error_after_pa);
}

// Checks: on data of one effect the chain stops after it (the second step's candidates are
// rejected or not tried) and `selected_effects` has that effect alone.
TEST(EffectChain, OneEffectStopsTheChain) {
  cal::Model m = syn::he2019();
  m.effect = "strain_stiffening";
  m.k1_pa = 20e3;
  m.k2 = 3.0;
  syn::Rng rng(5);
  syn::Protocol p;
  p.ramp(1.6, 0.05, 0.2);
  auto r = cal::calibrate({syn::make_test("u", Mode::uniaxial, "", p, m, 0.01, rng, false)},
                          cal::Options{});
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_EQ(r.value().selected_effects.size(), 1u);
  EXPECT_EQ(r.value().selected_effects[0], "strain_stiffening");
  ASSERT_EQ(r.value().steps.size(), 1u);
}

// Checks: the combined model's stress is the composition the docs state: the Mullins factor on
// the stiffened elastic stress, then the QLV convolution; with the second effect's parameters
// neutral it reduces to the first effect alone.
TEST(EffectChain, CombinedModelReducesToEachEffect) {
  cal::TestData t;
  t.mode = Mode::uniaxial;
  t.has_time = true;
  for (int i = 0; i <= 40; ++i) {
    t.t_s.push_back(0.1 * i);
    t.stretch.push_back(i <= 20 ? 1.0 + 0.025 * i : 1.5 - 0.025 * (i - 20));
  }
  t.stress_pa.assign(t.stretch.size(), 0.0);
  cal::Model v = syn::he2019();
  v.effect = "viscoelastic";
  v.prony_g = {0.3};
  v.prony_tau_s = {1.0};
  cal::Model vs = v;
  vs.more_effects = {"strain_stiffening"};
  vs.k1_pa = 0.0;
  vs.k2 = 2.0;
  auto a = cal::simulate(v, t), b = cal::simulate(vs, t);
  ASSERT_TRUE(a && b);
  for (size_t i = 0; i < t.stretch.size(); ++i) EXPECT_DOUBLE_EQ(a.value()[i], b.value()[i]);
  cal::Model mv = syn::he2019();
  mv.effect = "mullins";
  mv.more_effects = {"viscoelastic"};
  mv.mullins_r = 2.0;
  mv.mullins_m_pa = 5e3;
  mv.prony_g = {0.0};
  mv.prony_tau_s = {1.0};
  cal::Model mo = mv;
  mo.more_effects.clear();
  auto c = cal::simulate(mv, t), d = cal::simulate(mo, t);
  ASSERT_TRUE(c && d);
  for (size_t i = 0; i < t.stretch.size(); ++i) EXPECT_NEAR(c.value()[i], d.value()[i], 1e-9);
  // With g > 0 the chain differs from Mullins alone (the QLV acts on η Pe).
  mv.prony_g = {0.3};
  auto e = cal::simulate(mv, t);
  ASSERT_TRUE(e);
  EXPECT_GT(std::abs(e.value()[20] - d.value()[20]), 1.0);
}

// Checks: a chained material reaches the job side as the list of its effects in order, with
// every effect's fields; reads back from the report's JSON as the same chain; is a material the
// API takes for "calibration:<id>" (calibration_material_refusal is empty, the job spec's
// material holds the chain and round-trips through the spec JSON that colonsim run and the Slurm
// executor read); and the shell's effect material has both effects.
TEST(EffectChain, ChainedMaterialRoundTripsAndReachesTheShell) {
  cal::Model m = syn::he2019();
  m.effect = "viscoelastic";
  m.more_effects = {"strain_stiffening", "offset"};
  m.prony_g = {0.3};
  m.prony_tau_s = {2.0};
  m.k1_pa = 5e3;
  m.k2 = 2.0;
  m.offset_pa = 100.0;
  const auto spec = cal::to_material_spec(m, "x");
  EXPECT_EQ(spec.effects, (std::vector<std::string>{"viscoelastic", "strain_stiffening"}));
  EXPECT_EQ(colonsim::effect_chain_name(spec.effects), "viscoelastic+strain_stiffening");
  EXPECT_DOUBLE_EQ(spec.k1_pa, 5e3);
  ASSERT_EQ(spec.prony_g.size(), 1u);
  auto shell = colonsim::effect_material_from_spec(spec);
  ASSERT_TRUE(shell) << shell.error().message;
  EXPECT_EQ(shell.value().effects,
            (std::vector<colonsim::MaterialEffect>{colonsim::MaterialEffect::kViscoelastic,
                                                   colonsim::MaterialEffect::kStrainStiffening}));
  cal::Report rep;
  rep.material = cal::without_measurement(m);
  rep.model = m;
  const auto j = colonsim::jobs::report_to_json(rep, {});
  EXPECT_EQ(j["material"]["effect"], "viscoelastic+strain_stiffening") << j["material"].dump();
  EXPECT_EQ(j["material"]["effects"], nlohmann::json({"viscoelastic", "strain_stiffening"}));
  auto back = colonsim::jobs::model_from_report(j);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back.value().effect, "viscoelastic");
  ASSERT_EQ(back.value().more_effects.size(), 1u);
  EXPECT_EQ(back.value().more_effects[0], "strain_stiffening");
  EXPECT_DOUBLE_EQ(back.value().k2, 2.0);
  // The API's path for "calibration:7": the report's material is usable, and the job spec holds
  // the chain; its spec JSON reads back as the same material.
  EXPECT_EQ(colonsim::jobs::calibration_material_refusal(j, nullptr, "7"), "") << j.dump();
  const auto resolver = [&j](const std::string& id) {
    colonsim::jobs::CalibrationLookup l;
    l.material = colonsim::jobs::material_from_report(j, "calibration:" + id);
    return l;
  };
  const auto job = colonsim::jobs::parse_job_spec(
      nlohmann::json{{"scope", "UTC"}, {"beta_deg", 0}, {"material", "calibration:7"}}, resolver);
  ASSERT_TRUE(job.ok()) << job.errors.front().message;
  const colonsim::MaterialSpec& jm = job.spec.material;
  EXPECT_EQ(jm.effects, spec.effects);
  EXPECT_EQ(jm.prony_tau_s, spec.prony_tau_s);
  EXPECT_EQ(jm.k2, spec.k2);
  const auto again =
      colonsim::jobs::parse_job_spec(colonsim::jobs::resolved_spec_to_json(job.spec));
  ASSERT_TRUE(again.ok()) << again.errors.front().pointer << " " << again.errors.front().message;
  EXPECT_EQ(again.spec.material.effects, spec.effects);
  EXPECT_EQ(again.spec.material.k1_pa, spec.k1_pa);
  EXPECT_EQ(again.spec.material.prony_g, spec.prony_g);
  // A report whose "effects" list contradicts its "effect" name is refused, not guessed at.
  auto contradict = j;
  contradict["material"]["effects"] = {"strain_stiffening", "viscoelastic"};
  EXPECT_FALSE(colonsim::jobs::model_from_report(contradict));
}

// Checks: a chain whose first effect has a variant keeps it when the next effect is added. Three
// uniaxial load-unload cycles (0.01, 0.1, 1 /s) of he2019 with Gent stiffening (k1 20 kPa,
// jm 0.65: the curve turns up sharply towards λ 1.5, I1 − 3 = 0.58, which MR3 cannot follow, so
// stiffening is the first step) and a weaker QLV (g 0.06 / 0.04, τ 2 / 40 s, the second step),
// 0.5 % noise. The first step chooses the Gent form; the chain strain_stiffening + viscoelastic
// is refitted with it (old code: refitted as the exponential form, reported as `exponential`),
// so the delivered material is Gent, the report says so, and the error after is within 1.5× the
// noise.
TEST(EffectChain, ChainKeepsTheFirstEffectsVariant) {
  cal::Model m = syn::he2019();
  m.effect = "strain_stiffening";
  m.more_effects = {"viscoelastic"};
  m.k1_pa = 20e3;
  m.jm = 0.65;
  m.prony_g = {0.06, 0.04};
  m.prony_tau_s = {2.0, 40.0};
  const double noise = 0.005;
  const std::vector<cal::TestData> tests = three_rate_tests(m, noise, 33);
  cal::Options o;
  o.bootstrap_resamples = 0;
  auto r = cal::calibrate(tests, o);
  ASSERT_TRUE(r) << r.error().message;
  const auto& rep = r.value();
  for (const auto& c : rep.candidates) {
    std::printf("%-32s %s jm %.4g k2 %.4g RMSE %.4g Pa: %s\n", c.fit.effect.c_str(),
                c.accepted ? "accepted" : "rejected", c.fit.model.jm, c.fit.model.k2,
                c.fit.stats.rmse_pa, c.reason.c_str());
  }
  ASSERT_EQ(rep.selected_effects, (std::vector<std::string>{"strain_stiffening", "viscoelastic"}));
  // The first step's accepted stiffening is the Gent form.
  const cal::Candidate* first = nullptr;
  for (const auto& c : rep.candidates) {
    if (c.fit.effect == "strain_stiffening" && c.accepted) first = &c;
  }
  ASSERT_NE(first, nullptr);
  EXPECT_GT(first->fit.model.jm, 0.0);
  EXPECT_GT(rep.material.jm, 0.0);
  EXPECT_NEAR(rep.material.jm, m.jm, 0.05 * m.jm);
  EXPECT_LT(rep.error_after_pa, 1.5 * noise * peak(tests));
  const auto j = colonsim::jobs::report_to_json(rep, tests);
  EXPECT_EQ(j["material"]["stiffening_form"], "gent") << j["material"].dump();
  EXPECT_TRUE(j["material"].contains("jm")) << j["material"].dump();
}

// Checks: every fit in the report says which parameter each row and column of its correlation
// matrix is (`param_names`, the fit's order: the MR3 constants, then each effect's), not the
// alphabetical key order of `params`; on one uniaxial curve the C10–C01 entry found by name is the
// strong negative correlation of docs/calibration.md §4.3, and C11 with itself is 1.
TEST(EffectChain, CorrelationMatrixNamesItsRowsAndColumns) {
  cal::Model m = syn::he2019();
  m.effect = "viscoelastic";
  m.prony_g = {0.3, 0.2};
  m.prony_tau_s = {2.0, 40.0};
  syn::Rng rng(8);
  syn::Protocol p;
  p.ramp(1.5, 0.05, 0.5).ramp(1.0, 0.05, 0.5);
  std::vector<cal::TestData> tests = {
      syn::make_test("cycle", Mode::uniaxial, "", p, m, 0.005, rng)};
  cal::Options o;
  o.auto_effects = false;
  o.effects = {"viscoelastic"};
  o.bootstrap_resamples = 0;
  auto r = cal::calibrate(tests, o);
  ASSERT_TRUE(r) << r.error().message;
  const auto j = colonsim::jobs::report_to_json(r.value(), tests);
  std::vector<nlohmann::json> fits = {j["base"]};
  for (const auto& c : j["candidates"]) fits.push_back(c);
  ASSERT_GE(fits.size(), 2u);
  for (const auto& f : fits) {
    ASSERT_TRUE(f.contains("param_names")) << f.dump();
    const auto names = f["param_names"].get<std::vector<std::string>>();
    ASSERT_EQ(names.size(), f["correlation"].size());
    ASSERT_EQ(names.size(), f["params"].size());
    for (const auto& n : names) EXPECT_TRUE(f["params"].contains(n)) << n;
    ASSERT_GE(names.size(), 3u);
    EXPECT_EQ(names[0], "c10_pa");  // the fit's order, not the keys' ("c01_pa" sorts first)
    EXPECT_EQ(names[1], "c01_pa");
    EXPECT_EQ(names[2], "c11_pa");
  }
  const auto& v = fits[1];
  const auto names = v["param_names"].get<std::vector<std::string>>();
  EXPECT_EQ(names, (std::vector<std::string>{"c10_pa", "c01_pa", "c11_pa", "g1", "tau1_s", "g2",
                                             "tau2_s"}));
  const auto at = [&](const std::string& a, const std::string& b) {
    const auto ia = std::find(names.begin(), names.end(), a) - names.begin();
    const auto ib = std::find(names.begin(), names.end(), b) - names.begin();
    return v["correlation"][ia][ib];
  };
  EXPECT_DOUBLE_EQ(at("c11_pa", "c11_pa").get<double>(), 1.0);
  ASSERT_TRUE(fits[0]["correlation"][0][1].is_number());
  EXPECT_LT(fits[0]["correlation"][0][1].get<double>(), -0.9);  // C10–C01 on one uniaxial curve
}

// Checks: a calibration on a base other than MR3 that selects an effect says, in a named
// warning, that the shell cannot run its material, and the job side refuses it with the reason
// (the shell's effect materials build on the MR3 membrane, docs/calibration.md §7); the same
// data on the MR3 base give a material a job takes.
TEST(EffectChain, EffectsOnAnotherBaseAreRefusedWithTheReason) {
  cal::Model m = syn::he2019();
  m.effect = "viscoelastic";
  m.prony_g = {0.4};
  m.prony_tau_s = {5.0};
  syn::Rng rng(12);
  std::vector<cal::TestData> tests;
  for (double rate : {0.02, 0.2}) {
    syn::Protocol p;
    const double dt = 0.5 / rate / 30.0;
    p.ramp(1.5, rate, dt).ramp(1.0, rate, dt);
    tests.push_back(
        syn::make_test("rate " + std::to_string(rate), Mode::uniaxial, "", p, m, 0.005, rng));
  }
  for (const std::string base : {"yeoh-3", "mooney-rivlin-3"}) {
    cal::Options o;
    o.base_model = base;
    o.auto_effects = false;
    o.effects = {"viscoelastic"};
    o.bootstrap_resamples = 0;
    auto r = cal::calibrate(tests, o);
    ASSERT_TRUE(r) << r.error().message;
    ASSERT_EQ(r.value().selected_effect, "viscoelastic") << base;
    bool warned = false;
    for (const auto& w : r.value().warnings) warned |= w.rfind("shell_material:", 0) == 0;
    const auto j = colonsim::jobs::report_to_json(r.value(), tests);
    const std::string refusal = colonsim::jobs::calibration_material_refusal(j, nullptr, "3");
    if (base == "mooney-rivlin-3") {
      EXPECT_FALSE(warned);
      EXPECT_EQ(refusal, "");
    } else {
      EXPECT_TRUE(warned) << base;
      EXPECT_NE(refusal.find("mooney-rivlin-3 base only"), std::string::npos) << refusal;
      EXPECT_NE(refusal.find("not on " + base), std::string::npos) << refusal;
    }
  }
}
