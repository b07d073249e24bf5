// Effect materials inside the shell (ShellBody with ShellParams::effect): a strip under a
// homogeneous uniaxial stretch history in time gives the calibration engine's nominal stress
// (calibration::simulate, the fitted model) for every effect, with the history committed once
// per time, for one effect and for chains; the explicit run does not depend on the thread count.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "colonsim/calibration.hpp"
#include "colonsim/integrator.hpp"
#include "colonsim/material_effects.hpp"
#include "colonsim/shell.hpp"
#include "effect_test_models.hpp"

namespace cal = colonsim::calibration;
using colonsim::Vec3;

namespace {

constexpr double kLx = 0.03, kLy = 0.01, kT = 0.002;  // m

cal::Model engine_model(const std::string& effect) {
  return effect_test::model(effect);
}

/// Shell strip of `m` (bending off); fibre along x (`fibre_x`) or y, distorted mesh so that the
/// element frames differ from the strip axes.
struct Strip {
  colonsim::Model model;
  std::shared_ptr<colonsim::ShellBody> shell;
  colonsim::TriMesh mesh;
};

Strip make_strip(const cal::Model& m, bool fibre_x) {
  Strip s;
  s.mesh = colonsim::make_plate_mesh(kLx, kLy, 6, 2, colonsim::PlatePattern::kColumns);
  colonsim::distort_interior(s.mesh, kLx / 6, 0.2, 3);
  colonsim::ShellParams sp;
  sp.material = colonsim::MooneyRivlin3{m.c10_pa, m.c01_pa, m.c11_pa};
  sp.thickness_m = kT;
  sp.bending_scale = 0.0;
  auto em = colonsim::effect_material_from_spec(cal::to_material_spec(m, "strip"));
  EXPECT_TRUE(em.ok());
  sp.effect = em.value();
  sp.fibre_direction.assign(s.mesh.tri.size(), fibre_x ? Vec3::UnitX() : Vec3::UnitY());
  auto b = colonsim::ShellBody::add_to(s.model, s.mesh, sp);
  EXPECT_TRUE(b.ok());
  s.shell = b.value();
  return s;
}

/// Nominal stress from the right-edge reaction at the homogeneous state x = (l X, l^-1/2 Y),
/// evaluated at time t (prepare / compute_phase / finish / gather, as the integrator does).
double evaluate(Strip& s, double t, double l) {
  auto& nd = s.model.nodes;
  for (std::size_t i = 0; i < nd.size(); ++i)
    nd.x[i] = Vec3(l * nd.x0[i].x(), nd.x0[i].y() / std::sqrt(l), 0.0);
  colonsim::StepContext ctx;
  ctx.t_s = t;
  ctx.nodes = &nd;
  EXPECT_TRUE(s.shell->prepare(ctx).ok());
  for (int p = 0; p < s.shell->num_phases(); ++p)
    s.shell->compute_phase(ctx, p, 0, s.shell->phase_items(p));
  EXPECT_TRUE(s.shell->finish(ctx).ok());
  std::vector<Vec3> f(nd.size(), Vec3::Zero()), fd(nd.size(), Vec3::Zero());
  colonsim::ForceTarget out;
  out.conservative = f.data();
  out.dissipative = fd.data();
  s.shell->gather(ctx, 0, nd.size(), out);
  double r = 0.0;
  for (int i : s.mesh.node_sets.at("right")) r -= f[s.shell->first_node() + i].x();
  return r / (kLy * kT);
}

/// Ramp to 1.6 in 0.3 s, unload to 1.18, hold, reload to 1.72, hold; 10 ms samples.
cal::TestData history(const std::string& orientation) {
  cal::TestData t;
  t.has_time = true;
  t.orientation = orientation;
  effect_test::sample_history(
      t, {{{0.0, 1.0}, {0.30, 1.6}, {0.45, 1.18}, {0.60, 1.18}, {1.00, 1.72}, {1.60, 1.72}}});
  return t;
}

}  // namespace

