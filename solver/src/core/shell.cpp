#include "colonsim/shell.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <utility>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "core/material_kernels.hpp"
#include "core/shell_simd.hpp"
#include "core/small_angle.hpp"

namespace colonsim {

namespace {

constexpr double kPi = 3.14159265358979323846;

double sym2_max_eig(double a, double b, double c) {  // [[a, c], [c, b]]
  const double m = 0.5 * (a + b), d = 0.5 * (a - b);
  return m + std::sqrt(d * d + c * c);
}

/// The stiffness bound's reference-only factors of element r (membrane_kernel): with the shape
/// gradients g_0 = -g_1 - g_2, g_1, g_2 (rows of Dm^-1, 1/m), a = sum g_j0^2, b = sum g_j0 g_j1,
/// c = sum g_j1^2 (1/m^2) and lam = lambda_max([[a, b], [b, c]]) (1/m^2).
MembraneBound membrane_bound(const MembraneRef& r) {
  const double* di = r.dinv;
  const double g[3][2] = {{-di[0] - di[2], -di[1] - di[3]}, {di[0], di[1]}, {di[2], di[3]}};
  double a = 0, b = 0, c = 0;
  for (const auto& gj : g) {
    a += gj[0] * gj[0];
    b += gj[0] * gj[1];
    c += gj[1] * gj[1];
  }
  return {a, b, c, sym2_max_eig(a, c, b)};
}

/// Upper bound of the largest eigenvalue (per unit volume, 1/m^2 x the stress unit) of the nodal
/// Hessian of a function of C with first derivative q = d./dE (Voigt, as S) and second derivative
/// dd = d2./dE2 (3x3 Voigt row-major, as D), symmetric of either sign:
/// lambda_max(B^T dd B) <= ||dd^1/2 B B^T dd^1/2||_F = sqrt(tr((dd P)^2)), P = B B^T; geometric
/// part max(0, q_max) |G2|. a, b, c and |G2| depend on the reference only (membrane_bound).
inline double hessian_bound(const MembraneBound& kb, double c11, double c22, double c12,
                            const double q[3], const double dd[9]) {
  const double a = kb.a, b = kb.b, c = kb.c;
  const double p[9] = {a * c11,           b * c12,           b * c11 + a * c12,
                       b * c12,           c * c22,           c * c12 + b * c22,
                       b * c11 + a * c12, c * c12 + b * c22, c * c11 + 2 * b * c12 + a * c22};
  double x[9];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      x[3 * i + j] = dd[3 * i] * p[j] + dd[3 * i + 1] * p[3 + j] + dd[3 * i + 2] * p[6 + j];
  double tr = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) tr += x[3 * i + j] * x[3 * j + i];
  const double smax = std::max(0.0, sym2_max_eig(q[0], q[1], q[2]));
  return std::sqrt(std::abs(tr)) + smax * kb.lam;
}

/// Membrane CST kernel. f: (3) N, w: J, k: N/m eigenvalue bound (if non-null; then kb holds the
/// element's membrane_bound).
/// F = [x1-x0, x2-x0] Dm^-1; f_j = -V P g_j with g_1, g_2 the rows of Dm^-1, g_0 = -g_1-g_2.
template <class Mat>
bool membrane_kernel(const Mat& mat, const MembraneRef& r, const MembraneBound* kb, const Vec3& x0,
                     const Vec3& x1, const Vec3& x2, Vec3 f[3], double& w, double* k) {
  const Vec3 e1 = x1 - x0, e2 = x2 - x0;
  const double* di = r.dinv;
  const Vec3 F1 = e1 * di[0] + e2 * di[2];
  const Vec3 F2 = e1 * di[1] + e2 * di[3];
  const double c11 = F1.squaredNorm(), c22 = F2.squaredNorm(), c12 = F1.dot(F2);
  double s[3] = {0, 0, 0}, d[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  const bool ok = kernels::response(mat, c11, c22, c12, w, s, k != nullptr ? d : nullptr);
  w *= r.vol;
  const Vec3 P1 = F1 * s[0] + F2 * s[2];
  const Vec3 P2 = F1 * s[2] + F2 * s[1];
  f[1] = -r.vol * (P1 * di[0] + P2 * di[1]);
  f[2] = -r.vol * (P1 * di[2] + P2 * di[3]);
  f[0] = -(f[1] + f[2]);
  if (k != nullptr) *k = r.vol * hessian_bound(*kb, c11, c22, c12, s, d);
  return ok && std::isfinite(w);
}

/// C = F^T F (c = (c11, c22, c12)) of element r at x0, x1, x2, and F's columns F1, F2.
inline void element_c(const MembraneRef& r, const Vec3& x0, const Vec3& x1, const Vec3& x2,
                      Vec3& F1, Vec3& F2, double c[3]) {
  const Vec3 e1 = x1 - x0, e2 = x2 - x0;
  const double* di = r.dinv;
  F1 = e1 * di[0] + e2 * di[2];
  F2 = e1 * di[1] + e2 * di[3];
  c[0] = F1.squaredNorm();
  c[1] = F2.squaredNorm();
  c[2] = F1.dot(F2);
}

/// Nodal gradient (3 nodes) of a function of C whose derivative dq/dE is q (Voigt, as S):
/// grad_j = (F Q) g_j, Q = [[q0, q2], [q2, q1]], g_j the shape gradients (membrane_kernel).
inline void c_gradient(const MembraneRef& r, const Vec3& F1, const Vec3& F2, const double q[3],
                       Vec3 gr[3]) {
  const double* di = r.dinv;
  const Vec3 P1 = F1 * q[0] + F2 * q[2];
  const Vec3 P2 = F1 * q[2] + F2 * q[1];
  gr[1] = P1 * di[0] + P2 * di[1];
  gr[2] = P1 * di[2] + P2 * di[3];
  gr[0] = -(gr[1] + gr[2]);
}

using kernels::angle_of;

/// Dihedral angle theta at edge (x0, x1) with wings x2 (triangle a) and x3 (triangle b), and
/// its gradient g (4 nodes). Bridson, Marino & Fedkiw, SCA 2003, §4 (their x1, x2, x3, x4 are
/// our x2, x3, x0, x1). theta > 0 when the surface folds towards the normal of triangle a.
/// With (c0, s0) = (cos theta0, sin theta0), returns in `dth` the change theta - theta0 wrapped
/// into (-pi, pi]: atan2(sin(theta - theta0), cos(theta - theta0)) from the unnormalized
/// s = |n1||n2| sin theta, c = |n1||n2| cos theta. (c0, s0) = (1, 0) gives theta itself.
inline bool dihedral(const Vec3& x0, const Vec3& x1, const Vec3& x2, const Vec3& x3, double c0,
                     double s0, double& dth, Vec3 g[4]) {
  const Vec3 e = x1 - x0;
  const Vec3 d20 = x2 - x0, d21 = x2 - x1, d30 = x3 - x0, d31 = x3 - x1;
  const Vec3 n1 = d20.cross(d21);
  const Vec3 n2 = d31.cross(d30);
  const double el2 = e.squaredNorm(), a1 = n1.squaredNorm(), a2 = n2.squaredNorm();
  if (!(el2 > 0.0) || !(a1 > 0.0) || !(a2 > 0.0)) return false;
  const double el = std::sqrt(el2), iel = 1.0 / el;
  const double s = n1.cross(n2).dot(e) * iel, c = n1.dot(n2);
  dth = angle_of(s * c0 - c * s0, c * c0 + s * s0);
  const Vec3 u1 = n1 * (1.0 / a1), u2 = n2 * (1.0 / a2);
  g[2] = -el * u1;
  g[3] = -el * u2;
  g[0] = -(d21.dot(e) * iel * u1 + d31.dot(e) * iel * u2);
  g[1] = d20.dot(e) * iel * u1 + d30.dot(e) * iel * u2;
  return std::isfinite(dth);
}

/// dihedral() split in stages over a block of up to kHingeBlock hinges, so that the square roots
/// and divisions of neighbouring hinges overlap instead of forming one dependency chain per hinge.
/// Every hinge goes through exactly the floating-point operations of dihedral() (same values,
/// bit for bit); a block with a degenerate hinge is left to dihedral() (returns false).
constexpr std::size_t kHingeBlock = 8;

bool dihedral_block(const HingeRef* r, std::size_t nb, const Vec3* x, double* dth, Vec3* g) {
  Vec3 e[kHingeBlock], d20[kHingeBlock], d21[kHingeBlock], d30[kHingeBlock], d31[kHingeBlock];
  Vec3 n1[kHingeBlock], n2[kHingeBlock];
  double el2[kHingeBlock], a1[kHingeBlock], a2[kHingeBlock];
  bool ok = true;
  for (std::size_t k = 0; k < nb; ++k) {
    const Vec3 &x0 = x[r[k].n[0]], &x1 = x[r[k].n[1]], &x2 = x[r[k].n[2]], &x3 = x[r[k].n[3]];
    e[k] = x1 - x0;
    d20[k] = x2 - x0;
    d21[k] = x2 - x1;
    d30[k] = x3 - x0;
    d31[k] = x3 - x1;
    n1[k] = d20[k].cross(d21[k]);
    n2[k] = d31[k].cross(d30[k]);
    el2[k] = e[k].squaredNorm();
    a1[k] = n1[k].squaredNorm();
    a2[k] = n2[k].squaredNorm();
    ok = ok && el2[k] > 0.0 && a1[k] > 0.0 && a2[k] > 0.0;
  }
  if (!ok) return false;
  double el[kHingeBlock], iel[kHingeBlock], ia1[kHingeBlock], ia2[kHingeBlock];
  for (std::size_t k = 0; k < nb; ++k) {
    el[k] = std::sqrt(el2[k]);
    iel[k] = 1.0 / el[k];
    ia1[k] = 1.0 / a1[k];
    ia2[k] = 1.0 / a2[k];
  }
  double ay[kHingeBlock] = {}, ax[kHingeBlock] = {}, ser[kHingeBlock];
  for (std::size_t k = 0; k < nb; ++k) {
    const double s = n1[k].cross(n2[k]).dot(e[k]) * iel[k], c = n1[k].dot(n2[k]);
    ay[k] = s * r[k].cos0 - c * r[k].sin0;
    ax[k] = c * r[k].cos0 + s * r[k].sin0;
  }
  // angle_of(ay, ax): its series for every hinge of the block (lanes where it does not apply are
  // discarded), then atan2 where needed.
  for (std::size_t k = 0; k < kHingeBlock; ++k) ser[k] = kernels::angle_series(ay[k], ax[k]);
  for (std::size_t k = 0; k < nb; ++k)
    dth[k] = kernels::angle_series_applies(ay[k], ax[k]) ? ser[k] : std::atan2(ay[k], ax[k]);
  for (std::size_t k = 0; k < nb; ++k) {
    const Vec3 u1 = n1[k] * ia1[k], u2 = n2[k] * ia2[k];
    Vec3* gk = g + 4 * k;
    gk[2] = -el[k] * u1;
    gk[3] = -el[k] * u2;
    gk[0] = -(d21[k].dot(e[k]) * iel[k] * u1 + d31[k].dot(e[k]) * iel[k] * u2);
    gk[1] = d20[k].dot(e[k]) * iel[k] * u1 + d30[k].dot(e[k]) * iel[k] * u2;
  }
  return true;
}

bool dihedral_angle(const Vec3& x0, const Vec3& x1, const Vec3& x2, const Vec3& x3, double& theta) {
  Vec3 g[4];
  return dihedral(x0, x1, x2, x3, 1.0, 0.0, theta, g);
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
  const double e_mod = params.effect ? small_strain_modulus_pa(*params.effect)
                                     : small_strain_modulus_pa(params.material);
  std::vector<std::array<double, 2>> fibre;  // (n_tri) in the element frames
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
    if (params.effect)
      fibre.push_back(e < params.fibre_direction.size()
                          ? fibre_in_element_frame(params.fibre_direction[e], t1, t2)
                          : std::array<double, 2>{1.0, 0.0});
    MembraneRef r{};
    r.dinv[0] = di(0, 0);
    r.dinv[1] = di(0, 1);
    r.dinv[2] = di(1, 0);
    r.dinv[3] = di(1, 1);
    r.vol = ar * t;
    r.n = tr;
    sb->mem_.push_back(r);
    sb->mem_k_.push_back(membrane_bound(r));
    for (int i : tr) mass[i] += params.density_kg_m3 * t * ar / 3.0;
  }
  if (params.effect) sb->effects_.init(*params.effect, std::move(fibre), sb->mem_.size());
  // Bending at the current stretch: the MR3 law of the membrane (the effect's MR3 base).
  if (params.effect) {
    sb->bend_mr3_ = true;
    sb->bend_mat_ = params.effect->base;
  } else if (const auto* mr = std::get_if<MooneyRivlin3>(&params.material)) {
    sb->bend_mr3_ = true;
    sb->bend_mat_ = *mr;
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
      if (!dihedral_angle(X[h.n[0]], X[h.n[1]], X[h.n[2]], X[h.n[3]], h.theta0))
        return Error{"invalid_model", "degenerate hinge in shell mesh"};
      h.cos0 = std::cos(h.theta0);
      h.sin0 = std::sin(h.theta0);
      for (int& i : h.n) i += off;
      sb->hinge_.push_back(h);
    }
  }
  if (params.bending_scale > 0.0) {
    auto r = sb->build_bending(mesh, off);
    if (!r) return r.error();
  }
  const std::size_t ne = sb->mem_.size(), nh = sb->hinge_.size();
  sb->hinge_g_.assign(12 * nh, 0.0);
  sb->hinge_dth_.assign(nh + 1, 0.0);  // the last entry: the padding hinge of a free edge
  sb->hinge_g2_.assign(nh + 1, 0.0);
  sb->hinge_bad_.assign(nh, 0);
  sb->mem_f_.assign(9 * ne, 0.0);
  sb->mu_.assign(3 * ne, 0.0);
  sb->w_.assign(ne, 0.0);
  sb->km_.assign(ne, 0.0);
  sb->kb_.assign(ne, 0.0);
  sb->bad_.assign(ne, 0);
  sb->build_gather(static_cast<std::size_t>(nn));
  sb->build_fast();
  model.forces.push_back(sb);
  return sb;
}

