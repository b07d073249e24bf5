// Verification of the scope rod (colonsim verify, module "rod").
#include <cmath>
#include <numbers>

#include <Eigen/Eigenvalues>

#include "colonsim/integrator.hpp"
#include "colonsim/rod.hpp"
#include "colonsim/verify.hpp"

namespace colonsim::rod {

namespace {

constexpr double kPi = std::numbers::pi;

/// Dead load on one node (kExternal).
class NodeLoad : public ForceContributor {
 public:
  NodeLoad(int node, Vec3 f) : node_(node), f_(std::move(f)) {}
  [[nodiscard]] std::string name() const override { return "node_load"; }
  [[nodiscard]] ForceKind kind() const override { return ForceKind::kExternal; }
  [[nodiscard]] std::size_t num_items() const override { return 0; }
  void compute(const StepContext&, std::size_t, std::size_t) override {}
  void gather(const StepContext&, std::size_t n0, std::size_t n1,
              const ForceTarget& out) const override {
    if (static_cast<std::size_t>(node_) >= n0 && static_cast<std::size_t>(node_) < n1)
      out.conservative[node_] += f_;
  }

 private:
  int node_;
  Vec3 f_;
};

ScopeSpec sdc() {
  return ScopeSpec{};
}

/// Cantilever of free length L with n segments, clamped by holding nodes 0 and 1: the clamp
/// sits at the midpoint of edge 0 (x = 0), the tip node at x = L, l = L / (n − 1/2).
Rod clamped_rod(const ScopeSpec& s, double L, int n) {
  const double l = L / (n - 0.5);
  ScopeSpec t = s;
  t.length_m = n * l + 0.5 * s.diameter_m;  // make_straight_rod puts the tip node at length − d/2
  return make_straight_rod(t, Vec3(-0.5 * l, 0, 0), Vec3::UnitX(), l);
}

/// Lowest eigenvalue of the lateral (y) Hessian of E_rod + P x_tip at the straight state
/// compressed by P/EA, base clamped (nodes 0, 1 held), by central differences of the gradient.
double lateral_min_eigen(const Rod& r, double P) {
  const int n = static_cast<int>(r.x0.size());
  std::vector<Vec3> x = r.x0;
  const double strain = -P / r.section.ea_n;
  for (int i = 0; i < n; ++i) x[i].x() = r.x0[0].x() + (r.x0[i].x() - r.x0[0].x()) * (1.0 + strain);
  const int m = n - 2;  // lateral DOFs of nodes 2..n-1
  Eigen::MatrixXd H(m, m);
  const double h = 1e-7;
  for (int j = 0; j < m; ++j) {
    std::vector<Vec3> fp(n, Vec3::Zero()), fm(n, Vec3::Zero());
    x[j + 2].y() += h;
    elastic_energy(r, x, &fp);
    x[j + 2].y() -= 2 * h;
    elastic_energy(r, x, &fm);
    x[j + 2].y() += h;
    for (int i = 0; i < m; ++i) H(i, j) = -(fp[i + 2].y() - fm[i + 2].y()) / (2 * h);
  }
  // The dead load P along −x does no work laterally at first order; its second-order effect
  // enters through the axial pre-stress already in the stretch Hessian.
  const Eigen::MatrixXd Hs = 0.5 * (H + H.transpose());
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(Hs, Eigen::EigenvaluesOnly)
      .eigenvalues()(0);
}

VerifyCase euler_buckling() {
  const ScopeSpec s = sdc();
  const double L = s.length_m;
  Rod r = clamped_rod(s, L, 80);
  const double ref = kPi * kPi * r.section.ei_nm2 / (4 * L * L);
  double lo = 0.2 * ref, hi = 3.0 * ref;
  for (int k = 0; k < 50; ++k) {
    const double mid = 0.5 * (lo + hi);
    (lateral_min_eigen(r, mid) > 0.0 ? lo : hi) = mid;
  }
  return make_case(
      "euler_buckling_cantilever_sdc", "critical_load_n", 0.5 * (lo + hi), ref,
      "pi^2 EI / (4 L^2), Euler (Timoshenko & Gere, Theory of Elastic Stability, 1961)", 0.02);
}

/// Elastica of a cantilever with a dead tip load perpendicular to the undeformed axis:
/// θ'' = −α cos θ on s ∈ [0, 1], θ(0) = 0, θ'(1) = 0, α = P L²/EI. Shooting on θ'(0) with RK4.
/// Returns the tip (x/L, y/L) with y along the load.
Eigen::Vector2d elastica_tip(double alpha) {
  auto shoot = [alpha](double k0, Eigen::Vector2d* tip) {
    const int N = 4000;
    const double h = 1.0 / N;
    double th = 0.0, k = k0, x = 0.0, y = 0.0;
    auto f = [alpha](double t) { return -alpha * std::cos(t); };
    for (int i = 0; i < N; ++i) {
      // state (θ, κ, x, y): θ' = κ, κ' = −α cos θ, x' = cos θ, y' = sin θ
      const double k1t = k, k1k = f(th), k1x = std::cos(th), k1y = std::sin(th);
      const double t2 = th + 0.5 * h * k1t, c2 = k + 0.5 * h * k1k;
      const double k2t = c2, k2k = f(t2), k2x = std::cos(t2), k2y = std::sin(t2);
      const double t3 = th + 0.5 * h * k2t, c3 = k + 0.5 * h * k2k;
      const double k3t = c3, k3k = f(t3), k3x = std::cos(t3), k3y = std::sin(t3);
      const double t4 = th + h * k3t, c4 = k + h * k3k;
      const double k4t = c4, k4k = f(t4), k4x = std::cos(t4), k4y = std::sin(t4);
      th += h / 6 * (k1t + 2 * k2t + 2 * k3t + k4t);
      k += h / 6 * (k1k + 2 * k2k + 2 * k3k + k4k);
      x += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
      y += h / 6 * (k1y + 2 * k2y + 2 * k3y + k4y);
    }
    if (tip) *tip = {x, y};
    return k;  // κ(1), must vanish
  };
  double lo = 0.0, hi = alpha;  // κ(0) ∈ (0, α): the root of κ(1)
  for (int i = 0; i < 80; ++i) {
    const double mid = 0.5 * (lo + hi);
    (shoot(mid, nullptr) > 0.0 ? hi : lo) = mid;
  }
  Eigen::Vector2d tip;
  shoot(0.5 * (lo + hi), &tip);
  return tip;
}

std::vector<VerifyCase> large_deflection() {
  std::vector<VerifyCase> out;
  const ScopeSpec s = sdc();
  for (double alpha : {2.0, 10.0}) {
    Model m;
    const int b = m.add_body("scope");
    const double L = s.length_m;
    Rod r = clamped_rod(s, L, 50);
    const int first = m.add_nodes(b, r.x0, r.mass);
    const int n = static_cast<int>(r.x0.size());
    const double ei = r.section.ei_nm2;
    const double mpl = r.section.mass_per_m;
    // Tip mass equal to the neighbours' (the hemisphere mass would only slow the relaxation).
    m.nodes.mass[first + n - 1] = m.nodes.mass[first + n - 2] * 0.5;
    m.forces.push_back(std::make_shared<RodForces>(r, b, first));
    m.forces.push_back(
        std::make_shared<NodeLoad>(first + n - 1, Vec3(0, -alpha * ei / (L * L), 0)));
    m.fixed_nodes = {first, first + 1};  // clamp: position and slope at the base
    IntegratorSettings is;
    // Dynamic relaxation: damping near critical for the first bending mode,
    // ω1 = 1.875² sqrt(EI / (ρ A L⁴)).
    const double w1 = 1.875 * 1.875 * std::sqrt(ei / (mpl * std::pow(L, 4)));
    is.damping_per_s = 2.0 * w1;
    Integrator integ(m, is);
    auto ok = integ.advance_to(40.0 / w1);
    Eigen::Vector2d tip(std::nan(""), std::nan(""));
    if (ok) tip = {m.nodes.x[first + n - 1].x() / L, -m.nodes.x[first + n - 1].y() / L};
    const Eigen::Vector2d ref = elastica_tip(alpha);
    const std::string a = std::to_string(static_cast<int>(alpha));
    const std::string src =
        "elastica theta''=-alpha cos(theta), shooting + RK4 (Bisshopp & Drucker 1945; "
        "Mattiasson 1981 tabulates the same)";
    out.push_back(make_case("cantilever_elastica_alpha" + a + "_tip_deflection", "tip_y_over_L",
                            tip.y(), ref.y(), src, 0.02));
    out.push_back(make_case("cantilever_elastica_alpha" + a + "_tip_shortening",
                            "tip_1_minus_x_over_L", 1.0 - tip.x(), 1.0 - ref.x(), src, 0.02));
  }
  return out;
}

VerifyCase axial_wave_speed() {
  // Fixed-free bar, uniform initial strain released: the tip oscillates with period 4 L / c.
  const ScopeSpec s = sdc();
  Model m;
  const int b = m.add_body("scope");
  Rod r = make_straight_rod(s, Vec3::Zero(), Vec3::UnitX(), s.length_m / 100.0);
  for (auto& mi : r.mass) mi = 0.0;
  for (std::size_t j = 0; j < r.rest_length.size(); ++j) {  // uniform bar, no tip mass
    r.mass[j] += 0.5 * r.section.mass_per_m * r.rest_length[j];
    r.mass[j + 1] += 0.5 * r.section.mass_per_m * r.rest_length[j];
  }
  const int n = static_cast<int>(r.x0.size());
  const double L = (r.x0.back() - r.x0.front()).norm();
  std::vector<Vec3> x = r.x0;
  for (auto& p : x) p.x() *= 1.001;
  const int first = m.add_nodes(b, x, r.mass);
  m.forces.push_back(std::make_shared<RodForces>(r, b, first));
  m.fixed_nodes = {first};
  IntegratorSettings is;
  Integrator integ(m, is);
  const double c = r.section.wave_speed_m_s;
  const double T = 4 * L / c;
  // Times at which the tip displacement crosses zero going down: one period apart.
  std::vector<double> crossings;
  double prev = m.nodes.x[first + n - 1].x() - r.x0.back().x(), tprev = 0.0;
  auto ok = integ.advance_to(3.2 * T, [&] {
    const double u = m.nodes.x[first + n - 1].x() - r.x0.back().x();
    const double t = integ.time();
    if (prev > 0.0 && u <= 0.0) crossings.push_back(tprev + (t - tprev) * prev / (prev - u));
    prev = u;
    tprev = t;
    return true;
  });
  double cnum = std::nan("");
  if (ok && crossings.size() >= 3)
    cnum = 4 * L / ((crossings.back() - crossings.front()) / (crossings.size() - 1.0));
  return make_case("axial_wave_speed_sdc", "wave_speed_m_s", cnum, c,
                   "sqrt(E / rho), E 16 MPa, rho 2944 kg/m^3 (paper §II.B)", 0.01);
}

}  // namespace

std::vector<VerifyCase> verify_cases() {
  std::vector<VerifyCase> out;
  out.push_back(euler_buckling());
  for (auto& c : large_deflection()) out.push_back(c);
  out.push_back(axial_wave_speed());
  return out;
}

}  // namespace colonsim::rod

namespace colonsim {
std::vector<VerifyCase> verify_rod() {
  return rod::verify_cases();
}
}  // namespace colonsim
