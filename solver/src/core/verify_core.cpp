#include "core/verify_core.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <utility>

#include <Eigen/Geometry>

#include "colonsim/integrator.hpp"
#include "colonsim/material.hpp"
#include "colonsim/shell.hpp"
#include "core/tube_problem.hpp"

namespace colonsim::core {

namespace {

constexpr double kPi = 3.14159265358979323846;

/// Constant-direction nodal loads f_i * s(t) (kExternal).
class NodalLoad : public ForceContributor {
 public:
  NodalLoad(std::vector<int> nodes, std::vector<Vec3> f, std::function<double(double)> s)
      : nodes_(std::move(nodes)), f_(std::move(f)), s_(std::move(s)) {}
  std::string name() const override { return "nodal_load"; }
  ForceKind kind() const override { return ForceKind::kExternal; }
  std::size_t num_items() const override { return 0; }
  void compute(const StepContext&, std::size_t, std::size_t) override {}
  void gather(const StepContext& ctx, std::size_t n0, std::size_t n1,
              const ForceTarget& out) const override {
    const double s = s_(ctx.t_s);
    for (std::size_t k = 0; k < nodes_.size(); ++k) {
      const auto i = static_cast<std::size_t>(nodes_[k]);
      if (i >= n0 && i < n1) out.conservative[i] += s * f_[k];
    }
  }

 private:
  std::vector<int> nodes_;
  std::vector<Vec3> f_;
  std::function<double(double)> s_;
};

/// Follower end moment M(t) about y on the strip end: potential -M phi, phi = atan2(d_z, d_x),
/// d = mean(x of `last`) - mean(x of `prev`); f = M dphi/dx.
class EndMoment : public ForceContributor {
 public:
  EndMoment(std::vector<int> prev, std::vector<int> last, std::function<double(double)> m)
      : prev_(std::move(prev)), last_(std::move(last)), m_(std::move(m)) {}
  std::string name() const override { return "end_moment"; }
  ForceKind kind() const override { return ForceKind::kExternal; }
  std::size_t num_items() const override { return 0; }
  Result<Ok> prepare(const StepContext& ctx) override {
    Vec3 a = Vec3::Zero(), b = Vec3::Zero();
    for (int i : prev_) a += ctx.nodes->x[i];
    for (int i : last_) b += ctx.nodes->x[i];
    d_ = b / static_cast<double>(last_.size()) - a / static_cast<double>(prev_.size());
    mom_ = m_(ctx.t_s);
    return Ok{};
  }
  void compute(const StepContext&, std::size_t, std::size_t) override {}
  void gather(const StepContext&, std::size_t n0, std::size_t n1,
              const ForceTarget& out) const override {
    const double r2 = d_.x() * d_.x() + d_.z() * d_.z();
    const Vec3 g(-d_.z() / r2, 0.0, d_.x() / r2);  // d phi / d d
    for (int i : last_)
      if (static_cast<std::size_t>(i) >= n0 && static_cast<std::size_t>(i) < n1)
        out.conservative[i] += (mom_ / static_cast<double>(last_.size())) * g;
    for (int i : prev_)
      if (static_cast<std::size_t>(i) >= n0 && static_cast<std::size_t>(i) < n1)
        out.conservative[i] -= (mom_ / static_cast<double>(prev_.size())) * g;
  }

