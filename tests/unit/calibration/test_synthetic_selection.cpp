// Synthetic homogeneous tests on the he2019 wall, one per effect plus noise: the calibration
// must name the effect that generated the data, and "none" for a clean set. Noise (1–3 % of the
// peak stress), rates, modes and protocols vary from case to case.
#include <cstdio>
#include <cstdlib>
#include <functional>

#include <gtest/gtest.h>

#include "colonsim/calibration.hpp"
#include "unit/calibration/synthetic.hpp"

namespace cal = colonsim::calibration;
namespace syn = colonsim::calibration::synthetic;
using cal::Mode;

namespace {

/// COLONSIM_SYNTH_SEED shifts every seed, to explore robustness by hand (default 0).
uint64_t seed(uint64_t s) {
  const char* e = std::getenv("COLONSIM_SYNTH_SEED");
  return s + (e ? std::strtoull(e, nullptr, 10) : 0u);
}

std::string run(const std::vector<cal::TestData>& tests, const std::string& label) {
  cal::Options o;
  auto r = cal::calibrate(tests, o);
  if (!r) {
    ADD_FAILURE() << label << ": " << r.error().message;
    return "error";
  }
  const auto& rep = r.value();
  std::printf("%-22s base %.4g Pa  runs z %6.2f lag1 %5.2f  ->", label.c_str(),
              rep.base.stats.rmse_pa, rep.diagnostics.runs_z, rep.diagnostics.lag1_autocorr);
  for (const auto& c : rep.candidates) {
    std::printf("  %s%s(dAIC %.0f, x%.2f, ho %.2f)", c.accepted ? "*" : "", c.fit.effect.c_str(),
                c.delta_aic, rep.base.stats.rmse_pa / c.fit.stats.rmse_pa, c.held_out_ratio);
  }
  std::printf("  => %s\n", rep.selected_effect.c_str());
  return rep.selected_effect;
}

cal::Model with(const std::string& effect, const std::function<void(cal::Model&)>& set) {
  cal::Model m = syn::he2019();
  m.effect = effect;
  set(m);
  return m;
}

}  // namespace

TEST(SyntheticSelection, CleanSetsGiveNone) {
  syn::Rng rng(seed(11));
  const cal::Model m = syn::he2019();
  // A: one load-unload cycle in time, 1 % noise.
  syn::Protocol a;
  a.ramp(1.5, 0.01, 1.0).ramp(1.0, 0.01, 1.0);
  EXPECT_EQ(run({syn::make_test("a", Mode::uniaxial, "", a, m, 0.01, rng)}, "clean cycle"), "none");
  // B: uniaxial and equibiaxial curves without time, 2 % noise.
  syn::Protocol b1, b2;
  b1.ramp(1.6, 0.1, 0.2);
  b2.ramp(1.3, 0.1, 0.15);
  EXPECT_EQ(run({syn::make_test("u", Mode::uniaxial, "", b1, m, 0.02, rng, false),
                 syn::make_test("b", Mode::equibiaxial, "", b2, m, 0.02, rng, false)},
                "clean two modes"),
            "none");
  // C: relaxation and two rates, 3 % noise, pure shear among them.
  syn::Protocol c1, c2;
  c1.ramp(1.4, 0.2, 0.2).hold(60, 1.0);
  c2.ramp(1.45, 0.02, 1.0).ramp(1.0, 0.02, 1.0);
  EXPECT_EQ(run({syn::make_test("r", Mode::uniaxial, "", c1, m, 0.03, rng),
                 syn::make_test("s", Mode::pure_shear, "", c2, m, 0.03, rng)},
                "clean hold+shear"),
            "none");
}

TEST(SyntheticSelection, ViscoelasticIsNamed) {
  syn::Rng rng(seed(21));
  const auto m = with("viscoelastic", [](cal::Model& x) {
    x.prony_g = {0.3, 0.2};
    x.prony_tau_s = {2.0, 30.0};
  });
  syn::Protocol slow, fast;
  slow.ramp(1.5, 0.01, 1.0).ramp(1.0, 0.01, 1.0);
  fast.ramp(1.5, 0.1, 0.1).ramp(1.0, 0.1, 0.1);
  EXPECT_EQ(run({syn::make_test("slow", Mode::uniaxial, "", slow, m, 0.01, rng),
                 syn::make_test("fast", Mode::uniaxial, "", fast, m, 0.01, rng)},
                "visco two rates"),
            "viscoelastic");
  const auto m2 = with("viscoelastic", [](cal::Model& x) {
    x.prony_g = {0.4, 0.15};
    x.prony_tau_s = {0.5, 50.0};
  });
  syn::Protocol relax, cyc;
  relax.ramp(1.4, 0.2, 0.1).hold(100, 0.5);
  cyc.ramp(1.3, 0.02, 0.5).ramp(1.0, 0.02, 0.5);
  EXPECT_EQ(run({syn::make_test("relax", Mode::uniaxial, "", relax, m2, 0.02, rng),
                 syn::make_test("cycle", Mode::equibiaxial, "", cyc, m2, 0.02, rng)},
                "visco relax+biax"),
            "viscoelastic");
}

