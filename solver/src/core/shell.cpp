#include "colonsim/shell.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

namespace colonsim {

namespace {

constexpr double kPi = 3.14159265358979323846;

double wrap_angle(double a) {  // into [-pi, pi]
  return std::isfinite(a) ? std::remainder(a, 2.0 * kPi) : a;
}

double sym2_max_eig(double a, double b, double c) {  // [[a, c], [c, b]]
  const double m = 0.5 * (a + b), d = 0.5 * (a - b);
  return m + std::sqrt(d * d + c * c);
}

/// Membrane CST kernel. f: (3) N, w: J, k: N/m eigenvalue bound (if non-null).
/// F = [x1-x0, x2-x0] Dm^-1; f_j = -V P g_j with g_1, g_2 the rows of Dm^-1, g_0 = -g_1-g_2.
template <class Mat>
bool membrane_kernel(const Mat& mat, const MembraneRef& r, const Vec3& x0, const Vec3& x1,
                     const Vec3& x2, Vec3 f[3], double& w, double* k) {
  const Vec3 e1 = x1 - x0, e2 = x2 - x0;
  const double* di = r.dinv;
  const Vec3 F1 = e1 * di[0] + e2 * di[2];
  const Vec3 F2 = e1 * di[1] + e2 * di[3];
  const double c11 = F1.squaredNorm(), c22 = F2.squaredNorm(), c12 = F1.dot(F2);
  double s[3], d[9];
  const bool ok = membrane_response(mat, c11, c22, c12, w, s, k != nullptr ? d : nullptr);
  w *= r.vol;
  const Vec3 P1 = F1 * s[0] + F2 * s[2];
  const Vec3 P2 = F1 * s[2] + F2 * s[1];
  f[1] = -r.vol * (P1 * di[0] + P2 * di[1]);
  f[2] = -r.vol * (P1 * di[2] + P2 * di[3]);
  f[0] = -(f[1] + f[2]);
  if (k != nullptr) {
    // lambda_max(V B^T D B) <= V ||D^1/2 B B^T D^1/2||_F; geometric part V max(0, s_max) |G2|.
    const double g[3][2] = {{-di[0] - di[2], -di[1] - di[3]}, {di[0], di[1]}, {di[2], di[3]}};
    double a = 0, b = 0, c = 0;
    for (const auto& gj : g) {
      a += gj[0] * gj[0];
      b += gj[0] * gj[1];
      c += gj[1] * gj[1];
    }
    const double p[9] = {a * c11,           b * c12,           b * c11 + a * c12,
                         b * c12,           c * c22,           c * c12 + b * c22,
                         b * c11 + a * c12, c * c12 + b * c22, c * c11 + 2 * b * c12 + a * c22};
    double x[9];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        x[3 * i + j] = d[3 * i] * p[j] + d[3 * i + 1] * p[3 + j] + d[3 * i + 2] * p[6 + j];
    double tr = 0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) tr += x[3 * i + j] * x[3 * j + i];
    const double smax = std::max(0.0, sym2_max_eig(s[0], s[1], s[2]));
    *k = r.vol * (std::sqrt(std::abs(tr)) + smax * sym2_max_eig(a, c, b));
  }
  return ok && std::isfinite(w);
}

/// Dihedral angle theta at edge (x0, x1) with wings x2 (triangle a) and x3 (triangle b), and
/// its gradient g (4 nodes). Bridson, Marino & Fedkiw, SCA 2003, §4 (their x1, x2, x3, x4 are
/// our x2, x3, x0, x1). theta > 0 when the surface folds towards the normal of triangle a.
bool dihedral(const Vec3& x0, const Vec3& x1, const Vec3& x2, const Vec3& x3, double& theta,
              Vec3 g[4]) {
  const Vec3 e = x1 - x0;
  const Vec3 n1 = (x2 - x0).cross(x2 - x1);
  const Vec3 n2 = (x3 - x1).cross(x3 - x0);
  const double el = e.norm(), a1 = n1.squaredNorm(), a2 = n2.squaredNorm();
  if (!(el > 0.0) || !(a1 > 0.0) || !(a2 > 0.0)) return false;
  const Vec3 eh = e / el;
  const double s = n1.cross(n2).dot(eh), c = n1.dot(n2);
  theta = std::atan2(s, c);
  const Vec3 u1 = n1 / a1, u2 = n2 / a2;
  g[2] = -el * u1;
  g[3] = -el * u2;
  g[0] = -((x2 - x1).dot(eh) * u1 + (x3 - x1).dot(eh) * u2);
  g[1] = ((x2 - x0).dot(eh) * u1 + (x3 - x0).dot(eh) * u2);
  return std::isfinite(theta);
}

}  // namespace

