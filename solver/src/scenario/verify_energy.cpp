// Verification of the integrator's energy report in magnitude, not only in balance
// (colonsim verify, module "energy"). A balance that closes on two wrong terms proves nothing,
// so each term is compared with a closed form or with an estimate computed here, independently
// of the integrator's bookkeeping, from the sampled forces, displacements and velocities.
#include <array>
#include <cmath>
#include <memory>
#include <vector>

#include "colonsim/contact.hpp"
#include "colonsim/integrator.hpp"
#include "colonsim/rod.hpp"
#include "colonsim/scenario.hpp"
#include "colonsim/shell.hpp"
#include "colonsim/verify.hpp"

namespace colonsim {

namespace {

/// 1/s, the scenario's default relative damping of the scope (NumericsSpec).
constexpr double kAlpha = 20.0;

/// A piecewise-linear approximation (n segments) of the smooth ramp
/// v(t) = v0 + (v1 - v0) (1 - cos(pi t / T)) / 2 on [0, T], then v1 until t_end.
std::vector<MotionPoint> smooth_ramp(double v0, double v1, double ramp_s, double t_end_s, int n) {
  std::vector<MotionPoint> p;
  for (int k = 0; k <= n; ++k) {
    const double t = ramp_s * k / n;
    p.push_back({t, v0 + (v1 - v0) * 0.5 * (1.0 - std::cos(M_PI * t / ramp_s))});
  }
  p.push_back({t_end_s, v1});
  return p;
}

/// A free straight scope (13.3 mm, 0.3 m, 5 mm segments) along x, driven at its proximal node
/// with `profile`, with the scenario's relative damping and no contact.
struct FreeScope {
  Model m;
  double mass_kg = 0.0;
};

std::unique_ptr<FreeScope> free_scope(const std::vector<MotionPoint>& profile) {
  auto s = std::make_unique<FreeScope>();
  ScopeSpec spec;
  spec.length_m = 0.3;
  rod::Rod r = rod::make_straight_rod(spec, Vec3::Zero(), Vec3::UnitX(), 5e-3);
  const int body = s->m.add_body("scope");
  const int first = s->m.add_nodes(body, r.x0, r.mass);
  const int n = static_cast<int>(r.x0.size());
  for (double mi : r.mass) s->mass_kg += mi;
  const double v0 = scenario::motion_velocity(profile, 0.0);
  for (int i = 0; i < n; ++i) s->m.nodes.v[first + i] = v0 * Vec3::UnitX();
  s->m.forces.push_back(std::make_shared<rod::RodForces>(std::move(r), body, first));
  s->m.forces.push_back(std::make_shared<scenario::RelativeDamping>(first, n, kAlpha, profile));
  PrescribedVelocity drive;
  drive.name = "drive";
  drive.nodes = {first};
  drive.velocity_m_s = [profile](double t) {
    return scenario::motion_velocity(profile, t) * Vec3::UnitX();
  };
  s->m.prescribed.push_back(drive);
  return s;
}

std::vector<VerifyCase> free_scope_cases() {
  std::vector<VerifyCase> out;
  const double v = 0.6;  // m/s, the default insertion speed (docs/reproduction.md, loading)
  // 1. Already at the drive's speed: the scope slides rigidly, nothing is dissipated and nothing
  // is worked. (Booking the damper's -alpha m v part as damping and its +alpha m v_d tau part as
  // external work gives alpha M v^2 t on both sides: 4.4 % of the kinetic energy per ms here.)
  {
    const double t_end = 0.1;
    auto s = free_scope({{0.0, v}, {t_end, v}});
    IntegratorSettings is;
    is.dt_safety = 0.8;
    Integrator integ(s->m, is);
    auto ok = integ.advance_to(t_end);
    const double ke = 0.5 * s->mass_kg * v * v;  // J, closed form
    const EnergyReport e = integ.energies();
    const double d = ok ? e.damping_j / ke : std::nan("");
    const double w = ok ? std::abs(e.external_work_j) / ke : std::nan("");
    const char* src =
        "closed form: a rod sliding rigidly at the drive speed v_d along its tangent has zero "
        "relative velocity, so the relative damper f = -alpha m (v - v_d tau) dissipates and "
        "works nothing; reported as a fraction of 1/2 M v^2 (0.3 m scope, 0.6 m/s, 0.1 s)";
    out.push_back(
        make_case("free_scope_constant_speed_damping", "damping_over_kinetic", d, 0.0, src, 1e-6));
    out.push_back(make_case("free_scope_constant_speed_external_work", "external_work_over_kinetic",
                            w, 0.0, src, 1e-6));
  }
  // 2. From rest, a smooth ramp to v over 50 ms, then v for 50 ms: the drive's work is the
  // kinetic energy it gave, 1/2 M v^2, plus the little the damper took from the axial waves.
  {
    const double t_end = 0.4;
    auto s = free_scope(smooth_ramp(0.0, v, 0.2, t_end, 200));
    IntegratorSettings is;
    is.dt_safety = 0.8;
    Integrator integ(s->m, is);
    auto ok = integ.advance_to(t_end);
    const double ke = 0.5 * s->mass_kg * v * v;
    const EnergyReport e = integ.energies();
    out.push_back(make_case(
        "free_scope_ramp_external_work_equals_kinetic", "external_work_j",
        ok ? e.external_work_j : std::nan(""), ke,
        "closed form: work-energy theorem, W = 1/2 M v^2 for a free rod brought from rest to v "
        "(0.3 m, 13.3 mm scope, M from its lumped masses; elastic and damped parts are below "
        "1e-3 of it for a ramp 50 ms long, 12 axial transit times)",
        1e-2));
    out.push_back(make_case("free_scope_ramp_kinetic_energy", "kinetic_energy_j",
                            ok ? e.kinetic_total() : std::nan(""), ke,
                            "closed form: 1/2 M v^2 once every node moves at v", 1e-2));
  }
  return out;
}

/// Contact force of `c` on the nodes [first, first + count) (N), from its slots.
Vec3 contact_force_on(const contact::RodWallContact& c, const NodeArrays& nodes, int first,
                      int count) {
  const std::size_t n = nodes.size();
  std::vector<Vec3> fc(n, Vec3::Zero()), fd(n, Vec3::Zero());
  StepContext ctx;
  ctx.nodes = &nodes;
  c.gather(ctx, 0, n, ForceTarget{fc.data(), fd.data(), nullptr});
  Vec3 f = Vec3::Zero();
  for (int i = first; i < first + count; ++i) f += fc[i] + fd[i];
  return f;
}

/// What a pressed-scope run reports and what the series give independently (J, N).
struct Pressed {
  bool ok = false;
  EnergyReport e;
  double work_drive = 0.0;  ///< J, sampled drive force over the sampled drive advance
  double work_wall = 0.0;   ///< J, sampled contact force over the wall's deflection under the tip
  double work_pen = 0.0;    ///< J, sampled contact force over the sampled penetration
  double dissipated = 0.0;  ///< J, alpha m |v - u|^2 dt of the wall and scope dampers
  double force_n = 0.0;     ///< N, contact force at the end
  double rod_length_m = 0.0, ea_n = 0.0;
};

/// A 40 x 40 mm colon-wall plate (he2019 MR3, 2 mm, 16 x 16 structured, clamped edges, mass
/// damping 20 1/s; `rigid`: every node fixed) in z = 0, and a 13.3 mm scope 0.1 m long along -z
/// whose tip is 0.5 mm above a triangle's centroid (one face under the tip, so that no two
/// pairs share a closest feature). The proximal node is driven down by `advance_m` in 0.2 s
/// (smooth ramps of 50 ms), then held; the run settles to 0.5 s. Contact: the scenario's law
/// (Winkler penalty k = scale E0 l d / t with hardening 0.05 t, dashpot zeta 0.5), the scope's
/// relative damping.
Pressed pressed_scope(bool rigid, double advance_m, double penalty_scale) {
  Pressed out;
  Model m;
  const double side = 0.04, half = 0.5 * side, h = side / 16;
  TriMesh plate = make_plate_mesh(side, side, 16, 16, PlatePattern::kStructured);
  for (auto& x : plate.x) x -= Vec3(half, half, 0.0);
  ShellParams sp;
  auto mat = mooney_rivlin_set("he2019");
  if (!mat) return out;
  sp.material = mat.value();
  sp.thickness_m = 2e-3;
  sp.body_name = "wall";
  auto shell = ShellBody::add_to(m, plate, sp);
  if (!shell) return out;
  const int wall_first = shell.value()->first_node();
  const int n_wall = static_cast<int>(plate.x.size());
  for (int i = 0; i < n_wall; ++i) {
    const Vec3& x = plate.x[i];
    if (rigid || std::abs(std::abs(x.x()) - half) < 1e-9 || std::abs(std::abs(x.y()) - half) < 1e-9)
      m.fixed_nodes.push_back(wall_first + i);
  }
  m.forces.push_back(std::make_shared<scenario::MassDamping>(wall_first, n_wall, kAlpha, "wall"));
  // The lower triangle of cell (8, 8): centroid (2/3, 1/3) h from the plate's centre.
  const auto& cell = plate.tri[2 * (8 + 8 * 16)];
  const std::array<int, 3> under = {wall_first + cell[0], wall_first + cell[1],
                                    wall_first + cell[2]};
  ScopeSpec spec;
  spec.length_m = 0.1;
  const rod::Section sec = rod::section_of(spec);
  const double offset = sec.radius_m + 0.5 * sp.thickness_m;  // capsule radius + half the wall
  const double gap = 5e-4;                                    // m
  const Vec3 proximal(2.0 * h / 3.0, h / 3.0, offset + gap + spec.length_m - sec.radius_m);
  rod::Rod r = rod::make_straight_rod(spec, proximal, -Vec3::UnitZ(), 5e-3);
  out.rod_length_m = (r.x0.back() - r.x0.front()).norm();
  out.ea_n = r.section.ea_n;
  const int scope = m.add_body("scope");
  const int rod_first = m.add_nodes(scope, r.x0, r.mass);
  const int n_rod = static_cast<int>(r.x0.size());
  const int tip = rod_first + n_rod - 1;
  const double l_seg = (r.x0[1] - r.x0[0]).norm();
  m.forces.push_back(std::make_shared<rod::RodForces>(std::move(r), scope, rod_first));
  contact::Params cp;
  cp.offset_m = offset;
  const double e0 = 6.0 * (mat.value().c10_pa + mat.value().c01_pa);
  cp.stiffness_n_m = penalty_scale * e0 * l_seg * spec.diameter_m / sp.thickness_m;
  cp.hardening_depth_m = 0.05 * sp.thickness_m;
  cp.damping_ratio = 0.5;
  auto contact = std::make_shared<contact::RodWallContact>(rod_first, n_rod, wall_first, plate.tri,
                                                           n_wall, cp);
  m.forces.push_back(contact);
  const double push = 0.2, ramp = 0.05, t_end = 0.5;
  const double v = advance_m / (push - ramp);  // m/s: ramps of mean v/2 and 0.1 s at v
  std::vector<MotionPoint> prof = smooth_ramp(0.0, v, ramp, push - ramp, 25);
  for (int k = 0; k <= 25; ++k) {
    const double t = ramp * k / 25;
    prof.push_back({push - ramp + t, v * 0.5 * (1.0 + std::cos(M_PI * t / ramp))});
  }
  prof.push_back({t_end, 0.0});
  m.forces.push_back(std::make_shared<scenario::RelativeDamping>(rod_first, n_rod, kAlpha, prof));
  PrescribedVelocity drive;
  drive.name = "drive";
  drive.nodes = {rod_first};
  drive.velocity_m_s = [prof](double t) {
    return scenario::motion_velocity(prof, t) * -Vec3::UnitZ();
  };
  m.prescribed.push_back(drive);

  IntegratorSettings is;
  is.dt_safety = 0.8;
  is.mass_scaling_dt_s = 2e-5;
  Integrator integ(m, is);
  if (!integ.initialize()) return out;
  const auto& nd = m.nodes;
  const Vec3 x_drive0 = nd.x0[rod_first];
  struct State {
    double f, w, pen, f_drive, z_drive;
  };
  // The contact force pushing the wall down (N), the wall's deflection under the tip (m, the
  // centroid of the triangle under it), the penetration along the axis (m), the drive's force
  // (N, down +) and its advance (m).
  auto state = [&] {
    const Vec3 fw = contact_force_on(*contact, nd, wall_first, n_wall);
    double zw = 0.0;
    for (int k : under) zw += nd.x[k].z() / 3.0;
    return State{-fw.z(), -zw, offset + zw - nd.x[tip].z(), -integ.reaction_force(0).z(),
                 -(nd.x[rod_first] - x_drive0).z()};
  };
  State prev = state();
  auto ok = integ.advance_to(t_end, [&] {
    const State now = state();
    const double f = 0.5 * (prev.f + now.f);
    out.work_wall += f * (now.w - prev.w);
    out.work_pen += f * (now.pen - prev.pen);
    out.work_drive += 0.5 * (prev.f_drive + now.f_drive) * (now.z_drive - prev.z_drive);
    // alpha m |v - u|^2 over the step, v = v(n+1/2): the wall's mass damping (u = 0) and the
    // scope's relative damper (u = v_d tau).
    const double dt = integ.dt();
    for (int i = wall_first; i < wall_first + n_wall; ++i)
      out.dissipated += kAlpha * nd.mass[i] * nd.v[i].squaredNorm() * dt;
    const double vd = scenario::motion_velocity(prof, integ.time() - 0.5 * dt);
    for (int i = 0; i < n_rod; ++i) {
      const int g = rod_first + i, a = i > 0 ? g - 1 : g, b = i + 1 < n_rod ? g + 1 : g;
      const Vec3 u = vd * (nd.x[b] - nd.x[a]).normalized();
      out.dissipated += kAlpha * nd.mass[g] * (nd.v[g] - u).squaredNorm() * dt;
    }
    prev = now;
    return true;
  });
  out.ok = ok.ok();
  out.e = integ.energies();
  out.force_n = prev.f;
  return out;
}

std::vector<VerifyCase> pressed_scope_cases() {
  std::vector<VerifyCase> out;
  const double nan = std::nan("");
  // 1. A soft clamped plate deflected 2.4 mm (the contact force 0.07 N), penalty scale 0.025 so
  // that the contact energy is 2 % of the total.
  {
    const Pressed p = pressed_scope(false, 3e-3, 0.025);
    const EnergyReport& e = p.e;
    const double u_wall = p.ok ? e.internal_j[0] : nan, u_rod = p.ok ? e.internal_j[1] : nan;
    const double total = u_wall + u_rod + e.contact_j + e.damping_j + e.kinetic_total();
    const std::string setup =
        " (13.3 mm scope pressed into a clamped 40 mm he2019 plate, 2 mm, by a 3 mm drive "
        "advance in 0.2 s, held, settled at 0.5 s)";
    out.push_back(make_case(
        "pressed_scope_external_work_balance", "external_work_j", p.ok ? e.external_work_j : nan,
        total, "energy balance W = U_wall + U_scope + U_contact + D + KE" + setup, 1e-2));
    out.push_back(
        make_case("pressed_scope_external_work", "external_work_j", p.ok ? e.external_work_j : nan,
                  p.work_drive,
                  "work of the sampled drive force over the sampled drive advance" + setup, 5e-2));
    out.push_back(make_case("pressed_scope_wall_internal", "wall_internal_j", u_wall, p.work_wall,
                            "work of the sampled contact force over the sampled deflection of "
                            "the wall under the tip (which includes the 1 % the wall's damping "
                            "takes)" +
                                setup,
                            5e-2));
    out.push_back(make_case(
        "pressed_scope_scope_internal", "scope_internal_j", u_rod,
        p.force_n * p.force_n * p.rod_length_m / (2.0 * p.ea_n),
        "closed form: a bar of length L, EA held by an end force F stores F^2 L / (2 EA), with F "
        "the sampled contact force at the end" +
            setup,
        5e-2));
    out.push_back(make_case("pressed_scope_damping", "damping_j", p.ok ? e.damping_j : nan,
                            p.dissipated,
                            "sum over the steps of alpha m |v - u|^2 dt of the wall's mass "
                            "damping (u = 0) and the scope's relative damping (u = v_d tau), "
                            "from the sampled velocities (the contact dashpot takes little in "
                            "a slow push)" +
                                setup,
                            5e-2));
  }
  // 2. The same scope pressed 0.05 mm beyond contact onto the rigid (fixed) plate, at the
  // scenario's penalty (scale 25): one pair, the contact energy a tenth of the total.
  {
    const Pressed p = pressed_scope(true, 5.5e-4, 25.0);
    const EnergyReport& e = p.e;
    const std::string setup =
        " (13.3 mm scope pressed 0.05 mm beyond contact onto a fixed plate, the scenario's "
        "Winkler penalty with hardening, held, settled at 0.5 s)";
    const double total =
        e.internal_j[1] + e.contact_j + e.damping_j + e.kinetic_total() + e.mass_scaling_j;
    out.push_back(make_case(
        "pressed_rigid_external_work_balance", "external_work_j", p.ok ? e.external_work_j : nan,
        total, "energy balance W = U_scope + U_contact + D + KE + E_ms" + setup, 1e-2));
    out.push_back(make_case("pressed_rigid_contact_energy", "contact_energy_j",
                            p.ok ? e.contact_j : nan, p.work_pen,
                            "work of the sampled contact force over the sampled penetration "
                            "along the axis" +
                                setup,
                            5e-2));
    out.push_back(make_case(
        "pressed_rigid_scope_internal", "scope_internal_j", p.ok ? e.internal_j[1] : nan,
        p.force_n * p.force_n * p.rod_length_m / (2.0 * p.ea_n),
        "closed form: F^2 L / (2 EA) of the held bar, F the sampled contact force" + setup, 5e-2));
  }
  return out;
}

}  // namespace

std::vector<VerifyCase> verify_energy() {
  std::vector<VerifyCase> out = free_scope_cases();
  for (auto& c : pressed_scope_cases()) out.push_back(std::move(c));
  return out;
}

}  // namespace colonsim
