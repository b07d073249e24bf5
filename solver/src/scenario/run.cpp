// run(spec, observer): the insertion scenario of ../shared/docs/scenario.md, end to end.
#include "colonsim/run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "colonsim/scenario.hpp"

namespace colonsim {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

MeshInfo mesh_info(const scenario::Scene& sc) {
  MeshInfo mi;
  const auto& nd = sc.model.nodes;
  for (int i = 0; i < sc.n_colon; ++i)
    for (int k = 0; k < 3; ++k) mi.colon_nodes_m.push_back(nd.x0[sc.colon_first + i][k]);
  for (const auto& t : sc.colon.mesh.tri)
    mi.colon_triangles.insert(mi.colon_triangles.end(), t.begin(), t.end());
  for (int i = 0; i < sc.n_scope; ++i)
    for (int k = 0; k < 3; ++k) mi.scope_nodes_m.push_back(nd.x0[sc.scope_first + i][k]);
  for (int i = 0; i + 1 < sc.n_scope; ++i)
    mi.scope_segments.insert(mi.scope_segments.end(), {i, i + 1});
  mi.node_sets = sc.colon.mesh.node_sets;
  return mi;
}

Frame make_frame(const scenario::Scene& sc, double t) {
  Frame f;
  f.t_s = t;
  const auto& x = sc.model.nodes.x;
  f.colon_nodes_m.reserve(static_cast<size_t>(3 * sc.n_colon));
  for (int i = 0; i < sc.n_colon; ++i)
    for (int k = 0; k < 3; ++k) f.colon_nodes_m.push_back(x[sc.colon_first + i][k]);
  for (int i = 0; i < sc.n_scope; ++i)
    for (int k = 0; k < 3; ++k) f.scope_nodes_m.push_back(x[sc.scope_first + i][k]);
  return f;
}

}  // namespace

double final_window_range(const std::vector<double>& t, const std::vector<double>& values,
                          double window_s) {
  const std::size_t n = std::min(t.size(), values.size());
  if (n == 0) return 0.0;
  const double t0 = t[n - 1] - window_s;
  double lo = values[n - 1], hi = values[n - 1];
  for (std::size_t i = n; i-- > 0 && t[i] >= t0 - 1e-12;) {
    lo = std::min(lo, values[i]);
    hi = std::max(hi, values[i]);
  }
  return hi - lo;
}

double sample_at(const std::vector<double>& t, const std::vector<double>& values, double tq) {
  const std::size_t n = std::min(t.size(), values.size());
  if (n == 0) return 0.0;
  if (tq <= t[0]) return values[0];
  for (std::size_t i = 1; i < n; ++i) {
    if (tq <= t[i]) {
      const double a = t[i] > t[i - 1] ? (tq - t[i - 1]) / (t[i] - t[i - 1]) : 1.0;
      return (1.0 - a) * values[i - 1] + a * values[i];
    }
  }
  return values[n - 1];
}

bool energy_is_plausible(double internal_j, double external_work_j, double damping_j) {
  const double bound = kEnergyPlausibleFactor * std::max(internal_j, kEnergyFloorJ);
  return std::abs(external_work_j) <= bound && std::abs(damping_j) <= bound;
}

Result<RunSummary> run(const JobSpec& spec, RunObserver& observer) {
  return scenario::run_with(spec, spec.numerics, observer);
}