Result<std::shared_ptr<ShellBody>> ShellBody::add_to(Model& model, const TriMesh& mesh,
                                                     const ShellParams& params) {
  if (!(params.thickness_m > 0.0) || !(params.density_kg_m3 > 0.0) ||
      !(params.bending_scale >= 0.0))
    return Error{"invalid_model", "shell thickness and density must be > 0"};
  auto sb = std::shared_ptr<ShellBody>(new ShellBody());
  sb->params_ = params;
  const double t = params.thickness_m;
  const double e_mod = small_strain_modulus_pa(params.material);
  const double nu = small_strain_poisson(params.material);
  sb->d_plate_ = e_mod * t * t * t / (12.0 * (1.0 - nu * nu));
  const int nn = static_cast<int>(mesh.x.size());
  std::vector<double> mass(nn, 0.0);
  std::vector<double> area(mesh.tri.size());
  for (std::size_t e = 0; e < mesh.tri.size(); ++e) {
    const auto& tr = mesh.tri[e];
    for (int i : tr)
      if (i < 0 || i >= nn) return Error{"invalid_model", "triangle node index out of range"};
    const Vec3 a = mesh.x[tr[1]] - mesh.x[tr[0]], b = mesh.x[tr[2]] - mesh.x[tr[0]];
    const Vec3 n = a.cross(b);
    const double ar = 0.5 * n.norm();
    const double lmax = std::max({a.norm(), b.norm(), (b - a).norm()});
    if (!(ar > 1e-10 * lmax * lmax))
      return Error{"invalid_model", "degenerate triangle " + std::to_string(e)};
    area[e] = ar;
    const Vec3 t1 = a.normalized(), t2 = n.normalized().cross(t1);
    Eigen::Matrix2d dm;
    dm << a.dot(t1), b.dot(t1), a.dot(t2), b.dot(t2);
    const Eigen::Matrix2d di = dm.inverse();
    MembraneRef r{};
    r.dinv[0] = di(0, 0);
    r.dinv[1] = di(0, 1);
    r.dinv[2] = di(1, 0);
    r.dinv[3] = di(1, 1);
    r.vol = ar * t;
    r.n = tr;
    sb->mem_.push_back(r);
    for (int i : tr) mass[i] += params.density_kg_m3 * t * ar / 3.0;
  }
  sb->body_ = model.add_body(params.body_name);
  sb->first_node_ = model.add_nodes(sb->body_, mesh.x, mass);
  const int off = sb->first_node_;
  for (auto& r : sb->mem_)
    for (int& i : r.n) i += off;

  // Hinges: each interior edge shared by exactly two consistently oriented triangles.
  std::map<std::pair<int, int>, std::vector<std::pair<int, int>>> edges;  // (tri, wing)
  for (std::size_t e = 0; e < mesh.tri.size(); ++e) {
    const auto& tr = mesh.tri[e];
    for (int k = 0; k < 3; ++k) {
      const int a = tr[k], b = tr[(k + 1) % 3], w = tr[(k + 2) % 3];
      edges[{std::min(a, b), std::max(a, b)}].push_back({a < b ? 1 : -1, w});
    }
  }
  if (params.bending_scale > 0.0) {
    for (const auto& [key, adj] : edges) {
      if (adj.size() > 2) return Error{"invalid_model", "non-manifold edge in shell mesh"};
      if (adj.size() < 2) continue;
      if (adj[0].first == adj[1].first)
        return Error{"invalid_model", "inconsistent triangle orientation in shell mesh"};
      // Triangle a runs n0 -> n1.
      const auto& ta = adj[0].first > 0 ? adj[0] : adj[1];
      const auto& tb = adj[0].first > 0 ? adj[1] : adj[0];
      HingeRef h{};
      h.n = {key.first, key.second, ta.second, tb.second};
      const auto& X = mesh.x;
      h.k = 0.0;
      Vec3 g[4];
      if (!dihedral(X[h.n[0]], X[h.n[1]], X[h.n[2]], X[h.n[3]], h.theta0, g))
        return Error{"invalid_model", "degenerate hinge in shell mesh"};
      for (int& i : h.n) i += off;
      sb->hinge_.push_back(h);
    }
  }
  if (params.bending_scale > 0.0) {
    auto r = sb->build_bending(mesh, off);
    if (!r) return r.error();
  }
  const std::size_t nglob = model.nodes.size();
  std::vector<int> conn;
  conn.reserve(sb->mem_.size() * 3);
  for (const auto& r : sb->mem_) conn.insert(conn.end(), r.n.begin(), r.n.end());
  sb->mem_gather_.build(nglob, conn, 3);
  conn.clear();
  for (std::size_t b = 0; b < sb->bend_.size(); ++b) {
    const auto nb = sb->bending_nodes(b);
    conn.insert(conn.end(), nb.begin(), nb.end());
  }
  sb->bend_gather_.build(nglob, conn, 12);
  sb->mem_f_.assign(sb->mem_.size() * 3, Vec3::Zero());
  sb->bend_f_.assign(sb->bend_.size() * 12, Vec3::Zero());
  sb->mem_w_.assign(sb->mem_.size(), 0.0);
  sb->bend_w_.assign(sb->bend_.size(), 0.0);
  sb->mem_k_.assign(sb->mem_.size(), 0.0);
  sb->bend_k_.assign(sb->bend_.size() * 12, 0.0);
  sb->bad_.assign(sb->num_items(), 0);
  model.forces.push_back(sb);
  return sb;
}