 private:
  std::vector<int> prev_, last_;
  std::function<double(double)> m_;
  Vec3 d_ = Vec3::UnitX();
  double mom_ = 0.0;
};

std::vector<int> all_nodes(std::size_t n) {
  std::vector<int> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = static_cast<int>(i);
  return v;
}

/// Staged displacement along dir: n ramps of `du` (m) over [k T, k T + tr), held in between.
std::function<Vec3(double)> staged_displacement(double du, double t_ramp, double t_stage, int n,
                                                Vec3 dir) {
  return [=](double t) {
    const int k = std::min(n, static_cast<int>(std::floor(t / t_stage)));
    const double local = std::min(1.0, (t - k * t_stage) / t_ramp);
    return Vec3(dir * du * (k + (k < n ? local : 0.0)));
  };
}

VerifyCase failed_case(const std::string& name, const std::string& q, const Error& e) {
  VerifyCase c =
      make_case(name, q, std::nan(""), 1.0, "run failed: " + e.code + ": " + e.message, 0);
  c.passed = false;
  return c;
}

/// Richardson extrapolation of three meshes h0 > h1 > h2 (any unit) with values w_k = w0 + C h^p,
/// p fitted by bisection on [0.2, 4]: {w0, p}, both NaN when the values do not converge
/// monotonically at an order in that range.
std::pair<double, double> richardson(const double (&h)[3], const double (&w)[3]) {
  const double nan = std::nan("");
  const double d0 = w[1] - w[0], d1 = w[2] - w[1];
  if (!(d0 * d1 > 0.0)) return {nan, nan};
  const double ratio = d0 / d1;
  auto f = [&](double p) {
    return (std::pow(h[0], p) - std::pow(h[1], p)) / (std::pow(h[1], p) - std::pow(h[2], p)) -
           ratio;
  };
  double lo = 0.2, hi = 4.0;
  if (!(f(lo) * f(hi) < 0.0)) return {nan, nan};
  for (int k = 0; k < 100; ++k) {
    const double mid = 0.5 * (lo + hi);
    (f(lo) * f(mid) <= 0.0 ? hi : lo) = mid;
  }
  const double p = 0.5 * (lo + hi);
  return {w[2] + d0 / (std::pow(h[0], p) - std::pow(h[1], p)) * std::pow(h[2], p), p};
}

}  // namespace

std::vector<VerifyCase> verify_uniaxial_strip() {
  // 30 x 10 x 2 mm strip, MR3 he2019, docs/solver.md, Reference problems, "Uniaxial strip".
  const double lx = 0.03, ly = 0.01, t = 0.002;
  TriMesh mesh = make_plate_mesh(lx, ly, 6, 2, PlatePattern::kStructured);
  Model model;
  ShellParams p;
  p.material = mooney_rivlin_set("he2019").value();
  p.thickness_m = t;
  p.bending_scale = 0.0;
  p.body_name = "strip";
  if (auto r = ShellBody::add_to(model, mesh, p); !r)
    return {failed_case("uniaxial_strip", "force_n", r.error())};
  const auto& left = mesh.node_sets.at("left");
  model.direction_constraints.push_back({"z", all_nodes(model.nodes.size()), Vec3::UnitZ()});
  model.direction_constraints.push_back({"left_x", left, Vec3::UnitX()});
  model.fixed_nodes.push_back(left.front());  // (0, 0): no rigid motion in y
  const double t_ramp = 0.01, t_stage = 0.05, dl = 0.2 * lx;
  PrescribedVelocity grip{"grip", mesh.node_sets.at("right"), {}, Vec3::UnitX()};
  grip.displacement_m = staged_displacement(dl, t_ramp, t_stage, 3, Vec3::UnitX());
  model.prescribed.push_back(grip);
  IntegratorSettings s;
  s.damping_per_s = 1000.0;  // ~ critical for the slowest in-plane mode (~500 rad/s)
  Integrator it(model, s);
  const double refs[3] = {1.546737, 5.694715, 12.95131};
  std::vector<VerifyCase> out;
  for (int k = 0; k < 3; ++k) {
    const double lam = 1.2 + 0.2 * k;
    const std::string name = "uniaxial_strip_lambda_" + std::to_string(lam).substr(0, 3);
    if (auto r = it.advance_to((k + 0.8) * t_stage); !r)
      return {failed_case(name, "force_n", r.error())};
    // 1e-4: the CST reproduces the homogeneous state, so dynamic relaxation reaches ~2e-7; C10
    // carries 0.85 % of the force at λ 1.2 (1 % accepted C10 doubled).
    out.push_back(make_case(name, "force_n", it.reaction_force(0).x(), refs[k],
                            "docs/solver.md, Reference problems, \"Uniaxial strip\": closed-form "
                            "incompressible MR3 he2019 nominal stress x A0, 1.546737 / "
                            "5.694715 / 12.95131 N",
                            1e-4));
  }
  return out;
}

std::vector<VerifyCase> verify_equibiaxial_sheet() {
  const double l = 0.01, t = 0.002, lam = 1.5;
  TriMesh mesh = make_plate_mesh(l, l, 4, 4, PlatePattern::kStructured);
  Model model;
  ShellParams p;
  p.material = mooney_rivlin_set("he2019").value();
  p.thickness_m = t;
  p.bending_scale = 0.0;
  if (auto r = ShellBody::add_to(model, mesh, p); !r)
    return {failed_case("equibiaxial", "force_n", r.error())};
  model.direction_constraints.push_back({"z", all_nodes(model.nodes.size()), Vec3::UnitZ()});
  model.direction_constraints.push_back({"left_x", mesh.node_sets.at("left"), Vec3::UnitX()});
  model.direction_constraints.push_back({"bottom_y", mesh.node_sets.at("bottom"), Vec3::UnitY()});
  const double t_ramp = 0.01;
  for (const char* set : {"right", "top"}) {
    const Vec3 dir = std::string(set) == "right" ? Vec3::UnitX() : Vec3::UnitY();
    PrescribedVelocity pv{set, mesh.node_sets.at(set), {}, dir};
    pv.displacement_m = staged_displacement((lam - 1.0) * l, t_ramp, 1.0, 1, dir);
    model.prescribed.push_back(pv);
  }
  IntegratorSettings s;
  s.damping_per_s = 1500.0;
  Integrator it(model, s);
  if (auto r = it.advance_to(0.05); !r)
    return {failed_case("equibiaxial_sheet_lambda_1.5", "force_n", r.error())};
  const MooneyRivlin3 m = std::get<MooneyRivlin3>(p.material);
  const double ref = mr3_equibiaxial_nominal_stress_pa(m, lam) * l * t;
  return {make_case(
      "equibiaxial_sheet_lambda_1.5", "edge_force_n", it.reaction_force(0).x(), ref,
      "closed form P = 2 (l - l^-5)(W1 + l^2 W2) x L t (incompressible, plane stress)", 1e-4)};
}

std::vector<VerifyCase> verify_patch_test() {
  // Patch test A (Zienkiewicz & Taylor, The FEM vol. 1, §9.3): the affine field x = c + F X on a
  // distorted mesh must leave every interior node in equilibrium.
  TriMesh mesh = make_plate_mesh(0.02, 0.015, 5, 4, PlatePattern::kColumns);
  distort_interior(mesh, 0.004, 0.3, 7);
  Model model;
  auto sb = ShellBody::add_to(model, mesh, ShellParams{});
  if (!sb) return {failed_case("patch_test", "residual", sb.error())};
  Eigen::Matrix<double, 3, 2> F2;
  F2 << 1.3, 0.2, -0.1, 0.85, 0.0, 0.0;
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Matrix<double, 3, 2> F = R * F2;
  for (std::size_t i = 0; i < model.nodes.size(); ++i)
    model.nodes.x[i] = Vec3(0.01, -0.02, 0.03) + F * model.nodes.x0[i].head<2>();
  Integrator it(model, IntegratorSettings{});
  if (auto r = it.initialize(); !r) return {failed_case("patch_test", "residual", r.error())};
  double fel = 0.0, res = 0.0;
  for (std::size_t e = 0; e < sb.value()->num_elements(); ++e) {
    Vec3 f[3];
    sb.value()->element_forces(e, model.nodes.x, f);
    for (auto& v : f) fel = std::max(fel, v.norm());
  }
  for (int i : mesh.node_sets.at("interior")) res = std::max(res, it.nodal_forces()[i].norm());
  const auto fields = sb.value()->element_fields(model.nodes.x);
  double smin = 1e300, smax = -1e300;
  for (const auto& f : fields) {
    smin = std::min(smin, f.cauchy_max_pa);
    smax = std::max(smax, f.cauchy_max_pa);
  }
  return {
      make_case("patch_test_distorted_interior_residual", "max|f_interior|/max|f_element|",
                res / fel, 0.0, "exact: uniform stress is in equilibrium (patch test A)", 1e-10),
      make_case("patch_test_distorted_stress_spread", "(max-min)/max principal Cauchy stress",
                (smax - smin) / smax, 0.0, "exact: uniform strain gives uniform stress", 1e-10)};
}

std::vector<VerifyCase> verify_bending_patch_test() {
  // Bending patch test (Onate & Zarate, IJNME 47, 2000: the rotation-free triangle is exact for
  // quadratic deflections): w = (a x^2 + 2 b x y + c y^2) / 2 on a distorted mesh has the
  // constant curvature (kxx, kyy, kxy) = (a, c, b), Kirchhoff moments Mxx = D (a + nu c),
  // Myy = D (c + nu a), Mxy = D (1 - nu) b and energy density
  // D/2 [(a + c)^2 - 2 (1 - nu)(a c - b^2)], D = E t^3 / (12 (1 - nu^2)) (Timoshenko &
  // Woinowsky-Krieger, Theory of Plates and Shells, §10 and §11). Every triangle with three
  // hinges must carry them; a triangle on the free edge drops that hinge (M_nn = 0) and is not
  // compared.
  std::vector<VerifyCase> out;
  const double E = 1e7, t = 0.002, lx = 0.02, ly = 0.015;
  for (double nu : {0.3, 0.5}) {
    const std::string tag = "bending_patch_test_nu_" + std::to_string(nu).substr(0, 3);
    TriMesh mesh = make_plate_mesh(lx, ly, 5, 4, PlatePattern::kColumns);
    distort_interior(mesh, 0.004, 0.3, 11);
    Model model;
    ShellParams p;
    p.material = SaintVenantKirchhoff{E, nu};
    p.thickness_m = t;
    auto sb = ShellBody::add_to(model, mesh, p);
    if (!sb) return {failed_case(tag, "energy", sb.error())};
    const ShellBody& body = *sb.value();
    const double d = E * t * t * t / (12.0 * (1.0 - nu * nu));
    // 1/m; small: the dihedral angle is linear in the curvature to O(slope^2) ~ 1e-8.
    const double k0[3] = {0.01, 0.004, -0.006};  // a, b, c
    auto place = [&](const double(&k)[3]) {
      for (std::size_t i = 0; i < model.nodes.size(); ++i) {
        const Vec3 X = model.nodes.x0[i] - Vec3(0.5 * lx, 0.5 * ly, 0.0);
        const double w =
            0.5 * (k[0] * X.x() * X.x() + 2.0 * k[1] * X.x() * X.y() + k[2] * X.y() * X.y());
        model.nodes.x[i] = model.nodes.x0[i] + Vec3(0.0, 0.0, w);
      }
    };
    double e_err = 0.0, m_err = 0.0;
    int full = 0;
    const double a = k0[0], b = k0[1], c = k0[2];
    const double w_exact = 0.5 * d * ((a + c) * (a + c) - 2.0 * (1.0 - nu) * (a * c - b * b));
    const double m_exact[3] = {d * (a + nu * c), d * (1.0 - nu) * b, d * (c + nu * a)};
    const double m_scale =
        std::max({std::abs(m_exact[0]), std::abs(m_exact[1]), std::abs(m_exact[2])});
    for (std::size_t tri = 0; tri < body.num_bending(); ++tri) {
      const auto nodes = body.bending_nodes(tri);
      if (nodes[0] < 0 || nodes[4] < 0 || nodes[8] < 0) continue;
      ++full;
      const auto& n = body.elements()[tri].n;
      const auto& x0 = model.nodes.x0;
      const double area = 0.5 * (x0[n[1]] - x0[n[0]]).cross(x0[n[2]] - x0[n[0]]).norm();
      place(k0);
      const double w = body.bending_energy(tri, model.nodes.x) / area;
      e_err = std::max(e_err, std::abs(w - w_exact) / w_exact);
      // Moments dW/dkappa by central differences in a, b, c (W is quadratic in them).
      for (int j = 0; j < 3; ++j) {
        double kp[3] = {a, b, c}, km[3] = {a, b, c};
        const double h = 1e-3;
        kp[j] += h;
        km[j] -= h;
        place(kp);
        const double wp = body.bending_energy(tri, model.nodes.x);
        place(km);
        const double wm = body.bending_energy(tri, model.nodes.x);
        const double m = (wp - wm) / (2.0 * h * area) / (j == 1 ? 2.0 : 1.0);
        m_err = std::max(m_err, std::abs(m - m_exact[j]) / m_scale);
      }
    }
    const std::string src =
        "exact for quadratic w (Onate & Zarate 2000), Kirchhoff plate D = E t^3/(12(1-nu^2)), "
        "E 10 MPa, t 2 mm, nu " +
        std::to_string(nu).substr(0, 3) + "; w = (a x^2 + 2 b x y + c y^2)/2, (a, b, c) = " +
        "(0.01, 0.004, -0.006) 1/m, 5x4 kColumns mesh with 30 % node jitter, " +
        std::to_string(full) + " triangles with three hinges";
    // 1e-6: the dihedral angle is linear in the curvature to O(slope^2) (slope ~ 1e-4 here).
    out.push_back(make_case(tag + "_energy", "max |W_T/A_T - W|/W", e_err, 0.0,
                            src + "; W = D/2 [(a + c)^2 - 2 (1 - nu)(a c - b^2)]", 1e-6));
    out.push_back(make_case(tag + "_moments", "max |M_T - M|/max|M|", m_err, 0.0,
                            src + "; M = D (a + nu c, (1 - nu) b, c + nu a) (Mxx, Mxy, Myy), "
                                  "M_T = dW_T/dkappa / A_T by central differences",
                            1e-6));
  }
  return out;
}

namespace {

struct CantileverResult {
  Result<Ok> status = Ok{};
  double tip_w = 0, tip_u = 0, angle = 0;
};

/// Cantilever strip L x b x t, SVK E = 1e7 Pa and nu, clamped at x = 0 by fixing the nodes of
/// x in [-h, 0]. Tip shear load P (z) or follower end moment M.
CantileverResult run_cantilever(int nx, int ny, double tip_load, double end_moment,
                                double nu = 0.0) {
  const double L = 0.1, b = 0.01, t = 0.002, h = L / nx;
  TriMesh mesh = make_plate_mesh(L + h, b, nx + 1, ny, PlatePattern::kStructured);
  // Fixed ghost column at x = -h/10: a flat ghost cell clamps the slope at its mid-point, so a
  // thin ghost cell puts the clamp at x = 0 (a full one would clamp at -h/2).
  for (auto& x : mesh.x) x.x() = x.x() < 0.5 * h ? -0.1 * h : x.x() - h;
  Model model;
  ShellParams p;
  p.material = SaintVenantKirchhoff{1e7, nu};
  p.density_kg_m3 = 1000.0;
  p.thickness_m = t;
  CantileverResult out;
  if (auto r = ShellBody::add_to(model, mesh, p); !r) {
    out.status = r.error();
    return out;
  }
  std::vector<int> tip, prev;
  for (int i = 0; i < static_cast<int>(mesh.x.size()); ++i) {
    if (mesh.x[i].x() < 1e-9 * L) model.fixed_nodes.push_back(i);
    if (std::abs(mesh.x[i].x() - L) < 1e-9 * L) tip.push_back(i);
    if (std::abs(mesh.x[i].x() - (L - h)) < 1e-9 * L) prev.push_back(i);
  }
  const double ei = 1e7 * b * t * t * t / 12.0;
  const double w1 = 3.516 * std::sqrt(ei / (1000.0 * b * t * L * L * L * L));  // rad/s
  double t_end = 0.0;
  std::shared_ptr<EndMoment> em;
  if (tip_load != 0.0) {
    std::vector<Vec3> f;
    for (std::size_t k = 0; k < tip.size(); ++k) {
      const bool end = k == 0 || k + 1 == tip.size();
      f.emplace_back(0, 0, tip_load / ny * (end ? 0.5 : 1.0));
    }
    model.forces.push_back(std::make_shared<NodalLoad>(tip, f, [](double) { return 1.0; }));
    t_end = 22.0 / w1;
  } else {
    const double t_ramp = 12.0 / w1;
    em = std::make_shared<EndMoment>(
        prev, tip, [=](double tt) { return end_moment * std::min(1.0, tt / t_ramp); });
    model.forces.push_back(em);
    t_end = t_ramp + 16.0 / w1;
  }
  if (end_moment != 0.0) {
    // Planar elastica: y held. Without it the follower couple (angle in the x-z plane) pumps
    // energy into out-of-plane motion of the rolled strip and no static state is reached.
    DirectionConstraint cy;
    cy.name = "planar_y";
    cy.nodes = all_nodes(model.nodes.size());
    cy.direction = Vec3::UnitY();
    model.direction_constraints.push_back(cy);
  }
  IntegratorSettings s;
  s.damping_per_s = 2.0 * w1;
  s.dt_update_interval = 10;
  Integrator it(model, s);
  out.status = it.advance_to(t_end);
  if (!out.status) return out;
  for (int i : tip) {
    out.tip_w += model.nodes.x[i].z() / static_cast<double>(tip.size());
    out.tip_u += (model.nodes.x[i].x() - model.nodes.x0[i].x()) / static_cast<double>(tip.size());
  }
  // Rotation of the last segment: sum of the turning angles of the column-mean centre line.
  std::map<long, std::pair<Vec3, int>> cols;
  for (std::size_t i = 0; i < mesh.x.size(); ++i) {
    auto& c =
        cols.try_emplace(std::lround(mesh.x[i].x() / (0.1 * h)), Vec3::Zero(), 0).first->second;
    c.first += model.nodes.x[i];
    ++c.second;
  }
  std::vector<Vec3> cl;
  for (const auto& [k, c] : cols) cl.push_back(c.first / c.second);
  for (std::size_t i = 1; i + 1 < cl.size(); ++i) {
    const Vec3 a = cl[i] - cl[i - 1], c = cl[i + 1] - cl[i];
    out.angle += std::atan2(a.x() * c.z() - a.z() * c.x(), a.x() * c.x() + a.z() * c.z());
  }
  return out;
}

}  // namespace

std::vector<VerifyCase> verify_cantilever_tip_load() {
  const double L = 0.1, b = 0.01, t = 0.002, E = 1e7;
  const double ei = E * b * t * t * t / 12.0, P = 3.0 * ei * 1e-3 / (L * L * L);  // ~1 mm
  // A single mesh carries its discretisation error (10x1 +4.1 %, 20x2 +1.7 %, 40x4 +0.65 %;
  // refining in x alone stalls near +1 %: 40x2 +1.3 %, 80x2 +1.0 %), so 3 % on 20x2 accepted a
  // bending stiffness -1.3 .. +4.8 % off. Richardson over 10x1, 20x2, 40x4 (order ~1.2: the
  // clamp's ghost cell puts the clamp h/20 behind x = 0) gives about -0.2 %; 1 % on the limit
  // accepts a stiffness error of -0.8 .. +1.2 %.
  const int nx[3] = {10, 20, 40};
  double w[3];
  for (int k = 0; k < 3; ++k) {
    const auto r = run_cantilever(nx[k], nx[k] / 10, P, 0.0);
    if (!r.status)
      return {failed_case("cantilever_tip_load", "tip_deflection_m", r.status.error())};
    w[k] = r.tip_w;
  }
  const double h[3] = {1.0 / nx[0], 1.0 / nx[1], 1.0 / nx[2]};
  const auto [w0, order] = richardson(h, w);
  return {make_case("cantilever_tip_load_richardson_10x1_20x2_40x4", "tip_deflection_m", w0,
                    P * L * L * L / (3 * ei),
                    "Euler-Bernoulli P L^3 / (3 E I) (Timoshenko & Gere, Mechanics of "
                    "Materials); ours extrapolated from 10x1 " +
                        std::to_string(w[0]) + ", 20x2 " + std::to_string(w[1]) + ", 40x4 " +
                        std::to_string(w[2]) + " m (fitted order " + std::to_string(order) + ")",
                    0.01)};
}

namespace {

struct PureBendingResult {
  Result<Ok> status = Ok{};
  std::vector<double> x, w;  ///< m: column x and the column-mean deflection z
};

/// Free-free strip L x b x t, SVK E = 1e7 Pa and nu, nx x ny kStructured cells, bent by the
/// follower couples +M (last cell) and -M (first cell), ramped, y held (planar); z and x held at
/// the two mid-length edge nodes (rigid modes). Dynamic relaxation.
PureBendingResult run_pure_bending(double nu, int nx, int ny, double moment) {
  const double L = 0.1, b = 0.01, t = 0.002, E = 1e7, h = L / nx;
  TriMesh mesh = make_plate_mesh(L, b, nx, ny, PlatePattern::kStructured);
  Model model;
  ShellParams p;
  p.material = SaintVenantKirchhoff{E, nu};
  p.density_kg_m3 = 1000.0;
  p.thickness_m = t;
  PureBendingResult out;
  if (auto r = ShellBody::add_to(model, mesh, p); !r) {
    out.status = r.error();
    return out;
  }
  std::vector<std::vector<int>> col(nx + 1);
  for (int i = 0; i < static_cast<int>(mesh.x.size()); ++i)
    col[std::lround(mesh.x[i].x() / h)].push_back(i);
  std::vector<int> hold;
  for (int i : col[nx / 2])
    if (mesh.x[i].y() < 1e-9 * b || mesh.x[i].y() > b * (1 - 1e-9)) hold.push_back(i);
  model.direction_constraints.push_back({"planar_y", all_nodes(model.nodes.size()), Vec3::UnitY()});
  model.direction_constraints.push_back({"mid_z", hold, Vec3::UnitZ()});
  model.direction_constraints.push_back({"mid_x", hold, Vec3::UnitX()});
  const double ei = E * b * t * t * t / 12.0;
  // rad/s, lowest elastic mode: symmetric about the held mid-line, i.e. a cantilever of L/2.
  const double w1 = 3.516 * std::sqrt(ei / (1000.0 * b * t * std::pow(0.5 * L, 4)));
  const double t_ramp = 12.0 / w1;
  auto m = [=](double tt) { return moment * std::min(1.0, tt / t_ramp); };
  model.forces.push_back(std::make_shared<EndMoment>(col[nx - 1], col[nx], m));
  model.forces.push_back(
      std::make_shared<EndMoment>(col[0], col[1], [=](double tt) { return -m(tt); }));
  IntegratorSettings s;
  s.damping_per_s = 2.0 * w1;
  s.dt_update_interval = 10;
  Integrator it(model, s);
  out.status = it.advance_to(t_ramp + 16.0 / w1);
  if (!out.status) return out;
  for (int c = 0; c <= nx; ++c) {
    double z = 0.0;
    for (int i : col[c]) z += model.nodes.x[i].z();
    out.x.push_back(c * h);
    out.w.push_back(z / static_cast<double>(col[c].size()));
  }
  return out;
}

}  // namespace

std::vector<VerifyCase> verify_cantilever_poisson() {
  // Pure bending with nu != 0 (Timoshenko & Woinowsky-Krieger, Theory of Plates and Shells,
  // §10): end couples M on a strip with free long edges give Myy = 0, so
  // w = -M / (2 D (1 - nu^2) b) (x^2 - nu y^2): constant curvature k = M / (E I),
  // E I = E b t^3 / 12 = D (1 - nu^2) b, the anticlastic curvature -nu k across. Each half of
  // the strip is a cantilever of length L/2 from the symmetry plane x = L/2 (whose section may
  // curl, unlike a clamp): tip deflection k (L/2)^2 / 2 relative to it. The field is quadratic,
  // so the element is exact in the interior (bending patch test) and at the free edges
  // (M_nn = 0); only the couples' application on the last cell disturbs the end cell. A full clamp
  // would hold the anticlastic curvature at the root: the tip-load cantilever of case 4a
  // (10x1, 20x2, 40x4, Richardson) comes out 1.3 % (nu 0.3) and 3.2 % (nu 0.5) stiffer than
  // P L^3 / (3 E I), a plate effect of order nu^2 b / L with no closed form, so it is not a case.
  const double L = 0.1, b = 0.01, t = 0.002, E = 1e7;
  const int nx = 20;
  const double ei = E * b * t * t * t / 12.0, kappa = 0.1, M = kappa * ei;  // 1/m, N m
  std::vector<VerifyCase> out;
  for (double nu : {0.3, 0.5}) {
    const std::string tag =
        "half_strip_cantilever_pure_bending_nu_" + std::to_string(nu).substr(0, 3);
    const auto r = run_pure_bending(nu, nx, 2, M);
    if (!r.status) return {failed_case(tag, "tip_deflection_m", r.status.error())};
    const int c = nx / 2, q = nx / 4;
    const double tip = 0.5 * (r.w[0] + r.w[nx]) - r.w[c];
    const double dq = r.x[c] - r.x[q];
    const double k_mid = 0.5 * (r.w[q] + r.w[nx - q] - 2.0 * r.w[c]) * 2.0 / (dq * dq);
    const std::string src =
        "pure bending of a strip with free long edges, M = " + std::to_string(M) +
        " N m, E 10 MPa, nu " + std::to_string(nu).substr(0, 3) +
        ", 100x10x2 mm, 20x2 cells (Timoshenko & Woinowsky-Krieger §10): ";
    out.push_back(
        make_case(tag + "_tip_deflection", "tip_deflection_m", tip, 0.5 * (M / ei) * 0.25 * L * L,
                  src + "M (L/2)^2 / (2 E I), E I = E b t^3 / 12 = D (1 - nu^2) b", 0.003));
    out.push_back(make_case(tag + "_curvature_mid_half", "curvature_1_m", k_mid, M / ei,
                            src + "k = M / (E I) from w(L/4), w(L/2), w(3L/4)", 1e-4));
  }
  return out;
}

std::vector<VerifyCase> verify_cantilever_end_moment() {
  const double L = 0.1, b = 0.01, t = 0.002, E = 1e7;
  const int nx = 20;
  const double ei = E * b * t * t * t / 12.0, h = L / nx;
  const auto r = run_cantilever(nx, 2, 0.0, 2.0 * kPi * ei / L);
  if (!r.status)
    return {failed_case("cantilever_end_moment", "tip_rotation_rad", r.status.error())};
  // M = 2 pi EI / L bends the strip to the constant curvature 2 pi / L. The last segment
  // [L - h, L] carries no hinge: its direction is the tangent at L - h/2, 2 pi (1 - h/(2L)).
  // 1 %: a bending stiffness 3 % off moves the angle by 3 %, the tip by 0.03 L.
  const double tip_dist = std::hypot(L + r.tip_u, r.tip_w) / L;
  return {make_case("cantilever_end_moment_full_circle_20x2", "last_segment_rotation_rad", r.angle,
                    2.0 * kPi * (1.0 - 0.5 * h / L),
                    "elastica (Sze et al. 2004): M = 2 pi E I / L gives curvature 2 pi / L; the "
                    "last segment's direction is the tangent at L - h/2: 2 pi (1 - h/(2L)), h = "
                    "L/20",
                    0.01),
          make_case("cantilever_end_moment_tip_u_over_L", "tip_u/L", r.tip_u / L, -1.0,
                    "elastica: the tip returns to the clamp, u = -L (Sze et al. 2004)", 0.01),
          make_case("cantilever_end_moment_tip_distance_from_clamp",
                    "|x_tip - x_clamp|/L (absolute)", tip_dist, 0.0,
                    "elastica: the tip returns to the clamp, distance 0 (Sze et al. 2004)", 0.01)};
}

namespace {

struct InflationResult {
  Result<Ok> status = Ok{};
  double stretch = 1;        ///< 1, FE circumferential stretch r/R of the mid ring
  double stretch_exact = 1;  ///< 1, closed-form stretch at the applied pressure
};

/// Thin membrane, lambda_z = 1, lambda_3 = 1/lambda: p = sigma_theta t / r = sigma t0 / (R l^2).
/// m: MR3 constants; lambda: circumferential stretch; t0, radius_m: reference thickness, radius, m.
double inflation_pressure_pa(const MooneyRivlin3& m, double lambda, double t0, double radius_m) {
  return mr3_membrane_cauchy_pa(m, lambda, 1.0)(0) * t0 / (radius_m * lambda * lambda);
}

/// Long tube, ends held axially (lambda_z = 1), under internal pressure p; MR3 he2019.
InflationResult run_inflation(int n_circ, double p) {
  const double R = 0.025, t = 0.002, L = 0.05;
  const int n_ax = std::max(2, static_cast<int>(std::lround(L / (2 * kPi * R / n_circ))));
  ShellParams sp;
  sp.material = mooney_rivlin_set("he2019").value();
  sp.thickness_m = t;
  InflationResult out;
  const double t_ramp = 0.02;
  auto tube = make_tube(
      R, L, n_circ, n_ax, sp, [=](double tt) { return p * std::min(1.0, tt / t_ramp); },
      TubeEnds::kAxialHeld);
  if (!tube) {
    out.status = tube.error();
    return out;
  }
  Model& model = tube.value().model;
  IntegratorSettings s;
  s.damping_per_s = 1000.0;
  Integrator it(model, s);
  out.status = it.advance_to(t_ramp + 0.06);
  if (!out.status) return out;
  out.stretch = 1.0 + mean_radial_displacement(model.nodes, tube.value().mid, R) / R;
  // Closed form: p(lambda) is increasing here; bisection on [1, 3].
  const MooneyRivlin3 m = std::get<MooneyRivlin3>(sp.material);
  double lo = 1.0, hi = 3.0;
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    (inflation_pressure_pa(m, mid, t, R) < p ? lo : hi) = mid;
  }
  out.stretch_exact = 0.5 * (lo + hi);
  return out;
}

}  // namespace

