#include "colonsim/rod.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace colonsim::rod {

Section section_of(const ScopeSpec& s) {
  constexpr double kPi = std::numbers::pi;
  const double d = s.diameter_m;
  Section out;
  out.radius_m = 0.5 * d;
  out.area_m2 = kPi * d * d / 4.0;
  out.ea_n = s.youngs_modulus_pa * out.area_m2;
  out.ei_nm2 = s.youngs_modulus_pa * kPi * std::pow(d, 4) / 64.0;
  const double g = s.youngs_modulus_pa / (2.0 * (1.0 + s.poisson_ratio));
  out.gj_nm2 = g * kPi * std::pow(d, 4) / 32.0;
  out.mass_per_m = s.density_kg_m3 * out.area_m2;
  out.wave_speed_m_s = std::sqrt(s.youngs_modulus_pa / s.density_kg_m3);
  return out;
}

Rod make_straight_rod(const ScopeSpec& scope, const Eigen::Vector3d& proximal,
                      const Eigen::Vector3d& axis, double segment_m) {
  Rod r;
  r.section = section_of(scope);
  const double len = scope.length_m - r.section.radius_m;
  const int n = std::max(2, static_cast<int>(std::lround(len / segment_m)));
  const double l = len / n;
  const Eigen::Vector3d a = axis.normalized();
  for (int i = 0; i <= n; ++i) r.x0.push_back(proximal + (l * i) * a);
  r.rest_length.assign(static_cast<size_t>(n), l);
  r.mass.assign(static_cast<size_t>(n + 1), 0.0);
  for (int j = 0; j < n; ++j) {
    r.mass[j] += 0.5 * r.section.mass_per_m * l;
    r.mass[j + 1] += 0.5 * r.section.mass_per_m * l;
  }
  // The hemispherical tip's mass (2/3 π r³ ρ) sits on the tip node.
  const double rr = r.section.radius_m;
  r.mass[n] +=
      r.section.mass_per_m / r.section.area_m2 * (2.0 / 3.0) * std::numbers::pi * rr * rr * rr;
  return r;
}

double stretch_energy(const Eigen::Vector3d& x0, const Eigen::Vector3d& x1, double l0, double ea,
                      Eigen::Vector3d* g0, Eigen::Vector3d* g1) {
  const Eigen::Vector3d e = x1 - x0;
  const double l = e.norm();
  const double d = l - l0;
  if (g0 && g1) {
    const Eigen::Vector3d g = (ea * d / (l0 * l)) * e;
    *g0 = -g;
    *g1 = g;
  }
  return 0.5 * ea * d * d / l0;
}

double bend_energy(const Eigen::Vector3d& x0, const Eigen::Vector3d& x1, const Eigen::Vector3d& x2,
                   double lbar, double ei, Eigen::Vector3d* g0, Eigen::Vector3d* g1,
                   Eigen::Vector3d* g2) {
  // E = k |κb|², κb = 2 c / D, c = a×b, D = |a||b| + a·b, k = EI / (2 l̄).
  const Eigen::Vector3d a = x1 - x0, b = x2 - x1;
  const double la = a.norm(), lb = b.norm();
  const Eigen::Vector3d c = a.cross(b);
  const double D = la * lb + a.dot(b);
  const double k = ei / (2.0 * lbar);
  const double cc = c.squaredNorm();
  const double E = 4.0 * k * cc / (D * D);
  if (g0 && g1 && g2) {
    // dE/da = 4k [2 (b×c)/D² − 2|c|²/D³ (|b| â + b)], dE/db = 4k [2 (c×a)/D² − 2|c|²/D³ (|a| b̂ +
    // a)]
    const double D2 = D * D, D3 = D2 * D;
    const Eigen::Vector3d ga =
        4.0 * k * (2.0 * b.cross(c) / D2 - 2.0 * cc / D3 * ((lb / la) * a + b));
    const Eigen::Vector3d gb =
        4.0 * k * (2.0 * c.cross(a) / D2 - 2.0 * cc / D3 * ((la / lb) * b + a));
    *g0 = -ga;
    *g1 = ga - gb;
    *g2 = gb;
  }
  return E;
}