void ShellBody::compute(const StepContext& ctx, std::size_t begin, std::size_t end) {
  const Vec3* x = ctx.nodes->x.data();
  const std::size_t ne = mem_.size();
  const bool want_k = ctx.want_stiffness;
  std::visit(
      [&](const auto& mat) {
        for (std::size_t e = begin; e < std::min(end, ne); ++e) {
          const MembraneRef& r = mem_[e];
          const bool ok = membrane_kernel(mat, r, x[r.n[0]], x[r.n[1]], x[r.n[2]], &mem_f_[3 * e],
                                          mem_w_[e], want_k ? &mem_k_[e] : nullptr);
          bad_[e] = ok ? 0 : 1;
        }
      },
      params_.material);
  for (std::size_t i = std::max(begin, ne); i < end; ++i) {
    const std::size_t b = i - ne;
    bool ok = true;
    bend_w_[b] = bend_item(b, x, &bend_f_[12 * b], want_k ? &bend_k_[12 * b] : nullptr, ok);
    bad_[i] = ok ? 0 : 1;
  }
}

/// W = 1/2 dth^T G dth, f = -(G dth)_k grad theta_k; k: gmax sum_k |grad theta_k|^2.
double ShellBody::bend_item(std::size_t b, const Vec3* x, Vec3 f[12], double* k, bool& ok) const {
  const BendRef& r = bend_[b];
  double th[3] = {0, 0, 0};
  Vec3 g[3][4];
  double g2 = 0.0;
  for (int e = 0; e < 3; ++e) {
    if (r.hinge[e] < 0) {
      for (auto& v : g[e]) v.setZero();
      continue;
    }
    const HingeRef& h = hinge_[r.hinge[e]];
    double t = h.theta0;
    ok = dihedral(x[h.n[0]], x[h.n[1]], x[h.n[2]], x[h.n[3]], t, g[e]) && ok;
    th[e] = wrap_angle(t - h.theta0);
    for (const auto& v : g[e]) g2 += v.squaredNorm();
  }
  const double* G = r.g;
  const double mu[3] = {G[0] * th[0] + G[3] * th[1] + G[4] * th[2],
                        G[3] * th[0] + G[1] * th[1] + G[5] * th[2],
                        G[4] * th[0] + G[5] * th[1] + G[2] * th[2]};
  for (int e = 0; e < 3; ++e)
    for (int j = 0; j < 4; ++j) f[4 * e + j] = -mu[e] * g[e][j];
  if (k != nullptr) {  // the item bound, once per distinct node: k[slot] = bound / multiplicity
    const double lam = r.gmax * g2;
    int ids[12];
    for (int e = 0; e < 3; ++e)
      for (int j = 0; j < 4; ++j) ids[4 * e + j] = r.hinge[e] >= 0 ? hinge_[r.hinge[e]].n[j] : -1;
    for (int a = 0; a < 12; ++a) {
      int mult = 0;
      for (int b = 0; b < 12; ++b) mult += ids[b] == ids[a] ? 1 : 0;
      k[a] = ids[a] >= 0 ? lam / mult : 0.0;
    }
  }
  return 0.5 * (th[0] * mu[0] + th[1] * mu[1] + th[2] * mu[2]);
}