namespace scenario {

Result<RunSummary> run_with(const JobSpec& spec, const Settings& st, RunObserver& observer) {
  const auto wall0 = Clock::now();
  if (!(spec.end_time_s > 0.0)) return Error{"invalid_model", "end_time_s must be positive"};
  if (!(spec.output.sample_interval_s > 0.0) || !(spec.output.frame_interval_s > 0.0))
    return Error{"invalid_model", "output intervals must be positive"};
  JobSpec js = spec;
  if (js.motion.empty()) js.motion = default_motion();
  auto built = build_scene(js, st);
  if (!built) return built.error();
  Scene& sc = *built.value();

  IntegratorSettings is;
  is.dt_safety = st.dt_safety;
  is.mass_scaling_dt_s = st.mass_scaling_dt_s;
  is.max_added_mass_fraction = st.max_added_mass_fraction;
  is.threads = std::max(1, js.threads);
  Integrator integ(sc.model, is);
  if (auto r = integ.initialize(); !r) return r.error();

  RunSummary sum;
  sum.colon_nodes = sc.n_colon;
  sum.colon_triangles = static_cast<int>(sc.colon.mesh.tri.size());
  sum.scope_nodes = sc.n_scope;
  sum.dt_s = integ.dt();
  observer.on_mesh(mesh_info(sc));

  const auto& nd = sc.model.nodes;
  const int tip = sc.scope_first + sc.n_scope - 1;
  double next_sample = 0.0, next_frame = 0.0;
  double max_pen_interval = 0.0, max_contact_force = 0.0;
  bool contact_started = false;
  long long ratio_samples = 0, ratio_below = 0, def_below = 0, colon_below = 0;
  // J, over the samples: the largest |E_total - W_ext - E0| and the largest energy scale
  // max(|W_ext|, |E_total|, |E0|). Their ratio is the run's balance error: the per-sample ratio
  // is O(1) in the first steps of a run that starts at rest, where both are ~0.
  double imbalance_max_j = 0.0, energy_scale_max_j = 0.0;
  auto last_poll = Clock::now();
  Sample last{};
  std::vector<double> sample_t, sample_u;  // s, m: transverse deformation history
  std::vector<double> sample_tip_s;        // m, centre-line arc length nearest the tip
  std::vector<double> sample_tip_out;      // 1 when the tip is past an open end, else 0

  // The summary (final range, drive-stop value, energy ratios) is kept at least every
  // kSummaryIntervalS whatever output.sample_interval_s is; only the output schedule's samples
  // go to the observer. With the default 1e-3 s both schedules are one.
  auto take_sample = [&](double t, bool emit) {
    Sample s;
    s.t_s = t;
    const EnergyReport e = integ.energies();
    s.colon_kinetic_j = e.kinetic_j[sc.colon_body];
    s.colon_internal_j = e.internal_j[sc.colon_body];
    s.scope_kinetic_j = e.kinetic_j[sc.scope_body];
    s.scope_internal_j = e.internal_j[sc.scope_body];
    s.contact_j = e.contact_j;
    s.damping_j = e.damping_j;
    s.external_work_j = e.external_work_j;
    s.energy_balance_error = e.balance_error;
    imbalance_max_j = std::max(imbalance_max_j, e.imbalance_j);
    energy_scale_max_j = std::max(energy_scale_max_j, e.energy_scale_j);
    double umax = 0.0, ulat = 0.0;
    for (int n : sc.transverse_nodes) {
      const Vec3 u = nd.x[n] - nd.x0[n];
      umax = std::max(umax, u.norm());
      ulat = std::max(ulat, std::abs(u.dot(sc.lateral)));
    }
    s.transverse_deformation_m = umax;
    s.lateral_deformation_m = ulat;
    s.insertion_force_n = integ.reaction_force(0).dot(sc.insertion_axis);
    s.contact_force_n = sc.contact->normal_force_n();
    const double stretch = sc.shell->peak_stretch(nd.x);
    s.peak_wall_stretch = stretch;
    s.max_penetration_m = max_pen_interval;
    for (int k = 0; k < 3; ++k) s.tip_position_m[k] = nd.x[tip][k];
    if (emit) max_pen_interval = 0.0;  // the output sample covers its whole interval
    // Scope KE relative to the prescribed sliding along its own tangent, v_d(t) τ_i.
    const double vd = motion_velocity(js.motion, t);
    double ke_rel = 0.0;
    for (int i = 0; i < sc.n_scope; ++i) {
      const int g = sc.scope_first + i;
      const int a = i > 0 ? g - 1 : g, b = i + 1 < sc.n_scope ? g + 1 : g;
      const Vec3 tau = (nd.x[b] - nd.x[a]).normalized();
      ke_rel += 0.5 * nd.mass[g] * (nd.v[g] - vd * tau).squaredNorm();
    }
    s.scope_kinetic_relative_j = ke_rel;

    // Summary bookkeeping.
    if (s.contact_force_n > 0.0) contact_started = true;
    if (contact_started) {
      const double ke = s.colon_kinetic_j + s.scope_kinetic_j;
      const double ie = s.colon_internal_j + s.scope_internal_j;
      const double ratio = ie > 0.0 ? ke / ie : std::numeric_limits<double>::infinity();
      ++ratio_samples;
      if (ratio < 0.1) ++ratio_below;
      if (std::isfinite(ratio))
        sum.max_kinetic_internal_ratio = std::max(sum.max_kinetic_internal_ratio, ratio);
      const double kd = s.colon_kinetic_j + s.scope_kinetic_relative_j;
      const double rdef = ie > 0.0 ? kd / ie : std::numeric_limits<double>::infinity();
      if (rdef < 0.1) ++def_below;
      if (std::isfinite(rdef))
        sum.max_deformational_ratio = std::max(sum.max_deformational_ratio, rdef);
      if (s.colon_kinetic_j < 0.1 * s.colon_internal_j) ++colon_below;
    }
    sum.max_deformation_m = std::max(sum.max_deformation_m, umax);
    sample_t.push_back(t);
    sample_u.push_back(umax);
    sample_tip_s.push_back(sc.colon.centerline.closest_s(nd.x[tip]));
    sample_tip_out.push_back(sc.colon.centerline.beyond_ends(nd.x[tip]) ? 1.0 : 0.0);
    sum.peak_insertion_force_n =
        std::max(sum.peak_insertion_force_n, std::abs(s.insertion_force_n));
    sum.peak_wall_stretch = std::max(sum.peak_wall_stretch, stretch);
    last = s;
    if (emit) observer.on_sample(s);
  };

  const double summary_interval_s = std::min(js.output.sample_interval_s, kSummaryIntervalS);
  take_sample(0.0, true);
  next_sample = js.output.sample_interval_s;
  double next_summary = summary_interval_s;
  observer.on_frame(make_frame(sc, 0.0));
  next_frame = js.output.frame_interval_s;
  std::optional<Error> failure;
  while (integ.time() < js.end_time_s * (1.0 - 1e-12)) {
    if (auto r = integ.step(); !r) {
      failure = r.error();
      break;
    }
    sum.dt_s = std::min(sum.dt_s, integ.dt());
    const double pen = sc.contact->max_penetration_m();
    max_pen_interval = std::max(max_pen_interval, pen);
    sum.max_penetration_m = std::max(sum.max_penetration_m, pen);
    max_contact_force = std::max(max_contact_force, sc.contact->normal_force_n());
    const double t = integ.time();
    // The run's last state is always an output sample (the final values are read from it).
    const bool end = t >= js.end_time_s * (1.0 - 1e-12);
    const bool output_due = end || t >= next_sample - 1e-12;
    const bool summary_due = t >= next_summary - 1e-12;
    if (output_due || summary_due) {
      take_sample(t, output_due);
      while (next_sample <= t + 1e-12) next_sample += js.output.sample_interval_s;
      while (next_summary <= t + 1e-12) next_summary += summary_interval_s;
    }
    if (t >= next_frame - 1e-12) {
      observer.on_frame(make_frame(sc, t));
      while (next_frame <= t + 1e-12) next_frame += js.output.frame_interval_s;
    }
    const auto now = Clock::now();
    if (now - last_poll > std::chrono::milliseconds(50)) {
      last_poll = now;
      if (observer.cancel_requested()) return Error{"cancelled", "the run was cancelled"};
      Progress p;
      p.sim_time_s = t;
      p.fraction = std::min(1.0, t / js.end_time_s);
      p.step = integ.steps();
      const double el = seconds_since(wall0);
      p.eta_s = p.fraction > 0.0 ? el * (1.0 - p.fraction) / p.fraction : 0.0;
      observer.on_progress(p);
    }
  }
  if (failure) return *failure;
  if (last.t_s < integ.time()) take_sample(integ.time(), true);
  Progress p;
  p.fraction = 1.0;
  p.sim_time_s = integ.time();
  p.step = integ.steps();
  observer.on_progress(p);

  sum.final_deformation_m = last.transverse_deformation_m;
  sum.final_lateral_deformation_m = last.lateral_deformation_m;
  sum.final_deformation_range_m = final_window_range(sample_t, sample_u, kFinalWindowS);
  sum.drive_stop_time_s = drive_stop_time(js.motion, js.end_time_s);
  sum.drive_stop_deformation_m = sample_at(sample_t, sample_u, sum.drive_stop_time_s);
  sum.drive_stop_tip_s_m = sample_at(sample_t, sample_tip_s, sum.drive_stop_time_s);
  sum.final_tip_s_m = sample_tip_s.empty() ? 0.0 : sample_tip_s.back();
  const auto& cl = sc.colon.centerline;
  sum.drive_stop_tip_region = sample_at(sample_t, sample_tip_out, sum.drive_stop_time_s) >= 0.5
                                  ? std::string("outside")
                                  : cl.region(sum.drive_stop_tip_s_m);
  sum.final_tip_region = cl.region_of(nd.x[tip]);
  sum.peak_contact_force_n = max_contact_force;
  sum.energy_balance_error = energy_scale_max_j > 0.0 ? imbalance_max_j / energy_scale_max_j : 0.0;
  if (!(sum.energy_balance_error <= kMaxEnergyBalanceError))
    return Error{"unstable", "energy balance error " +
                                 std::to_string(100.0 * sum.energy_balance_error) +
                                 " % of the run's energy scale exceeds " +
                                 std::to_string(100.0 * kMaxEnergyBalanceError) +
                                 " %: the results are not trustworthy"};
  auto frac = [&](long long below) {
    return ratio_samples > 0 ? static_cast<double>(below) / static_cast<double>(ratio_samples)
                             : 1.0;
  };
  sum.fraction_time_ratio_below_10pct = frac(ratio_below);
  sum.fraction_time_deformational_ratio_below_10pct = frac(def_below);
  sum.fraction_time_colon_ratio_below_10pct = frac(colon_below);
  sum.ratio_samples = ratio_samples;
  sum.added_mass_kg = integ.added_mass_kg();
  sum.added_mass_colon_kg = integ.added_mass_by_body_kg()[sc.colon_body];
  sum.added_mass_scope_kg = integ.added_mass_by_body_kg()[sc.scope_body];
  for (std::size_t b = 0; b < integ.body_mass_kg().size(); ++b)
    sum.added_mass_fraction = std::max(sum.added_mass_fraction,
                                       integ.added_mass_by_body_kg()[b] / integ.body_mass_kg()[b]);
  sum.max_penetration_wall_fraction = sum.max_penetration_m / js.colon.wall_thickness_m;
  sum.penetration_within_tolerance = sum.max_penetration_wall_fraction < kPenetrationTolerance;
  sum.mass_scaling_energy_j = integ.energies().mass_scaling_j;
  sum.final_internal_energy_j = last.colon_internal_j + last.scope_internal_j;
  sum.final_external_work_j = last.external_work_j;
  sum.final_damping_j = last.damping_j;
  sum.energy_plausible = energy_is_plausible(sum.final_internal_energy_j, sum.final_external_work_j,
                                             sum.final_damping_j);
  sum.steps = integ.steps();
  sum.threads_used = integ.threads_used();
  sum.wall_time_s = seconds_since(wall0);
  return sum;
}

}  // namespace scenario
}  // namespace colonsim
