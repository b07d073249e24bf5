// Guards on the selection (docs/calibration.md §3, "Plausibility and re-check"): a candidate
// on a bound or with an implausible artefact is rejected, the report states the error of the
// material the solver gets, flags a residual left structured, says when nothing was tried, and
// fits the shape effects on small data sets.
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "colonsim/calibration.hpp"
#include "unit/calibration/synthetic.hpp"

namespace cal = colonsim::calibration;
namespace syn = colonsim::calibration::synthetic;
using cal::Mode;

namespace {

/// he2019 uniaxial ramp 1 -> 1.6 (n points, no time) with `noise` × peak.
cal::TestData ramp(int n, double noise, uint64_t seed, const cal::Model& m = syn::he2019()) {
  syn::Rng rng(seed);
  syn::Protocol p;  // exactly n points, λ_i = 1 + 0.6 i/(n − 1), t_i = i
  for (int i = 1; i < n; ++i) {
    p.t_s.push_back(i);
    p.stretch.push_back(1.0 + 0.6 * i / (n - 1));
  }
  return syn::make_test("u", Mode::uniaxial, "", p, m, noise, rng, false);
}

/// Softening that no effect of the vocabulary describes: P × (1 − D), D = 0.35 (1 + tanh((λ −
/// 1.45)/0.05))/2 (up to 35 % above λ ≈ 1.45; the reviewer's damage_plateau case).
cal::TestData softened(uint64_t seed) {
  cal::TestData t = ramp(61, 0.0, seed);
  syn::Rng rng(seed);
  double pmax = 0;
  for (size_t i = 0; i < t.stretch.size(); ++i) {
    const double d = 0.35 * (1.0 + std::tanh((t.stretch[i] - 1.45) / 0.05)) / 2.0;
    t.stress_pa[i] *= 1.0 - d;
    pmax = std::max(pmax, std::abs(t.stress_pa[i]));
  }
  for (double& v : t.stress_pa) v += 0.02 * pmax * rng.normal();
  return t;
}

bool on_bad_bound(const cal::Param& p) {
  if (!p.at_bound) return false;
  const bool upper = std::abs(p.value - p.upper) < std::abs(p.value - p.lower);
  const bool mr3 = p.name == "c10_pa" || p.name == "c01_pa" || p.name == "c11_pa";
  return (mr3 && upper) || p.name == "slack_stretch" || (p.name == "series_modulus_pa" && !upper);
}

}  // namespace

// Checks: an undeclared softening is not accepted as compliance or slack whose parameters end on
// a bound or whose grips take an implausible share of the stretch; the report gives the error of
// the delivered material, and flags that the residual is still structured. (Old code: compliance
// accepted with C11 = 2.5 MPa on its bound, no flag.)
TEST(SelectionGuards, UndeclaredSofteningIsNotBlamedOnAnArtefact) {
  for (uint64_t seed : {1u, 2u, 3u}) {
    const cal::TestData t = softened(seed);
    auto r = cal::calibrate({t}, cal::Options{});
    ASSERT_TRUE(r) << r.error().message;
    const auto& rep = r.value();
    ASSERT_FALSE(rep.candidates.empty()) << "seed " << seed << ": no candidate was fitted";
    for (const auto& c : rep.candidates) {
      if (!c.accepted) continue;
      for (const auto& p : c.fit.params) {
        EXPECT_FALSE(on_bad_bound(p)) << "seed " << seed << ": accepted " << c.fit.effect
                                      << " with " << p.name << " = " << p.value << " on a bound";
      }
    }
    EXPECT_NE(rep.selected_effect, "compliance") << "seed " << seed;
    bool compliance_fitted = false;
    for (const auto& c : rep.candidates) {
      if (c.fit.effect == "compliance") {
        compliance_fitted = true;
        EXPECT_FALSE(c.accepted) << "seed " << seed << ": " << c.reason;
      }
    }
    EXPECT_TRUE(compliance_fitted) << "seed " << seed << ": compliance was not tried";
    // The delivered material's error is computed independently here: simulate() on the data.
    cal::Model m = rep.material;
    auto sim = cal::simulate(m, t);
    ASSERT_TRUE(sim);
    double sse = 0;
    for (size_t i = 0; i < t.stretch.size(); ++i) {
      sse += std::pow(sim.value()[i] - t.stress_pa[i], 2);
    }
    EXPECT_NEAR(rep.delivered_material_error_pa, std::sqrt(sse / t.stretch.size()),
                1e-9 * rep.delivered_material_error_pa);
    EXPECT_TRUE(rep.residual_unexplained) << "seed " << seed;
    EXPECT_TRUE(rep.selected_diagnostics.structured);
    EXPECT_FALSE(rep.warnings.empty());
  }
}