double elastic_energy(const Rod& rod, const std::vector<Eigen::Vector3d>& x,
                      std::vector<Eigen::Vector3d>* f) {
  const size_t n = x.size();
  double E = 0.0;
  Eigen::Vector3d g0, g1, g2;
  for (size_t j = 0; j + 1 < n; ++j) {
    if (f) {
      E += stretch_energy(x[j], x[j + 1], rod.rest_length[j], rod.section.ea_n, &g0, &g1);
      (*f)[j] -= g0;
      (*f)[j + 1] -= g1;
    } else {
      E += stretch_energy(x[j], x[j + 1], rod.rest_length[j], rod.section.ea_n);
    }
  }
  for (size_t i = 1; i + 1 < n; ++i) {
    const double lbar = 0.5 * (rod.rest_length[i - 1] + rod.rest_length[i]);
    if (f) {
      E += bend_energy(x[i - 1], x[i], x[i + 1], lbar, rod.section.ei_nm2, &g0, &g1, &g2);
      (*f)[i - 1] -= g0;
      (*f)[i] -= g1;
      (*f)[i + 1] -= g2;
    } else {
      E += bend_energy(x[i - 1], x[i], x[i + 1], lbar, rod.section.ei_nm2);
    }
  }
  return E;
}

double critical_dt(const Rod& rod) {
  const Section& s = rod.section;
  const double lmin = *std::min_element(rod.rest_length.begin(), rod.rest_length.end());
  const double axial = lmin / s.wave_speed_m_s;
  const double bend = lmin * lmin / (2.0 * std::sqrt(s.ei_nm2 / s.mass_per_m));
  return std::min(axial, bend);
}

}  // namespace colonsim::rod

namespace colonsim::rod {

RodForces::RodForces(Rod rod, int body, int first_node)
    : rod_(std::move(rod)), body_(body), first_(first_node) {
  const int n = static_cast<int>(rod_.x0.size());
  const double ea = rod_.section.ea_n, ei = rod_.section.ei_nm2;
  for (int j = 0; j + 1 < n; ++j) {
    nodes_.insert(nodes_.end(), {first_ + j, first_ + j + 1, -1});
    // Spring k = EA/l: largest eigenvalue 2k.
    kmax_.push_back(2.0 * ea / rod_.rest_length[j]);
  }
  for (int i = 1; i + 1 < n; ++i) {
    nodes_.insert(nodes_.end(), {first_ + i - 1, first_ + i, first_ + i + 1});
    const double l = 0.5 * (rod_.rest_length[i - 1] + rod_.rest_length[i]);
    // Three hinges meet at an interior node; their sum is the 4th-difference bound 16 EI / l³.
    kmax_.push_back(16.0 / 3.0 * ei / (l * l * l));
  }
  slots_.assign(nodes_.size(), Vec3::Zero());
  e_.assign(nodes_.size() / 3, 0.0);
}

Result<Ok> RodForces::prepare(const StepContext& ctx) {
  if (!built_) {
    gather_.build(ctx.nodes->size(), nodes_, 3);
    built_ = true;
  }
  return Ok{};
}

void RodForces::compute(const StepContext& ctx, std::size_t begin, std::size_t end) {
  const auto& x = ctx.nodes->x;
  const std::size_t nseg = rod_.rest_length.size();
  for (std::size_t q = begin; q < end; ++q) {
    const int* id = &nodes_[3 * q];
    Vec3* g = &slots_[3 * q];
    if (q < nseg) {
      e_[q] =
          stretch_energy(x[id[0]], x[id[1]], rod_.rest_length[q], rod_.section.ea_n, &g[0], &g[1]);
      g[0] = -g[0];
      g[1] = -g[1];
      g[2].setZero();
    } else {
      const std::size_t i = q - nseg + 1;
      const double lbar = 0.5 * (rod_.rest_length[i - 1] + rod_.rest_length[i]);
      e_[q] =
          bend_energy(x[id[0]], x[id[1]], x[id[2]], lbar, rod_.section.ei_nm2, &g[0], &g[1], &g[2]);
      for (int k = 0; k < 3; ++k) g[k] = -g[k];
    }
  }
}

Result<Ok> RodForces::finish(const StepContext& /*ctx*/) {
  energy_ = 0.0;
  for (double e : e_) energy_ += e;
  if (!std::isfinite(energy_)) return Error{"nan", "scope rod energy is not finite"};
  return Ok{};
}

void RodForces::gather(const StepContext& ctx, std::size_t n0, std::size_t n1,
                       const ForceTarget& out) const {
  gather_.add_vec3(slots_.data(), n0, n1, out.conservative);
  if (ctx.want_stiffness && out.stiffness)
    gather_.add_item_scalar(kmax_.data(), n0, n1, out.stiffness);
}

}  // namespace colonsim::rod
