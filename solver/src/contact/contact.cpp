#include "colonsim/contact.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

namespace colonsim::contact {

using Eigen::Vector3d;

Vector3d closest_point_triangle(const Vector3d& p, const Vector3d& a, const Vector3d& b,
                                const Vector3d& c) {
  // Ericson (2005) §5.1.5, ClosestPtPointTriangle, returning barycentric weights.
  const Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return {1, 0, 0};
  const Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return {1 - v - w, v, w};
}

void closest_segment_segment(const Vector3d& p0, const Vector3d& p1, const Vector3d& q0,
                             const Vector3d& q1, double& s, double& u) {
  // Ericson (2005) §5.1.9, ClosestPtSegmentSegment.
  constexpr double kEps = 1e-30;
  const Vector3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  if (a <= kEps && e <= kEps) {
    s = u = 0.0;
    return;
  }
  if (a <= kEps) {
    s = 0.0;
    u = std::clamp(f / e, 0.0, 1.0);
    return;
  }
  const double c = d1.dot(r);
  if (e <= kEps) {
    u = 0.0;
    s = std::clamp(-c / a, 0.0, 1.0);
    return;
  }
  const double b = d1.dot(d2), denom = a * e - b * b;
  s = denom > 0.0 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
  u = (b * s + f) / e;
  if (u < 0.0) {
    u = 0.0;
    s = std::clamp(-c / a, 0.0, 1.0);
  } else if (u > 1.0) {
    u = 1.0;
    s = std::clamp((b - c) / a, 0.0, 1.0);
  }
}

Closest closest_segment_triangle(const Vector3d& a0, const Vector3d& a1, const Vector3d& y0,
                                 const Vector3d& y1, const Vector3d& y2) {
  // For a segment that does not cross the triangle, the minimum lies at an end point against
  // the face, or on an edge against the segment.
  Closest best;
  best.distance = std::numeric_limits<double>::infinity();
  auto consider = [&](double s, const Vector3d& w) {
    const Vector3d p = (1 - s) * a0 + s * a1;
    const Vector3d q = w[0] * y0 + w[1] * y1 + w[2] * y2;
    const double d = (p - q).norm();
    if (d < best.distance) best = {d, s, w};
  };
  consider(0.0, closest_point_triangle(a0, y0, y1, y2));
  consider(1.0, closest_point_triangle(a1, y0, y1, y2));
  const Vector3d* ys[3] = {&y0, &y1, &y2};
  for (int e = 0; e < 3; ++e) {
    double s = 0.0, u = 0.0;
    closest_segment_segment(a0, a1, *ys[e], *ys[(e + 1) % 3], s, u);
    Vector3d w = Vector3d::Zero();
    w[e] = 1 - u;
    w[(e + 1) % 3] = u;
    consider(s, w);
  }
  return best;
}

Penalty penalty(double penetration_m, double k, double hardening_depth_m) {
  const double d = std::max(0.0, penetration_m);
  const double q =
      hardening_depth_m > 0.0 ? (d / hardening_depth_m) * (d / hardening_depth_m) : 0.0;
  return {k * d * d * (0.5 + 0.25 * q), k * d * (1.0 + q), k * (1.0 + 3.0 * q)};
}

double pair_energy(const std::array<Vector3d, 2>& a, const std::array<Vector3d, 3>& y,
                   double offset, double k, std::array<Vector3d, 2>* ga,
                   std::array<Vector3d, 3>* gy, double hardening_depth) {
  const Closest c = closest_segment_triangle(a[0], a[1], y[0], y[1], y[2]);
  const double g = c.distance - offset;
  if (ga) ga->fill(Vector3d::Zero());
  if (gy) gy->fill(Vector3d::Zero());
  if (g >= 0.0) return 0.0;
  const Penalty pen = penalty(-g, k, hardening_depth);
  if (ga && gy && c.distance > 0.0) {
    const Vector3d p = (1 - c.s) * a[0] + c.s * a[1];
    const Vector3d q = c.w[0] * y[0] + c.w[1] * y[1] + c.w[2] * y[2];
    const Vector3d n = (p - q) / c.distance;
    // dU/dg = -f.
    (*ga)[0] = -pen.force_n * (1 - c.s) * n;
    (*ga)[1] = -pen.force_n * c.s * n;
    for (int i = 0; i < 3; ++i) (*gy)[i] = pen.force_n * c.w[i] * n;
  }
  return pen.energy_j;
}

PairForces pair_forces(const std::array<Vector3d, 5>& x, const std::array<Vector3d, 5>& v,
                       const std::array<double, 5>& m, const Params& p, Vector3d* slip, double dt_s,
                       const std::array<double, 5>* inverse_mass) {
  PairForces out;
  for (auto& f : out.fc) f.setZero();
  for (auto& f : out.fd) f.setZero();
  const Closest c = closest_segment_triangle(x[0], x[1], x[2], x[3], x[4]);
  out.gap_m = c.distance - p.offset_m;
  out.w = c.w;
  out.s = c.s;
  out.tangent_n_m = p.stiffness_n_m;
  if (out.gap_m >= 0.0) {
    if (slip != nullptr) slip->setZero();
    return out;
  }
  const std::array<double, 5> wt = {1 - c.s, c.s, -c.w[0], -c.w[1], -c.w[2]};
  Vector3d n;
  if (c.distance > 1e-12) {
    Vector3d d = Vector3d::Zero();
    for (int i = 0; i < 5; ++i) d += wt[i] * x[i];
    n = d / c.distance;
  } else {
    n = (x[3] - x[2]).cross(x[4] - x[2]).normalized();  // inward normal of the triangle
  }
  const Penalty pen = penalty(-out.gap_m, p.stiffness_n_m, p.hardening_depth_m);
  const double k = pen.tangent_n_m;
  const double fel = pen.force_n;
  out.energy_j = pen.energy_j;
  out.tangent_n_m = k;
  Vector3d vrel = Vector3d::Zero();
  for (int i = 0; i < 5; ++i) vrel += wt[i] * v[i];
  const double vn = vrel.dot(n);
  const double m_rod = wt[0] * m[0] + wt[1] * m[1];
  const double m_wall = -(wt[2] * m[2] + wt[3] * m[3] + wt[4] * m[4]);
  const double meff = m_rod * m_wall / std::max(m_rod + m_wall, 1e-300);
  const double cdamp = 2.0 * p.damping_ratio * std::sqrt(k * meff);
  const double fn = std::max(0.0, fel - cdamp * vn);
  out.normal_force_n = fn;
  out.damping_n_s_m = cdamp;
  Vector3d fdis = (fn - fel) * n;
  if (p.friction > 0.0) {
    const Vector3d vt = vrel - vn * n;
    if (p.friction_law == FrictionLaw::kStick && slip != nullptr) {
      const double kt = p.tangential_stiffness_factor * pen.tangent_n_m;
      Vector3d u = *slip - slip->dot(n) * n + vt * dt_s;
      Vector3d ft = -kt * u;
      const double cap = p.friction * fn, fm = ft.norm();
      if (fm > cap) {
        ft *= cap / fm;
        u = -ft / kt;
      }
      *slip = u;
      fdis += ft;
    } else {
      // Near v_t = 0 the law is a damper of slope μ f_n / ε on the pair's slip, explicit, stable
      // only for dt μ f_n Σ w_i² / m_i < 2 ε; beyond that v_t flipped sign every step (amplitude
      // up to dt μ f_n Σ w_i² / m_i). ε is raised to that value, which makes the slope at most
      // the deadbeat value μ_p / dt; below it the law is unchanged.
      double eps = p.slip_velocity_m_s;
      if (dt_s > 0.0) {
        double inv = 0.0;  // 1/kg, Σ w_i² / m_i
        for (int i = 0; i < 5; ++i)
          inv += wt[i] * wt[i] * (inverse_mass != nullptr ? (*inverse_mass)[i] : 1.0 / m[i]);
        eps = std::max(eps, dt_s * p.friction * fn * inv);
      }
      fdis += (-p.friction * fn / std::sqrt(vt.squaredNorm() + eps * eps)) * vt;
    }
  }
  for (int i = 0; i < 5; ++i) {
    out.fc[i] = (wt[i] * fel) * n;
    out.fd[i] = wt[i] * fdis;
  }
  return out;
}

// ---------------------------------------------------------------------------------------------

RodWallContact::RodWallContact(int rod_first, int n_rod, int wall_first,
                               const std::vector<std::array<int, 3>>& triangles, int n_wall,
                               Params p)
    : rod_first_(rod_first), n_rod_(n_rod), wall_first_(wall_first), n_wall_(n_wall), p_(p) {
  tri_.reserve(triangles.size());
  for (const auto& t : triangles)
    tri_.push_back({t[0] + wall_first, t[1] + wall_first, t[2] + wall_first});
}

namespace {
struct Box {
  Vector3d lo, hi;
};
bool overlap(const Box& a, const Box& b) {
  return (a.lo.array() <= b.hi.array()).all() && (b.lo.array() <= a.hi.array()).all();
}
long long cell_key(long long i, long long j, long long k) {
  return (i & 0x1fffff) | ((j & 0x1fffff) << 21) | ((k & 0x1fffff) << 42);
}
}  // namespace

std::vector<std::pair<int, int>> RodWallContact::hashed_pairs(const std::vector<Vec3>& x) const {
  const double inflate = p_.offset_m + p_.margin_m;
  const int nseg = n_rod_ - 1;
  std::vector<Box> seg(static_cast<size_t>(nseg));
  double lmax = 0.0;
  for (int s = 0; s < nseg; ++s) {
    const Vec3& a = x[rod_first_ + s];
    const Vec3& b = x[rod_first_ + s + 1];
    seg[s] = {a.cwiseMin(b).array() - inflate, a.cwiseMax(b).array() + inflate};
    lmax = std::max(lmax, (seg[s].hi - seg[s].lo).maxCoeff());
  }
  const double cell = std::max(lmax, 1e-6);
  auto idx = [cell](double v) { return static_cast<long long>(std::floor(v / cell)); };
  std::unordered_map<long long, std::vector<int>> grid;
  for (int s = 0; s < nseg; ++s) {
    for (long long i = idx(seg[s].lo.x()); i <= idx(seg[s].hi.x()); ++i)
      for (long long j = idx(seg[s].lo.y()); j <= idx(seg[s].hi.y()); ++j)
        for (long long k = idx(seg[s].lo.z()); k <= idx(seg[s].hi.z()); ++k)
          grid[cell_key(i, j, k)].push_back(s);
  }
  std::vector<std::pair<int, int>> out;
  std::vector<int> stamp(static_cast<size_t>(nseg), -1);
  for (int t = 0; t < static_cast<int>(tri_.size()); ++t) {
    const Vec3 &y0 = x[tri_[t][0]], &y1 = x[tri_[t][1]], &y2 = x[tri_[t][2]];
    const Box tb{y0.cwiseMin(y1).cwiseMin(y2), y0.cwiseMax(y1).cwiseMax(y2)};
    for (long long i = idx(tb.lo.x()); i <= idx(tb.hi.x()); ++i)
      for (long long j = idx(tb.lo.y()); j <= idx(tb.hi.y()); ++j)
        for (long long k = idx(tb.lo.z()); k <= idx(tb.hi.z()); ++k) {
          auto it = grid.find(cell_key(i, j, k));
          if (it == grid.end()) continue;
          for (int s : it->second) {
            if (stamp[s] == t) continue;
            stamp[s] = t;
            if (overlap(seg[s], tb)) out.emplace_back(s, t);
          }
        }
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::pair<int, int>> RodWallContact::brute_force_pairs(
    const std::vector<Vec3>& x) const {
  const double inflate = p_.offset_m + p_.margin_m;
  std::vector<std::pair<int, int>> out;
  for (int s = 0; s + 1 < n_rod_; ++s) {
    const Vec3& a = x[rod_first_ + s];
    const Vec3& b = x[rod_first_ + s + 1];
    const Box sb{a.cwiseMin(b).array() - inflate, a.cwiseMax(b).array() + inflate};
    for (int t = 0; t < static_cast<int>(tri_.size()); ++t) {
      const Vec3 &y0 = x[tri_[t][0]], &y1 = x[tri_[t][1]], &y2 = x[tri_[t][2]];
      if (overlap(sb, {y0.cwiseMin(y1).cwiseMin(y2), y0.cwiseMax(y1).cwiseMax(y2)}))
        out.emplace_back(s, t);
    }
  }
  return out;
}

Result<Ok> RodWallContact::prepare(const StepContext& ctx) {
  const auto& x = ctx.nodes->x;
  bool need = !built_;
  if (!need) {
    double dr = 0.0, dw = 0.0;
    for (int i = 0; i < n_rod_; ++i)
      dr = std::max(dr, (x[rod_first_ + i] - x_ref_[i]).squaredNorm());
    for (int i = 0; i < n_wall_; ++i)
      dw = std::max(dw, (x[wall_first_ + i] - x_ref_[n_rod_ + i]).squaredNorm());
    need = std::sqrt(dr) + std::sqrt(dw) > p_.margin_m;
  }
  if (need) {
    const bool stick = p_.friction_law == FrictionLaw::kStick && p_.friction > 0.0;
    std::unordered_map<long long, Vec3> kept;  // (segment, triangle) -> u_t, m
    const long long ntri = static_cast<long long>(tri_.size());
    if (stick)
      for (std::size_t q = 0; q < pairs_.size(); ++q)
        if (slip_[q].squaredNorm() > 0.0)
          kept[pairs_[q].first * ntri + pairs_[q].second] = slip_[q];
    pairs_ = hashed_pairs(x);
    x_ref_.resize(static_cast<size_t>(n_rod_) + static_cast<size_t>(n_wall_));
    for (int i = 0; i < n_rod_; ++i) x_ref_[i] = x[rod_first_ + i];
    for (int i = 0; i < n_wall_; ++i) x_ref_[n_rod_ + i] = x[wall_first_ + i];
    size_for_pairs(ctx.nodes->size());
    const size_t n = pairs_.size();
    slip_.assign(n, Vec3::Zero());
    if (stick)
      for (std::size_t q = 0; q < n; ++q) {
        auto it = kept.find(pairs_[q].first * ntri + pairs_[q].second);
        if (it != kept.end()) slip_[q] = it->second;
      }
    built_ = true;
    ++rebuilds_;
  }
  return Ok{};
}

void RodWallContact::size_for_pairs(std::size_t n_nodes) {
  std::vector<int> nodes;
  nodes.reserve(pairs_.size() * 5);
  for (const auto& [s, t] : pairs_) {
    nodes.insert(nodes.end(),
                 {rod_first_ + s, rod_first_ + s + 1, tri_[t][0], tri_[t][1], tri_[t][2]});
  }
  n_nodes_ = n_nodes;
  gather_.build(n_nodes, nodes, 5);
  const size_t n = pairs_.size();
  fc_.resize(n);
  fd_.resize(n);
  e_item_.resize(n);
  pen_item_.resize(n);
  fn_item_.resize(n);
  k_item_.resize(n);
  kn_item_.resize(n);
  c_item_.resize(n);
  w_item_.resize(n);
  feature_.resize(n);
  k_slot_.resize(n);
}

void RodWallContact::save_state(StateWriter& w) const {
  w.boolean(built_);
  w.i64(rebuilds_);
  w.i64(active_);
  for (double v : {energy_, normal_force_, max_pen_}) w.f64(v);
  w.u64(pairs_.size());
  for (const auto& [s, t] : pairs_) {
    w.i64(s);
    w.i64(t);
  }
  w.vec3s(x_ref_);
  w.vec3s(slip_);
}

bool RodWallContact::restore_state(StateReader& r) {
  long long active = 0;
  std::size_t np = 0;
  r.boolean(built_);
  r.i64(rebuilds_);
  r.i64(active);
  active_ = static_cast<int>(active);
  for (double* v : {&energy_, &normal_force_, &max_pen_}) r.f64(*v);
  if (!r.u64(np)) return false;
  if (np > (std::size_t{1} << 40)) return r.fail("contact: too many pairs");
  pairs_.assign(np, {0, 0});
  const long long nseg = n_rod_ - 1, ntri = static_cast<long long>(tri_.size());
  for (auto& [s, t] : pairs_) {
    long long a = -1, b = -1;
    r.i64(a);
    r.i64(b);
    if (!r.ok() || a < 0 || a >= nseg || b < 0 || b >= ntri)
      return r.fail("contact: pair out of range");
    s = static_cast<int>(a);
    t = static_cast<int>(b);
  }
  r.vec3s_n(x_ref_, static_cast<std::size_t>(n_rod_) + static_cast<std::size_t>(n_wall_));
  r.vec3s_n(slip_, np);
  if (!r.ok()) return false;
  if (n_nodes_ == 0) return r.fail("contact: restored before its first evaluation");
  size_for_pairs(n_nodes_);
  return true;
}

void RodWallContact::compute(const StepContext& ctx, std::size_t begin, std::size_t end) {
  const NodeArrays& nd = *ctx.nodes;
  // m: a pair whose segment and triangle boxes are farther apart than this has a gap of at least
  // 0.1 margin (the distance of the boxes bounds the distance of the shapes from below; the
  // 1e-9 m slack covers the round-off of both distances): it is inactive and adds no stiffness,
  // so its slots are those pair_forces() gives at g >= 0 and the closest points are not needed.
  const double far = p_.offset_m + 0.1 * p_.margin_m + 1e-9;
  const bool stick_law = p_.friction_law == FrictionLaw::kStick && p_.friction > 0.0;
  for (std::size_t q = begin; q < end; ++q) {
    const auto [s, t] = pairs_[q];
    const std::array<int, 5> id = {rod_first_ + s, rod_first_ + s + 1, tri_[t][0], tri_[t][1],
                                   tri_[t][2]};
    {
      const Vec3 &a0 = nd.x[id[0]], &a1 = nd.x[id[1]];
      const Vec3 &y0 = nd.x[id[2]], &y1 = nd.x[id[3]], &y2 = nd.x[id[4]];
      double d2 = 0.0;  // m^2, squared distance of the two boxes
      for (int k = 0; k < 3; ++k) {
        const double slo = std::min(a0[k], a1[k]), shi = std::max(a0[k], a1[k]);
        const double tlo = std::min({y0[k], y1[k], y2[k]}), thi = std::max({y0[k], y1[k], y2[k]});
        const double g = std::max({0.0, tlo - shi, slo - thi});
        d2 += g * g;
      }
      if (d2 > far * far) {
        for (auto& f : fc_[q]) f.setZero();
        for (auto& f : fd_[q]) f.setZero();
        e_item_[q] = pen_item_[q] = fn_item_[q] = k_item_[q] = c_item_[q] = 0.0;
        kn_item_[q] = p_.stiffness_n_m;
        w_item_[q] = {1.0, 0.0, 1.0, 0.0, 0.0};
        feature_[q] = {-(static_cast<long long>(s) + 1), -(static_cast<long long>(t) + 1)};
        if (stick_law) slip_[q].setZero();
        continue;
      }
    }
    std::array<Vec3, 5> x, v;
    std::array<double, 5> m;
    for (int i = 0; i < 5; ++i) {
      x[i] = nd.x[id[i]];
      v[i] = nd.v[id[i]];
      m[i] = nd.mass[id[i]];
    }
    std::array<double, 5> inv{};
    for (int i = 0; i < 5; ++i)
      inv[i] = ctx.inverse_mass != nullptr ? ctx.inverse_mass[id[i]] : 1.0 / m[i];
    const bool stick = p_.friction_law == FrictionLaw::kStick && p_.friction > 0.0;
    const PairForces pf = pair_forces(x, v, m, p_, stick ? &slip_[q] : nullptr, ctx.dt_s, &inv);
    fc_[q] = pf.fc;
    fd_[q] = pf.fd;
    e_item_[q] = pf.energy_j;
    pen_item_[q] = std::max(0.0, -pf.gap_m);
    fn_item_[q] = pf.normal_force_n;
    kn_item_[q] = pf.tangent_n_m;
    c_item_[q] = pf.damping_n_s_m;
    // Gershgorin row sum of the pair's penalty tangent k_t (w ⊗ w) ⊗ n nᵀ at node i:
    // k_t |w_i| Σ_j |w_j| = 2 k_t |w_i|. Counted from a gap of 10 % of the skin, so that the step
    // shrinks just before contact starts.
    // The stick law adds k_t (I − n nᵀ): the block's largest eigenvalue is max(k, k_t).
    const double kb =
        stick ? std::max(1.0, p_.tangential_stiffness_factor) * pf.tangent_n_m : pf.tangent_n_m;
    k_item_[q] = pf.gap_m < 0.1 * p_.margin_m ? 2.0 * kb : 0.0;
    w_item_[q] = {1 - pf.s, pf.s, pf.w[0], pf.w[1], pf.w[2]};
    // Closest features: rod node id (s at an end) or −(segment + 1); wall vertex id, edge
    // (a, b) or −(triangle + 1), made unique by ranges.
    const long long big = 1LL << 31;
    long long fr = -(static_cast<long long>(s) + 1);
    if (pf.s <= 0.0)
      fr = id[0];
    else if (pf.s >= 1.0)
      fr = id[1];
    int nz = 0, a = -1, b = -1;
    for (int k = 0; k < 3; ++k) {
      if (pf.w[k] > 0.0) {
        ++nz;
        (a < 0 ? a : b) = id[2 + k];
      }
    }
    long long fw = -(static_cast<long long>(t) + 1);
    if (nz == 1)
      fw = a;
    else if (nz == 2)
      fw = big + std::min(a, b) * big + std::max(a, b);
    feature_[q] = {fr, fw};
  }
}

Result<Ok> RodWallContact::finish(const StepContext& /*ctx*/) {
  // Keep one pair per (rod feature, wall feature) among the active or near pairs.
  std::vector<std::pair<std::array<long long, 2>, std::size_t>> keys;
  for (std::size_t q = 0; q < pairs_.size(); ++q) {
    if (k_item_[q] > 0.0) keys.push_back({feature_[q], q});
  }
  std::sort(keys.begin(), keys.end());
  for (std::size_t i = 1; i < keys.size(); ++i) {
    if (keys[i].first == keys[i - 1].first) {
      const std::size_t q = keys[i].second;
      for (auto& f : fc_[q]) f.setZero();
      for (auto& f : fd_[q]) f.setZero();
      e_item_[q] = pen_item_[q] = fn_item_[q] = k_item_[q] = 0.0;
    }
  }
  energy_ = normal_force_ = max_pen_ = 0.0;
  active_ = 0;
  for (std::size_t q = 0; q < pairs_.size(); ++q) {
    energy_ += e_item_[q];
    normal_force_ += fn_item_[q];
    max_pen_ = std::max(max_pen_, pen_item_[q]);
    if (pen_item_[q] > 0.0) ++active_;
    for (int i = 0; i < 5; ++i) k_slot_[q][i] = k_item_[q] * std::abs(w_item_[q][i]);
  }
  if (!std::isfinite(energy_)) return Error{"nan", "contact force is not finite"};
  if (max_pen_ > 0.5 * p_.offset_m) {
    return Error{"penetration", "scope penetrates the colon wall by " +
                                    std::to_string(max_pen_ * 1e3) +
                                    " mm, more than half its radius"};
  }
  return Ok{};
}

double pair_damped_step_s(double k_n_m, double c_n_s_m, double inv_mass_kg) {
  const double w2 = k_n_m * inv_mass_kg, a = 0.5 * c_n_s_m * inv_mass_kg;
  return 2.0 / (a + std::sqrt(a * a + w2));
}

double RodWallContact::stable_dt_limit_s(const double* inverse_mass) const {
  if (!p_.dashpot_in_step) return std::numeric_limits<double>::infinity();
  return dashpot_pair_limit_s(inverse_mass);
}

double RodWallContact::dashpot_pair_limit_s(const double* inverse_mass) const {
  double lim = std::numeric_limits<double>::infinity();
  if (!(p_.damping_ratio > 0.0) || inverse_mass == nullptr) return lim;
  for (std::size_t q = 0; q < pairs_.size(); ++q) {
    if (!(pen_item_[q] > 0.0) || !(c_item_[q] > 0.0)) continue;  // active; duplicates zeroed
    const auto [s, t] = pairs_[q];
    const std::array<int, 5> id = {rod_first_ + s, rod_first_ + s + 1, tri_[t][0], tri_[t][1],
                                   tri_[t][2]};
    double inv = 0.0;  // 1/kg, Σ w_i² / m_i with the masses of the next update
    for (int i = 0; i < 5; ++i) inv += w_item_[q][i] * w_item_[q][i] * inverse_mass[id[i]];
    if (inv > 0.0) lim = std::min(lim, pair_damped_step_s(kn_item_[q], c_item_[q], inv));
  }
  return lim;
}

void RodWallContact::gather(const StepContext& ctx, std::size_t n0, std::size_t n1,
                            const ForceTarget& out) const {
  if (pairs_.empty()) return;
  gather_.add_vec3(fc_[0].data(), n0, n1, out.conservative);
  gather_.add_vec3(fd_[0].data(), n0, n1, out.dissipative);
  if (ctx.want_stiffness && out.stiffness && !k_slot_.empty())
    gather_.add_slot_scalar(k_slot_[0].data(), n0, n1, out.stiffness);
}

}  // namespace colonsim::contact
