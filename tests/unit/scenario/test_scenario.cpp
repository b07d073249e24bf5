// Scenario assembly: motion profile, boundary conditions, sheath, observer protocol, errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "colonsim/integrator.hpp"
#include "colonsim/run.hpp"
#include "colonsim/scenario.hpp"

using namespace colonsim;
using namespace colonsim::scenario;

TEST(MotionProfile, DefaultAdvanceKeepsTipInsideAtBetaZero) {
  const auto p = default_motion();
  const double end = JobSpec{}.end_time_s;  // s
  EXPECT_DOUBLE_EQ(p.back().t_s, end);      // the profile covers the whole run
  EXPECT_NEAR(motion_advance(p, end), 0.6 * 0.31 + 0.6 * 0.25, 1e-12);  // 0.336 m
  EXPECT_DOUBLE_EQ(motion_velocity(p, 1.2), 0.0);                       // rest after 0.97 s
  EXPECT_DOUBLE_EQ(motion_velocity(p, 0.5), 0.0);
  EXPECT_DOUBLE_EQ(motion_velocity(p, 0.8), 0.6);
  EXPECT_NEAR(motion_velocity(p, 0.31), 0.3, 1e-12);
  // Tip path: 1 cm start depth + advance < centre-line length at β = 0 (37.85 cm).
  const Settings st = default_settings();
  EXPECT_LT(st.tip_inside_m + motion_advance(p, end),
            geometry::centerline_length(ColonSpec{}, 0.0) - 0.03);
  EXPECT_NEAR(motion_time_to_advance(p, 0.18, 1.2), 0.3, 1e-9);
  EXPECT_TRUE(std::isinf(motion_time_to_advance(p, 1.0, 1.2)));
}

TEST(Scene, BoundaryConditionsSheathAndDrive) {
  JobSpec js;
  js.scope.diameter_m = 9.2e-3;
  js.beta_rad = 30.0 * std::numbers::pi / 180.0;
  js.mesh.element_size_m = 8e-3;
  js.motion = default_motion();
  auto sc = build_scene(js, default_settings());
  ASSERT_TRUE(sc.ok()) << sc.error().message;
  const Scene& s = *sc.value();
  // Fixed: ascending + hepatic flexure + splenic edge, no transverse interior node.
  const auto& ns = s.colon.mesh.node_sets;
  EXPECT_GE(s.model.fixed_nodes.size(), ns.at("ascending").size() + ns.at("splenic_edge").size());
  ASSERT_EQ(s.model.direction_constraints.front().name, "transverse_lateral");
  EXPECT_DOUBLE_EQ(s.model.direction_constraints.front().t1_s, 0.6);
  EXPECT_NEAR(s.model.direction_constraints.front().direction.y(), 1.0, 1e-15);
  // The drive pushes along the entry axis, into the colon.
  ASSERT_EQ(s.model.prescribed.size(), 1u);
  const Vec3 v = s.model.prescribed[0].velocity_m_s(0.1);
  EXPECT_NEAR(v.dot(s.insertion_axis), 0.6, 1e-12);
  // Sheath constraints (listed from the proximal end) release later the further back the node.
  double last = std::numeric_limits<double>::infinity();
  int n_sheath = 0;
  for (const auto& c : s.model.direction_constraints) {
    if (c.name != "sheath") continue;
    ++n_sheath;
    EXPECT_LE(c.t1_s, last + 1e-12);
    last = c.t1_s;
  }
  EXPECT_GT(n_sheath, 100);
  // The tip starts inside the colon, on the entry axis.
  const Vec3 tip = s.model.nodes.x[s.scope_first + s.n_scope - 1];
  EXPECT_NEAR((tip - s.entry_point).dot(s.insertion_axis), 0.01, 1e-12);
  EXPECT_GT(s.contact_stiffness_n_m, 0.0);
}