Result<Ok> ShellBody::prepare(const StepContext& ctx) {
  if (effects_.active()) effects_.begin_evaluation(ctx.t_s);
  return Ok{};
}

void ShellBody::compute(const StepContext& ctx, std::size_t begin, std::size_t end) {
  compute_phase(ctx, 1, begin, end);
}

struct ShellBody::FastKernels {
  simd::HingeSoA hinges;
  simd::TriSoA tris;
  simd::Mr3 mem{}, bend{};
  std::vector<double> ay, ax;  // (n_hinge) scratch of hinge_angles
};

const char* ShellBody::fast_kernels_isa() {
  return simd::isa();
}

/// The vectorised kernels apply to the MR3 membrane (no effect) with MR3 bending.
void ShellBody::build_fast() {
  fast_.reset();
  const auto* mr = std::get_if<MooneyRivlin3>(&params_.material);
  if (mr == nullptr || effects_.active() || bend_.size() != mem_.size() || !bend_mr3_) return;
  auto fk = std::make_shared<FastKernels>();
  const std::size_t ne = mem_.size(), nh = hinge_.size();
  for (std::size_t h = 0; h < nh; ++h) {
    for (int j = 0; j < 4; ++j) fk->hinges.n[j].push_back(hinge_[h].n[j]);
    fk->hinges.cos0.push_back(hinge_[h].cos0);
    fk->hinges.sin0.push_back(hinge_[h].sin0);
  }
  auto& T = fk->tris;
  for (std::size_t t = 0; t < ne; ++t) {
    const MembraneRef& r = mem_[t];
    const MembraneBound& k = mem_k_[t];
    const BendRef& br = bend_[t];
    for (int a = 0; a < 3; ++a) {
      T.n[a].push_back(r.n[a]);
      T.hinge[a].push_back(br.hinge[a] >= 0 ? br.hinge[a] : static_cast<int>(nh));
    }
    for (int i = 0; i < 4; ++i) T.dinv[i].push_back(r.dinv[i]);
    T.vol.push_back(r.vol);
    T.ka.push_back(k.a);
    T.kb.push_back(k.b);
    T.kc.push_back(k.c);
    T.klam.push_back(k.lam);
    for (int i = 0; i < 6; ++i) T.g[i].push_back(br.g[i]);
    T.gmax.push_back(br.gmax);
  }
  fk->mem = {mr->c10_pa, mr->c01_pa, mr->c11_pa};
  fk->bend = {bend_mat_.c10_pa, bend_mat_.c01_pa, bend_mat_.c11_pa};
  fk->ay.assign(nh, 0.0);
  fk->ax.assign(nh, 0.0);
  fast_ = std::move(fk);
}

