// Verification of rod–wall contact (colonsim verify, module "contact").
#include <cmath>
#include <limits>

#include "colonsim/contact.hpp"
#include "colonsim/integrator.hpp"
#include "colonsim/rod.hpp"
#include "colonsim/shell.hpp"
#include "colonsim/verify.hpp"

namespace colonsim::contact {

namespace {

/// Dead load on a set of nodes (kExternal).
class Loads : public ForceContributor {
 public:
  explicit Loads(std::vector<std::pair<int, Vec3>> f) : f_(std::move(f)) {}
  [[nodiscard]] std::string name() const override { return "loads"; }
  [[nodiscard]] ForceKind kind() const override { return ForceKind::kExternal; }
  [[nodiscard]] std::size_t num_items() const override { return 0; }
  void compute(const StepContext&, std::size_t, std::size_t) override {}
  void gather(const StepContext&, std::size_t n0, std::size_t n1,
              const ForceTarget& out) const override {
    for (const auto& [i, f] : f_) {
      if (static_cast<std::size_t>(i) >= n0 && static_cast<std::size_t>(i) < n1)
        out.conservative[i] += f;
    }
  }

 private:
  std::vector<std::pair<int, Vec3>> f_;
};

/// A fixed flat wall (plate in z = 0, normals +z) and a straight rod along x at height z0.
struct Bench {
  Model m;
  std::shared_ptr<RodWallContact> contact;
  int rod_first = 0, n_rod = 0, wall_first = 0, n_wall = 0;
  double k = 0.0, offset = 0.0;
};

std::unique_ptr<Bench> make_bench(double rod_len, int n_seg, double z_gap, Params p,
                                  double youngs = 16e6, int nx = 24, int ny = 12) {
  auto b = std::make_unique<Bench>();
  TriMesh plate = make_plate_mesh(0.12, 0.06, nx, ny, PlatePattern::kStructured);
  for (auto& x : plate.x) x -= Vec3(0.02, 0.03, 0.0);
  const int wall = b->m.add_body("wall");
  const int wall_first = b->m.add_nodes(wall, plate.x, std::vector<double>(plate.x.size(), 1e-4));
  b->wall_first = wall_first;
  b->n_wall = static_cast<int>(plate.x.size());
  for (int i = 0; i < static_cast<int>(plate.x.size()); ++i)
    b->m.fixed_nodes.push_back(wall_first + i);
  ScopeSpec s;
  s.youngs_modulus_pa = youngs;
  s.length_m = rod_len + 0.5 * s.diameter_m;
  rod::Rod r = rod::make_straight_rod(s, Vec3(0.0, 0.0013, 0.0), Vec3::UnitX(), rod_len / n_seg);
  b->offset = r.section.radius_m + 0.001;  // wall thickness 2 mm
  for (auto& x : r.x0) x.z() = b->offset + z_gap;
  const int scope = b->m.add_body("scope");
  b->rod_first = b->m.add_nodes(scope, r.x0, r.mass);
  b->n_rod = static_cast<int>(r.x0.size());
  b->m.forces.push_back(std::make_shared<rod::RodForces>(r, scope, b->rod_first));
  p.offset_m = b->offset;
  b->k = p.stiffness_n_m;
  b->contact = std::make_shared<RodWallContact>(b->rod_first, b->n_rod, wall_first, plate.tri,
                                                static_cast<int>(plate.x.size()), p);
  b->m.forces.push_back(b->contact);
  return b;
}

std::vector<std::pair<int, Vec3>> uniform_load(const Bench& b, double total) {
  // Lumped like the mass: half weight at the two end nodes.
  std::vector<std::pair<int, Vec3>> f;
  const int n = b.n_rod;
  for (int i = 0; i < n; ++i) {
    const double w = (i == 0 || i == n - 1) ? 0.5 : 1.0;
    f.emplace_back(b.rod_first + i, Vec3(0, 0, -total * w / (n - 1)));
  }
  return f;
}

std::vector<VerifyCase> force_balance() {
  Params p;
  p.stiffness_n_m = 2e4;
  p.damping_ratio = 1.0;
  auto b = make_bench(0.04, 4, 0.0, p);
  const double load = 2.0;  // N
  b->m.forces.push_back(std::make_shared<Loads>(uniform_load(*b, load)));
  IntegratorSettings is;
  is.damping_per_s = 20.0;
  Integrator integ(b->m, is);
  // Time average of the vertical contact force on the rod over [0.5, 1] s: by the momentum
  // balance it equals the load up to m Δv / T, whether or not the rod has come fully to rest.
  // The wall (fixed) takes the same force with the opposite sign (Newton's third law per pair).
  const std::size_t n = b->m.nodes.size();
  std::vector<Vec3> fc(n), fd(n);
  double impulse = 0.0, wall_impulse = 0.0, span = 0.0;
  auto ok = integ.advance_to(0.5);
  if (ok) {
    ok = integ.advance_to(1.0, [&] {
      std::fill(fc.begin(), fc.end(), Vec3::Zero());
      std::fill(fd.begin(), fd.end(), Vec3::Zero());
      StepContext ctx;
      ctx.nodes = &b->m.nodes;
      b->contact->gather(ctx, 0, n, ForceTarget{fc.data(), fd.data(), nullptr});
      double fz = 0.0, fw = 0.0;
      for (int i = 0; i < b->n_rod; ++i) fz += fc[b->rod_first + i].z() + fd[b->rod_first + i].z();
      for (int i = 0; i < b->n_wall; ++i)
        fw += fc[b->wall_first + i].z() + fd[b->wall_first + i].z();
      impulse += fz * integ.dt();
      wall_impulse += fw * integ.dt();
      span += integ.dt();
      return true;
    });
  }
  const double fz = ok && span > 0.0 ? impulse / span : std::nan("");
  const double fw = ok && span > 0.0 ? wall_impulse / span : std::nan("");
  return {
      make_case("rod_pressed_on_wall_force_balance", "contact_force_z_n", fz, load,
                "momentum balance: mean vertical contact force on the rod = applied load 2 N",
                0.005),
      make_case("rod_pressed_on_wall_wall_reaction", "contact_force_z_on_wall_n", fw, -fz,
                "Newton's third law per pair: the contact forces on the wall nodes sum to minus "
                "those on the rod",
                1e-9)};
}

/// One capsule end (the rod stood upright over a wall triangle's interior, one contact pair)
/// pushed onto the fixed wall by a dead load F: the static depth solves the penalty law.
VerifyCase equilibrium_depth() {
  Params p;
  p.stiffness_n_m = 5e4;                 // N/m
  p.hardening_depth_m = 4e-5;            // m, delta_h: the cubic term matters at F/k = 4e-5 m
  const double load = 2.0, e_rod = 1.0;  // N; Pa, a nearly slack rod segment
  auto b = make_bench(0.02, 1, 0.0, p, e_rod, /*nx=*/2, /*ny=*/1);
  auto& x = b->m.nodes.x;
  for (int i = 0; i < b->n_rod; ++i) {
    const int g = b->rod_first + i;
    x[g] = Vec3(0.025, 0.0, b->offset + 0.02 * i);  // the segment at its rest length
    b->m.nodes.x0[g] = x[g];
    if (i > 0) b->m.fixed_nodes.push_back(g);
  }
  const int tip = b->rod_first;
  b->m.forces.push_back(
      std::make_shared<Loads>(std::vector<std::pair<int, Vec3>>{{tip, Vec3(0, 0, -load)}}));
  // Reference: k (d + d^3/d_h^2) + (EA/l) d = F, EA/l the segment's spring (its rest length:
  // 1e-6 of F at E = 1 Pa); bisection on this closed form, written out here and not through
  // contact::penalty(), which makes the force under test.
  ScopeSpec scope;
  scope.youngs_modulus_pa = e_rod;
  const double k_rod = rod::section_of(scope).ea_n / 0.02;
  const double k = p.stiffness_n_m, dh = p.hardening_depth_m;
  const auto residual = [&](double d) {
    return k * (d + d * d * d / (dh * dh)) + k_rod * d - load;
  };
  double lo = 0.0, hi = load / k;  // residual(0) = -F < 0, residual(F/k) >= 0
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (residual(mid) < 0.0 ? lo : hi) = mid;
  }
  IntegratorSettings is;
  const double m0 = b->m.nodes.mass[tip];
  is.damping_per_s = 2.0 * std::sqrt(4.0 * p.stiffness_n_m / m0);  // ~ critical at the end
  Integrator integ(b->m, is);
  const auto ok = integ.advance_to(0.05);
  const double depth = ok ? b->offset - x[tip].z() : std::nan("");
  return make_case(
      "capsule_end_on_wall_equilibrium_depth", "penetration_m", depth, 0.5 * (lo + hi),
      "static penalty law of one pair: k (d + d^3/d_h^2) = F, k 5e4 N/m, d_h 0.04 mm, "
      "F 2 N, E_rod 1 Pa (closed form, bisection); tolerance 0.1 %: a force term off by "
      "0.16 % moves the depth by 0.1 % (d/d_h = 0.68, secant/tangent 0.61)",
      1e-3);
}

/// Rod pressed on the wall by N = 2 N and pulled along x by r μ N (μ = 0.3, r ≥ 0), both dead
/// loads: the bench of the friction cases.
std::unique_ptr<Bench> friction_bench(FrictionLaw law, double r) {
  Params p;
  p.stiffness_n_m = 2e4;
  p.damping_ratio = 1.0;
  p.friction = 0.3;
  p.friction_law = law;
  auto b = make_bench(0.04, 4, 0.0, p);
  auto f = uniform_load(*b, 2.0);
  for (auto& [i, fi] : f) fi.x() = -r * p.friction * fi.z();
  b->m.forces.push_back(std::make_shared<Loads>(f));
  return b;
}

VerifyCase friction_dissipation(FrictionLaw law) {
  auto b = friction_bench(law, 0.0);
  const double mu = b->contact->params().friction, n_load = 2.0;  // 1, N
  const double v = 0.1, t0 = 0.1, t1 = 0.3;                       // m/s, s, s
  PrescribedVelocity drive;
  drive.name = "slide";
  for (int i = 0; i < b->n_rod; ++i) drive.nodes.push_back(b->rod_first + i);
  drive.axis = Vec3::UnitX();
  drive.velocity_m_s = [t0, v](double t) { return Vec3(t >= t0 ? v : 0.0, 0, 0); };
  b->m.prescribed.push_back(drive);
  IntegratorSettings is;
  Integrator integ(b->m, is);
  double d0 = std::nan(""), d1 = std::nan("");
  auto ok = integ.advance_to(t0);
  if (ok) d0 = integ.energies().damping_j;
  const double ts = integ.time();
  if (ok) ok = integ.advance_to(t1);
  if (ok) d1 = integ.energies().damping_j;
  const double span = integ.time() - ts;  // s, the steps taken from t0 to t1
  return make_case(law == FrictionLaw::kStick ? "rod_sliding_stick_friction_dissipation"
                                              : "rod_sliding_friction_dissipation",
                   "dissipated_j", d1 - d0, mu * n_load * v * span,
                   "Coulomb: mu N s, mu 0.3, N 2 N, s = 0.1 m/s x the simulated span from t0 = "
                   "0.1 s to t1 = 0.3 s (" +
                       std::to_string(span) + " s)",
                   0.02);
}

/// x-velocity of the rod's centre of mass, m/s, and its mass, kg.
double rod_velocity_x(const Bench& b, double* mass = nullptr) {
  double p = 0.0, mt = 0.0;
  for (int i = 0; i < b.n_rod; ++i) {
    const int g = b.rod_first + i;
    p += b.m.nodes.mass[g] * b.m.nodes.v[g].x();
    mt += b.m.nodes.mass[g];
  }
  if (mass != nullptr) *mass = mt;
  return p / mt;
}

std::vector<VerifyCase> friction_laws() {
  std::vector<VerifyCase> out;
  IntegratorSettings is;
  is.damping_per_s = 100.0;  // 1/s, settles the drop onto the wall; its drag is in the reference
  // Below the limit (r = 0.5): the stick law holds the rod, the regularised law lets it creep
  // at v = ε r / sqrt(1 − r²) (the steady state of μ N v / sqrt(v² + ε²) = r μ N).
  for (FrictionLaw law : {FrictionLaw::kStick, FrictionLaw::kRegularized}) {
    auto b = friction_bench(law, 0.5);
    // The regularised law is a tangential damper c = μ f_n / ε: explicit steps are stable for
    // dt < 2 m / c (here 5e-5 s at the 0.5 N, 4 g interior nodes; the bench's own step is
    // 8.8e-5 s, where it chatters). Run it well below.
    is.dt_max_s = law == FrictionLaw::kRegularized ? 1e-5 : std::numeric_limits<double>::infinity();
    Integrator integ(b->m, is);
    auto ok = integ.advance_to(0.2);
    const double x0 = b->m.nodes.x[b->rod_first].x();
    if (ok) ok = integ.advance_to(1.0);
    const double v = ok ? (b->m.nodes.x[b->rod_first].x() - x0) / 0.8 : std::nan("");
    if (law == FrictionLaw::kStick) {
      // Not exactly 0: contact pairs at the rim of the contact patch flicker in and out, and a
      // pair that separates drops its u_t (1.4e-5 m/s measured). The bound is 5 % of the
      // regularised law's creep below.
      out.push_back(make_case("stick_friction_holds_below_the_limit", "creep_velocity_m_s", v, 0.0,
                              "Coulomb: no slip while the tangential load (0.5 mu N, mu 0.3, N "
                              "2 N) is below mu N",
                              3e-5));
    } else {
      // Steady state: μ N v / sqrt(v² + ε²) + a M v = 0.5 μ N (a M v: the mass damping's drag).
      const double eps = Params{}.slip_velocity_m_s, mu_n = 0.3 * 2.0;
      double mass = 0.0;
      rod_velocity_x(*b, &mass);
      double lo = 0.0, hi = 10.0 * eps;
      for (int k = 0; k < 100; ++k) {
        const double mid = 0.5 * (lo + hi);
        const double f =
            mu_n * mid / std::sqrt(mid * mid + eps * eps) + is.damping_per_s * mass * mid;
        (f < 0.5 * mu_n ? lo : hi) = mid;
      }
      out.push_back(make_case("regularized_friction_creeps_below_the_limit", "creep_velocity_m_s",
                              v, 0.5 * (lo + hi),
                              "steady state of mu N v / sqrt(v^2 + eps^2) + a M v = 0.5 mu N, "
                              "eps 1 mm/s, a 100/s (about eps r / sqrt(1 - r^2), r = 0.5)",
                              0.02));
    }
  }
  {
    // Above the limit (r = 1.1, no damping): the rod slides with a = (F_t − μ N) / M.
    auto b = friction_bench(FrictionLaw::kStick, 1.1);
    IntegratorSettings free;
    Integrator integ(b->m, free);
    auto ok = integ.advance_to(0.02);
    double mass = 0.0;
    const double v0 = rod_velocity_x(*b, &mass), t0 = integ.time();
    if (ok) ok = integ.advance_to(0.12);
    const double a = ok ? (rod_velocity_x(*b) - v0) / (integ.time() - t0) : std::nan("");
    out.push_back(make_case(
        "stick_friction_slides_above_the_limit", "acceleration_m_s2", a, 0.1 * 0.3 * 2.0 / mass,
        "Newton with Coulomb sliding: a = (1.1 mu N - mu N) / M, mu 0.3, N 2 N", 0.03));
  }
  return out;
}

std::vector<VerifyCase> stable_dt() {
  // One rod node resting on the fixed wall: a mass m on a penalty spring k. Critical step of
  // central differences 2 sqrt(m/k); the Gershgorin bound 2k per node gives 2 sqrt(m/(2k)).
  std::vector<VerifyCase> out;
  Params p;
  p.stiffness_n_m = 5e4;
  p.damping_ratio = 0.0;
  auto make = [&](double safety, double* ratio, double* drift) {
    // Triangles much larger than the contact cap (radius sqrt(2 r δ) ≈ 1.2 mm): one pair acts.
    auto b = make_bench(0.02, 1, -1e-4, p, /*youngs=*/1.0, /*nx=*/2, /*ny=*/1);
    // Stand the rod upright above a triangle interior: node 0 touches, the others are fixed far
    // above it.
    auto& x = b->m.nodes.x;
    for (int i = 0; i < b->n_rod; ++i) {
      const int g = b->rod_first + i;
      x[g] = Vec3(0.025, 0.0, b->offset - (i == 0 ? 1e-4 : -0.01 * i));
      b->m.nodes.x0[g] = x[g];
      if (i > 0) b->m.fixed_nodes.push_back(g);
    }
    const double m0 = b->m.nodes.mass[b->rod_first];
    // A dead load holds node 0 on the spring: equilibrium depth F/k = 0.2 mm, start at 0.1 mm,
    // so it oscillates without leaving contact.
    b->m.forces.push_back(std::make_shared<Loads>(
        std::vector<std::pair<int, Vec3>>{{b->rod_first, Vec3(0, 0, -2e-4 * p.stiffness_n_m)}}));
    IntegratorSettings is;
    is.dt_safety = safety;
    Integrator integ(b->m, is);
    if (!integ.initialize()) return false;
    *ratio = integ.dt() / (2.0 * std::sqrt(m0 / p.stiffness_n_m));
    const double z_eq = b->offset - 2e-4;
    double first = 0.0, last = 0.0;
    for (int k = 0; k < 4000; ++k) {
      if (!integ.step()) return false;
      const double a = std::abs(b->m.nodes.x[b->rod_first].z() - z_eq);
      (k < 1000 ? first : last) =
          std::max(k < 1000 ? first : last, k >= 3000 || k < 1000 ? a : 0.0);
    }
    *drift = last / first;
    return true;
  };
  double ratio = std::nan(""), drift = std::nan("");
  if (!make(1.0, &ratio, &drift)) ratio = std::nan("");
  // The step at dt_safety 1 is set by the pair's stiffness bound: the Gershgorin row sum of the
  // penalty tangent k (w ⊗ w) ⊗ n nᵀ at the rod node, k |w_rod| Σ|w| = 2 k (w = (1, -1) for a
  // rod node on a wall vertex or (1, -w_1, -w_2, -w_3) inside a triangle, Σ w_i = 1), so
  // dt = 2 sqrt(m / (2 k)) = 2 sqrt(m/k) / sqrt(2). The exact critical step of this pair (the wall
  // fixed: one mass on one spring) is 2 sqrt(m/k) (Belytschko, Liu & Moran 2014, §6.2): the bound
  // is safe by sqrt(2) here (it is exact for two equal free masses), and the next case runs at
  // 0.95 of the exact step to show that the margin is the bound's, not a missing stiffness.
  out.push_back(make_case(
      "contact_stiffness_sets_stable_dt", "dt_over_exact_critical", ratio, 1.0 / std::sqrt(2.0),
      "Gershgorin bound of the pair's penalty tangent, row sum 2k at the rod node: dt = 2 sqrt(m "
      "/ (2k)) = 2 sqrt(m/k) / sqrt(2), k 5e4 N/m; the exact critical step 2 sqrt(m/k) of the "
      "mass-penalty pair (central differences, Belytschko, Liu & Moran 2014, §6.2) is the unit",
      0.02));
  // At 95 % of the exact critical step the undamped penalty oscillator stays bounded.
  double r2 = 0.0, drift2 = std::nan("");
  if (!make(0.95 * std::sqrt(2.0), &r2, &drift2)) drift2 = std::nan("");
  out.push_back(
      make_case("contact_oscillator_bounded_at_0.95_critical_dt",
                "amplitude_growth_last_over_first_1000_steps", drift2, 1.0,
                "central differences are stable below 2/omega (Belytschko et al. 2014, §6.2); "
                "no growth",
                0.05));
  return out;
}

}  // namespace

std::vector<VerifyCase> verify_cases() {
  std::vector<VerifyCase> out;
  for (auto& c : force_balance()) out.push_back(c);
  out.push_back(equilibrium_depth());
  out.push_back(friction_dissipation(FrictionLaw::kRegularized));
  out.push_back(friction_dissipation(FrictionLaw::kStick));
  for (auto& c : friction_laws()) out.push_back(c);
  for (auto& c : stable_dt()) out.push_back(c);
  return out;
}

}  // namespace colonsim::contact

namespace colonsim {
std::vector<VerifyCase> verify_contact() {
  return contact::verify_cases();
}
}  // namespace colonsim
