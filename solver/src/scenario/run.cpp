// run(spec, observer): the insertion scenario of docs/reproduction.md, end to end.
#include "colonsim/run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>

#include "colonsim/scenario.hpp"
#include "colonsim/state_io.hpp"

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

namespace {

/// Every double of a Sample, in declaration order (checkpoints).
template <class S, class F>
void each_double(S& s, F f) {
  static_assert(sizeof(Sample) == 19 * sizeof(double), "a Sample field is missing here");
  for (auto* v :
       {&s.t_s, &s.colon_kinetic_j, &s.colon_internal_j, &s.scope_kinetic_j, &s.scope_internal_j,
        &s.contact_j, &s.damping_j, &s.external_work_j, &s.energy_balance_error,
        &s.transverse_deformation_m, &s.lateral_deformation_m, &s.insertion_force_n,
        &s.contact_force_n, &s.peak_wall_stretch, &s.max_penetration_m, &s.tip_position_m[0],
        &s.tip_position_m[1], &s.tip_position_m[2], &s.scope_kinetic_relative_j})
    f(*v);
}

void save_sample(StateWriter& w, const Sample& s) {
  each_double(s, [&](const double& v) { w.f64(v); });
}
bool restore_sample(StateReader& r, Sample& s) {
  each_double(s, [&](double& v) { r.f64(v); });
  return r.ok();
}

/// What the run loop carries from one step to the next, besides the integrator.
struct LoopState {
  double next_sample = 0.0, next_frame = 0.0, next_summary = 0.0;
  double max_pen_interval = 0.0, max_contact_force = 0.0;
  bool contact_started = false;
  long long ratio_samples = 0, ratio_below = 0, def_below = 0, colon_below = 0;
  // J, over the samples: the largest |E_total - W_ext - E0| and the largest energy scale
  // max(|W_ext|, |E_total|, |E0|). Their ratio is the run's balance error: the per-sample ratio
  // is O(1) in the first steps of a run that starts at rest, where both are ~0.
  double imbalance_max_j = 0.0, energy_scale_max_j = 0.0;
  Sample last{};
  std::vector<double> sample_t, sample_u;  // s, m: transverse deformation history
  std::vector<double> sample_tip_s;        // m, centre-line arc length nearest the tip
  std::vector<double> sample_tip_out;      // 1 when the tip is past an open end, else 0
  /// The summary's running extremes (RunSummary fields of the same names).
  double dt_s = 0.0, max_kinetic_internal_ratio = 0.0, max_deformational_ratio = 0.0;
  double max_deformation_m = 0.0, peak_insertion_force_n = 0.0, peak_wall_stretch = 1.0;
  double max_penetration_m = 0.0;
  /// Emitted samples and frames, kept when the observer wants checkpoints.
  std::vector<Sample> emitted;
  std::vector<Frame> frames;

  void save(StateWriter& w) const {
    w.tag("loop");
    for (double v : {next_sample, next_frame, next_summary, max_pen_interval, max_contact_force,
                     imbalance_max_j, energy_scale_max_j, dt_s, max_kinetic_internal_ratio,
                     max_deformational_ratio, max_deformation_m, peak_insertion_force_n,
                     peak_wall_stretch, max_penetration_m})
      w.f64(v);
    w.boolean(contact_started);
    for (long long v : {ratio_samples, ratio_below, def_below, colon_below}) w.i64(v);
    save_sample(w, last);
    for (const auto* v : {&sample_t, &sample_u, &sample_tip_s, &sample_tip_out}) w.vec(*v);
    w.u64(emitted.size());
    for (const auto& s : emitted) save_sample(w, s);
    w.u64(frames.size());
    for (const auto& f : frames) {
      w.f64(f.t_s);
      w.vec(f.colon_nodes_m);
      w.vec(f.scope_nodes_m);
    }
  }
  bool restore(StateReader& r) {
    if (!r.tag("loop")) return false;
    for (double* v : {&next_sample, &next_frame, &next_summary, &max_pen_interval,
                      &max_contact_force, &imbalance_max_j, &energy_scale_max_j, &dt_s,
                      &max_kinetic_internal_ratio, &max_deformational_ratio, &max_deformation_m,
                      &peak_insertion_force_n, &peak_wall_stretch, &max_penetration_m})
      r.f64(*v);
    r.boolean(contact_started);
    for (long long* v : {&ratio_samples, &ratio_below, &def_below, &colon_below}) r.i64(*v);
    restore_sample(r, last);
    r.vec(sample_t);
    for (auto* v : {&sample_u, &sample_tip_s, &sample_tip_out}) r.vec_n(*v, sample_t.size());
    std::size_t n = 0;
    if (!r.u64(n)) return false;
    if (n > (std::size_t{1} << 32)) return r.fail("too many samples");
    emitted.resize(n);
    for (auto& s : emitted)
      if (!restore_sample(r, s)) return false;
    if (!r.u64(n)) return false;
    if (n > (std::size_t{1} << 32)) return r.fail("too many frames");
    frames.resize(n);
    for (auto& f : frames) {
      r.f64(f.t_s);
      r.vec(f.colon_nodes_m);
      r.vec(f.scope_nodes_m);
    }
    return r.ok();
  }
};

/// FNV-1a, 64 bit, over raw bytes.
struct Fnv {
  std::uint64_t h = 1469598103934665603ULL;
  void bytes(const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ c[i]) * 1099511628211ULL;
  }
  template <class T>
  void pod(const T& v) {
    bytes(&v, sizeof v);
  }
};