std::vector<VerifyCase> verify_tube_inflation() {
  const auto r = run_inflation(32, 5000.0);
  if (!r.status) return {failed_case("tube_inflation", "stretch", r.status.error())};
  // 0.1 % in stretch is ~1.2 % in pressure on this part of the curve (dp/p ~ 12 dl/l at 5 kPa).
  return {make_case("tube_inflation_32_circ_p_5kPa", "circumferential_stretch", r.stretch,
                    r.stretch_exact,
                    "thin membrane p = sigma_theta(l, 1) t0 / (R l^2), MR3 he2019 plane stress, "
                    "solved for l at p = 5 kPa",
                    0.001)};
}

std::vector<VerifyCase> verify_mesh_convergence() {
  double e[3];
  const int n[3] = {12, 24, 48};
  for (int k = 0; k < 3; ++k) {
    const auto r = run_inflation(n[k], 5000.0);
    if (!r.status) return {failed_case("mesh_convergence", "rate", r.status.error())};
    e[k] = std::abs(r.stretch - r.stretch_exact) / r.stretch_exact;
  }
  const char* src = "faceting error of the circumference O(h^2): 1 - cos(pi/N)";
  return {make_case("mesh_convergence_inflation_12_24", "observed_order", std::log2(e[0] / e[1]),
                    2.0, src, 0.15),
          make_case("mesh_convergence_inflation_24_48", "observed_order", std::log2(e[1] / e[2]),
                    2.0, src, 0.15)};
}