static_assert(sizeof(Vec3) == 3 * sizeof(double), "Vec3 arrays are read as packed doubles");

/// Phase 0, hinge h: dth_h = theta_h - theta0_h, g_h = grad theta_h (4 nodes), |g_h|^2.
/// Phase 1, triangle t: membrane kernel; mu_T = s_b A_T G_T dth_T (dth_T the 3 edge angle
/// changes, 0 on a free edge), W_T += 1/2 dth_T . mu_T, bending bound gmax_T sum_e |g_e|^2.
/// Phase 2, hinge h: g_h <- (mu_a + mu_b) g_h, the hinge's force with minus sign.
void ShellBody::compute_phase(const StepContext& ctx, int phase, std::size_t begin,
                              std::size_t end) {
  const Vec3* x = ctx.nodes->x.data();
  const std::size_t nh = hinge_.size(), ne = mem_.size();
  if (phase == 2) {
    double* g = hinge_g_.data();
    const double* mu = mu_.data();
    for (std::size_t h = begin; h < end; ++h) {
      const double m = mu[hinge_mu_[h][0]] + mu[hinge_mu_[h][1]];
      for (int c = 0; c < 12; ++c) g[c * nh + h] = m * g[c * nh + h];
    }
    return;
  }
  if (phase == 0) {
    if (fast_kernels()) {
      simd::HingeOut o;
      o.n = nh;
      o.dth = hinge_dth_.data();
      o.g = hinge_g_.data();
      o.g2 = hinge_g2_.data();
      o.bad = hinge_bad_.data();
      o.ay = fast_->ay.data();
      o.ax = fast_->ax.data();
      simd::hinge_angles(fast_->hinges, begin, end, reinterpret_cast<const double*>(x), o);
      return;
    }
    auto store = [&](std::size_t h, const Vec3* g) {
      hinge_g2_[h] =
          g[0].squaredNorm() + g[1].squaredNorm() + g[2].squaredNorm() + g[3].squaredNorm();
      for (int j = 0; j < 4; ++j)
        for (int k = 0; k < 3; ++k) hinge_g_[(4 * k + j) * nh + h] = g[j](k);
    };
    Vec3 gb[4 * kHingeBlock];
    for (std::size_t h0 = begin; h0 < end; h0 += kHingeBlock) {
      const std::size_t nb = std::min(kHingeBlock, end - h0);
      if (dihedral_block(&hinge_[h0], nb, x, &hinge_dth_[h0], gb)) {
        for (std::size_t h = h0; h < h0 + nb; ++h) {
          store(h, &gb[4 * (h - h0)]);
          hinge_bad_[h] = std::isfinite(hinge_dth_[h]) ? 0 : 1;
        }
        continue;
      }
      for (std::size_t h = h0; h < h0 + nb; ++h) {
        const HingeRef& r = hinge_[h];
        Vec3 g[4] = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
        double d = 0.0;
        const bool ok = dihedral(x[r.n[0]], x[r.n[1]], x[r.n[2]], x[r.n[3]], r.cos0, r.sin0, d, g);
        hinge_dth_[h] = d;
        store(h, g);
        hinge_bad_[h] = ok ? 0 : 1;
      }
    }
    return;
  }
  const bool want_k = ctx.want_stiffness;
  if (fast_kernels()) {
    simd::TriOut o;
    o.n = ne;
    o.f = mem_f_.data();
    o.mu = mu_.data();
    o.w = w_.data();
    o.km = km_.data();
    o.kb = kb_.data();
    o.bad = bad_.data();
    simd::mr3_triangles(fast_->tris, fast_->mem, fast_->bend, want_k, begin, end,
                        reinterpret_cast<const double*>(x), hinge_dth_.data(), hinge_g2_.data(), o);
    return;
  }
  const bool bending = !bend_.empty();
  std::visit(
      [&](const auto& mat) {
        for (std::size_t t = begin; t < end; ++t) {
          const MembraneRef& r = mem_[t];
          double w = 0.0;
          Vec3 mf[3];
          const bool ok =
              effects_.active()
                  ? membrane_kernel(effects_.trial(t), r, &mem_k_[t], x[r.n[0]], x[r.n[1]],
                                    x[r.n[2]], mf, w, want_k ? &km_[t] : nullptr)
                  : membrane_kernel(mat, r, &mem_k_[t], x[r.n[0]], x[r.n[1]], x[r.n[2]], mf, w,
                                    want_k ? &km_[t] : nullptr);
          bad_[t] = ok ? 0 : 1;
          if (bending) {
            const BendRef& br = bend_[t];
            double th[3], g2 = 0.0;
            for (int k = 0; k < 3; ++k) {
              const int h = br.hinge[k];
              th[k] = h >= 0 ? hinge_dth_[h] : 0.0;
              g2 += h >= 0 ? hinge_g2_[h] : 0.0;
            }
            const double* G = br.g;
            double mu[3];
            mu[0] = G[0] * th[0] + G[3] * th[1] + G[4] * th[2];
            mu[1] = G[3] * th[0] + G[1] * th[1] + G[5] * th[2];
            mu[2] = G[4] * th[0] + G[5] * th[1] + G[2] * th[2];
            const double w0 = 0.5 * (th[0] * mu[0] + th[1] * mu[1] + th[2] * mu[2]);
            if (bend_mr3_) {
              // W_T = s(C) W0_T: moments s mu0, forces -s mu0 grad theta (gather) and
              // -W0 grad s on the triangle's own nodes (membrane slots).
              Vec3 F1, F2, gr[3];
              double c[3], sg[3] = {0, 0, 0}, sh[9] = {}, s = 1.0;
              element_c(r, x[r.n[0]], x[r.n[1]], x[r.n[2]], F1, F2, c);
              if (!kernels::bending_ratio(bend_mat_, c[0], c[1], c[2], s, sg,
                                          want_k ? sh : nullptr))
                bad_[t] = 1;
              c_gradient(r, F1, F2, sg, gr);
              for (int j = 0; j < 3; ++j) mf[j] -= w0 * gr[j];
              const double m2 = mu[0] * mu[0] + mu[1] * mu[1] + mu[2] * mu[2];
              for (int k = 0; k < 3; ++k) mu[k] *= s;
              w += s * w0;
              // Hessian s H0 + grad s (x) grad W0 + grad W0 (x) grad s + W0 H_s:
              // s gmax sum|grad theta|^2 + 2 |grad s| |grad W0| + W0 lambda_max(H_s), with
              // |grad W0| <= |mu0| (sum |grad theta|^2)^1/2.
              if (want_k) {
                const double gs2 = gr[0].squaredNorm() + gr[1].squaredNorm() + gr[2].squaredNorm();
                kb_[t] = s * br.gmax * g2 + 2.0 * std::sqrt(gs2 * m2 * g2) +
                         w0 * hessian_bound(mem_k_[t], c[0], c[1], c[2], sg, sh);
              }
            } else {
              w += w0;
              kb_[t] = br.gmax * g2;
            }
            for (int k = 0; k < 3; ++k) mu_[k * ne + t] = mu[k];
          }
          for (int a = 0; a < 3; ++a)
            for (int k = 0; k < 3; ++k) mem_f_[(3 * k + a) * ne + t] = mf[a](k);
          w_[t] = w;
        }
      },
      params_.material);
}