/// Fingerprint of the scene as the run starts from zero: every node's reference position,
/// lumped mass (after the mass scaling of t = 0) and body, the contributors, the first stable
/// step (which the material, the contact and the mass scaling set), and every field of the spec
/// and the numerical settings. A checkpoint of another scene is refused.
std::uint64_t scene_fingerprint(const Scene& sc, const Integrator& integ, const JobSpec& js,
                                const Settings& st) {
  Fnv f;
  const auto& nd = sc.model.nodes;
  f.pod(nd.size());
  for (std::size_t i = 0; i < nd.size(); ++i) {
    for (int k = 0; k < 3; ++k) f.pod(nd.x0[i][k]);
    f.pod(nd.mass[i]);
    f.pod(nd.body[i]);
  }
  for (const auto& c : sc.model.forces) {
    const std::string n = c->name();
    f.bytes(n.data(), n.size());
    f.pod(c->num_items());
  }
  f.pod(sc.model.fixed_nodes.size());
  f.pod(sc.model.prescribed.size());
  f.pod(sc.model.direction_constraints.size());
  f.pod(integ.dt());
  f.pod(integ.stable_dt());
  // Every field of the spec and settings but threads (results do not depend on them); a field
  // added to JobSpec belongs here too.
  const auto str = [&](const std::string& v) {
    f.pod(v.size());
    f.bytes(v.data(), v.size());
  };
  const auto& sp = js.scope;
  str(sp.name);
  for (double v : {sp.diameter_m, sp.length_m, sp.youngs_modulus_pa, sp.poisson_ratio,
                   sp.density_kg_m3, js.beta_rad, js.release_time_s, js.end_time_s})
    f.pod(v);
  const auto& m = js.material;
  str(m.name);
  str(m.model);
  f.pod(m.effects.size());
  for (const auto& e : m.effects) str(e);
  str(m.fibre_axis);
  for (double v : {m.c10_pa, m.c01_pa, m.c11_pa, m.density_kg_m3, m.k1_pa, m.k2, m.jm, m.mullins_r,
                   m.mullins_m_pa})
    f.pod(v);
  for (const auto* v : {&m.prony_g, &m.prony_tau_s, &m.base_params}) {
    f.pod(v->size());
    for (double x : *v) f.pod(x);
  }
  str(js.mesh.preset);
  f.pod(js.mesh.element_size_m);
  const auto& c = js.colon;
  for (double v : {c.inner_diameter_m, c.wall_thickness_m, c.apex_radius_m, c.ascending_length_m,
                   c.flexure_radius_m, c.flexure_span_m})
    f.pod(v);
  str(c.ascending_end);
  f.pod(js.motion.size());
  for (const auto& p : js.motion) {
    f.pod(p.t_s);
    f.pod(p.velocity_m_s);
  }
  f.pod(js.contact.friction);
  str(js.contact.friction_law);
  for (const NumericsSpec* n : {&js.numerics, &st}) {
    for (double v :
         {n->rod_segment_m, n->tip_inside_m, n->entry_tilt_rad, n->contact_stiffness_scale,
          n->contact_hardening_fraction, n->contact_damping_ratio, n->contact_margin_m,
          n->colon_damping_per_s, n->scope_damping_per_s, n->scope_relative_damping_per_s,
          n->bending_scale, n->dt_safety, n->mass_scaling_dt_s, n->max_added_mass_fraction})
      f.pod(v);
    f.pod(n->contact_dashpot_in_step);
  }
  f.pod(js.output.sample_interval_s);
  f.pod(js.output.frame_interval_s);
  f.pod(js.output.vtk);
  return f.h;
}