std::array<int, 12> ShellBody::bending_nodes(std::size_t b) const {
  std::array<int, 12> n;
  n.fill(-1);
  for (int e = 0; e < 3; ++e)
    if (bend_[b].hinge[e] >= 0)
      for (int j = 0; j < 4; ++j) n[4 * e + j] = hinge_[bend_[b].hinge[e]].n[j];
  return n;
}

Result<Ok> ShellBody::build_bending(const TriMesh& mesh, int off) {
  // Hinge lookup by sorted edge (local ids).
  std::map<std::pair<int, int>, int> hid;
  for (std::size_t h = 0; h < hinge_.size(); ++h) {
    const int a = hinge_[h].n[0] - off, c = hinge_[h].n[1] - off;
    hid[{std::min(a, c), std::max(a, c)}] = static_cast<int>(h);
  }
  const double nu = small_strain_poisson(params_.material);
  Eigen::Matrix3d db;
  db << 1, nu, 0, nu, 1, 0, 0, 0, 0.5 * (1 - nu);
  db *= d_plate_;
  const Eigen::Matrix3d dbi = db.inverse();
  const auto& X = mesh.x;
  for (std::size_t t = 0; t < mesh.tri.size(); ++t) {
    const auto& tr = mesh.tri[t];
    const Vec3 e1 = X[tr[1]] - X[tr[0]], e2 = X[tr[2]] - X[tr[0]];
    const Vec3 nrm = e1.cross(e2);
    const double area = 0.5 * nrm.norm();
    const Vec3 t1 = e1.normalized(), t2 = nrm.normalized().cross(t1);
    auto flat = [&](const Vec3& p) {
      return Eigen::Vector2d((p - X[tr[0]]).dot(t1), (p - X[tr[0]]).dot(t2));
    };
    Eigen::Vector2d p2[3] = {flat(X[tr[0]]), flat(X[tr[1]]), flat(X[tr[2]])};
    const Eigen::Vector2d cen = (p2[0] + p2[1] + p2[2]) / 3.0;
    const double hsz = std::sqrt(area);
    BendRef br{};
    br.hinge = {-1, -1, -1};
    Eigen::Matrix3d L = Eigen::Matrix3d::Zero();
    std::vector<int> rows;
    for (int k = 0; k < 3; ++k) {
      const int a = tr[k], c = tr[(k + 1) % 3], own = tr[(k + 2) % 3];
      const auto it = hid.find({std::min(a, c), std::max(a, c)});
      if (it == hid.end()) continue;
      br.hinge[k] = it->second;
      rows.push_back(k);
      const HingeRef& h = hinge_[it->second];
      // Flattened 2D positions of the hinge's 4 nodes; the foreign wing unfolded across the edge.
      Eigen::Vector2d q[4];
      const Eigen::Vector2d pa = p2[k], pc = p2[(k + 1) % 3], po = p2[(k + 2) % 3];
      const Eigen::Vector2d ed = (pc - pa).normalized();
      Eigen::Vector2d nd(-ed.y(), ed.x());
      if ((po - pa).dot(nd) > 0) nd = -nd;
      for (int j = 0; j < 4; ++j) {
        const int id = h.n[j] - off;
        if (id == a)
          q[j] = pa;
        else if (id == c)
          q[j] = pc;
        else if (id == own)
          q[j] = po;
        else {
          const Vec3 d3 = X[id] - X[a], ed3 = (X[c] - X[a]).normalized();
          const double sa = d3.dot(ed3), dist = (d3 - sa * ed3).norm();
          q[j] = pa + sa * ed + dist * nd;
        }
      }
      const double eps = 1e-5 / hsz;
      for (int v = 0; v < 3; ++v) {
        double th[2];
        for (int sgn = 0; sgn < 2; ++sgn) {
          Vec3 P[4];
          for (int j = 0; j < 4; ++j) {
            const Eigen::Vector2d r2 = q[j] - cen;
            const double w = v == 0   ? 0.5 * r2.x() * r2.x()
                             : v == 1 ? 0.5 * r2.y() * r2.y()
                                      : 0.5 * r2.x() * r2.y();
            P[j] = Vec3(q[j].x(), q[j].y(), (sgn == 0 ? eps : -eps) * w);
          }
          Vec3 g[4];
          double tv = 0.0;
          if (!dihedral(P[0], P[1], P[2], P[3], tv, g))
            return Error{"invalid_model", "degenerate hinge in shell mesh"};
          th[sgn] = tv;
        }
        L(k, v) = (th[0] - th[1]) / (2 * eps);
      }
    }
    if (rows.empty()) continue;
    const int m = static_cast<int>(rows.size());
    Eigen::MatrixXd Lm(m, 3);
    for (int i = 0; i < m; ++i) Lm.row(i) = L.row(rows[i]);
    const Eigen::MatrixXd S = Lm * dbi * Lm.transpose();
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(S);
    if (!(svd.singularValues()(m - 1) > 1e-12 * svd.singularValues()(0)))
      return Error{"invalid_model", "bending of triangle " + std::to_string(t) + " is singular"};
    const Eigen::MatrixXd Gm = S.inverse() * (params_.bending_scale * area);
    Eigen::Matrix3d G = Eigen::Matrix3d::Zero();
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < m; ++j) G(rows[i], rows[j]) = Gm(i, j);
    br.g[0] = G(0, 0);
    br.g[1] = G(1, 1);
    br.g[2] = G(2, 2);
    br.g[3] = G(0, 1);
    br.g[4] = G(0, 2);
    br.g[5] = G(1, 2);
    br.gmax = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(G, Eigen::EigenvaluesOnly)
                  .eigenvalues()
                  .cwiseAbs()
                  .maxCoeff();
    bend_.push_back(br);
  }
  return Ok{};
}