// Checks: the same softening answers "none", not slack: the slack fit lowers the AIC (λ0 ≈ 1.09)
// but leaves its residual structured beyond 3σ, and a correction stripped from the material must
// explain the residual; the report warns, flags the residual and delivers the base MR3. True
// slack and compliance stay selected (SyntheticSelection). (Old code: slack selected, delivered
// error 89–110 kPa against 20–22 kPa for the base.)
TEST(SelectionGuards, AnArtefactThatLeavesTheResidualStructuredIsRejected) {
  for (uint64_t seed : {1u, 2u, 3u}) {
    const cal::TestData t = softened(seed);
    auto r = cal::calibrate({t}, cal::Options{});
    ASSERT_TRUE(r) << r.error().message;
    const auto& rep = r.value();
    EXPECT_EQ(rep.selected_effect, "none") << "seed " << seed;
    EXPECT_TRUE(rep.residual_unexplained) << "seed " << seed;
    EXPECT_NEAR(rep.delivered_material_error_pa, rep.base.stats.rmse_pa,
                1e-9 * rep.base.stats.rmse_pa);
    bool slack_tried = false;
    for (const auto& c : rep.candidates) {
      if (c.fit.effect != "slack") continue;
      slack_tried = true;
      EXPECT_LT(c.delta_aic, -10.0) << "seed " << seed;  // the information criteria alone accept
      EXPECT_FALSE(c.accepted) << "seed " << seed << ": " << c.reason;
      EXPECT_NE(c.reason.find("residual is still structured"), std::string::npos) << c.reason;
    }
    EXPECT_TRUE(slack_tried) << "seed " << seed;
    bool warned = false;
    for (const auto& w : rep.warnings) {
      warned |= w.find("measurement correction that lowers the AIC") != std::string::npos;
    }
    EXPECT_TRUE(warned) << "seed " << seed;
  }
}

// Checks: on plain MR3 data with a white residual "auto" says that nothing was tried and why,
// and the residual is not flagged. (Old code: candidates empty, no reason field.)
TEST(SelectionGuards, NothingTriedIsSaidSo) {
  auto r = cal::calibrate({ramp(61, 0.02, 5)}, cal::Options{});
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r.value().selected_effect, "none");
  EXPECT_TRUE(r.value().candidates_tried.empty());
  EXPECT_NE(r.value().no_candidate_reason.find("not structured"), std::string::npos);
  EXPECT_FALSE(r.value().residual_unexplained);
  EXPECT_NEAR(r.value().delivered_material_error_pa, r.value().error_after_pa,
              1e-9 * r.value().error_after_pa);
}

// Checks: with fewer than 10 points (no power for the runs test) "auto" still fits the shape
// effects: strong stiffening is found, plain MR3 stays "none". (Old code: nothing nominated.)
TEST(SelectionGuards, SmallDataSetsStillTryTheShapeEffects) {
  cal::Model st = syn::he2019();
  st.effect = "strain_stiffening";
  st.k1_pa = 10e3;
  st.k2 = 3.0;
  auto r = cal::calibrate({ramp(9, 0.01, 7, st)}, cal::Options{});
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_FALSE(r.value().candidates_tried.empty());
  EXPECT_EQ(r.value().selected_effect, "strain_stiffening");
  for (uint64_t seed = 3000; seed < 3010; ++seed) {
    auto p = cal::calibrate({ramp(8, 0.02, seed)}, cal::Options{});
    ASSERT_TRUE(p) << p.error().message;
    EXPECT_FALSE(p.value().candidates_tried.empty());
    EXPECT_EQ(p.value().selected_effect, "none") << "seed " << seed;
  }
}

