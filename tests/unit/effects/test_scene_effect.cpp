// A job material with a calibrated effect or a chain of them reaches the colon shell (scene.cpp):
// the shell's membrane then uses the effect material, with axial fibres along the centre line.
#include <cmath>

#include <gtest/gtest.h>

#include "colonsim/calibration_shell.hpp"
#include "colonsim/scenario.hpp"

namespace sc = colonsim::scenario;

TEST(SceneEffect, CalibratedEffectReachesTheColonShell) {
  colonsim::JobSpec spec;
  spec.beta_rad = 0.5;
  spec.mesh.element_size_m = 0.008;
  spec.motion = sc::default_motion();
  auto plain = sc::build_scene(spec, sc::default_settings());
  ASSERT_TRUE(plain.ok());
  EXPECT_FALSE(plain.value()->shell->effects().active());

  spec.material.effects = {"anisotropy"};
  spec.material.k1_pa = 1e5;
  spec.material.k2 = 1.0;
  spec.material.fibre_axis = "axial";
  auto s = sc::build_scene(spec, sc::default_settings());
  ASSERT_TRUE(s.ok()) << s.error().message;
  const auto& shell = *s.value()->shell;
  ASSERT_TRUE(shell.effects().active());
  EXPECT_EQ(shell.effects().material().effects,
            std::vector<colonsim::MaterialEffect>{colonsim::MaterialEffect::kAnisotropy});
  // Stretching the whole tube 10 % along its local axis loads the fibres: element energy above
  // the MR3 base. Check one element: stretch its nodes along the fibre (the centre line).
  const auto& c = s.value()->colon;
  const auto dirs = colonsim::calibration::colon_fibre_directions(c, colonsim::FibreAxis::kAxial);
  std::vector<colonsim::Vec3> x = s.value()->model.nodes.x0;
  const auto& r = shell.elements()[10];
  const colonsim::Vec3 a = dirs[10], x0 = x[r.n[0]];
  for (int k = 0; k < 3; ++k) x[r.n[k]] += 0.1 * a * a.dot(x[r.n[k]] - x0);
  const double w_eff = shell.element_energy(10, x);
  const double w_base = plain.value()->shell->element_energy(10, x);
  EXPECT_GT(w_eff, 1.01 * w_base);

  // A calibrated chain reaches the shell as a chain, in its order, with its per-element history
  // (W_max 1 + QLV 10 + 3 x 1 Prony term), virgin before the first evaluation.
  spec.material.effects = {"mullins", "viscoelastic"};
  spec.material.mullins_r = 2.0;
  spec.material.mullins_m_pa = 5e3;
  spec.material.prony_g = {0.3};
  spec.material.prony_tau_s = {0.1};
  auto ch = sc::build_scene(spec, sc::default_settings());
  ASSERT_TRUE(ch.ok()) << ch.error().message;
  const auto& cs = *ch.value()->shell;
  ASSERT_TRUE(cs.effects().active());
  EXPECT_EQ(cs.effects().material().effects,
            (std::vector<colonsim::MaterialEffect>{colonsim::MaterialEffect::kMullins,
                                                   colonsim::MaterialEffect::kViscoelastic}));
  ASSERT_EQ(cs.effects().material().num_state(), 14);
  for (int k = 0; k < 14; ++k) EXPECT_EQ(cs.effects().state(0)[k], 0.0);
  // The same two effects with a repeated one are refused, not merged.
  spec.material.effects = {"mullins", "viscoelastic", "mullins"};
  EXPECT_FALSE(sc::build_scene(spec, sc::default_settings()).ok());

  spec.material.effects = {"viscoelastic"};
  spec.material.prony_g = {1.2};
  spec.material.prony_tau_s = {0.1};
  auto bad = sc::build_scene(spec, sc::default_settings());
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error().code, "invalid_model");
}
