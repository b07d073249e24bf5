// The scenario's explicit dampers (scene.cpp): MassDamping f = -alpha m v and RelativeDamping
// f = -alpha m (v - v_d(t) tau), their rates in the stable step, and their energy booking.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "colonsim/integrator.hpp"
#include "colonsim/scenario.hpp"

using namespace colonsim;
using namespace colonsim::scenario;

namespace {

/// Three nodes on the x axis, 5 mm apart, 2 g each, with the given velocities (m/s).
Model three_nodes(const std::vector<Vec3>& v) {
  Model m;
  const int body = m.add_body("scope");
  m.add_nodes(body, {Vec3(0, 0, 0), Vec3(0.005, 0, 0), Vec3(0.010, 0, 0)}, {2e-3, 2e-3, 2e-3});
  m.nodes.v = v;
  return m;
}

}  // namespace

TEST(Dampers, MassDampingIsMinusAlphaMassVelocityAndLimitsTheStep) {
  const std::vector<Vec3> v = {Vec3(0.1, -0.2, 0.3), Vec3(0, 0, 0), Vec3(-1, 0.5, 2)};
  Model m = three_nodes(v);
  const double alpha = 400.0;  // 1/s
  m.forces.push_back(std::make_shared<MassDamping>(0, 3, alpha, "damping"));
  Integrator it(m, IntegratorSettings{});
  ASSERT_TRUE(it.initialize().ok());
  for (int i = 0; i < 3; ++i)
    EXPECT_LT((it.nodal_forces()[i] - (-alpha * 2e-3) * v[i]).norm(), 1e-15) << i;
  // Explicit in v(n-1/2): stable only for alpha dt < 2 (Belytschko, Liu & Moran 2014, §6.2).
  EXPECT_LE(it.stable_dt(), 2.0 / alpha);
  EXPECT_GT(it.stable_dt(), 0.1 * 2.0 / alpha);
}

TEST(Dampers, RelativeDampingLeavesSlidingAtTheDriveSpeedAlone) {
  const double vd = 0.6, alpha = 50.0;  // m/s, 1/s
  const std::vector<MotionPoint> profile = {{0.0, vd}, {1.0, vd}};
  // Sliding along its own tangent at the drive speed: no force (reference: f = 0).
  {
    Model m = three_nodes({Vec3(vd, 0, 0), Vec3(vd, 0, 0), Vec3(vd, 0, 0)});
    m.forces.push_back(std::make_shared<RelativeDamping>(0, 3, alpha, profile));
    Integrator it(m, IntegratorSettings{});
    ASSERT_TRUE(it.initialize().ok());
    for (int i = 0; i < 3; ++i) EXPECT_LT(it.nodal_forces()[i].norm(), 1e-15) << i;
  }
  // A lateral velocity w on top: f = -alpha m w, the sliding part untouched.
  {
    const Vec3 w(0, 0.2, -0.1);
    Model m = three_nodes({Vec3(vd, 0, 0) + w, Vec3(vd, 0, 0) + w, Vec3(vd, 0, 0) + w});
    m.forces.push_back(std::make_shared<RelativeDamping>(0, 3, alpha, profile));
    Integrator it(m, IntegratorSettings{});
    ASSERT_TRUE(it.initialize().ok());
    for (int i = 0; i < 3; ++i)
      EXPECT_LT((it.nodal_forces()[i] - (-alpha * 2e-3) * w).norm(), 1e-15) << i;
    EXPECT_LE(it.stable_dt(), 2.0 / alpha);
  }
}

TEST(Dampers, AFreeBodyUnderMassDampingDissipatesItsKineticEnergy) {
  // v(t) = v0 exp(-alpha t); every joule of kinetic energy lost is booked as damping and the
  // balance closes (reference: KE(t) + D(t) = KE(0)).
  Model m = three_nodes({Vec3(1, 0, 0), Vec3(1, 0, 0), Vec3(1, 0, 0)});
  const double alpha = 20.0;
  m.forces.push_back(std::make_shared<MassDamping>(0, 3, alpha, "damping"));
  IntegratorSettings s;
  s.dt_max_s = 1e-4;  // alpha dt = 2e-3: the discrete decay is exp(-alpha t) to O(alpha dt)
  Integrator it(m, s);
  ASSERT_TRUE(it.initialize().ok());
  ASSERT_TRUE(it.advance_to(0.05).ok());
  const EnergyReport e = it.energies();
  const double ke0 = 0.5 * 6e-3 * 1.0;
  EXPECT_NEAR(e.kinetic_total(), ke0 * std::exp(-2.0 * alpha * (it.time() - it.dt())), 0.02 * ke0);
  EXPECT_GT(e.damping_j, 0.5 * ke0);
  EXPECT_LT(e.balance_error, 1e-3);
}

TEST(Dampers, ARodDraggedBehindTheDriveBooksNoNegativeDamping) {
  // Three nodes at rest, RelativeDamping with v_d = 0.6 m/s along their tangent: the force
  // -alpha m (v - v_d tau) pulls them up to the drive speed, v(t) = v_d (1 - exp(-alpha t)).
  // Its part -alpha m v dissipates (D >= 0 at every step), its part +alpha m v_d tau is the
  // drive's work (reference: KE + D = W, W = integral of alpha M v_d v dt > 0). Before the split
  // the whole force was booked as damping, D = -KE - ... < 0 while the rod lagged.
  const double vd = 0.6, alpha = 50.0;  // m/s, 1/s
  Model m = three_nodes({Vec3::Zero(), Vec3::Zero(), Vec3::Zero()});
  m.forces.push_back(std::make_shared<RelativeDamping>(
      0, 3, alpha, std::vector<MotionPoint>{{0.0, vd}, {1.0, vd}}));
  IntegratorSettings s;
  s.dt_max_s = 1e-4;  // alpha dt = 5e-3
  Integrator it(m, s);
  ASSERT_TRUE(it.initialize().ok());
  double min_d = 0.0;
  ASSERT_TRUE(it.advance_to(0.1, [&] {
                  min_d = std::min(min_d, it.energies().damping_j);
                  return true;
                }).ok());
  const EnergyReport e = it.energies();
  EXPECT_GE(min_d, 0.0);
  const double t = it.time() - it.dt(), v = vd * (1.0 - std::exp(-alpha * t)), mass = 6e-3;
  EXPECT_NEAR(e.kinetic_total(), 0.5 * mass * v * v, 0.02 * 0.5 * mass * vd * vd);
  EXPECT_GT(e.damping_j, 0.0);
  EXPECT_GT(e.external_work_j, e.kinetic_total());
  EXPECT_LT(e.balance_error, 1e-3);
}