/// Reference path for one triangle (tests): evaluates its own 3 hinges.
/// W = 1/2 dth^T G dth, f = -(G dth)_k grad theta_k.
double ShellBody::bend_item(std::size_t b, const Vec3* x, Vec3 f[12], bool& ok) const {
  const BendRef& r = bend_[b];
  double th[3] = {0, 0, 0};
  Vec3 g[3][4];
  for (int e = 0; e < 3; ++e) {
    for (auto& v : g[e]) v.setZero();
    if (r.hinge[e] < 0) continue;
    const HingeRef& h = hinge_[r.hinge[e]];
    ok = dihedral(x[h.n[0]], x[h.n[1]], x[h.n[2]], x[h.n[3]], h.cos0, h.sin0, th[e], g[e]) && ok;
  }
  const double* G = r.g;
  const double mu[3] = {G[0] * th[0] + G[3] * th[1] + G[4] * th[2],
                        G[3] * th[0] + G[1] * th[1] + G[5] * th[2],
                        G[4] * th[0] + G[5] * th[1] + G[2] * th[2]};
  const double w0 = 0.5 * (th[0] * mu[0] + th[1] * mu[1] + th[2] * mu[2]);
  if (!bend_mr3_) {
    for (int e = 0; e < 3; ++e)
      for (int j = 0; j < 4; ++j) f[4 * e + j] = -mu[e] * g[e][j];
    return w0;
  }
  // W = s(C_T) W0: f = -s mu0_e grad theta_e - W0 grad s (grad s on the triangle's 3 nodes, put in
  // the first slot of that node in bending_nodes(b)).
  const MembraneRef& m = mem_[b];
  Vec3 F1, F2, gr[3];
  double c[3], sg[3] = {0, 0, 0}, s = 1.0;
  element_c(m, x[m.n[0]], x[m.n[1]], x[m.n[2]], F1, F2, c);
  ok = kernels::bending_ratio(bend_mat_, c[0], c[1], c[2], s, sg, nullptr) && ok;
  c_gradient(m, F1, F2, sg, gr);
  for (int e = 0; e < 3; ++e)
    for (int j = 0; j < 4; ++j) f[4 * e + j] = -(s * mu[e]) * g[e][j];
  const auto nodes = bending_nodes(b);
  for (int a = 0; a < 3; ++a) {
    const auto it = std::find(nodes.begin(), nodes.end(), m.n[a]);
    if (it != nodes.end()) f[it - nodes.begin()] -= w0 * gr[a];
  }
  return s * w0;
}