TEST(SyntheticSelection, StrainStiffeningIsNamed) {
  syn::Rng rng(seed(31));
  const auto m = with("strain_stiffening", [](cal::Model& x) {
    x.k1_pa = 5e3;
    x.k2 = 3.0;
  });
  syn::Protocol p;
  p.ramp(1.7, 0.05, 0.2);
  EXPECT_EQ(
      run({syn::make_test("u", Mode::uniaxial, "", p, m, 0.01, rng, false)}, "stiffening uni"),
      "strain_stiffening");
  const auto m2 = with("strain_stiffening", [](cal::Model& x) {
    x.k1_pa = 10e3;
    x.k2 = 8.0;
  });
  syn::Protocol p1, p2;
  p1.ramp(1.6, 0.05, 0.25);
  p2.ramp(1.5, 0.05, 0.25);
  EXPECT_EQ(run({syn::make_test("u", Mode::uniaxial, "", p1, m2, 0.02, rng, false),
                 syn::make_test("ps", Mode::pure_shear, "", p2, m2, 0.02, rng, false)},
                "stiffening uni+shear"),
            "strain_stiffening");
}

TEST(SyntheticSelection, MullinsIsNamed) {
  syn::Rng rng(seed(41));
  const auto m = with("mullins", [](cal::Model& x) {
    x.mullins_r = 1.5;
    x.mullins_m_pa = 20e3;
  });
  // Cycles to rising peaks, slow enough to be quasi-static, with time: viscoelastic competes.
  syn::Protocol p;
  p.ramp(1.2, 0.01, 1.0)
      .ramp(1.0, 0.01, 1.0)
      .ramp(1.4, 0.01, 1.0)
      .ramp(1.0, 0.01, 1.0)
      .ramp(1.6, 0.01, 1.0)
      .ramp(1.0, 0.01, 1.0);
  EXPECT_EQ(run({syn::make_test("cycles", Mode::uniaxial, "", p, m, 0.01, rng)}, "mullins cycles"),
            "mullins");
  const auto m2 = with("mullins", [](cal::Model& x) {
    x.mullins_r = 3.0;
    x.mullins_m_pa = 10e3;
  });
  syn::Protocol q;
  q.ramp(1.3, 0.01, 2.0).ramp(1.05, 0.01, 2.0).ramp(1.5, 0.01, 2.0).ramp(1.05, 0.01, 2.0);
  EXPECT_EQ(run({syn::make_test("cycles", Mode::equibiaxial, "", q, m2, 0.02, rng, false)},
                "mullins biax no time"),
            "mullins");
}

TEST(SyntheticSelection, AnisotropyIsNamed) {
  syn::Rng rng(seed(51));
  const auto m = with("anisotropy", [](cal::Model& x) {
    x.k1_pa = 100e3;
    x.k2 = 2.0;
    x.fibre_orientation = "longitudinal";
  });
  syn::Protocol p;
  p.ramp(1.5, 0.05, 0.2);
  EXPECT_EQ(run({syn::make_test("L", Mode::uniaxial, "longitudinal", p, m, 0.01, rng, false),
                 syn::make_test("C", Mode::uniaxial, "circumferential", p, m, 0.01, rng, false)},
                "aniso two"),
            "anisotropy");
  const auto m2 = with("anisotropy", [](cal::Model& x) {
    x.k1_pa = 40e3;
    x.k2 = 1.0;
    x.fibre_orientation = "circumferential";
  });
  syn::Protocol p1, p2;
  p1.ramp(1.4, 0.05, 0.2);
  p2.ramp(1.6, 0.05, 0.2);
  EXPECT_EQ(run({syn::make_test("L1", Mode::uniaxial, "longitudinal", p1, m2, 0.02, rng, false),
                 syn::make_test("L2", Mode::uniaxial, "longitudinal", p2, m2, 0.02, rng, false),
                 syn::make_test("C1", Mode::uniaxial, "circumferential", p1, m2, 0.02, rng, false),
                 syn::make_test("C2", Mode::uniaxial, "circumferential", p2, m2, 0.02, rng, false)},
                "aniso four"),
            "anisotropy");
}