constexpr const char* kCheckpointTag = "colonsim-run-checkpoint";

struct Setup {
  std::unique_ptr<Scene> scene;
  std::unique_ptr<Integrator> integ;
  std::uint64_t fingerprint = 0;
};

Result<Setup> set_up(const JobSpec& js, const Settings& st) {
  auto built = build_scene(js, st);
  if (!built) return built.error();
  Setup s;
  s.scene = std::move(built.value());
  IntegratorSettings is;
  is.dt_safety = st.dt_safety;
  is.mass_scaling_dt_s = st.mass_scaling_dt_s;
  is.max_added_mass_fraction = st.max_added_mass_fraction;
  is.threads = std::max(1, js.threads);
  s.integ = std::make_unique<Integrator>(s.scene->model, is);
  if (auto r = s.integ->initialize(); !r) return r.error();
  s.fingerprint = scene_fingerprint(*s.scene, *s.integ, js, st);
  return s;
}

/// Reads a checkpoint into `setup` and `loop`; "" when it fits, else why not (the setup is then
/// spoiled and must be built again).
std::string restore_checkpoint(const std::string& bytes, Setup& setup, LoopState& loop) {
  StateReader r(bytes);
  std::size_t format = 0;
  std::uint64_t fp = 0;
  if (!r.tag(kCheckpointTag) || !r.u64(format)) return "not a run checkpoint";
  if (format != static_cast<std::size_t>(kRunCheckpointFormat))
    return "checkpoint format " + std::to_string(format) + ", this binary reads " +
           std::to_string(kRunCheckpointFormat);
  if (!r.pod(fp)) return "truncated";
  if (fp != setup.fingerprint) return "the checkpoint is of another scene (spec or binary)";
  LoopState l;
  if (!l.restore(r)) return "loop state: " + r.error();
  if (auto ok = setup.integ->restore_state(r); !ok) return ok.error().message;
  if (!r.tag("end") || !r.at_end()) return "trailing bytes: " + r.error();
  loop = std::move(l);
  return "";
}

}  // namespace