// Checks: with as many points as parameters the message says so (old: "fewer data points").
TEST(SelectionGuards, AsManyPointsAsParametersMessage) {
  auto f = cal::fit_model({ramp(5, 0.01, 1)}, "strain_stiffening", cal::Options{});
  ASSERT_FALSE(f);
  EXPECT_NE(f.error().message.find("5 data points for 5 parameters"), std::string::npos)
      << f.error().message;
}

// Checks: the engine refuses what no tension test can be (constant stretch, stretch never above
// 1, no positive stress) and an orientation outside the vocabulary. (Old code: fitted them.)
TEST(SelectionGuards, ImpossibleDataAreRefused) {
  cal::TestData t = ramp(13, 0.0, 1);
  auto expect_invalid = [](const cal::TestData& x, const std::string& text) {
    auto r = cal::calibrate({x}, cal::Options{});
    ASSERT_FALSE(r) << text;
    EXPECT_EQ(r.error().code, "invalid_model");
    EXPECT_NE(r.error().message.find(text), std::string::npos) << r.error().message;
  };
  cal::TestData zero = t;
  for (double& v : zero.stress_pa) v = 0.0;
  expect_invalid(zero, "nowhere positive");
  cal::TestData neg = t;
  for (double& v : neg.stress_pa) v = -v;
  expect_invalid(neg, "nowhere positive");
  cal::TestData strain = t;
  for (double& v : strain.stretch) v -= 0.99;
  expect_invalid(strain, "never above 1");
  cal::TestData flat = t;
  for (double& v : flat.stretch) v = 1.2;
  expect_invalid(flat, "constant");
  cal::TestData lab = t;
  lab.orientation = "transverse";
  expect_invalid(lab, "orientation");
}

// Checks: the fibre axis comes from the vocabulary; an unknown label gives no axis (the solver
// then refuses it) instead of silently "axial". (Old code: substring "circ", else axial.)
TEST(SelectionGuards, FibreAxisFromVocabulary) {
  EXPECT_EQ(cal::orientation_axis("Longitudinal").value_or("?"), "axial");
  EXPECT_EQ(cal::orientation_axis("axial").value_or("?"), "axial");
  EXPECT_EQ(cal::orientation_axis("hoop").value_or("?"), "circumferential");
  EXPECT_EQ(cal::orientation_axis("circumferential").value_or("?"), "circumferential");
  for (const char* bad : {"transverse", "90deg", "C", "quer", "circ"}) {
    EXPECT_FALSE(cal::orientation_axis(bad)) << bad;
    cal::Model m;
    m.effect = "anisotropy";
    m.fibre_orientation = bad;
    EXPECT_EQ(cal::to_material_spec(m, "x").fibre_axis, "") << bad;
  }
  cal::Model m;
  m.effect = "anisotropy";
  m.fibre_orientation = "hoop";
  EXPECT_EQ(cal::to_material_spec(m, "x").fibre_axis, "circumferential");
}