TEST(SyntheticSelection, SlackIsNamed) {
  syn::Rng rng(seed(61));
  const auto m = with("slack", [](cal::Model& x) { x.slack_stretch = 1.10; });
  syn::Protocol p;
  p.ramp(1.6, 0.05, 0.2);
  EXPECT_EQ(run({syn::make_test("u", Mode::uniaxial, "", p, m, 0.01, rng, false)}, "slack uni"),
            "slack");
  const auto m2 = with("slack", [](cal::Model& x) { x.slack_stretch = 1.08; });
  syn::Protocol p1, p2;
  p1.ramp(1.55, 0.05, 0.25);
  p2.ramp(1.35, 0.05, 0.25);
  EXPECT_EQ(run({syn::make_test("u", Mode::uniaxial, "", p1, m2, 0.02, rng, false),
                 syn::make_test("b", Mode::equibiaxial, "", p2, m2, 0.02, rng, false)},
                "slack uni+biax"),
            "slack");
}

TEST(SyntheticSelection, ComplianceIsNamed) {
  syn::Rng rng(seed(71));
  const auto m = with("compliance", [](cal::Model& x) { x.series_modulus_pa = 1.5e6; });
  syn::Protocol p;
  p.ramp(1.8, 0.05, 0.2);
  EXPECT_EQ(
      run({syn::make_test("u", Mode::uniaxial, "", p, m, 0.01, rng, false)}, "compliance uni"),
      "compliance");
  const auto m2 = with("compliance", [](cal::Model& x) { x.series_modulus_pa = 1e6; });
  syn::Protocol p1, p2;
  p1.ramp(1.7, 0.05, 0.25);
  p2.ramp(1.6, 0.05, 0.25);
  EXPECT_EQ(run({syn::make_test("u", Mode::uniaxial, "", p1, m2, 0.02, rng, false),
                 syn::make_test("ps", Mode::pure_shear, "", p2, m2, 0.02, rng, false)},
                "compliance uni+shear"),
            "compliance");
}

TEST(SyntheticSelection, ElasticEffectsUnderLoadHistoriesAreNotMistakenForHistoryEffects) {
  syn::Rng rng(seed(81));
  // Elastic stiffening under a load-unload cycle in time: viscoelastic and mullins are nominated
  // by the history, but cannot explain a residual without hysteresis.
  const auto m = with("strain_stiffening", [](cal::Model& x) {
    x.k1_pa = 8e3;
    x.k2 = 4.0;
  });
  syn::Protocol p;
  p.ramp(1.65, 0.02, 0.5).ramp(1.0, 0.02, 0.5);
  EXPECT_EQ(
      run({syn::make_test("cycle", Mode::uniaxial, "", p, m, 0.015, rng)}, "stiffening cycle"),
      "strain_stiffening");
  // Slack under a cycle with a hold.
  const auto s = with("slack", [](cal::Model& x) { x.slack_stretch = 1.12; });
  syn::Protocol q;
  q.ramp(1.6, 0.02, 0.5).hold(30, 1.0).ramp(1.0, 0.02, 0.5);
  EXPECT_EQ(run({syn::make_test("cycle", Mode::uniaxial, "", q, s, 0.01, rng)}, "slack cycle+hold"),
            "slack");
  // One relaxation test alone names viscoelastic.
  const auto v = with("viscoelastic", [](cal::Model& x) {
    x.prony_g = {0.35, 0.25};
    x.prony_tau_s = {3.0, 40.0};
  });
  syn::Protocol r;
  r.ramp(1.45, 0.1, 0.1).hold(200, 1.0);
  EXPECT_EQ(run({syn::make_test("relax", Mode::uniaxial, "", r, v, 0.02, rng)}, "visco one relax"),
            "viscoelastic");
  // A clean equibiaxial cycle with a hold at 5 % noise stays "none".
  syn::Protocol c;
  c.ramp(1.3, 0.01, 1.0).hold(50, 1.0).ramp(1.0, 0.01, 1.0);
  EXPECT_EQ(run({syn::make_test("clean", Mode::equibiaxial, "", c, syn::he2019(), 0.05, rng)},
                "clean biax 5%"),
            "none");
}