Result<RunSummary> run_with(const JobSpec& spec, const Settings& st, RunObserver& observer) {
  const auto wall0 = Clock::now();
  if (!(spec.end_time_s > 0.0)) return Error{"invalid_model", "end_time_s must be positive"};
  if (!(spec.output.sample_interval_s > 0.0) || !(spec.output.frame_interval_s > 0.0))
    return Error{"invalid_model", "output intervals must be positive"};
  JobSpec js = spec;
  if (js.motion.empty()) js.motion = default_motion();
  auto setup = set_up(js, st);
  if (!setup) return setup.error();
  const bool keep = observer.wants_checkpoints();
  LoopState L;
  bool resumed = false;
  if (std::string bytes = observer.resume_state(); !bytes.empty()) {
    const std::string why = restore_checkpoint(bytes, setup.value(), L);
    if (why.empty()) {
      resumed = true;
    } else {
      observer.on_resume_refused(why);
      L = LoopState{};
      setup = set_up(js, st);
      if (!setup) return setup.error();
    }
  }
  Scene& sc = *setup.value().scene;
  Integrator& integ = *setup.value().integ;
  const std::uint64_t fingerprint = setup.value().fingerprint;

  RunSummary sum;
  sum.colon_nodes = sc.n_colon;
  sum.colon_triangles = static_cast<int>(sc.colon.mesh.tri.size());
  sum.scope_nodes = sc.n_scope;
  if (!resumed) L.dt_s = integ.dt();
  observer.on_mesh(mesh_info(sc));

  const auto& nd = sc.model.nodes;
  const int tip = sc.scope_first + sc.n_scope - 1;
  auto last_poll = Clock::now();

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
    L.imbalance_max_j = std::max(L.imbalance_max_j, e.imbalance_j);
    L.energy_scale_max_j = std::max(L.energy_scale_max_j, e.energy_scale_j);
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
    s.max_penetration_m = L.max_pen_interval;
    for (int k = 0; k < 3; ++k) s.tip_position_m[k] = nd.x[tip][k];
    if (emit) L.max_pen_interval = 0.0;  // the output sample covers its whole interval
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
    if (s.contact_force_n > 0.0) L.contact_started = true;
    if (L.contact_started) {
      const double ke = s.colon_kinetic_j + s.scope_kinetic_j;
      const double ie = s.colon_internal_j + s.scope_internal_j;
      const double ratio = ie > 0.0 ? ke / ie : std::numeric_limits<double>::infinity();
      ++L.ratio_samples;
      if (ratio < 0.1) ++L.ratio_below;
      if (std::isfinite(ratio))
        L.max_kinetic_internal_ratio = std::max(L.max_kinetic_internal_ratio, ratio);
      const double kd = s.colon_kinetic_j + s.scope_kinetic_relative_j;
      const double rdef = ie > 0.0 ? kd / ie : std::numeric_limits<double>::infinity();
      if (rdef < 0.1) ++L.def_below;
      if (std::isfinite(rdef))
        L.max_deformational_ratio = std::max(L.max_deformational_ratio, rdef);
      if (s.colon_kinetic_j < 0.1 * s.colon_internal_j) ++L.colon_below;
    }
    L.max_deformation_m = std::max(L.max_deformation_m, umax);
    L.sample_t.push_back(t);
    L.sample_u.push_back(umax);
    L.sample_tip_s.push_back(sc.colon.centerline.closest_s(nd.x[tip]));
    L.sample_tip_out.push_back(sc.colon.centerline.beyond_ends(nd.x[tip]) ? 1.0 : 0.0);
    L.peak_insertion_force_n = std::max(L.peak_insertion_force_n, std::abs(s.insertion_force_n));
    L.peak_wall_stretch = std::max(L.peak_wall_stretch, stretch);
    L.last = s;
    if (emit) {
      if (keep) L.emitted.push_back(s);
      observer.on_sample(s);
    }
  };
  auto emit_frame = [&](double t) {
    Frame f = make_frame(sc, t);
    if (keep) L.frames.push_back(f);
    observer.on_frame(f);
  };
  auto checkpoint = [&] {
    std::string bytes;
    StateWriter w(bytes);
    w.tag(kCheckpointTag);
    w.u64(static_cast<std::size_t>(kRunCheckpointFormat));
    w.pod(fingerprint);
    L.save(w);
    integ.save_state(w);
    w.tag("end");
    observer.on_checkpoint(std::move(bytes));
  };

  const double summary_interval_s = std::min(js.output.sample_interval_s, kSummaryIntervalS);
  double resumed_fraction = 0.0;
  if (resumed) {
    for (const auto& s : L.emitted) observer.on_sample(s);
    for (const auto& f : L.frames) observer.on_frame(f);
    Progress p;
    p.sim_time_s = integ.time();
    p.fraction = resumed_fraction = std::min(1.0, integ.time() / js.end_time_s);
    p.step = integ.steps();
    observer.on_resumed(p);
  } else {
    take_sample(0.0, true);
    L.next_sample = js.output.sample_interval_s;
    L.next_summary = summary_interval_s;
    emit_frame(0.0);
    L.next_frame = js.output.frame_interval_s;
  }
  std::optional<Error> failure;
  while (integ.time() < js.end_time_s * (1.0 - 1e-12)) {
    if (auto r = integ.step(); !r) {
      failure = r.error();
      break;
    }
    L.dt_s = std::min(L.dt_s, integ.dt());
    const double pen = sc.contact->max_penetration_m();
    L.max_pen_interval = std::max(L.max_pen_interval, pen);
    L.max_penetration_m = std::max(L.max_penetration_m, pen);
    L.max_contact_force = std::max(L.max_contact_force, sc.contact->normal_force_n());
    const double t = integ.time();
    // The run's last state is always an output sample (the final values are read from it).
    const bool end = t >= js.end_time_s * (1.0 - 1e-12);
    const bool output_due = end || t >= L.next_sample - 1e-12;
    const bool summary_due = t >= L.next_summary - 1e-12;
    if (output_due || summary_due) {
      take_sample(t, output_due);
      while (L.next_sample <= t + 1e-12) L.next_sample += js.output.sample_interval_s;
      while (L.next_summary <= t + 1e-12) L.next_summary += summary_interval_s;
    }
    if (t >= L.next_frame - 1e-12) {
      emit_frame(t);
      while (L.next_frame <= t + 1e-12) L.next_frame += js.output.frame_interval_s;
    }
    const auto now = Clock::now();
    if (now - last_poll > std::chrono::milliseconds(50)) {
      last_poll = now;
      Progress p;
      p.sim_time_s = t;
      p.fraction = std::min(1.0, t / js.end_time_s);
      p.step = integ.steps();
      const double el = seconds_since(wall0), done = p.fraction - resumed_fraction;
      p.eta_s = done > 0.0 ? el * (1.0 - p.fraction) / done : 0.0;
      observer.on_progress(p);
      // Before the cancel poll: an observer that stops the run (a shutdown) may want the state.
      if (keep && !end && observer.checkpoint_due()) checkpoint();
      if (observer.cancel_requested()) return Error{"cancelled", "the run was cancelled"};
    }
  }
  if (failure) return *failure;
  if (L.last.t_s < integ.time()) take_sample(integ.time(), true);
  Progress p;
  p.fraction = 1.0;
  p.sim_time_s = integ.time();
  p.step = integ.steps();
  observer.on_progress(p);

  sum.dt_s = L.dt_s;
  sum.max_kinetic_internal_ratio = L.max_kinetic_internal_ratio;
  sum.max_deformational_ratio = L.max_deformational_ratio;
  sum.max_deformation_m = L.max_deformation_m;
  sum.peak_insertion_force_n = L.peak_insertion_force_n;
  sum.peak_wall_stretch = L.peak_wall_stretch;
  sum.max_penetration_m = L.max_penetration_m;
  const Sample& last = L.last;
  const auto& sample_t = L.sample_t;
  const auto& sample_tip_s = L.sample_tip_s;
  sum.final_deformation_m = last.transverse_deformation_m;
  sum.final_lateral_deformation_m = last.lateral_deformation_m;
  sum.final_deformation_range_m = final_window_range(sample_t, L.sample_u, kFinalWindowS);
  sum.drive_stop_time_s = drive_stop_time(js.motion, js.end_time_s);
  sum.drive_stop_deformation_m = sample_at(sample_t, L.sample_u, sum.drive_stop_time_s);
  sum.drive_stop_tip_s_m = sample_at(sample_t, sample_tip_s, sum.drive_stop_time_s);
  sum.final_tip_s_m = sample_tip_s.empty() ? 0.0 : sample_tip_s.back();
  const auto& cl = sc.colon.centerline;
  sum.drive_stop_tip_region = sample_at(sample_t, L.sample_tip_out, sum.drive_stop_time_s) >= 0.5
                                  ? std::string("outside")
                                  : cl.region(sum.drive_stop_tip_s_m);
  sum.final_tip_region = cl.region_of(nd.x[tip]);
  sum.peak_contact_force_n = L.max_contact_force;
  sum.energy_balance_error =
      L.energy_scale_max_j > 0.0 ? L.imbalance_max_j / L.energy_scale_max_j : 0.0;
  if (!(sum.energy_balance_error <= kMaxEnergyBalanceError))
    return Error{"unstable", "energy balance error " +
                                 std::to_string(100.0 * sum.energy_balance_error) +
                                 " % of the run's energy scale exceeds " +
                                 std::to_string(100.0 * kMaxEnergyBalanceError) +
                                 " %: the results are not trustworthy"};
  auto frac = [&](long long below) {
    return L.ratio_samples > 0 ? static_cast<double>(below) / static_cast<double>(L.ratio_samples)
                               : 1.0;
  };
  sum.fraction_time_ratio_below_10pct = frac(L.ratio_below);
  sum.fraction_time_deformational_ratio_below_10pct = frac(L.def_below);
  sum.fraction_time_colon_ratio_below_10pct = frac(L.colon_below);
  sum.ratio_samples = L.ratio_samples;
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
