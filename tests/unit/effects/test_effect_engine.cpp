// The membrane effect materials (colonsim/material_effects.hpp) reproduce the calibration
// engine (calibration::simulate, solver/src/calibration/model.cpp) under homogeneous stretch
// histories in time: uniaxial, equibiaxial and pure shear, loading, unloading, reloading and a
// hold, with the load axis rotated in the element frame; one effect and the chains of two or three
// that the forward selection can produce. Reference: the engine's nominal stress,
// the model the calibration fitted; same parameters, so the same numbers (to round-off: the
// membrane's QLV acts on the Biot stress, which is the engine's nominal stress along the
// principal axes, with the engine's recursion).
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "colonsim/calibration.hpp"
#include "colonsim/material_effects.hpp"
#include "effect_test_models.hpp"

namespace cal = colonsim::calibration;

namespace {

/// Engine model and the same material for the shell, both from the job-facing MaterialSpec
/// (the path a calibration:<id> takes).
struct Pair {
  cal::Model engine;
  colonsim::EffectMaterial shell;
};

Pair make(const std::string& effect) {
  const cal::Model m = effect_test::model(effect);
  auto s = colonsim::effect_material_from_spec(cal::to_material_spec(m, "test"));
  EXPECT_TRUE(s.ok()) << effect;
  return {m, s.ok() ? s.value() : colonsim::EffectMaterial{}};
}

/// Load to lmax, unload to 1 + 0.3 (lmax - 1), reload to 1 + 1.2 (lmax - 1), hold; 10 ms samples
/// at varying rates.
cal::TestData history(cal::Mode mode, double lmax, const std::string& orientation) {
  cal::TestData t;
  t.mode = mode;
  t.orientation = orientation;
  t.has_time = true;
  const double a = lmax - 1.0;
  effect_test::sample_history(t, {{{0.0, 1.0},
                                   {0.30, 1.0 + a},
                                   {0.45, 1.0 + 0.3 * a},
                                   {0.60, 1.0 + 0.3 * a},
                                   {1.00, 1.0 + 1.2 * a},
                                   {1.60, 1.0 + 1.2 * a}}});
  return t;
}

/// Membrane nominal stress along the load for the test's history, load axis at angle `theta` in
/// the element frame; also the largest |lateral 2nd PK stress| / |S along the load| (uniaxial: 0).
std::vector<double> membrane(const colonsim::EffectMaterial& m, const cal::TestData& t,
                             bool fibre_along_load, double theta, double& lateral_rel) {
  const int ns = m.num_state();
  std::vector<double> st(ns, 0.0), nx(ns, 0.0);
  Eigen::Matrix2d r;
  r << std::cos(theta), -std::sin(theta), std::sin(theta), std::cos(theta);
  const Eigen::Vector2d a = r * (fibre_along_load ? Eigen::Vector2d(1, 0) : Eigen::Vector2d(0, 1));
  const double fibre[2] = {a(0), a(1)};
  std::vector<double> p;
  lateral_rel = 0.0;
  for (std::size_t k = 0; k < t.t_s.size(); ++k) {
    const double l1 = t.stretch[k], l2 = cal::lateral_stretch(t.mode, l1);
    const Eigen::Matrix2d c = r * Eigen::Vector2d(l1 * l1, l2 * l2).asDiagonal() * r.transpose();
    const double dt = k == 0 ? 0.0 : t.t_s[k] - t.t_s[k - 1];
    double w, s[3];
    EXPECT_TRUE(colonsim::effect_membrane_response(m, c(0, 0), c(1, 1), c(0, 1), fibre,
                                                   ns ? st.data() : nullptr, dt,
                                                   ns ? nx.data() : nullptr, w, s, nullptr));
    st.swap(nx);
    Eigen::Matrix2d sm;
    sm << s[0], s[2], s[2], s[1];
    const Eigen::Matrix2d sp = r.transpose() * sm * r;  // in the load frame
    p.push_back(l1 * sp(0, 0));
    if (t.mode == cal::Mode::uniaxial && std::abs(sp(0, 0)) > 1.0)
      lateral_rel = std::max(lateral_rel, std::abs(sp(1, 1)) / std::abs(sp(0, 0)));
  }
  return p;
}

}  // namespace