namespace {

struct VibrationResult {
  Result<Ok> status = Ok{};
  double worst = 0.0;  ///< 1, largest energy balance error over the run
  double t_end = 0.0;  ///< s
};

/// Undamped clamped MR3 tube (R 25 mm, L 100 mm, 16 x 8 rings) launched with the radial velocity
/// v0 sin(pi z / L) (m/s); `steps` steps, or until t_end_s when it is > 0.
VibrationResult run_free_vibration(double v0, double dt_safety, int steps, double t_end_s) {
  const double R = 0.025, L = 0.1;
  VibrationResult out;
  auto tube = make_tube(R, L, 16, 8, ShellParams{}, nullptr, TubeEnds::kFixed);
  if (!tube) {
    out.status = tube.error();
    return out;
  }
  Model& model = tube.value().model;
  for (std::size_t i = 0; i < model.nodes.size(); ++i) {
    const Vec3& x = model.nodes.x0[i];
    const Vec3 radial(x.x(), x.y(), 0.0);
    model.nodes.v[i] = v0 * std::sin(kPi * x.z() / L) * radial.normalized();
  }
  for (int i : model.fixed_nodes) model.nodes.v[i].setZero();
  IntegratorSettings s;
  s.dt_safety = dt_safety;
  Integrator it(model, s);
  out.status = it.initialize();
  for (int k = 0; out.status && (t_end_s > 0.0 ? it.time() < t_end_s : k < steps); ++k) {
    out.status = it.step();
    out.worst = std::max(out.worst, it.energies().balance_error);
  }
  out.t_end = it.time();
  return out;
}

}  // namespace