Result<Ok> ShellBody::finish(const StepContext& /*ctx*/) {
  double w = 0.0;
  for (double v : mem_w_) w += v;
  for (double v : bend_w_) w += v;
  energy_ = w;
  if (!std::isfinite(w) || std::find(bad_.begin(), bad_.end(), 1) != bad_.end()) {
    const auto it = std::find(bad_.begin(), bad_.end(), 1);
    const std::size_t i = static_cast<std::size_t>(it - bad_.begin());
    if (it == bad_.end()) return Error{"nan", name() + ": strain energy is not finite"};
    if (i < mem_.size())
      return Error{"element_inversion",
                   name() + ": element " + std::to_string(i) + " inverted or collapsed"};
    return Error{"element_inversion",
                 name() + ": bending triangle " + std::to_string(i - mem_.size()) + " degenerate"};
  }
  return Ok{};
}

void ShellBody::gather(const StepContext& ctx, std::size_t n0, std::size_t n1,
                       const ForceTarget& out) const {
  mem_gather_.add_vec3(mem_f_.data(), n0, n1, out.conservative);
  bend_gather_.add_vec3(bend_f_.data(), n0, n1, out.conservative);
  if (ctx.want_stiffness && out.stiffness != nullptr) {
    mem_gather_.add_item_scalar(mem_k_.data(), n0, n1, out.stiffness);
    bend_gather_.add_slot_scalar(bend_k_.data(), n0, n1, out.stiffness);
  }
}

double ShellBody::memory_bytes_per_element() const {
  const double bytes = static_cast<double>(
      mem_.size() * (sizeof(MembraneRef) + 3 * sizeof(Vec3) + 2 * sizeof(double) + 1) +
      hinge_.size() * sizeof(HingeRef) +
      bend_.size() * (sizeof(BendRef) + 12 * sizeof(Vec3) + 13 * sizeof(double) + 1) +
      mem_gather_.memory_bytes() + bend_gather_.memory_bytes());
  return mem_.empty() ? 0.0 : bytes / static_cast<double>(mem_.size());
}