namespace {
struct Recorder : RunObserver {
  int meshes = 0, progress = 0, frames = 0;
  std::vector<Sample> samples;
  bool cancel = false;
  void on_mesh(const MeshInfo& m) override {
    ++meshes;
    EXPECT_FALSE(m.colon_triangles.empty());
  }
  void on_progress(const Progress&) override { ++progress; }
  void on_sample(const Sample& s) override { samples.push_back(s); }
  void on_frame(const Frame&) override { ++frames; }
  [[nodiscard]] bool cancel_requested() const override { return cancel; }
};
/// SDC at β = 0 on a 10 mm mesh for end_s (s), sampled every sample_s (s), frames every 0.01 s.
JobSpec short_sdc_run(double end_s, double sample_s) {
  JobSpec js;
  js.scope.diameter_m = 13.3e-3;
  js.beta_rad = 0.0;
  js.mesh.element_size_m = 10e-3;
  js.end_time_s = end_s;
  js.output.sample_interval_s = sample_s;
  js.output.frame_interval_s = 0.01;
  return js;
}

}  // namespace

TEST(Run, BalanceErrorOfARunFromRestIsRelativeToTheRunsEnergyScale) {
  // A drive ramped from rest: in the first samples every energy is ~0, so the per-sample ratio
  // |E - W - E0| / max(|W|, |E|, |E0|) is O(0.1) (7.5 % at 1 ms in a run with 0.1 s ramps)
  // while the imbalance in joules is tiny. The summary divides
  // the largest imbalance by the largest energy scale of the run; it must meet the tolerance of
  // a run that starts moving (ShortCoarseRunReportsSamplesAndBalancesEnergy, 1 %).
  JobSpec js = short_sdc_run(0.03, 0.001);
  js.motion = {{0.0, 0.0}, {0.01, 0.6}, {0.03, 0.6}};
  Recorder rec;
  auto r = run(js, rec);
  ASSERT_TRUE(r.ok()) << r.error().code << ": " << r.error().message;
  double per_sample_max = 0.0;
  for (const auto& s : rec.samples)
    per_sample_max = std::max(per_sample_max, s.energy_balance_error);
  EXPECT_GT(per_sample_max, 0.01) << "the start-up ratio this test is about did not occur";
  EXPECT_LE(r.value().energy_balance_error, per_sample_max);
  EXPECT_LT(r.value().energy_balance_error, 0.01);
}

TEST(Run, ShortCoarseRunReportsSamplesAndBalancesEnergy) {
  // Sampled at kSummaryIntervalS, so the output stream is the one the summary is kept on (a
  // coarser output is kept on its own: RunSampling).
  const JobSpec js = short_sdc_run(0.02, kSummaryIntervalS);
  Recorder rec;
  auto r = run(js, rec);
  ASSERT_TRUE(r.ok()) << r.error().code << ": " << r.error().message;
  EXPECT_EQ(rec.meshes, 1);
  EXPECT_GE(rec.frames, 2);
  EXPECT_GE(rec.samples.size(), 10u);
  const auto& s = r.value();
  EXPECT_GT(s.steps, 100);
  EXPECT_LT(s.energy_balance_error, 0.01);
  // Free flight inside the colon: the scope moves with the drive, 0.6 m/s × 0.02 s.
  const auto& a = rec.samples.front().tip_position_m;
  const auto& b = rec.samples.back().tip_position_m;
  const double moved = std::hypot(b[0] - a[0], b[1] - a[1], b[2] - a[2]);
  EXPECT_NEAR(moved, 0.6 * rec.samples.back().t_s, 1e-3);
  // Before contact the scope slides rigidly with the drive: its kinetic energy relative to the
  // prescribed sliding v_d τ is zero (reference), against ½ m v_d² of the plain value.
  const Sample& mid = rec.samples[rec.samples.size() / 2];
  EXPECT_GT(mid.scope_kinetic_j, 0.01);
  EXPECT_LT(mid.scope_kinetic_relative_j, 1e-6 * mid.scope_kinetic_j);
  // The summary's settle range is that of the sample stream over the last kFinalWindowS.
  std::vector<double> ts, us;
  for (const Sample& x : rec.samples) {
    ts.push_back(x.t_s);
    us.push_back(x.transverse_deformation_m);
  }
  EXPECT_EQ(s.final_deformation_range_m, final_window_range(ts, us, kFinalWindowS));
  // The drive still pushes at the end, so the insertion ends with the run.
  EXPECT_DOUBLE_EQ(s.drive_stop_time_s, js.end_time_s);
  EXPECT_EQ(s.drive_stop_deformation_m, sample_at(ts, us, s.drive_stop_time_s));
  // Where the tip got: at β = 0 it enters at the splenic end (centre-line arc length L, from the
  // ascending end) tip_inside_m deep and slides with the drive on the centre line, so at time t
  // it is at L − tip_inside_m − 0.6 m/s × t, in the transverse colon. The drive stop is t_end;
  // the last sample is the last step's time, up to one step later.
  const double len = geometry::centerline_length(ColonSpec{}, 0.0);  // 0.3785 m
  const double s0 = len - default_settings().tip_inside_m;
  EXPECT_NEAR(s.drive_stop_tip_s_m, s0 - 0.6 * s.drive_stop_time_s, 1e-4);
  EXPECT_NEAR(s.final_tip_s_m, s0 - 0.6 * rec.samples.back().t_s, 1e-4);
  EXPECT_EQ(s.final_tip_region, "transverse");
  EXPECT_EQ(s.drive_stop_tip_region, "transverse");
}