TEST(ShellEffects, StripUnderStretchHistoryReproducesCalibrationEngine) {
  for (const std::string effect :
       {"strain_stiffening", "anisotropy", "mullins", "viscoelastic",
        // Chains of the forward selection: the shell composes them as calibration::simulate.
        "viscoelastic+strain_stiffening", "mullins+viscoelastic"}) {
    for (const std::string orient : {"axial", "circumferential"}) {
      const cal::Model m = engine_model(effect);
      const cal::TestData t = history(orient);
      const auto ref = cal::simulate(m, t);
      ASSERT_TRUE(ref.ok());
      Strip s = make_strip(m, orient == "axial");
      double worst = 0.0, pmax = 0.0;
      for (double v : ref.value()) pmax = std::max(pmax, std::abs(v));
      for (std::size_t k = 0; k < t.t_s.size(); ++k) {
        const double p = evaluate(s, t.t_s[k], t.stretch[k]);
        // A second evaluation at the same time (same history) changes nothing.
        EXPECT_EQ(evaluate(s, t.t_s[k], t.stretch[k]), p);
        worst = std::max(worst, std::abs(p - ref.value()[k]) / pmax);
      }
      std::printf("%-30s fibre %-15s strip vs engine: max rel %.2e (peak %.4g Pa)\n",
                  effect.c_str(), orient.c_str(), worst, pmax);
      EXPECT_LT(worst, 1e-9) << effect << " " << orient;
      if (effect == "mullins+viscoelastic") {
        // Per-element history: W_max (1) then the QLV block (10 + 3 x 2 Prony terms).
        const auto& fx = s.shell->effects();
        ASSERT_EQ(fx.material().num_state(), 17);
        // W_max is the largest elastic energy of the history (at the peak stretch 1.72).
        const double l = 1.72;
        const double wpk = cal::strain_energy(m, l, 1.0 / std::sqrt(l), false);
        for (std::size_t e = 0; e < s.shell->num_elements(); ++e)
          EXPECT_NEAR(fx.state(e)[0], wpk, 1e-9 * wpk) << e;
      }
      if (effect != "anisotropy" || orient == "axial") continue;
      // Across the fibre the strip carries the base MR3 only (the fibre is compressed).
      cal::Model base = m;
      base.effect = "none";
      EXPECT_NEAR(evaluate(s, 2.0, 1.5), cal::nominal_stress(base, 1.5, 1 / std::sqrt(1.5), false),
                  1e-9 * pmax);
    }
  }
}

TEST(ShellEffects, ViscoelasticExplicitRunIsIndependentOfThreadCountAndBalancesEnergy) {
  // The chain runs the viscoelastic code path with Mullins under it.
  for (const std::string effect : {"mullins+viscoelastic"}) {
    auto run = [&effect](int threads, double& balance) {
      Strip s = make_strip(engine_model(effect), true);
      auto& m = s.model;
      const int off = s.shell->first_node();
      for (int i : s.mesh.node_sets.at("left")) m.fixed_nodes.push_back(off + i);
      colonsim::PrescribedVelocity pv;
      pv.name = "pull";
      for (int i : s.mesh.node_sets.at("right")) pv.nodes.push_back(off + i);
      pv.axis = Vec3::UnitX();
      pv.velocity_m_s = [](double t) { return Vec3(t < 0.01 ? 0.5 : -0.5, 0, 0); };
      m.prescribed.push_back(pv);
      colonsim::IntegratorSettings st;
      st.threads = threads;
      st.chunk = 4;
      st.damping_per_s = 50.0;
      colonsim::Integrator in(m, st);
      EXPECT_TRUE(in.advance_to(0.02).ok());
      EXPECT_EQ(in.threads_used(), threads);  // the team the runtime gave, not the request
      balance = in.energies().balance_error;
      return m.nodes.x;
    };
    double b1 = 0, b2 = 0;
    const auto x1 = run(1, b1), x2 = run(2, b2);
    ASSERT_EQ(x1.size(), x2.size());
    for (std::size_t i = 0; i < x1.size(); ++i) EXPECT_EQ(x1[i], x2[i]) << "node " << i;
    std::printf("%s strip pulled and released: energy balance error %.2e\n", effect.c_str(), b1);
    EXPECT_EQ(b1, b2);
    EXPECT_LT(b1, 0.02);
  }
}