double ShellBody::element_energy(std::size_t e, const std::vector<Vec3>& x) const {
  const MembraneRef& r = mem_[e];
  Vec3 f[3];
  double w = 0;
  std::visit(
      [&](const auto& m) { membrane_kernel(m, r, x[r.n[0]], x[r.n[1]], x[r.n[2]], f, w, nullptr); },
      params_.material);
  return w;
}

void ShellBody::element_forces(std::size_t e, const std::vector<Vec3>& x, Vec3 f[3]) const {
  const MembraneRef& r = mem_[e];
  double w = 0;
  std::visit(
      [&](const auto& m) { membrane_kernel(m, r, x[r.n[0]], x[r.n[1]], x[r.n[2]], f, w, nullptr); },
      params_.material);
}

double ShellBody::bending_energy(std::size_t b, const std::vector<Vec3>& x) const {
  Vec3 f[12];
  bool ok = true;
  return bend_item(b, x.data(), f, nullptr, ok);
}

void ShellBody::bending_forces(std::size_t b, const std::vector<Vec3>& x, Vec3 f[12]) const {
  bool ok = true;
  bend_item(b, x.data(), f, nullptr, ok);
}

std::vector<ShellBody::ElementField> ShellBody::element_fields(const std::vector<Vec3>& x) const {
  std::vector<ElementField> out(mem_.size());
  for (std::size_t e = 0; e < mem_.size(); ++e) {
    const MembraneRef& r = mem_[e];
    const Vec3 e1 = x[r.n[1]] - x[r.n[0]], e2 = x[r.n[2]] - x[r.n[0]];
    const Vec3 F1 = e1 * r.dinv[0] + e2 * r.dinv[2];
    const Vec3 F2 = e1 * r.dinv[1] + e2 * r.dinv[3];
    const double c11 = F1.squaredNorm(), c22 = F2.squaredNorm(), c12 = F1.dot(F2);
    const double m = 0.5 * (c11 + c22),
                 dd = std::sqrt(0.25 * (c11 - c22) * (c11 - c22) + c12 * c12);
    out[e].max_stretch = std::sqrt(m + dd);
    out[e].min_stretch = std::sqrt(std::max(0.0, m - dd));
    double w, s[3];
    std::visit([&](const auto& mat) { membrane_response(mat, c11, c22, c12, w, s, nullptr); },
               params_.material);
    // Cauchy (plane stress, per current volume): sigma = F S F^T / J, J = l1 l2 l3 (= 1 for MR3).
    Mat32 F;
    F.col(0) = F1;
    F.col(1) = F2;
    Eigen::Matrix2d S;
    S << s[0], s[2], s[2], s[1];
    const double j2 = std::sqrt(std::max(1e-300, c11 * c22 - c12 * c12));
    const double j = std::holds_alternative<MooneyRivlin3>(params_.material) ? 1.0 : j2;
    const Eigen::Matrix3d sig = F * S * F.transpose() / j;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(sig, Eigen::EigenvaluesOnly);
    out[e].cauchy_max_pa = es.eigenvalues()(2);
    out[e].cauchy_min_pa = es.eigenvalues()(0);
  }
  return out;
}

PressureLoad::PressureLoad(std::vector<std::array<int, 3>> tri_global, std::size_t n_nodes,
                           std::function<double(double)> pressure_pa)
    : tri_(std::move(tri_global)), p_(std::move(pressure_pa)) {
  slot_.assign(tri_.size() * 3, Vec3::Zero());
  std::vector<int> conn;
  for (const auto& t : tri_) conn.insert(conn.end(), t.begin(), t.end());
  gather_.build(n_nodes, conn, 3);
}

void PressureLoad::compute(const StepContext& ctx, std::size_t begin, std::size_t end) {
  const double p = p_(ctx.t_s);
  const Vec3* x = ctx.nodes->x.data();
  for (std::size_t e = begin; e < end; ++e) {
    const auto& t = tri_[e];
    const Vec3 f = (p / 6.0) * (x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]);
    slot_[3 * e] = f;
    slot_[3 * e + 1] = f;
    slot_[3 * e + 2] = f;
  }
}

void PressureLoad::gather(const StepContext& /*ctx*/, std::size_t n0, std::size_t n1,
                          const ForceTarget& out) const {
  gather_.add_vec3(slot_.data(), n0, n1, out.conservative);
}

}  // namespace colonsim