TEST(MotionProfile, DriveStopTimeIsTheEndOfTheLastPush) {
  const auto p = default_motion();
  EXPECT_NEAR(drive_stop_time(p, 1.7), 0.97, 1e-12);  // second push ends at 0.97 s
  EXPECT_NEAR(drive_stop_time(p, 0.5), 0.32, 1e-12);  // run ends in the pause
  EXPECT_DOUBLE_EQ(drive_stop_time(p, 0.8), 0.8);     // still pushing at the end
  // Linear fall 0.6 -> -0.6 m/s over [1, 2] s crosses 0 at 1.5 s; the retraction is no push.
  const std::vector<MotionPoint> back = {{0.0, 0.6}, {1.0, 0.6}, {2.0, -0.6}, {3.0, -0.6}};
  EXPECT_NEAR(drive_stop_time(back, 3.0), 1.5, 1e-12);
  EXPECT_DOUBLE_EQ(drive_stop_time({{0.0, 0.0}, {1.0, 0.0}}, 1.0), 0.0);  // never pushes
  EXPECT_DOUBLE_EQ(drive_stop_time({{0.0, 0.5}}, 2.0), 2.0);              // one point: constant
  const std::vector<MotionPoint> late = {{0.5, 0.6}, {1.0, 0.0}};         // first point after t = 0
  EXPECT_DOUBLE_EQ(drive_stop_time(late, 2.0), 1.0);
  EXPECT_DOUBLE_EQ(drive_stop_time(late, 0.2), 0.2);  // ends before the first point, pushing
  EXPECT_DOUBLE_EQ(drive_stop_time(late, 1.0), 1.0);  // the push ends exactly at the end
}

TEST(Run, SampleAtInterpolatesBetweenSamples) {
  const std::vector<double> t = {0.0, 0.1, 0.3}, u = {0.0, 2.0, 6.0};
  EXPECT_DOUBLE_EQ(sample_at(t, u, 0.05), 1.0);
  EXPECT_DOUBLE_EQ(sample_at(t, u, 0.2), 4.0);
  EXPECT_DOUBLE_EQ(sample_at(t, u, 0.1), 2.0);
  EXPECT_DOUBLE_EQ(sample_at(t, u, -1.0), 0.0);  // before the first: first value
  EXPECT_DOUBLE_EQ(sample_at(t, u, 9.0), 6.0);   // after the last: last value
  EXPECT_DOUBLE_EQ(sample_at({}, {}, 1.0), 0.0);
}

TEST(Run, FinalWindowRangeOfASampledSeries) {
  // Samples every 10 ms over 1 s; window 0.1 s = the 11 samples t = 0.90 ... 1.00.
  std::vector<double> t, ramp, settled, wave;
  for (int i = 0; i <= 100; ++i) {
    const double ti = 0.01 * i;
    t.push_back(ti);
    ramp.push_back(2.0 * ti);                                      // range 2 × 0.1 = 0.2
    settled.push_back(ti < 0.5 ? ti : 0.5);                        // constant over the window: 0
    wave.push_back(std::sin(2.0 * std::numbers::pi * 10.0 * ti));  // 10 Hz, one period
  }
  EXPECT_NEAR(final_window_range(t, ramp, 0.1), 0.2, 1e-12);
  EXPECT_EQ(final_window_range(t, settled, 0.1), 0.0);
  // Samples at phases k × 36°, k = 0..10: max − min = 2 sin 72°.
  EXPECT_NEAR(final_window_range(t, wave, 0.1), 2.0 * std::sin(0.4 * std::numbers::pi), 1e-12);
  // A window longer than the run covers every sample: max − min of the ramp = 2.
  EXPECT_NEAR(final_window_range(t, ramp, 5.0), 2.0, 1e-12);
  EXPECT_EQ(final_window_range({}, {}, 0.1), 0.0);
}