void ShellBody::build_gather(std::size_t nn) {
  const int off = first_node_;
  const std::size_t ne = mem_.size(), nh = hinge_.size();
  // Forces: counting sort of the (node, slot) pairs; slots visited in increasing order.
  std::vector<int> cnt(2 * nn + 1, 0);
  for (const auto& r : mem_)
    for (int i : r.n) ++cnt[2 * (i - off) + 1];
  for (const auto& r : hinge_)
    for (int i : r.n) ++cnt[2 * (i - off) + 2];
  for (std::size_t k = 1; k < cnt.size(); ++k) cnt[k] += cnt[k - 1];
  gf_off_ = cnt;
  gf_slot_.assign(static_cast<std::size_t>(cnt.back()), 0);
  std::vector<int> fill(cnt.begin(), cnt.end() - 1);
  // Slots in increasing (element, node) and (hinge, node) order per node, stored as the
  // struct-of-arrays indices a n_elem + e and j n_hinge + h.
  for (std::size_t e = 0; e < ne; ++e)
    for (int a = 0; a < 3; ++a)
      gf_slot_[fill[2 * (mem_[e].n[a] - off)]++] = static_cast<int>(a * ne + e);
  for (std::size_t h = 0; h < nh; ++h)
    for (int j = 0; j < 4; ++j)
      gf_slot_[fill[2 * (hinge_[h].n[j] - off) + 1]++] = static_cast<int>(j * nh + h);
  // Stiffness: triangle t adds kb_[t] once to each distinct node of its bending stencil.
  std::vector<std::vector<int>> tris(nn);
  for (std::size_t t = 0; t < bend_.size(); ++t) {
    auto ids = bending_nodes(t);
    std::sort(ids.begin(), ids.end());
    for (int k = 0; k < 12; ++k)
      if (ids[k] >= 0 && (k == 0 || ids[k] != ids[k - 1]))
        tris[ids[k] - off].push_back(static_cast<int>(t));
  }
  gk_off_.assign(nn + 1, 0);
  gk_tri_.clear();
  for (std::size_t i = 0; i < nn; ++i) {
    gk_tri_.insert(gk_tri_.end(), tris[i].begin(), tris[i].end());
    gk_off_[i + 1] = static_cast<int>(gk_tri_.size());
  }
  // Hinge -> the moment entries of its two triangles (for the hinge force in gather()).
  hinge_mu_.assign(nh, {0, 0});
  std::vector<int> seen(nh, 0);
  for (std::size_t t = 0; t < bend_.size(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int h = bend_[t].hinge[k];
      if (h >= 0) hinge_mu_[h][seen[h]++ < 1 ? 0 : 1] = static_cast<int>(k * bend_.size() + t);
    }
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
          double tv = 0.0;
          if (!dihedral_angle(P[0], P[1], P[2], P[3], tv))
            return Error{"invalid_model", "degenerate hinge in shell mesh"};
          th[sgn] = tv;
        }
        L(k, v) = (th[0] - th[1]) / (2 * eps);
      }
    }
    if (rows.empty()) {  // no hinge: no bending (g = 0)
      bend_.push_back(br);
      continue;
    }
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
  for (double v : w_) w += v;
  energy_ = w;
  const auto bt = std::find(bad_.begin(), bad_.end(), 1);
  if (bt != bad_.end())
    return Error{"element_inversion", name() + ": element " + std::to_string(bt - bad_.begin()) +
                                          " inverted or collapsed"};
  const auto bh = std::find(hinge_bad_.begin(), hinge_bad_.end(), 1);
  if (bh != hinge_bad_.end())
    return Error{"element_inversion", name() + ": bending hinge " +
                                          std::to_string(bh - hinge_bad_.begin()) + " degenerate"};
  if (!std::isfinite(w)) return Error{"nan", name() + ": strain energy is not finite"};
  return Ok{};
}

