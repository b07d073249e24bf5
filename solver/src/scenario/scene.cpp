#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "colonsim/calibration_shell.hpp"
#include "colonsim/scenario.hpp"

namespace colonsim {

double contact_dashpot_safety_limit(double damping_ratio) {
  const double z = std::max(0.0, damping_ratio);
  return std::sqrt(2.0) * (std::sqrt(1.0 + z * z) - z);
}

}  // namespace colonsim

namespace colonsim::scenario {

Settings default_settings() {
  return Settings{};
}

std::vector<MotionPoint> default_motion() {
  // Advance 0.6 (0.30 + 0.01) + 0.6 (0.01 + 0.23 + 0.01) = 0.336 m.
  return {{0.0, 0.6},  {0.30, 0.6}, {0.32, 0.0}, {0.70, 0.0},
          {0.72, 0.6}, {0.95, 0.6}, {0.97, 0.0}, {1.70, 0.0}};
}

double motion_time_to_advance(const std::vector<MotionPoint>& p, double d, double t_end) {
  if (d <= 0.0) return 0.0;
  // Bisection on the monotone part; the profile is sampled finely enough to find the first
  // crossing (1e-4 s grid, then bisection).
  const double step = 1e-4;
  double prev_t = 0.0;
  for (double t = step; t <= t_end + step; t += step) {
    if (motion_advance(p, t) >= d) {
      double lo = prev_t, hi = t;
      for (int k = 0; k < 60; ++k) {
        const double mid = 0.5 * (lo + hi);
        (motion_advance(p, mid) >= d ? hi : lo) = mid;
      }
      return hi;
    }
    prev_t = t;
  }
  return std::numeric_limits<double>::infinity();
}

double drive_stop_time(const std::vector<MotionPoint>& p, double t_end) {
  if (motion_velocity(p, t_end) > 0.0) return t_end;
  double stop = 0.0;
  for (size_t i = 0; i + 1 < p.size(); ++i) {
    const double va = p[i].velocity_m_s, vb = p[i + 1].velocity_m_s;
    if (p[i].t_s >= t_end) break;
    if (va > 0.0 && vb <= 0.0) {
      const double tz = p[i].t_s + (p[i + 1].t_s - p[i].t_s) * va / (va - vb);
      stop = std::min(tz, t_end);
    }
  }
  return stop;
}

MassDamping::MassDamping(int first, int count, double alpha, std::string name)
    : first_(first), count_(count), alpha_(alpha), name_(std::move(name)) {
  f_.assign(static_cast<size_t>(count), Vec3::Zero());
}

void MassDamping::compute(const StepContext& ctx, std::size_t begin, std::size_t end) {
  const NodeArrays& n = *ctx.nodes;
  for (std::size_t i = begin; i < end; ++i)
    f_[i] = (-alpha_ * n.mass[first_ + i]) * n.v[first_ + i];
}

void MassDamping::gather(const StepContext& ctx, std::size_t n0, std::size_t n1,
                         const ForceTarget& out) const {
  const std::size_t a = std::max<std::size_t>(n0, first_);
  const std::size_t b = std::min<std::size_t>(n1, first_ + count_);
  for (std::size_t i = a; i < b; ++i) out.dissipative[i] += f_[i - first_];
  // Explicit (from v(n-1/2)): its rate alpha limits the step (alpha dt < 2 alone).
  if (ctx.want_stiffness && out.damping_rate != nullptr)
    for (std::size_t i = a; i < b; ++i) out.damping_rate[i] += alpha_;
}

RelativeDamping::RelativeDamping(int first, int count, double alpha,
                                 std::vector<MotionPoint> profile)
    : first_(first), count_(count), alpha_(alpha), profile_(std::move(profile)) {
  f_.assign(static_cast<size_t>(count), Vec3::Zero());
  power_.assign(static_cast<size_t>(count), 0.0);
}

void RelativeDamping::compute(const StepContext& ctx, std::size_t begin, std::size_t end) {
  const NodeArrays& n = *ctx.nodes;
  // v holds v(t − dt/2).
  const double vd = motion_velocity(profile_, ctx.t_s - 0.5 * ctx.dt_s);
  for (std::size_t i = begin; i < end; ++i) {
    const int g = first_ + static_cast<int>(i);
    const int a = i > 0 ? g - 1 : g, b = static_cast<int>(i) + 1 < count_ ? g + 1 : g;
    const Vec3 tau = (n.x[b] - n.x[a]).normalized();
    f_[i] = (-alpha_ * n.mass[g]) * (n.v[g] - vd * tau);
    power_[i] = f_[i].dot(vd * tau);  // W, booked as external work (ForceTarget::drive_power)
  }
}

void RelativeDamping::gather(const StepContext& ctx, std::size_t n0, std::size_t n1,
                             const ForceTarget& out) const {
  const std::size_t a = std::max<std::size_t>(n0, first_);
  const std::size_t b = std::min<std::size_t>(n1, first_ + count_);
  for (std::size_t i = a; i < b; ++i) out.dissipative[i] += f_[i - first_];
  if (out.drive_power != nullptr)
    for (std::size_t i = a; i < b; ++i) out.drive_power[i] += power_[i - first_];
  if (ctx.want_stiffness && out.damping_rate != nullptr)
    for (std::size_t i = a; i < b; ++i) out.damping_rate[i] += alpha_;
}

Result<std::unique_ptr<Scene>> build_scene(const JobSpec& spec, const Settings& st) {
  auto sc = std::make_unique<Scene>();
  const double h = spec.mesh.element_size_m;
  sc->element_size_m = h;
  auto cm = geometry::build_colon_mesh(spec.colon, spec.beta_rad, h);
  if (!cm) return cm.error();
  sc->colon = std::move(cm.value());
  const TriMesh& mesh = sc->colon.mesh;

  ShellParams sp;
  auto base = calibration::shell_material(spec.material);
  if (!base) return base.error();
  sp.material = base.value();
  // A calibrated effect (issue 7): the effect material and, for anisotropy, the fibre
  // directions of the colon triangles (docs/calibration.md).
  auto effect = calibration::shell_effect(spec.material, sc->colon);
  if (!effect) return effect.error();
  sp.effect = effect.value().material;
  sp.fibre_direction = std::move(effect.value().fibre_direction);
  sp.density_kg_m3 = spec.material.density_kg_m3;
  sp.thickness_m = spec.colon.wall_thickness_m;
  sp.bending_scale = st.bending_scale;
  sp.body_name = "colon";
  Model& m = sc->model;
  auto shell = ShellBody::add_to(m, mesh, sp);
  if (!shell) return shell.error();
  sc->shell = shell.value();
  sc->colon_body = sc->shell->body();
  sc->colon_first = sc->shell->first_node();
  sc->n_colon = static_cast<int>(mesh.x.size());

  // Scope: straight along the entry axis, tip node tip_inside_m past the splenic ring centre.
  const auto& cl = sc->colon.centerline;
  sc->entry_point = cl.point(cl.length());
  sc->insertion_axis = -cl.tangent(cl.length());
  if (st.entry_tilt_rad != 0.0) {
    sc->insertion_axis = (std::cos(st.entry_tilt_rad) * sc->insertion_axis +
                          std::sin(st.entry_tilt_rad) * Vec3::UnitZ())
                             .normalized();
  }
  const double seg = st.rod_segment_m > 0.0 ? st.rod_segment_m : std::clamp(0.75 * h, 3e-3, 6e-3);
  const rod::Section sec = rod::section_of(spec.scope);
  const Vec3 tip = sc->entry_point + st.tip_inside_m * sc->insertion_axis;
  const Vec3 proximal = tip - (spec.scope.length_m - sec.radius_m) * sc->insertion_axis;
  rod::Rod r = rod::make_straight_rod(spec.scope, proximal, sc->insertion_axis, seg);
  sc->scope_body = m.add_body("scope");
  sc->scope_first = m.add_nodes(sc->scope_body, r.x0, r.mass);
  sc->n_scope = static_cast<int>(r.x0.size());
  // The scope starts moving with the drive (no impulsive start).
  const double v0 = motion_velocity(spec.motion, 0.0);
  for (int i = 0; i < sc->n_scope; ++i) m.nodes.v[sc->scope_first + i] = v0 * sc->insertion_axis;
  const std::vector<Vec3> rod_x0 = r.x0;
  sc->rod = std::make_shared<rod::RodForces>(std::move(r), sc->scope_body, sc->scope_first);
  m.forces.push_back(sc->rod);

  // Contact: capsule radius d/2 against the inner surface (mid-surface − t/2).
  const double e0 = calibration::small_strain_modulus_pa(spec.material);
  contact::Params cp;
  cp.offset_m = sec.radius_m + 0.5 * spec.colon.wall_thickness_m;
  // Winkler foundation of modulus scale · E0 / t over the scope's projected width d, one pair per
  // rod segment length: independent of the wall and rod mesh sizes to first order.
  cp.stiffness_n_m = st.contact_stiffness_scale * e0 * (rod_x0[1] - rod_x0[0]).norm() *
                     spec.scope.diameter_m / spec.colon.wall_thickness_m;
  cp.hardening_depth_m = st.contact_hardening_fraction * spec.colon.wall_thickness_m;
  cp.damping_ratio = st.contact_damping_ratio;
  cp.dashpot_in_step = st.contact_dashpot_in_step ||
                       st.dt_safety > contact_dashpot_safety_limit(st.contact_damping_ratio);
  cp.friction = spec.contact.friction;
  cp.friction_law = spec.contact.friction_law == "regularized" ? contact::FrictionLaw::kRegularized
                                                               : contact::FrictionLaw::kStick;
  cp.margin_m = st.contact_margin_m;
  sc->contact_stiffness_n_m = cp.stiffness_n_m;
  sc->contact = std::make_shared<contact::RodWallContact>(
      sc->scope_first, sc->n_scope, sc->colon_first, mesh.tri, sc->n_colon, cp);
  m.forces.push_back(sc->contact);
  if (st.colon_damping_per_s > 0.0) {
    m.forces.push_back(std::make_shared<MassDamping>(sc->colon_first, sc->n_colon,
                                                     st.colon_damping_per_s, "colon_damping"));
  }
  if (st.scope_relative_damping_per_s > 0.0) {
    m.forces.push_back(std::make_shared<RelativeDamping>(
        sc->scope_first, sc->n_scope, st.scope_relative_damping_per_s, spec.motion));
  }
  if (st.scope_damping_per_s > 0.0) {
    m.forces.push_back(std::make_shared<MassDamping>(sc->scope_first, sc->n_scope,
                                                     st.scope_damping_per_s, "scope_damping"));
  }

  // Boundary conditions (docs/reproduction.md, The scenario, colon): ascending and hepatic flexure
  // surfaces, splenic edge.
  std::set<int> fixed;
  for (const char* name : {"ascending", "hepatic_flexure", "splenic_edge"}) {
    for (int n : mesh.node_sets.at(name)) fixed.insert(sc->colon_first + n);
  }
  m.fixed_nodes.assign(fixed.begin(), fixed.end());
  for (int n : mesh.node_sets.at("transverse")) sc->transverse_nodes.push_back(sc->colon_first + n);
  // Lateral "birth and death" constraint on the free transverse nodes, [0, release).
  DirectionConstraint lat;
  lat.name = "transverse_lateral";
  for (int n : sc->transverse_nodes) {
    if (!fixed.count(n)) lat.nodes.push_back(n);
  }
  lat.direction = sc->lateral;
  lat.t0_s = 0.0;
  lat.t1_s = spec.release_time_s;
  m.direction_constraints.push_back(lat);

  // Drive: the proximal node follows the velocity profile along the axis (all components).
  const std::vector<MotionPoint> profile = spec.motion;
  const Vec3 axis = sc->insertion_axis;
  PrescribedVelocity drive;
  drive.name = "drive";
  drive.nodes = {sc->scope_first};
  drive.velocity_m_s = [profile, axis](double t) { return motion_velocity(profile, t) * axis; };
  m.prescribed.push_back(drive);

  // Sheath: rigid, straight, zero clearance. A node behind the entry plane has its two lateral
  // velocity components held until the drive has advanced it past the plane.
  Vec3 e1 = axis.cross(Vec3::UnitZ());
  if (e1.norm() < 1e-6) e1 = axis.cross(Vec3::UnitX());
  e1.normalize();
  const Vec3 e2 = axis.cross(e1).normalized();
  for (int i = 1; i < sc->n_scope; ++i) {
    const double xi = (rod_x0[i] - sc->entry_point).dot(axis);
    if (xi >= 0.0) break;
    const double t_exit = motion_time_to_advance(profile, -xi, spec.end_time_s);
    for (const Vec3& d : {e1, e2}) {
      DirectionConstraint c;
      c.name = "sheath";
      c.nodes = {sc->scope_first + i};
      c.direction = d;
      c.t0_s = 0.0;
      c.t1_s = t_exit;
      m.direction_constraints.push_back(c);
    }
  }
  return sc;
}

}  // namespace colonsim::scenario