TEST(Scene, NumericsOfTheJobSpecReachTheScene) {
  // Penalty per pair k = s E0 l_seg d / t (scene.cpp, docs/reproduction.md).
  JobSpec js;
  js.mesh.element_size_m = 8e-3;
  js.motion = default_motion();
  js.numerics.contact_stiffness_scale = 10.0;
  js.numerics.rod_segment_m = 5e-3;
  auto sc = build_scene(js, js.numerics);
  ASSERT_TRUE(sc.ok()) << sc.error().message;
  const Scene& s = *sc.value();
  const double l = (s.model.nodes.x0[s.scope_first + 1] - s.model.nodes.x0[s.scope_first]).norm();
  EXPECT_NEAR(l, 5e-3, 1e-4);
  const double e0 = 6.0 * (js.material.c10_pa + js.material.c01_pa);
  EXPECT_NEAR(s.contact_stiffness_n_m, 10.0 * e0 * l * js.scope.diameter_m / 0.002, 1e-9);
  EXPECT_DOUBLE_EQ(s.contact->params().damping_ratio, js.numerics.contact_damping_ratio);
  EXPECT_NEAR(s.contact->params().hardening_depth_m,
              js.numerics.contact_hardening_fraction * js.colon.wall_thickness_m, 1e-15);
  EXPECT_EQ(s.contact->params().friction_law, contact::FrictionLaw::kStick);  // the default
  JobSpec regularized = js;
  regularized.contact.friction = 0.3;
  regularized.contact.friction_law = "regularized";
  auto ss = build_scene(regularized, regularized.numerics);
  ASSERT_TRUE(ss.ok());
  EXPECT_EQ(ss.value()->contact->params().friction_law, contact::FrictionLaw::kRegularized);
  EXPECT_DOUBLE_EQ(ss.value()->contact->params().friction, 0.3);
  // Entry tilt: the insertion axis leaves the colon's plane (z = 0) by the angle, and the rod
  // lies along it.
  js.numerics.entry_tilt_rad = 0.1;
  auto tilted = build_scene(js, js.numerics);
  ASSERT_TRUE(tilted.ok());
  const Scene& t = *tilted.value();
  EXPECT_NEAR(std::asin(t.insertion_axis.z()), 0.1, 1e-12);
  const Vec3 d = t.model.nodes.x0[t.scope_first + 1] - t.model.nodes.x0[t.scope_first];
  EXPECT_NEAR(d.normalized().dot(t.insertion_axis), 1.0, 1e-12);
}

TEST(Run, CancellationAndBadInputComeBackAsErrors) {
  JobSpec js;
  js.mesh.element_size_m = 10e-3;
  js.end_time_s = 1.0;
  Recorder rec;
  rec.cancel = true;
  auto r = run(js, rec);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "cancelled");
  JobSpec bad;
  bad.mesh.element_size_m = 10e-3;
  bad.colon.apex_radius_m = 0.01;
  bad.beta_rad = 0.5;
  Recorder rec2;
  auto r2 = run(bad, rec2);
  ASSERT_FALSE(r2.ok());
  EXPECT_EQ(r2.error().code, "invalid_model");
}