/// Node i: f_i += sum of membrane slots - sum of its hinge slots ((mu_a + mu_b) g_h,j, phase 2);
/// k_i += sum of km over its triangles + sum of kb over the triangles of its bending stencil.
void ShellBody::gather(const StepContext& ctx, std::size_t n0, std::size_t n1,
                       const ForceTarget& out) const {
  const std::size_t first = static_cast<std::size_t>(first_node_);
  const std::size_t nn = gk_off_.size() - 1;
  const std::size_t b = std::max(n0, first), e = std::min(n1, first + nn);
  const std::size_t ne = mem_.size(), nh = hinge_.size();
  const double *mx = mem_f_.data(), *my = mx + 3 * ne, *mz = my + 3 * ne;
  const double *hx = hinge_g_.data(), *hy = hx + 4 * nh, *hz = hy + 4 * nh;
  const int* slot = gf_slot_.data();
  const int* off = gf_off_.data();
  for (std::size_t i = b; i < e; ++i) {
    const std::size_t l = i - first;
    Vec3 acc = Vec3::Zero();
    for (int k = off[2 * l]; k < off[2 * l + 1]; ++k) {
      const int s = slot[k];
      acc += Vec3(mx[s], my[s], mz[s]);
    }
    for (int k = off[2 * l + 1]; k < off[2 * l + 2]; ++k) {
      const int s = slot[k];
      acc -= Vec3(hx[s], hy[s], hz[s]);
    }
    out.conservative[i] += acc;
  }
  if (ctx.want_stiffness && out.stiffness != nullptr) {
    const int n1e = static_cast<int>(ne), n2e = static_cast<int>(2 * ne);
    for (std::size_t i = b; i < e; ++i) {
      const std::size_t l = i - first;
      double k = 0.0;
      for (int j = off[2 * l]; j < off[2 * l + 1]; ++j) {
        const int s = slot[j];
        k += km_[s >= n2e ? s - n2e : s >= n1e ? s - n1e : s];
      }
      for (int j = gk_off_[l]; j < gk_off_[l + 1]; ++j) k += kb_[gk_tri_[j]];
      out.stiffness[i] += k;
    }
  }
}