std::vector<VerifyCase> verify_free_vibration() {
  // Small amplitude: v0 = 0.05 m/s (~0.07 mm radial), dt_safety 0.9 (the default).
  const auto small = run_free_vibration(0.05, 0.9, 10000, 0.0);
  if (!small.status) return {failed_case("free_vibration", "balance", small.status.error())};
  std::vector<VerifyCase> out = {make_case(
      "free_vibration_1e4_steps_v0_0.05_m_s", "max_energy_balance_error", small.worst, 0.0,
      "exact: KE + U is conserved without damping or loads; small amplitude only: the O(dt^2) "
      "error grows with it (v0 = 0.5 m/s: ~2 % at this step, see the order case)",
      0.005)};
  // Realistic amplitude, v0 = 0.5 m/s (~0.7 mm radial): the error is the central difference's
  // O(dt^2) energy error (BLM 2014 §6.2), not a drift. Least-squares slope of ln(max error) on
  // ln(dt_safety) over the five steps 0.45 to 0.1125, each run for the time of 2000 default
  // steps. The default 0.9 is run and reported but not fitted: with the bending at the current
  // stretch (stiffer and more non-linear than the fixed plate D) it lies outside the dt^2 range
  // (1.20 % there; the fit with it gives 2.21).
  const double safety[6] = {0.9, 0.45, 0.3, 0.225, 0.15, 0.1125};
  double sx = 0, sy = 0, sxx = 0, sxy = 0, e_default = 0;
  int nfit = 0;
  for (double sf : safety) {
    const auto r = run_free_vibration(0.5, sf, 0, 0.2 * small.t_end);
    if (!r.status) return {failed_case("free_vibration_v0_0.5", "order", r.status.error())};
    if (sf == safety[0]) {
      e_default = r.worst;
      continue;
    }
    const double x = std::log(sf), y = std::log(r.worst);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
    ++nfit;
  }
  const double order = (nfit * sxy - sx * sy) / (nfit * sxx - sx * sx);
  out.push_back(make_case(
      "free_vibration_v0_0.5_m_s_balance_error_order_in_dt", "observed_order", order, 2.0,
      "central difference energy error O(dt^2) (BLM 2014 §6.2); fit over "
      "dt_safety 0.45 to 0.1125 (max error " +
          std::to_string(100.0 * e_default) + " % at the default 0.9, 2000 steps, not fitted)",
      0.1));
  return out;
}