TEST(Run, HeavyExplicitDampersStayStable) {
  // Colon damping 1e4 1/s with mass scaling to 2.5e-4 s: the old step (stiffness only, 2e-4 s)
  // had alpha dt = 2; the deformation grew 30x per ms and the run ended by "penetration". The
  // scope's relative damping at 1e4 1/s and 2e-4 s ended as "nan". With the dampers in the step,
  // the colon stays at rest (the scope does not touch it in 30 ms) and the energy balances.
  // Such steps add 31 x the scope's mass, so the mass-scaling guard is lifted here (with it the
  // runs end at t = 0 with "mass_scaling_excessive").
  for (int which = 0; which < 2; ++which) {
    JobSpec js = short_sdc_run(0.03, 0.001);
    js.numerics.mass_scaling_dt_s = which == 0 ? 2.5e-4 : 2e-4;
    (which == 0 ? js.numerics.colon_damping_per_s : js.numerics.scope_relative_damping_per_s) = 1e4;
    {
      Recorder guarded;
      auto g = run(js, guarded);
      ASSERT_FALSE(g.ok());
      EXPECT_EQ(g.error().code, "mass_scaling_excessive");
    }
    js.numerics.max_added_mass_fraction = 1e3;
    Recorder rec;
    auto r = run(js, rec);
    ASSERT_TRUE(r.ok()) << which << " " << r.error().code << ": " << r.error().message;
    EXPECT_LT(r.value().max_deformation_m, 1e-4) << which;
    EXPECT_LT(r.value().energy_balance_error, 0.01) << which;
    EXPECT_LE(r.value().dt_s * 1e4, 2.0 * kDampedStepFraction) << which;  // alpha dt <= 1.8
  }
}

TEST(Scene, DefaultStepRespectsTheContactDashpotLimitOfEveryActivePair) {
  // By default the contact dashpot's damped limit per active pair enters the step
  // (contact_dashpot_in_step): at every contact step the step is at most kDampedStepFraction x
  // the smallest pair limit 2 / (a_p + sqrt(a_p^2 + w_p^2)) (contact::pair_damped_step_s, here
  // RodWallContact::dashpot_pair_limit_s with the masses of the next update). Without the flag
  // (and with dt_safety below contact_dashpot_safety_limit(zeta), 0.874 at zeta = 0.5) the step
  // is the stiffness and damper bound min(safety 2 / max w_i, 0.9 min 2 / (sqrt(w_i^2 + a_i^2) +
  // a_i)), recomputed here from the contributors' Gershgorin bounds and damping rates. The scope
  // is pressed on the wall (tilted 20°, tip 50 mm in, as in the bit-identity test below).
  JobSpec js = short_sdc_run(0.02, 0.001);
  js.motion = default_motion();
  js.numerics.entry_tilt_rad = 20.0 * std::numbers::pi / 180.0;
  js.numerics.tip_inside_m = 0.05;
  EXPECT_NEAR(contact_dashpot_safety_limit(0.5), std::sqrt(2.0) * (std::sqrt(1.25) - 0.5), 1e-15);
  EXPECT_NEAR(contact_dashpot_safety_limit(1.0), std::sqrt(2.0) * (std::sqrt(2.0) - 1.0), 1e-15);
  // Steps with contact, and among them those whose step differs from the old bound.
  struct Count {
    int contact = 0, differ = 0, beyond_pair_limit = 0;
    bool in_step = true;
  };
  auto count = [](const JobSpec& spec) {
    Count out;
    auto built = build_scene(spec, spec.numerics);
    EXPECT_TRUE(built.ok());
    Scene& sc = *built.value();
    out.in_step = sc.contact->params().dashpot_in_step;
    IntegratorSettings is;
    is.dt_safety = spec.numerics.dt_safety;
    is.mass_scaling_dt_s = spec.numerics.mass_scaling_dt_s;
    Integrator integ(sc.model, is);
    EXPECT_TRUE(integ.initialize().ok());
    const Model& m = sc.model;
    const std::size_t n = m.nodes.size();
    std::vector<char> skip(n, 0);
    for (int i : m.fixed_nodes) skip[i] = 1;
    for (const auto& p : m.prescribed)
      for (int i : p.nodes) skip[i] = p.axis.isZero() ? 1 : skip[i];
    std::vector<Vec3> f(n), fd(n);
    std::vector<double> k(n), rate(n);
    while (integ.time() < spec.end_time_s) {
      EXPECT_TRUE(integ.step().ok());
      if (sc.contact->active_pairs() == 0) continue;
      ++out.contact;
      std::fill(k.begin(), k.end(), 0.0);
      std::fill(rate.begin(), rate.end(), 0.0);
      StepContext ctx;
      ctx.nodes = &m.nodes;
      ctx.want_stiffness = true;
      for (const auto& c : m.forces)
        c->gather(ctx, 0, n, {f.data(), fd.data(), k.data(), rate.data()});
      double w2max = 0.0, lim = 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        if (skip[i] != 0) continue;
        const double w2 = k[i] > 0.0 ? k[i] / m.nodes.mass[i] : 0.0, a = 0.5 * rate[i];
        w2max = std::max(w2max, w2);
        if (a > 0.0) lim = std::max(lim, std::sqrt(w2 + a * a) + a);
      }
      const double old_bound = std::min(2.0 * spec.numerics.dt_safety / std::sqrt(w2max),
                                        2.0 * kDampedStepFraction / lim);
      if (integ.stable_dt() != old_bound) ++out.differ;
      std::vector<double> inv(n);
      for (std::size_t i = 0; i < n; ++i) inv[i] = skip[i] != 0 ? 0.0 : 1.0 / m.nodes.mass[i];
      const double pair = sc.contact->dashpot_pair_limit_s(inv.data());
      if (integ.stable_dt() > kDampedStepFraction * pair * (1.0 + 1e-12)) ++out.beyond_pair_limit;
    }
    return out;
  };
  const Count def = count(js);
  EXPECT_TRUE(def.in_step);
  EXPECT_GT(def.contact, 100);
  EXPECT_EQ(def.beyond_pair_limit, 0);
  // The integrator takes exactly kDampedStepFraction x the pair limit when it binds:
  // StableStep.ContactDashpotAtTheWorstAllowedRatioAndSafetyStaysBounded (contact tests). In
  // this short scene it does not bind (the step is at most 0.63 of it), so the default's step
  // is the old bound too; in the coarse SDC 30° run it binds at about half the contact steps.
  js.numerics.contact_dashpot_in_step = false;
  const Count off = count(js);
  EXPECT_FALSE(off.in_step);
  EXPECT_GT(off.contact, 100);
  EXPECT_EQ(off.differ, 0);
  // ζ = 1 at the default dt_safety 0.8 (> 0.586): the scene takes the dashpot into the step
  // (StableStep.ContactDashpotAtTheWorstAllowedRatioAndSafetyStaysBounded, contact tests).
  js.numerics.contact_damping_ratio = 1.0;
  auto z1 = build_scene(js, js.numerics);
  ASSERT_TRUE(z1.ok());
  EXPECT_TRUE(z1.value()->contact->params().dashpot_in_step);
  js.numerics.contact_damping_ratio = 0.5;
  js.numerics.dt_safety = 0.87;  // just below 0.874, with contact_dashpot_in_step off
  auto below = build_scene(js, js.numerics);
  ASSERT_TRUE(below.ok());
  EXPECT_FALSE(below.value()->contact->params().dashpot_in_step);
}