// Checks: a base fit pinned on its MR3 bounds (he2019 × 3, so C01 ≈ 128 kPa, against the
// paper's 60 kPa, with widen_bounds: false) makes the report say so and accept no
// candidate, since candidates get no more MR3 room than the base. Stresses 10⁶ too large (Pa
// data declared as MPa, 9 GPa) are refused outright as outside the physical range. (Old code:
// slack accepted with λ0 ≈ 1 on ×10⁴ wider bounds, no warning.)
TEST(SelectionGuards, BaseOnItsBoundsWarnsAndAcceptsNothing) {
  cal::TestData t = ramp(13, 0.01, 7);
  cal::TestData mega = t;
  for (double& v : mega.stress_pa) v *= 1e6;
  auto refused = cal::calibrate({mega}, cal::Options{});
  ASSERT_FALSE(refused);
  EXPECT_NE(refused.error().message.find("physical_range"), std::string::npos);
  for (double& v : t.stress_pa) v *= 3.0;
  cal::Options o;
  o.widen_bounds = false;
  o.auto_effects = false;
  o.effects = {"strain_stiffening", "slack", "compliance", "offset"};
  auto r = cal::calibrate({t}, o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_DOUBLE_EQ(r.value().mr3_bounds.at("c01_pa").upper, 0.06e6);
  const auto& rep = r.value();
  bool warned = false;
  for (const auto& w : rep.warnings) warned |= w.find("ends on its bounds") != std::string::npos;
  EXPECT_TRUE(warned);
  EXPECT_EQ(rep.selected_effect, "none");
  ASSERT_FALSE(rep.candidates.empty()) << "no candidate was fitted";
  for (const auto& c : rep.candidates) {
    EXPECT_FALSE(c.accepted) << c.fit.effect << ": " << c.reason;
    for (size_t j = 0; j < 3; ++j) {
      EXPECT_EQ(c.fit.params[j].upper, rep.mr3_bounds.at(c.fit.params[j].name).upper)
          << c.fit.effect << " " << c.fit.params[j].name;
    }
  }
}

// Checks: slack that takes more than 60 % of a test's measured extension is rejected with the
// reason, like the grips' 60 % rule. Data: true slack λ0 = 1.6 with a second test to λ 1.9 (the
// slack is 67 % of its extension). (Old code: accepted.)
TEST(SelectionGuards, SlackTakingMostOfATestsExtensionIsRejected) {
  cal::Model m = syn::he2019();
  m.effect = "slack";
  m.slack_stretch = 1.6;
  syn::Rng rng(5);
  syn::Protocol a, b;
  a.ramp(3.0, 0.05, 0.2);
  b.ramp(1.9, 0.02, 0.2);
  cal::Options o;
  o.auto_effects = false;
  o.effects = {"slack"};
  auto r = cal::calibrate({syn::make_test("long", Mode::uniaxial, "", a, m, 0.01, rng, false),
                           syn::make_test("short", Mode::uniaxial, "", b, m, 0.01, rng, false)},
                          o);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_EQ(r.value().candidates.size(), 1u);
  const auto& c = r.value().candidates.front();
  EXPECT_GT(c.fit.model.slack_stretch - 1.0, 0.6 * 0.9);
  EXPECT_FALSE(c.accepted) << c.reason;
  EXPECT_NE(c.reason.find("implausible artefact: the slack"), std::string::npos) << c.reason;
  EXPECT_NE(c.reason.find("'short'"), std::string::npos) << c.reason;
}

// Checks: compliance whose grips take more than 60 % of a test's measured extension at its peak
// is rejected with that reason alone (rule 5), although K is off its lower bound K_ref and the
// information criteria accept it. Data: he2019 behind grips of K = 0.3 MPa, uniaxial to λ 2.0
// and equibiaxial to 1.3 (the grips take ≈ 62 % and 69 %). The share is recomputed here from
// predict(): λ + P(λ)/K = λ_meas by bisection. (No test reached this rule before.)
TEST(SelectionGuards, GripsTakingMostOfATestsExtensionAreRejected) {
  cal::Model m = syn::he2019();
  m.effect = "compliance";
  m.series_modulus_pa = 0.3e6;
  syn::Rng rng(5);
  syn::Protocol a, b;
  a.ramp(2.0, 0.05, 0.2);
  b.ramp(1.3, 0.02, 0.2);
  cal::Options o;
  o.auto_effects = false;
  o.effects = {"compliance"};
  const std::vector<cal::TestData> tests = {
      syn::make_test("uni", Mode::uniaxial, "", a, m, 0.01, rng, false),
      syn::make_test("biax", Mode::equibiaxial, "", b, m, 0.01, rng, false)};
  auto r = cal::calibrate(tests, o);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_EQ(r.value().candidates.size(), 1u);
  const auto& c = r.value().candidates.front();
  EXPECT_LT(c.delta_aic, -10.0);
  EXPECT_LT(c.delta_bic, 0.0);
  for (const auto& p : c.fit.params) EXPECT_FALSE(on_bad_bound(p)) << p.name;
  EXPECT_FALSE(c.accepted) << c.reason;
  EXPECT_EQ(r.value().selected_effect, "none");
  EXPECT_NE(c.reason.find("implausible artefact: the grips would take"), std::string::npos)
      << c.reason;
  EXPECT_NE(c.reason.find("'biax'"), std::string::npos) << c.reason;
  EXPECT_EQ(c.reason.find("bound"), std::string::npos) << c.reason;
  EXPECT_EQ(c.reason.find("still structured"), std::string::npos) << c.reason;
  // The largest share, independently: the true stretch of the equibiaxial peak.
  cal::Model mat = c.fit.model;
  mat.effect = "none";
  const double k = c.fit.model.series_modulus_pa, lm = 1.3;
  double lo = 1.0, hi = lm;
  for (int it = 0; it < 60; ++it) {
    const double l = 0.5 * (lo + hi);
    auto p = cal::predict(mat, {Mode::equibiaxial, {}, {l}, ""});
    ASSERT_TRUE(p);
    (l + p.value()[0] / k < lm ? lo : hi) = l;
  }
  EXPECT_GT((lm - lo) / (lm - 1.0), 0.65);
}

// Checks: Mullins ending on its floor r = 1.01 is rejected like the other validity edges (K on
// K_ref, Gent jm on its floor). Data: QLV hysteresis (g 0.3, 0.2; τ 2, 30 s) in one slow cycle
// without a time column, so viscoelastic cannot be fitted; Mullins mimics the load–unload gap at
// its extreme softening. True Mullins (r 1.5, 3) ends at r = 1.49–3.17 (SyntheticSelection).
// (Old code: mullins selected, r = 1.01, and delivered to the solver.)
TEST(SelectionGuards, MullinsEndingOnItsRFloorIsRejected) {
  cal::Model m = syn::he2019();
  m.effect = "viscoelastic";
  m.prony_g = {0.3, 0.2};
  m.prony_tau_s = {2.0, 30.0};
  syn::Rng rng(21);
  syn::Protocol p;
  p.ramp(1.5, 0.01, 1.0).ramp(1.0, 0.01, 1.0);
  auto r = cal::calibrate({syn::make_test("cycle", Mode::uniaxial, "", p, m, 0.01, rng, false)},
                          cal::Options{});
  ASSERT_TRUE(r) << r.error().message;
  const auto& rep = r.value();
  EXPECT_EQ(rep.selected_effect, "none");  // a rate effect without time is not in reach
  EXPECT_NE(rep.material.effect, "mullins");
  bool mullins = false;
  for (const auto& c : rep.candidates) {
    if (c.fit.effect != "mullins") continue;
    mullins = true;
    EXPECT_LT(c.delta_aic, -10.0);
    EXPECT_NEAR(c.fit.model.mullins_r, 1.01, 1e-6);
    EXPECT_FALSE(c.accepted) << c.reason;
    EXPECT_NE(c.reason.find("mullins_r ended on its lower bound 1.01"), std::string::npos)
        << c.reason;
  }
  EXPECT_TRUE(mullins);
}

// Checks: viscoelastic ending on its edge g_total = g1 + g2 = 0.98 is rejected like the other
// validity edges (the long-term fraction 1 − Σg is at its 2 % floor; the fit wanted less). Data:
// QLV relaxing by 99.5 % (g 0.6, 0.395; τ 2, 30 s), ramp and hold. A g_total bound set by the
// user is exempt, on its edge or off it. (Old code: viscoelastic accepted on the edge.)
TEST(SelectionGuards, ViscoelasticEndingOnItsGTotalEdgeIsRejected) {
  cal::Model m = syn::he2019();
  m.effect = "viscoelastic";
  m.prony_g = {0.6, 0.395};
  m.prony_tau_s = {2.0, 30.0};
  syn::Rng rng(23);
  syn::Protocol p;
  p.ramp(1.5, 0.1, 0.2).hold(150, 1.0);
  const std::vector<cal::TestData> tests = {
      syn::make_test("relax", Mode::uniaxial, "", p, m, 0.01, rng)};
  for (const double user_edge : {0.0, 0.98, 0.999}) {
    cal::Options o;
    o.auto_effects = false;
    o.effects = {"viscoelastic"};
    if (user_edge > 0) o.bounds["g_total"] = {0.0, user_edge};
    auto r = cal::calibrate(tests, o);
    ASSERT_TRUE(r) << r.error().message;
    const auto& rep = r.value();
    ASSERT_EQ(rep.candidates.size(), 1u);
    const auto& c = rep.candidates[0];
    const double g = c.fit.model.prony_g[0] + c.fit.model.prony_g[1];
    std::printf("user edge %g: g_total %.6f, ΔAIC %.1f, %s\n", user_edge, g, c.delta_aic,
                c.reason.c_str());
    if (user_edge < 0.99) {
      EXPECT_NEAR(g, 0.98, 1e-6);
    } else {
      EXPECT_GT(g, 0.985);  // off the edge, towards the truth 0.995
      EXPECT_LT(g, 0.999 - 1e-4);
    }
    EXPECT_LT(c.delta_aic, -10.0);
    const bool rejected = user_edge == 0.0;
    EXPECT_EQ(c.accepted, !rejected) << c.reason;
    EXPECT_EQ(c.reason.find("g_total = g1 + g2 ended on its upper bound 0.98") != std::string::npos,
              rejected)
        << c.reason;
    EXPECT_EQ(rep.selected_effect, rejected ? "none" : "viscoelastic");
  }
}

// Checks: with held_out: false the reason says so (old code: "no held-out error (one test)" on
// two tests), and a test that barely stretches (λ_max < 1.01) draws a warning (old code: none).
TEST(SelectionGuards, HeldOutOffIsNamedAndATinyStretchIsFlagged) {
  cal::Model m = syn::he2019();
  m.effect = "strain_stiffening";
  m.k1_pa = 5e3;
  m.k2 = 3.0;
  syn::Rng rng(3);
  syn::Protocol a, b;
  a.ramp(1.7, 0.05, 0.2);
  b.ramp(1.6, 0.05, 0.2);
  cal::Options o;
  o.held_out = false;
  o.auto_effects = false;
  o.effects = {"strain_stiffening"};
  auto r = cal::calibrate({syn::make_test("a", Mode::uniaxial, "", a, m, 0.01, rng, false),
                           syn::make_test("b", Mode::uniaxial, "", b, m, 0.01, rng, false)},
                          o);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_FALSE(r.value().candidates.empty());
  const auto& c = r.value().candidates.front();
  EXPECT_TRUE(c.accepted) << c.reason;
  EXPECT_NE(c.reason.find("held_out: false"), std::string::npos) << c.reason;
  EXPECT_EQ(c.reason.find("one test"), std::string::npos) << c.reason;
  bool tiny = false;
  for (const auto& w : r.value().warnings) tiny |= w.find("barely stretches") != std::string::npos;
  EXPECT_FALSE(tiny);

  syn::Protocol small;
  small.ramp(1.008, 0.0005, 0.2);
  auto s = cal::calibrate(
      {syn::make_test("tiny", Mode::uniaxial, "", small, syn::he2019(), 0.01, rng, false)}, o);
  ASSERT_TRUE(s) << s.error().message;
  for (const auto& w : s.value().warnings) tiny |= w.find("barely stretches") != std::string::npos;
  EXPECT_TRUE(tiny);
}