double ShellBody::memory_bytes_per_element() const {
  const std::size_t ne = mem_.size(), nh = hinge_.size();
  const double bytes = static_cast<double>(
      ne * (sizeof(MembraneRef) + sizeof(MembraneBound) + 9 * sizeof(double) + 6 * sizeof(double) +
            1) +
      bend_.size() * sizeof(BendRef) +
      nh * (sizeof(HingeRef) + 12 * sizeof(double) + 2 * sizeof(double) + 2 * sizeof(int) + 1) +
      (fast_ != nullptr ? ne * (6 * sizeof(int) + 16 * sizeof(double)) +
                              nh * (4 * sizeof(int) + 4 * sizeof(double))
                        : 0) +
      (gf_off_.size() + gf_slot_.size() + gk_off_.size() + gk_tri_.size()) * sizeof(int) +
      effects_.memory_bytes());
  return ne == 0 ? 0.0 : bytes / static_cast<double>(ne);
}

double ShellBody::element_energy(std::size_t e, const std::vector<Vec3>& x) const {
  const MembraneRef& r = mem_[e];
  Vec3 f[3];
  double w = 0;
  if (effects_.active()) {  // at the committed history, dt = 0
    membrane_kernel(effects_.committed(e), r, nullptr, x[r.n[0]], x[r.n[1]], x[r.n[2]], f, w,
                    nullptr);
    return w;
  }
  std::visit(
      [&](const auto& m) {
        membrane_kernel(m, r, nullptr, x[r.n[0]], x[r.n[1]], x[r.n[2]], f, w, nullptr);
      },
      params_.material);
  return w;
}