TEST(Run, ExcessiveMassScalingFailsWithAReason) {
  // 1 ms mass scaling added 57 kg to the ~0.15 kg colon and the run exited 0; a stiff custom MR3
  // at the default step added 54 kg. Both must fail, at t = 0.
  JobSpec js = short_sdc_run(0.01, 0.001);
  js.numerics.mass_scaling_dt_s = 1e-3;
  Recorder rec;
  auto r = run(js, rec);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "mass_scaling_excessive") << r.error().message;
  JobSpec stiff = short_sdc_run(0.01, 0.001);
  stiff.material.name = "custom";
  stiff.material.c10_pa =
      1e8;  // Pa: E0 = 1.2 GPa, 4600 x he2019; the colon would get 13 x its mass
  stiff.material.c01_pa = 1e8;
  stiff.material.c11_pa = 1e8;
  Recorder rec2;
  auto r2 = run(stiff, rec2);
  ASSERT_FALSE(r2.ok());
  EXPECT_EQ(r2.error().code, "mass_scaling_excessive") << r2.error().message;
  // The default step on this mesh adds next to nothing before contact.
  Recorder rec3;
  auto ok = run(short_sdc_run(0.01, 0.001), rec3);
  ASSERT_TRUE(ok.ok()) << ok.error().message;
  EXPECT_LT(ok.value().added_mass_fraction, 0.01);
  EXPECT_LE(ok.value().added_mass_colon_kg + ok.value().added_mass_scope_kg,
            ok.value().added_mass_kg * (1.0 + 1e-12));
}

