// A synthetic run for tests of the queue, the workers and the API. Its numbers are made up.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <thread>

#include "colonsim/jobs/executor.hpp"
#include "colonsim/jobs/spec.hpp"
#include "colonsim/scenario.hpp"

namespace colonsim::jobs {

Result<RunSummary> fake_run(const JobSpec& spec, RunObserver& obs) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  MeshInfo mesh;
  mesh.colon_nodes_m = {0, 0, 0, 0.01, 0, 0, 0, 0.01, 0, 0.01, 0.01, 0};
  mesh.colon_triangles = {0, 1, 2, 1, 3, 2};
  mesh.scope_nodes_m = {0, 0, -0.01, 0, 0, -0.02};
  mesh.scope_segments = {0, 1};
  mesh.node_sets["transverse"] = {0, 1, 2, 3};
  obs.on_mesh(mesh);

  const double end_t = spec.end_time_s;  // s
  const double wall_per_sim_s = 2.0;     // s of wall time per simulated s
  const double step_wall_s = 0.01;       // s
  const long long n_steps = std::max(1LL, std::llround(end_t * wall_per_sim_s / step_wall_s));
  const double dt = end_t / static_cast<double>(n_steps);  // s
  const double sample_dt = std::max(spec.output.sample_interval_s, end_t / 5000.0);
  const double frame_dt = std::max(spec.output.frame_interval_s, end_t / 200.0);
  const double beta_deg = spec.beta_rad * 180.0 / std::numbers::pi;
  const bool fail_halfway = spec.contact.friction == 1.5;
  const auto& motion = spec.motion.empty() ? scenario::default_motion() : spec.motion;
  // The drive stops where the spec's profile does (end_t if it still pushes then).
  const double t_stop = scenario::drive_stop_time(motion, end_t);  // s
  // A push that advances the scope less than the /motion warning's 10 mm (spec_warnings: m/s
  // typed as mm/s) never reaches the wall: no contact, no deformation.
  const bool contact = scenario::motion_advance(motion, end_t) >= kMinAdvanceWarningM;
  // With friction under the regularized law the deformation creeps on after the drive stops, as
  // that law does (docs/reproduction.md, session 9): the final value is not settled.
  const bool creeps = spec.contact.friction_law == "regularized" && spec.contact.friction > 0.0;
  const double final_m =
      contact ? 1e-3 * (10.0 + 0.1 * beta_deg + (13.3 - spec.scope.diameter_m * 1e3)) : 0.0;
  // The synthetic deformation (m): linear in t up to the drive stop, then held (or creeping at
  // kCreep, ending at final_m).
  constexpr double kCreep = 2e-3;  // m/s: 0.2 mm over the last 0.1 s, over the 0.1 mm threshold
  const double creep = creeps && contact ? kCreep : 0.0;
  const double at_stop_m = std::max(0.0, final_m - creep * (end_t - t_stop));
  auto deformation = [&](double t) {
    if (t >= t_stop) return std::max(0.0, final_m - creep * (end_t - t));
    return t_stop > 0.0 ? at_stop_m * t / t_stop : at_stop_m;
  };
  constexpr double kContactStiffness = 100.0;  // N/m: 1 N of contact force per 10 mm
  constexpr double kKineticRatio = 0.05;       // 1: colon kinetic / internal while driving

  double next_sample = 0.0, next_frame = 0.0, max_u = 0.0, peak_contact_n = 0.0;
  long long contact_samples = 0;
  RunSummary sum;
  for (long long k = 1; k <= n_steps; ++k) {
    std::this_thread::sleep_for(std::chrono::duration<double>(step_wall_s));
    if (obs.cancel_requested()) return Error{"cancelled", "cancelled during the synthetic run"};
    const double t = dt * static_cast<double>(k);
    const double u = deformation(t);  // m
    max_u = std::max(max_u, u);
    while (next_sample <= t + 1e-12) {
      Sample s;
      s.t_s = next_sample;
      s.transverse_deformation_m = deformation(next_sample);
      s.lateral_deformation_m = 0.2 * s.transverse_deformation_m;
      s.insertion_force_n = 2.0 * next_sample;
      s.contact_force_n = kContactStiffness * s.transverse_deformation_m;
      s.colon_internal_j = 1e-3 * next_sample;
      s.colon_kinetic_j = next_sample < t_stop ? kKineticRatio * s.colon_internal_j : 0.0;
      s.external_work_j = 1e-3 * next_sample;
      peak_contact_n = std::max(peak_contact_n, s.contact_force_n);
      if (s.contact_force_n > 0.0) ++contact_samples;
      obs.on_sample(s);
      next_sample += sample_dt;
    }
    if (next_frame <= t + 1e-12) {
      Frame f;
      f.t_s = t;
      f.colon_nodes_m = mesh.colon_nodes_m;
      for (std::size_t i = 2; i < f.colon_nodes_m.size(); i += 3) f.colon_nodes_m[i] -= u;
      f.scope_nodes_m = mesh.scope_nodes_m;
      obs.on_frame(f);
      next_frame += frame_dt;
    }
    const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
    const double frac = t / end_t;
    obs.on_progress({frac, t, k, frac > 0 ? elapsed * (1.0 - frac) / frac : 0.0});
    if (fail_halfway && t >= end_t / 2) {
      return Error{"unstable", "synthetic failure (fake runner, contact.friction = 1.5)"};
    }
  }
  sum.final_deformation_m = final_m;
  sum.final_lateral_deformation_m = 0.2 * final_m;
  sum.max_deformation_m = max_u;
  // The deformation never falls: its range over the last window is its rise there.
  sum.final_deformation_range_m = final_m - deformation(std::max(0.0, end_t - kFinalWindowS));
  sum.drive_stop_time_s = t_stop;
  sum.drive_stop_deformation_m = deformation(t_stop);
  // A synthetic tip: in the ascending colon at the drive stop and at the end.
  sum.drive_stop_tip_s_m = sum.final_tip_s_m = 0.05;
  sum.drive_stop_tip_region = sum.final_tip_region = "ascending";
  sum.peak_insertion_force_n = 2.0 * end_t;
  sum.peak_contact_force_n = peak_contact_n;
  // In contact from the first sample with a deformation; the kinetic / internal ratio stays at
  // kKineticRatio (under 10 %) throughout: quasi-static.
  sum.ratio_samples = contact_samples;
  sum.max_kinetic_internal_ratio = contact ? kKineticRatio : 0.0;
  const double below = contact_samples > 0 ? 1.0 : 0.0;
  sum.fraction_time_ratio_below_10pct = below;
  sum.fraction_time_deformational_ratio_below_10pct = below;
  sum.fraction_time_colon_ratio_below_10pct = below;
  // A synthetic penetration, checked against the wall as colonsim::run checks it (run.hpp).
  sum.max_penetration_m = contact ? 0.1e-3 : 0.0;
  sum.max_penetration_wall_fraction = sum.max_penetration_m / spec.colon.wall_thickness_m;
  sum.penetration_within_tolerance = sum.max_penetration_wall_fraction < kPenetrationTolerance;
  // 1 g of synthetic mass scaling, all on the colon; a made-up fraction of its own mass.
  sum.added_mass_kg = sum.added_mass_colon_kg = 1e-3;  // kg
  sum.added_mass_fraction = 1e-3;                      // 1
  sum.steps = n_steps;
  sum.dt_s = dt;
  sum.wall_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  sum.colon_nodes = 4;
  sum.colon_triangles = 2;
  sum.scope_nodes = 2;
  return sum;
}

}  // namespace colonsim::jobs