void ShellBody::element_forces(std::size_t e, const std::vector<Vec3>& x, Vec3 f[3]) const {
  const MembraneRef& r = mem_[e];
  double w = 0;
  if (effects_.active()) {  // at the committed history, dt = 0
    membrane_kernel(effects_.committed(e), r, nullptr, x[r.n[0]], x[r.n[1]], x[r.n[2]], f, w,
                    nullptr);
    return;
  }
  std::visit(
      [&](const auto& m) {
        membrane_kernel(m, r, nullptr, x[r.n[0]], x[r.n[1]], x[r.n[2]], f, w, nullptr);
      },
      params_.material);
}

double ShellBody::bending_energy(std::size_t b, const std::vector<Vec3>& x) const {
  Vec3 f[12];
  bool ok = true;
  return bend_item(b, x.data(), f, ok);
}

void ShellBody::bending_forces(std::size_t b, const std::vector<Vec3>& x, Vec3 f[12]) const {
  bool ok = true;
  bend_item(b, x.data(), f, ok);
}

namespace {
/// Element r at x: deformation gradient columns F1, F2 (1), C = F^T F (c11, c22, c12; 1), and the
/// mean m and half-difference dd of C's eigenvalues (1): principal stretches sqrt(m +- dd).
struct StretchState {
  Vec3 F1, F2;
  double c11, c22, c12, m, dd;
};
inline StretchState stretch_state(const MembraneRef& r, const std::vector<Vec3>& x) {
  StretchState st;
  const Vec3 e1 = x[r.n[1]] - x[r.n[0]], e2 = x[r.n[2]] - x[r.n[0]];
  st.F1 = e1 * r.dinv[0] + e2 * r.dinv[2];
  st.F2 = e1 * r.dinv[1] + e2 * r.dinv[3];
  st.c11 = st.F1.squaredNorm();
  st.c22 = st.F2.squaredNorm();
  st.c12 = st.F1.dot(st.F2);
  st.m = 0.5 * (st.c11 + st.c22);
  st.dd = std::sqrt(0.25 * (st.c11 - st.c22) * (st.c11 - st.c22) + st.c12 * st.c12);
  return st;
}
}  // namespace

double ShellBody::peak_stretch(const std::vector<Vec3>& x) const {
  double stretch = 1.0;
  for (const MembraneRef& r : mem_) {
    const StretchState st = stretch_state(r, x);
    stretch = std::max(stretch, std::sqrt(st.m + st.dd));
  }
  return stretch;
}

std::vector<ShellBody::ElementField> ShellBody::element_fields(const std::vector<Vec3>& x) const {
  std::vector<ElementField> out(mem_.size());
  for (std::size_t e = 0; e < mem_.size(); ++e) {
    const StretchState st = stretch_state(mem_[e], x);
    const double c11 = st.c11, c22 = st.c22, c12 = st.c12, m = st.m, dd = st.dd;
    out[e].max_stretch = std::sqrt(m + dd);
    out[e].min_stretch = std::sqrt(std::max(0.0, m - dd));
    double w, s[3];
    if (effects_.active())
      membrane_response(effects_.committed(e), c11, c22, c12, w, s, nullptr);
    else
      std::visit([&](const auto& mat) { membrane_response(mat, c11, c22, c12, w, s, nullptr); },
                 params_.material);
    // Cauchy (plane stress, per current volume): sigma = F S F^T / J, J = l1 l2 l3. Every
    // incompressible membrane (MR3, Yeoh, Ogden, Gent and the effect materials) has
    // l3 = 1/(l1 l2), so J = 1; only the compressible SVK membrane, which keeps no thickness
    // stretch, takes J as the area ratio l1 l2 = sqrt(det C).
    Mat32 F;
    F.col(0) = st.F1;
    F.col(1) = st.F2;
    Eigen::Matrix2d S;
    S << s[0], s[2], s[2], s[1];
    const bool compressible =
        !effects_.active() && std::holds_alternative<SaintVenantKirchhoff>(params_.material);
    const double j = compressible ? std::sqrt(std::max(1e-300, c11 * c22 - c12 * c12)) : 1.0;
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