TEST(EffectMaterialEngine, MembraneReproducesCalibrationEngineUnderHomogeneousHistories) {
  struct Case {
    cal::Mode mode;
    double lmax;
  };
  const Case cases[] = {
      {cal::Mode::uniaxial, 1.6}, {cal::Mode::equibiaxial, 1.3}, {cal::Mode::pure_shear, 1.5}};
  double worst_all = 0.0;
  for (const std::string effect :
       {"none", "strain_stiffening", "gent", "anisotropy", "mullins", "viscoelastic",
        // Chains the forward selection can produce (any order; composed as the engine does).
        "viscoelastic+strain_stiffening", "mullins+viscoelastic", "strain_stiffening+mullins",
        "viscoelastic+anisotropy", "anisotropy+mullins", "gent+mullins+viscoelastic"}) {
    const Pair pr = make(effect);
    double worst = 0.0, lateral = 0.0;
    for (const Case& c : cases) {
      for (const std::string orient : {"axial", "circumferential"}) {
        // The engine's non-fibre orientation sees no fibre; in an equibiaxial test the membrane's
        // fibre is stretched there, so that pairing is not a like-for-like comparison.
        if (effect.find("anisotropy") != std::string::npos && c.mode == cal::Mode::equibiaxial &&
            orient != "axial")
          continue;
        const cal::TestData t = history(c.mode, c.lmax, orient);
        const auto ref = cal::simulate(pr.engine, t);
        ASSERT_TRUE(ref.ok()) << effect;
        double pmax = 0.0;
        for (double v : ref.value()) pmax = std::max(pmax, std::abs(v));
        for (double theta : {0.0, 0.9}) {
          double lat = 0.0;
          const auto p = membrane(pr.shell, t, orient == "axial", theta, lat);
          lateral = std::max(lateral, lat);
          for (std::size_t k = 0; k < p.size(); ++k)
            worst = std::max(worst, std::abs(p[k] - ref.value()[k]) / pmax);
        }
      }
    }
    std::printf("%-30s max |P_membrane - P_engine| / max|P| = %.2e, uniaxial |S22/S11| %.1e\n",
                effect.c_str(), worst, lateral);
    EXPECT_LT(worst, 1e-9) << effect;
    EXPECT_LT(lateral, 1e-9) << effect;
    worst_all = std::max(worst_all, worst);
  }
  EXPECT_LT(worst_all, 1e-9);
}

TEST(EffectMaterialEngine, HistoryEffectsDifferFromTheElasticBaseWhereTheEngineSaysSo) {
  // A guard that the comparison above cannot pass trivially: Mullins softens reloading and the
  // QLV response depends on the rate, in the membrane as in the engine.
  const cal::TestData t = history(cal::Mode::uniaxial, 1.6, "axial");
  const Pair base = make("none"), mu = make("mullins"), ve = make("viscoelastic");
  double lat;
  const auto pb = membrane(base.shell, t, true, 0.0, lat);
  const auto pm = membrane(mu.shell, t, true, 0.0, lat);
  const auto pv = membrane(ve.shell, t, true, 0.0, lat);
  const std::size_t reload = 80;  // t = 0.8 s, reloading below the earlier peak
  EXPECT_LT(pm[reload], 0.95 * pb[reload]);
  EXPECT_LT(pv[30], 0.98 * pb[30]);    // end of the first ramp: relaxed below the instantaneous
  EXPECT_LT(pv[160], 0.98 * pv[100]);  // the hold relaxes
  // A chain is neither of its effects alone: with stiffening on top the QLV stress at the peak is
  // higher; with Mullins under it the reload is softer than the QLV alone, and it still relaxes.
  const Pair vs = make("viscoelastic+strain_stiffening"), mv = make("mullins+viscoelastic");
  const auto pvs = membrane(vs.shell, t, true, 0.0, lat);
  const auto pmv = membrane(mv.shell, t, true, 0.0, lat);
  EXPECT_GT(pvs[30], 1.05 * pv[30]);
  EXPECT_LT(pmv[reload], 0.95 * pv[reload]);
  EXPECT_LT(pmv[160], 0.98 * pmv[100]);
}