namespace {

struct SuddenPressureResult {
  Result<Ok> status = Ok{};
  std::vector<double> t, u;  ///< s, m: mean radial displacement of the mid ring after each step
  std::size_t elements = 0;
  double dt = 0.0;  ///< s, the first step
};

/// docs/solver.md, Reference problems, "Tube under sudden internal pressure": inner diameter 50 mm,
/// wall 2 mm (mid-surface radius 26 mm), length 200 mm, both end rings fixed, MR3 he2019 (the
/// ShellParams defaults: C10 652.01 Pa, C01 42.8 kPa, C11 219.1 kPa, 1040 kg/m^3, 2 mm), 500 Pa
/// from t = 0, undamped, no mass scaling; n_circ nodes per ring, the rings of `colonsim bench`
/// (shell).
SuddenPressureResult run_sudden_pressure(int n_circ, double t_end) {
  const double R = 0.026, L = 0.2;
  const double ring = std::sqrt(3.0) / 2.0 * 2.0 * kPi * R / n_circ;
  int n_ax = static_cast<int>(std::lround(L / ring));
  n_ax += n_ax % 2;  // a ring at mid-length
  SuddenPressureResult out;
  auto tube = make_tube(
      R, L, n_circ, n_ax, ShellParams{}, [](double) { return 500.0; }, TubeEnds::kFixed);
  if (!tube) {
    out.status = tube.error();
    return out;
  }
  Model& model = tube.value().model;
  const auto& mid = tube.value().mid;
  out.elements = tube.value().shell->num_elements();
  Integrator it(model, IntegratorSettings{});
  out.status = it.initialize();
  if (!out.status) return out;
  out.dt = it.dt();
  out.t.push_back(0.0);
  out.u.push_back(mean_radial_displacement(model.nodes, mid, R));
  out.status = it.advance_to(t_end, [&] {
    out.t.push_back(it.time());
    out.u.push_back(mean_radial_displacement(model.nodes, mid, R));
    return true;
  });
  return out;
}

struct FirstCycle {
  double period = std::nan("");     ///< s
  double mean = std::nan("");       ///< signal units, the mean over the cycle
  double peak_time = std::nan("");  ///< s, the first maximum (parabola through 3 samples)
  double peak = std::nan("");       ///< signal units, its value
};

/// The first cycle of a sampled oscillation u(t), its period from the crossings of its mean
/// (not from the peak time): crossings c_0 < c_1 < c_2 of u - m (linear interpolation),
/// T = c_2 - c_0 (the same direction), m the trapezoidal mean of u over [c_0, c_2] (five
/// passes, the first m the mean over the run). The peak is the largest sample in [c_0, c_1]
/// refined by the parabola through it and its neighbours.
FirstCycle first_cycle(const std::vector<double>& t, const std::vector<double>& u) {
  FirstCycle out;
  const std::size_t n = t.size();
  if (n < 4) return out;
  auto mean_over = [&](double a, double b) {
    double s = 0.0;
    for (std::size_t i = 1; i < n; ++i) {
      const double t0 = std::max(a, t[i - 1]), t1 = std::min(b, t[i]);
      if (t1 <= t0) continue;
      auto at = [&](double tt) {
        return u[i - 1] + (u[i] - u[i - 1]) * (tt - t[i - 1]) / (t[i] - t[i - 1]);
      };
      s += 0.5 * (at(t0) + at(t1)) * (t1 - t0);
    }
    return s / (b - a);
  };
  double m = mean_over(t.front(), t.back());
  std::vector<double> c;
  for (int pass = 0; pass < 5; ++pass) {
    c.clear();
    for (std::size_t i = 1; i < n; ++i) {
      const double a = u[i - 1] - m, b = u[i] - m;
      if ((a < 0.0) != (b < 0.0)) c.push_back(t[i - 1] + (t[i] - t[i - 1]) * a / (a - b));
    }
    if (c.size() < 3) return FirstCycle{};
    m = mean_over(c[0], c[2]);
  }
  out.period = c[2] - c[0];
  out.mean = m;
  std::size_t ip = 1;
  for (std::size_t i = 1; i + 1 < n && t[i] <= c[1]; ++i)
    if (t[i] >= c[0] && u[i] > u[ip]) ip = i;
  // Vertex of the parabola through (t, u) at ip - 1, ip, ip + 1 (unequal steps).
  const double t0 = t[ip - 1], t1 = t[ip], t2 = t[ip + 1];
  const double d1 = (u[ip] - u[ip - 1]) / (t1 - t0), d2 = (u[ip + 1] - u[ip]) / (t2 - t1);
  const double a = (d2 - d1) / (t2 - t0);    // half the second derivative
  const double slope1 = d1 + a * (t1 - t0);  // du/dt at t1
  out.peak_time = a < 0.0 ? t1 - slope1 / (2.0 * a) : t1;
  out.peak = u[ip] + (a < 0.0 ? -slope1 * slope1 / (4.0 * a) : 0.0);
  return out;
}

}  // namespace

