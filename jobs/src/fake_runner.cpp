// A synthetic run for tests of the queue, the workers and the API. Its numbers are made up.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <thread>

#include "colonsim/jobs/executor.hpp"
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
  const double final_m = 1e-3 * (10.0 + 0.1 * beta_deg + (13.3 - spec.scope.diameter_m * 1e3));
  const bool fail_halfway = spec.contact.friction == 1.5;

  double next_sample = 0.0, next_frame = 0.0, max_u = 0.0;
  RunSummary sum;
  for (long long k = 1; k <= n_steps; ++k) {
    std::this_thread::sleep_for(std::chrono::duration<double>(step_wall_s));
    if (obs.cancel_requested()) return Error{"cancelled", "cancelled during the synthetic run"};
    const double t = dt * static_cast<double>(k);
    const double u = final_m * std::min(1.0, t / end_t);  // m
    max_u = std::max(max_u, u);
    while (next_sample <= t + 1e-12) {
      Sample s;
      s.t_s = next_sample;
      s.transverse_deformation_m = final_m * std::min(1.0, next_sample / end_t);
      s.lateral_deformation_m = 0.2 * s.transverse_deformation_m;
      s.insertion_force_n = 2.0 * next_sample;
      s.colon_internal_j = 1e-3 * next_sample;
      s.external_work_j = 1e-3 * next_sample;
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
  // The synthetic deformation ramps linearly to final_m at end_t.
  sum.final_deformation_range_m = final_m * std::min(1.0, kFinalWindowS / end_t);
  // The drive stops where the spec's profile does; the synthetic deformation is linear in t.
  sum.drive_stop_time_s = scenario::drive_stop_time(
      spec.motion.empty() ? scenario::default_motion() : spec.motion, end_t);
  sum.drive_stop_deformation_m = final_m * std::min(1.0, sum.drive_stop_time_s / end_t);
  // A synthetic tip: in the ascending colon at the drive stop and at the end.
  sum.drive_stop_tip_s_m = sum.final_tip_s_m = 0.05;
  sum.drive_stop_tip_region = sum.final_tip_region = "ascending";
  sum.peak_insertion_force_n = 2.0 * end_t;
  // A synthetic penetration, checked against the wall as colonsim::run checks it (run.hpp).
  sum.max_penetration_m = 0.1e-3;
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