TEST(Run, TipPulledOutOfTheColonIsOutside) {
  // Drive at -5 m/s for 0.05 s: the tip, 10 mm inside at the start, ends 0.24 m behind the
  // splenic entry. Its nearest centre-line point is the splenic end (transverse), but it is out.
  JobSpec js = short_sdc_run(0.05, 0.005);
  js.motion = {{0.0, -5.0}, {1.0, -5.0}};
  Recorder rec;
  auto r = run(js, rec);
  ASSERT_TRUE(r.ok()) << r.error().code << ": " << r.error().message;
  EXPECT_EQ(r.value().final_tip_region, "outside");
  EXPECT_EQ(r.value().drive_stop_tip_region, "transverse");  // never pushes: the stop is t = 0
  JobSpec fwd = short_sdc_run(0.01, 0.005);
  Recorder rec2;
  auto r2 = run(fwd, rec2);
  ASSERT_TRUE(r2.ok());
  EXPECT_EQ(r2.value().final_tip_region, "transverse");
}

TEST(Run, RodContactAndFrictionGiveBitIdenticalResultsOnOneAndTwoThreads) {
  // Scope tilted 20 deg out of the colon's plane, tip 50 mm in: it starts 1.25 mm off the wall
  // and presses on it from ~6 ms, with stick friction (mu 0.3).
  auto once = [](int threads, Recorder& rec) {
    JobSpec js = short_sdc_run(0.02, 0.001);
    js.threads = threads;
    js.contact.friction = 0.3;
    js.numerics.entry_tilt_rad = 20.0 * std::numbers::pi / 180.0;
    js.numerics.tip_inside_m = 0.05;
    return run(js, rec);
  };
  Recorder a, b;
  auto ra = once(1, a), rb = once(2, b);
  ASSERT_TRUE(ra.ok()) << ra.error().message;
  ASSERT_TRUE(rb.ok()) << rb.error().message;
  EXPECT_GT(ra.value().peak_contact_force_n, 1.0);
  EXPECT_EQ(ra.value().steps, rb.value().steps);
  // Two threads really ran (OMP_THREAD_LIMIT=1 or OMP_DYNAMIC would compare 1 with 1).
  EXPECT_EQ(ra.value().threads_used, 1);
  EXPECT_EQ(rb.value().threads_used, 2);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t i = 0; i < a.samples.size(); ++i) {
    const Sample &x = a.samples[i], &y = b.samples[i];
    for (int k = 0; k < 3; ++k) ASSERT_EQ(x.tip_position_m[k], y.tip_position_m[k]) << i;
    ASSERT_EQ(x.contact_force_n, y.contact_force_n) << i;
    ASSERT_EQ(x.insertion_force_n, y.insertion_force_n) << i;
    ASSERT_EQ(x.damping_j, y.damping_j) << i;
    ASSERT_EQ(x.colon_internal_j, y.colon_internal_j) << i;
    ASSERT_EQ(x.scope_internal_j, y.scope_internal_j) << i;
    ASSERT_EQ(x.contact_j, y.contact_j) << i;
    ASSERT_EQ(x.transverse_deformation_m, y.transverse_deformation_m) << i;
  }
  // Penetration is reported against the wall thickness (issue 4: under 10 %).
  const RunSummary& s = ra.value();
  EXPECT_GT(s.max_penetration_m, 0.0);
  EXPECT_DOUBLE_EQ(s.max_penetration_wall_fraction, s.max_penetration_m / 0.002);
  EXPECT_EQ(s.penetration_within_tolerance, s.max_penetration_wall_fraction < 0.1);
}

#include "colonsim/jobs/spec.hpp"

TEST(MotionProfile, JobBoundaryDefaultMatchesSolverDefault) {
  const auto a = jobs::default_motion(), b = default_motion();
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_DOUBLE_EQ(a[i].t_s, b[i].t_s);
    EXPECT_DOUBLE_EQ(a[i].velocity_m_s, b[i].velocity_m_s);
  }
}