std::vector<VerifyCase> verify_tube_sudden_pressure() {
  // docs/solver.md, Reference problems, "Tube under sudden internal pressure": another code (8-node
  // reduced-integration solid shells) gave a peak radial displacement of 0.991 mm at 4.5 ms against
  // a static 0.505 mm, and "its vibration period was about 9 ms". The period is measured over the
  // first cycle, the reference's window (the benchmark runs to 10 ms): beyond it the mid ring's
  // signal is not periodic (the step excites the odd axial modes, whose frequencies differ; over
  // 2.5 cycles the mean crossings give 8.80 ms, the extrema are 8.4-9.0 ms apart and the peaks
  // grow to 1.6 mm by 80 ms, undamped). "About 9 ms" is 2 x 4.5 ms (the peak of a step
  // response is at half a period), so it carries the 4.5's precision (+-0.05 ms, 1.1 %); 2 % on
  // it. Measured (first cycle, 2 240 / 8 960 / 31 800 triangles):
  // period 8.890 / 8.895 / 8.889 ms, peak time 4.513 / 4.516 / 4.517 ms, mean 0.5044 / 0.5049 /
  // 0.5046 mm. Mass density +11 % moves both by +5.4 %.
  const auto r = run_sudden_pressure(56, 0.012);
  if (!r.status) return {failed_case("tube_sudden_pressure", "period_s", r.status.error())};
  const FirstCycle s = first_cycle(r.t, r.u);
  const std::string src =
      "docs/solver.md, Reference problems, \"Tube under sudden internal pressure\" (ID 50 mm, "
      "wall 2 mm, L 200 mm, ends fixed, MR3 he2019, 1040 kg/m^3, 500 Pa step, undamped), another "
      "code's 8-node solid shells: ";
  const std::string mesh = "; ours " + std::to_string(r.elements) + " triangles, dt " +
                           std::to_string(r.dt * 1e6) + " us, mid-ring mean radial displacement";
  return {
      make_case("tube_sudden_pressure_period_first_cycle", "period_s", s.period, 9e-3,
                src + "period about 9 ms (= 2 x 4.5 ms)" + mesh +
                    ", T = c2 - c0 over the first three crossings of its mean",
                0.02),
      make_case("tube_sudden_pressure_peak_time", "peak_time_s", s.peak_time, 4.5e-3,
                src + "peak 0.991 mm at 4.5 ms" + mesh +
                    ", first maximum (parabola through three samples)",
                0.02),
      make_case("tube_sudden_pressure_first_cycle_mean", "radial_displacement_m", s.mean, 0.505e-3,
                src + "static answer 0.505 mm" + mesh +
                    ", mean over the first cycle (a step response oscillates about the "
                    "static state)",
                0.01)};
}

std::vector<VerifyCase> verify_thread_independence() {
  auto run = [](int threads, std::vector<Vec3>& x, double& w, int& used) -> Result<Ok> {
    auto tube = make_tube(
        0.025, 0.1, 24, 16, ShellParams{}, [](double) { return 500.0; }, TubeEnds::kFixed);
    if (!tube) return tube.error();
    Model& model = tube.value().model;
    IntegratorSettings s;
    s.threads = threads;
    s.chunk = 64;
    Integrator it(model, s);
    for (int k = 0; k < 100; ++k)
      if (auto r = it.step(); !r) return r;
    x = model.nodes.x;
    w = it.energies().internal_total();
    used = it.threads_used();
    return Ok{};
  };
  std::vector<Vec3> x1, x2;
  double w1 = 0, w2 = 0;
  int n1 = 0, n2 = 0;
  if (auto r = run(1, x1, w1, n1); !r) return {failed_case("threads", "diff", r.error())};
  if (auto r = run(2, x2, w2, n2); !r) return {failed_case("threads", "diff", r.error())};
  // num_threads(2) is a request: under OMP_THREAD_LIMIT=1, OMP_DYNAMIC or one core's cpuset the
  // runtime may give one thread, and the comparison below would then compare 1 with 1.
  if (n2 != 2) {
    const Error e{"threads",
                  "the 2-thread run got " + std::to_string(n2) +
                      " OpenMP thread(s) (OMP_THREAD_LIMIT, OMP_DYNAMIC or the affinity mask?): "
                      "thread independence not tested"};
    return {failed_case("threads_1_vs_2_positions", "max|x1-x2|_m", e),
            failed_case("threads_1_vs_2_internal_energy", "|U1-U2|/U1", e)};
  }
  double d = 0.0;
  for (std::size_t i = 0; i < x1.size(); ++i)
    d = std::max(d, (x1[i] - x2[i]).cwiseAbs().maxCoeff());
  return {make_case("threads_1_vs_2_positions", "max|x1-x2|_m", d, 0.0,
                    "exact: deterministic chunked loops and fixed-order gathers", 0.0),
          make_case("threads_1_vs_2_internal_energy", "|U1-U2|/U1", std::abs(w1 - w2) / w1, 0.0,
                    "exact: fixed-order reductions", 0.0)};
}

namespace {

struct RoofResult {
  Result<Ok> status = Ok{};
  double w_mid_edge = 0;  ///< m-equivalent (model units), downward, at the reference load
  double ke_ratio = 0;    ///< final kinetic energy / internal energy
  long long steps = 0;
  std::size_t elements = 0;
};

/// Scordelis-Lo roof (MacNeal & Harder, Finite Elem. Anal. Des. 1, 1985, problem 5): cylinder
/// panel R = 25, L = 50, half-angle 40 deg, t = 0.25, E = 4.32e8, nu = 0, self weight 90 per
/// unit area (consistent units), rigid diaphragms at the ends (u_y = u_z = 0), free straight
/// edges. Full roof (the rotation-free element has no rotations to impose symmetry with), kColumns
/// mesh of nx x ny, u_x = 0 on the mid-section (exact by symmetry; removes the rigid x mode).
/// Solved by dynamic relaxation at load factor 1e-3 (linear range), the result scaled by 1e3.
RoofResult run_scordelis_lo(int nx, int ny, double t_end = 0.5, double damping = 100.0) {
  const double R = 25.0, L = 50.0, phi = 40.0 * kPi / 180.0, t = 0.25, q = 90.0, lf = 1e-3;
  TriMesh mesh = make_plate_mesh(L, 2.0 * phi * R, nx, ny, PlatePattern::kColumns);
  std::vector<double> yref(mesh.x.size());
  for (std::size_t i = 0; i < mesh.x.size(); ++i) {
    const Vec3 p = mesh.x[i];
    const double a = p.y() / R - phi;
    yref[i] = p.y();
    mesh.x[i] = Vec3(p.x() - 0.5 * L, R * std::sin(a), R * std::cos(a));
  }
  Model model;
  ShellParams sp;
  sp.material = SaintVenantKirchhoff{4.32e8, 0.0};
  sp.thickness_m = t;
  sp.density_kg_m3 = 1.0;  // static problem: any density; 1 gives omega_min ~ 50 rad/s
  sp.body_name = "roof";
  RoofResult out;
  auto sb = ShellBody::add_to(model, mesh, sp);
  if (!sb) {
    out.status = sb.error();
    return out;
  }
  out.elements = sb.value()->num_elements();
  // Dead load: q A / 3 per node of every triangle, along -z.
  std::vector<Vec3> f(mesh.x.size(), Vec3::Zero());
  for (const auto& tr : mesh.tri) {
    const double a =
        0.5 * (mesh.x[tr[1]] - mesh.x[tr[0]]).cross(mesh.x[tr[2]] - mesh.x[tr[0]]).norm();
    for (int i : tr) f[i].z() -= lf * q * a / 3.0;
  }
  model.forces.push_back(
      std::make_shared<NodalLoad>(all_nodes(mesh.x.size()), f, [](double) { return 1.0; }));
  for (const char* set : {"left", "right"}) {
    model.direction_constraints.push_back({"diaphragm_y", mesh.node_sets.at(set), Vec3::UnitY()});
    model.direction_constraints.push_back({"diaphragm_z", mesh.node_sets.at(set), Vec3::UnitZ()});
  }
  std::vector<int> mid, edge_mid;
  for (int i = 0; i < static_cast<int>(mesh.x.size()); ++i) {
    if (std::abs(mesh.x[i].x()) < 1e-9 * L) {
      mid.push_back(i);
      if (yref[i] < 1e-9 * R || yref[i] > 2.0 * phi * R * (1 - 1e-12)) edge_mid.push_back(i);
    }
  }
  if (edge_mid.size() != 2) {
    out.status = Error{"invalid_model", "Scordelis-Lo mesh has no node at the free-edge midpoints"};
    return out;
  }
  model.direction_constraints.push_back({"symmetry_x", mid, Vec3::UnitX()});
  IntegratorSettings s;
  s.damping_per_s = damping;  // ~ 2 omega_min (Rayleigh quotient of the static solution: ~50 rad/s)
  s.dt_update_interval = 10;
  Integrator it(model, s);
  out.status = it.advance_to(t_end);
  if (!out.status) return out;
  out.steps = it.steps();
  for (int i : edge_mid)
    out.w_mid_edge -= 0.5 * (model.nodes.x[i].z() - model.nodes.x0[i].z()) / lf;
  const auto e = it.energies();
  out.ke_ratio = e.kinetic_total() / std::max(1e-300, e.internal_total());
  return out;
}

}  // namespace

std::vector<VerifyCase> verify_scordelis_lo() {
  // The CST membrane + rotation-free bending facets converge from below at about O(h^1.4) on
  // this problem (docs/solver.md: 16x8 -9.5 %, 24x12 -6.3 %, 32x16 -4.1 %, 48x24 -2.2 %), so a
  // single mesh's value is a mesh tolerance. Richardson extrapolation of three meshes,
  // w(h) = w0 - C h^p (p fitted), removes it: 1.5 % on w0 accepts a stiffness error of
  // -1.2 .. +1.8 %. 0.3006 (deep-shell kinematics) is 0.6 % below 0.3024.
  const int nx[3] = {24, 32, 48};
  double w[3];
  RoofResult fine;
  for (int k = 0; k < 3; ++k) {
    // Mass damping 70 1/s for 0.35 s: the same w as 1.5 s to 1e-5 (100 1/s for 0.5 s is
    // overdamped and still 2.7e-4 short).
    const auto r = run_scordelis_lo(nx[k], nx[k] / 2, 0.35, 70.0);
    if (!r.status)
      return {failed_case("scordelis_lo_roof_richardson", "w_mid_free_edge", r.status.error())};
    w[k] = r.w_mid_edge;
    fine = r;
  }
  // Converging from below (w0 < w1 < w2); h = 1/nx.
  const double h[3] = {1.0 / nx[0], 1.0 / nx[1], 1.0 / nx[2]};
  double w0 = std::nan(""), order = std::nan("");
  if (w[0] < w[1] && w[1] < w[2]) std::tie(w0, order) = richardson(h, w);
  return {
      make_case("scordelis_lo_roof_richardson_24_32_48", "vertical_displacement_mid_free_edge", w0,
                0.3024,
                "MacNeal & Harder, Finite Elem. Anal. Des. 1 (1985) 3-20, Scordelis-Lo roof "
                "0.3024 (consistent units); ours extrapolated from 24x12 " +
                    std::to_string(w[0]) + ", 32x16 " + std::to_string(w[1]) + ", 48x24 " +
                    std::to_string(w[2]) + " (fitted order " + std::to_string(order) + ")",
                0.015),
      make_case("scordelis_lo_roof_48x24_static", "kinetic/internal energy at the end",
                fine.ke_ratio, 0.0, "dynamic relaxation converged: KE -> 0 (static state)", 1e-6)};
}

std::vector<VerifyCase> verify_all() {
  std::vector<VerifyCase> all;
  for (auto* f : {verify_uniaxial_strip, verify_equibiaxial_sheet, verify_patch_test,
                  verify_bending_patch_test, verify_cantilever_tip_load, verify_cantilever_poisson,
                  verify_cantilever_end_moment, verify_scordelis_lo, verify_tube_inflation,
                  verify_free_vibration, verify_tube_sudden_pressure, verify_mesh_convergence,
                  verify_thread_independence}) {
    auto c = f();
    all.insert(all.end(), c.begin(), c.end());
  }
  return all;
}

}  // namespace colonsim::core

namespace colonsim {
/// The "shell" suite registered in verify_registry.cpp.
std::vector<VerifyCase> verify_shell() {
  return core::verify_all();
}
}  // namespace colonsim
