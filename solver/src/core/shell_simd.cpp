// Vectorised shell kernels (shell_simd.hpp). Compiled with -ffp-contract=off, -fno-math-errno and
// -fno-trapping-math (solver/CMakeLists.txt): no fused multiply-add, so that every lane rounds as
// the scalar reference kernels of shell.cpp do; sqrt without errno and comparisons without trap
// semantics, so that the loops vectorise (neither changes a value).
//
// Each block of 32 elements first copies its gathered inputs (node positions, hinge angle
// changes) into contiguous per-lane arrays (GCC 12 does not emit hardware gathers for the generic
// tuning), then runs the kernel over the lanes in a loop the compiler vectorises (`GCC ivdep`:
// with `omp simd` GCC 12 privatises the kernel's small local arrays per lane and gives up).
// Logical operations use `&`, not `&&`, so that the loop body has no branches.
#include "core/shell_simd.hpp"

#include <cfloat>
#include <cmath>

#include "core/small_angle.hpp"

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define COLONSIM_SIMD_CLONES \
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define COLONSIM_SIMD_CLONES
#endif
#define COLONSIM_LANE inline __attribute__((always_inline))

namespace colonsim::simd {

namespace {

// The expressions below are written as in shell.cpp and material_kernels.hpp, with Eigen's
// fixed-size reductions spelled out: |v|^2 = (v0 v0 + v1 v1) + v2 v2, a.b likewise.
COLONSIM_LANE double sqn(const double v[3]) {
  return v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
}
COLONSIM_LANE double dot(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
COLONSIM_LANE void cross(const double a[3], const double b[3], double c[3]) {
  c[0] = a[1] * b[2] - a[2] * b[1];
  c[1] = a[2] * b[0] - a[0] * b[2];
  c[2] = a[0] * b[1] - a[1] * b[0];
}
COLONSIM_LANE bool finite(double v) {
  return std::fabs(v) <= DBL_MAX;
}

COLONSIM_LANE double sym2_max_eig(double a, double b, double c) {
  const double m = 0.5 * (a + b), d = 0.5 * (a - b);
  return m + std::sqrt(d * d + c * c);
}

/// shell.cpp hessian_bound with the MembraneBound (a, b, c, lam).
COLONSIM_LANE double hessian_bound(double a, double b, double c, double lam, double c11, double c22,
                                   double c12, const double q[3], const double dd[9]) {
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
  const double e = sym2_max_eig(q[0], q[1], q[2]);
  const double smax = 0.0 < e ? e : 0.0;  // std::max(0.0, e)
  return std::sqrt(std::fabs(tr)) + smax * lam;
}

/// kernels::response(MooneyRivlin3), without its early return (a lane with det C <= 0 computes
/// with det C = 1 and reports false).
template <bool WantK>
COLONSIM_LANE bool mr3_response(const Mr3& m, double c11, double c22, double c12, double& w,
                                double s[3], double tangent[9]) {
  const double d0 = c11 * c22 - c12 * c12;
  const bool ok = d0 > 0.0;
  const double d = ok ? d0 : 1.0;
  const double id = 1.0 / d, id2 = id * id;
  const double tr = c11 + c22;
  const double i1 = tr + id, i2 = tr * id + d;
  const double a = i1 - 3.0, b = i2 - 3.0;
  w = m.c10 * a + m.c01 * b + m.c11 * a * b;
  const double w1 = m.c10 + m.c11 * b, w2 = m.c01 + m.c11 * a;
  const double gd[3] = {c22, c11, -2.0 * c12};
  const double gt[3] = {1.0, 1.0, 0.0};
  double g1[3], g2[3];
  for (int k = 0; k < 3; ++k) {
    g1[k] = gt[k] - gd[k] * id2;
    g2[k] = gt[k] * id - tr * gd[k] * id2 + gd[k];
  }
  const double jv[3] = {2.0, 2.0, 1.0};
  for (int k = 0; k < 3; ++k) s[k] = jv[k] * (w1 * g1[k] + w2 * g2[k]);
  if (WantK) {
    constexpr double hd[3][3] = {{0, 1, 0}, {1, 0, 0}, {0, 0, -2}};
    const double id3 = id2 * id;
    for (int p = 0; p < 3; ++p) {
      for (int q = 0; q < 3; ++q) {
        const double h1 = 2.0 * gd[p] * gd[q] * id3 - hd[p][q] * id2;
        const double h2 = -(gt[p] * gd[q] + gd[p] * gt[q]) * id2 + 2.0 * tr * gd[p] * gd[q] * id3 -
                          tr * hd[p][q] * id2 + hd[p][q];
        const double h = w1 * h1 + w2 * h2 + m.c11 * (g1[p] * g2[q] + g2[p] * g1[q]);
        tangent[3 * p + q] = jv[p] * jv[q] * h;
      }
    }
  }
  return ok;
}

/// kernels::bending_ratio(MooneyRivlin3), branch-free as mr3_response.
template <bool WantK>
COLONSIM_LANE bool mr3_bending_ratio(const Mr3& m, double c11, double c22, double c12, double& s,
                                     double g[3], double h[9]) {
  const double d0 = c11 * c22 - c12 * c12;
  const bool ok = d0 > 0.0;
  const double d = ok ? d0 : 1.0;
  const double a = m.c10, b = m.c01, c = m.c11;
  const double tr = c11 + c22, u = 1.0 / d, u2 = u * u, u3 = u2 * u;
  const double k = 2.0 * a * u + b * tr * u +
                   c * (4.0 * tr * u2 + tr * tr * u - 3.0 * tr * u - 6.0 * u + d * tr - 2.0);
  const double kt = b * u + c * (4.0 * u2 + 2.0 * tr * u - 3.0 * u + d);
  const double kd = -2.0 * a * u2 - b * tr * u2 +
                    c * (-8.0 * tr * u3 - tr * tr * u2 + 3.0 * tr * u2 + 6.0 * u2 + tr);
  const double k0 = 1.0 / (2.0 * (a + b));
  const double p = u * std::sqrt(u) * k0;
  const double pd = -1.5 * p * u;
  s = p * k;
  const double st = p * kt, sd = pd * k + p * kd;
  const double gd[3] = {c22, c11, -2.0 * c12};
  const double gt[3] = {1.0, 1.0, 0.0};
  const double jv[3] = {2.0, 2.0, 1.0};
  for (int q = 0; q < 3; ++q) g[q] = jv[q] * (st * gt[q] + sd * gd[q]);
  if (WantK) {
    const double u4 = u2 * u2;
    const double ktt = 2.0 * c * u;
    const double ktd = -b * u2 + c * (-8.0 * u3 - 2.0 * tr * u2 + 3.0 * u2 + 1.0);
    const double kdd = 4.0 * a * u3 + 2.0 * b * tr * u3 +
                       c * (24.0 * tr * u4 + 2.0 * tr * tr * u3 - 6.0 * tr * u3 - 12.0 * u3);
    const double pdd = -2.5 * pd * u;
    const double stt = p * ktt, std_ = pd * kt + p * ktd;
    const double sdd = pdd * k + 2.0 * pd * kd + p * kdd;
    constexpr double hd[3][3] = {{0, 1, 0}, {1, 0, 0}, {0, 0, -2}};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        h[3 * i + j] = jv[i] * jv[j] *
                       (stt * gt[i] * gt[j] + std_ * (gt[i] * gd[j] + gd[i] * gt[j]) +
                        sdd * gd[i] * gd[j] + sd * hd[i][j]);
  }
  return ok & finite(s);
}

template <bool WantK>
COLONSIM_LANE void triangles(const TriSoA& T, const Mr3& mem, const Mr3& bend, std::size_t b,
                             std::size_t e, const double* __restrict x,
                             const double* __restrict dth, const double* __restrict g2h,
                             const TriOut& out) {
  const std::size_t n = out.n;
  double* __restrict f = out.f;
  double* __restrict mu = out.mu;
  double* __restrict wout = out.w;
  double* __restrict km = out.km;
  double* __restrict kbo = out.kb;
  char* __restrict bad = out.bad;
  const int *n0 = T.n[0].data(), *n1 = T.n[1].data(), *n2 = T.n[2].data();
  const int *h0 = T.hinge[0].data(), *h1 = T.hinge[1].data(), *h2 = T.hinge[2].data();
  const double *di0 = T.dinv[0].data(), *di1 = T.dinv[1].data(), *di2 = T.dinv[2].data(),
               *di3 = T.dinv[3].data(), *vol = T.vol.data();
  const double *ka = T.ka.data(), *kb = T.kb.data(), *kc = T.kc.data(), *kl = T.klam.data();
  const double *G0 = T.g[0].data(), *G1 = T.g[1].data(), *G2 = T.g[2].data(), *G3 = T.g[3].data(),
               *G4 = T.g[4].data(), *G5 = T.g[5].data(), *gmax = T.gmax.data();
  constexpr std::size_t kB = 32;  // elements per staged block
  for (std::size_t t0 = b; t0 < e; t0 += kB) {
    const std::size_t nb = e - t0 < kB ? e - t0 : kB;
    // Stage the gathered inputs (node positions, hinge angle changes) contiguously per lane.
    alignas(64) double X[9][kB], TH[3][kB], GH[3][kB];
    for (std::size_t l = 0; l < nb; ++l) {
      const std::size_t t = t0 + l;
      const int nd[3] = {n0[t], n1[t], n2[t]};
      for (int a = 0; a < 3; ++a)
        for (int k = 0; k < 3; ++k) X[3 * a + k][l] = x[3 * nd[a] + k];
      const int hh[3] = {h0[t], h1[t], h2[t]};
      for (int a = 0; a < 3; ++a) {
        TH[a][l] = dth[hh[a]];
        GH[a][l] = g2h[hh[a]];
      }
    }
#pragma GCC ivdep
    for (std::size_t l = 0; l < nb; ++l) {
      const std::size_t t = t0 + l;
      const double x0[3] = {X[0][l], X[1][l], X[2][l]};
      const double x1[3] = {X[3][l], X[4][l], X[5][l]};
      const double x2[3] = {X[6][l], X[7][l], X[8][l]};
      const double d0 = di0[t], d1 = di1[t], d2 = di2[t], d3 = di3[t], v = vol[t];
      double F1[3], F2[3];
      for (int k = 0; k < 3; ++k) {
        const double e1 = x1[k] - x0[k], e2 = x2[k] - x0[k];
        F1[k] = e1 * d0 + e2 * d2;
        F2[k] = e1 * d1 + e2 * d3;
      }
      const double c11 = sqn(F1), c22 = sqn(F2), c12 = dot(F1, F2);
      double s[3] = {0, 0, 0}, dd[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}, w = 0.0;
      bool ok = mr3_response<WantK>(mem, c11, c22, c12, w, s, dd);
      w *= v;
      double fe[3][3];  // [node][component]
      for (int k = 0; k < 3; ++k) {
        const double P1 = F1[k] * s[0] + F2[k] * s[2];
        const double P2 = F1[k] * s[2] + F2[k] * s[1];
        fe[1][k] = -v * (P1 * d0 + P2 * d1);
        fe[2][k] = -v * (P1 * d2 + P2 * d3);
        fe[0][k] = -(fe[1][k] + fe[2][k]);
      }
      if (WantK) km[t] = v * hessian_bound(ka[t], kb[t], kc[t], kl[t], c11, c22, c12, s, dd);
      ok = ok & finite(w);
      // Bending: moments mu0 = s_b A G dth, W0 = dth.mu0 / 2, scaled by s(C) (shell.cpp).
      const double th0 = TH[0][l], th1 = TH[1][l], th2 = TH[2][l];
      double g2 = 0.0;
      g2 += GH[0][l];
      g2 += GH[1][l];
      g2 += GH[2][l];
      const double m0 = G0[t] * th0 + G3[t] * th1 + G4[t] * th2;
      const double m1 = G3[t] * th0 + G1[t] * th1 + G5[t] * th2;
      const double m2 = G4[t] * th0 + G5[t] * th1 + G2[t] * th2;
      const double w0 = 0.5 * (th0 * m0 + th1 * m1 + th2 * m2);
      double sg[3] = {0, 0, 0}, sh[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}, sr = 1.0;
      const bool okb = mr3_bending_ratio<WantK>(bend, c11, c22, c12, sr, sg, sh);
      double gr[3][3];  // [node][component], grad s
      for (int k = 0; k < 3; ++k) {
        const double Q1 = F1[k] * sg[0] + F2[k] * sg[2];
        const double Q2 = F1[k] * sg[2] + F2[k] * sg[1];
        gr[1][k] = Q1 * d0 + Q2 * d1;
        gr[2][k] = Q1 * d2 + Q2 * d3;
        gr[0][k] = -(gr[1][k] + gr[2][k]);
      }
      for (int a = 0; a < 3; ++a)
        for (int k = 0; k < 3; ++k) f[(3 * k + a) * n + t] = fe[a][k] - w0 * gr[a][k];
      const double mm = m0 * m0 + m1 * m1 + m2 * m2;
      mu[t] = m0 * sr;
      mu[n + t] = m1 * sr;
      mu[2 * n + t] = m2 * sr;
      w += sr * w0;
      if (WantK) {
        const double gs2 = sqn(gr[0]) + sqn(gr[1]) + sqn(gr[2]);
        kbo[t] = sr * gmax[t] * g2 + 2.0 * std::sqrt(gs2 * mm * g2) +
                 w0 * hessian_bound(ka[t], kb[t], kc[t], kl[t], c11, c22, c12, sg, sh);
      }
      wout[t] = w;
      bad[t] = (ok & okb) ? 0 : 1;
    }
  }
}

}  // namespace

COLONSIM_SIMD_CLONES
void hinge_angles(const HingeSoA& H, std::size_t b, std::size_t e, const double* __restrict x,
                  const HingeOut& out) {
  const std::size_t n = out.n;
  const int *n0 = H.n[0].data(), *n1 = H.n[1].data(), *n2 = H.n[2].data(), *n3 = H.n[3].data();
  const double *cs0 = H.cos0.data(), *sn0 = H.sin0.data();
  double* __restrict dth = out.dth;
  double* __restrict g = out.g;
  double* __restrict g2 = out.g2;
  double* __restrict ay = out.ay;
  double* __restrict ax = out.ax;
  char* __restrict bad = out.bad;
  constexpr std::size_t kB = 32;  // hinges per staged block
  for (std::size_t b0 = b; b0 < e; b0 += kB) {
    const std::size_t nb = e - b0 < kB ? e - b0 : kB;
    alignas(64) double X[12][kB];
    for (std::size_t l = 0; l < nb; ++l) {
      const int nd[4] = {n0[b0 + l], n1[b0 + l], n2[b0 + l], n3[b0 + l]};
      for (int a = 0; a < 4; ++a)
        for (int k = 0; k < 3; ++k) X[3 * a + k][l] = x[3 * nd[a] + k];
    }
#pragma GCC ivdep
    for (std::size_t l = 0; l < nb; ++l) {
      const std::size_t h = b0 + l;
      const double x0[3] = {X[0][l], X[1][l], X[2][l]};
      const double x1[3] = {X[3][l], X[4][l], X[5][l]};
      const double x2[3] = {X[6][l], X[7][l], X[8][l]};
      const double x3[3] = {X[9][l], X[10][l], X[11][l]};
      double ev[3], d20[3], d21[3], d30[3], d31[3];
      for (int k = 0; k < 3; ++k) {
        ev[k] = x1[k] - x0[k];
        d20[k] = x2[k] - x0[k];
        d21[k] = x2[k] - x1[k];
        d30[k] = x3[k] - x0[k];
        d31[k] = x3[k] - x1[k];
      }
      double nv1[3], nv2[3], nx[3];
      cross(d20, d21, nv1);
      cross(d31, d30, nv2);
      const double el2 = sqn(ev), a1 = sqn(nv1), a2 = sqn(nv2);
      const bool ok = (el2 > 0.0) & (a1 > 0.0) & (a2 > 0.0);
      const double el = std::sqrt(ok ? el2 : 1.0), iel = 1.0 / el;
      const double ia1 = 1.0 / (ok ? a1 : 1.0), ia2 = 1.0 / (ok ? a2 : 1.0);
      cross(nv1, nv2, nx);
      const double s = dot(nx, ev) * iel, c = dot(nv1, nv2);
      const double y = s * cs0[h] - c * sn0[h], xx = c * cs0[h] + s * sn0[h];
      ay[h] = y;
      ax[h] = xx;
      dth[h] = kernels::angle_series(y, xx);
      const double q20 = dot(d20, ev) * iel, q21 = dot(d21, ev) * iel;
      const double q30 = dot(d30, ev) * iel, q31 = dot(d31, ev) * iel;
      double gj[4][3];
      for (int k = 0; k < 3; ++k) {
        const double u1 = nv1[k] * ia1, u2 = nv2[k] * ia2;
        gj[2][k] = -el * u1;
        gj[3][k] = -el * u2;
        gj[0][k] = -(q21 * u1 + q31 * u2);
        gj[1][k] = q20 * u1 + q30 * u2;
      }
      for (int j = 0; j < 4; ++j)
        for (int k = 0; k < 3; ++k) g[(4 * k + j) * n + h] = gj[j][k];
      g2[h] = sqn(gj[0]) + sqn(gj[1]) + sqn(gj[2]) + sqn(gj[3]);
      bad[h] = ok ? 0 : 1;
    }
  }
  // Lanes outside the series' range: atan2 (rare: an angle change above 0.9 deg in one step).
  for (std::size_t h = b; h < e; ++h) {
    if (!kernels::angle_series_applies(ay[h], ax[h])) dth[h] = std::atan2(ay[h], ax[h]);
    bad[h] = bad[h] != 0 || !std::isfinite(dth[h]) ? 1 : 0;
  }
}

COLONSIM_SIMD_CLONES
void mr3_triangles(const TriSoA& t, const Mr3& mem, const Mr3& bend, bool want_k, std::size_t b,
                   std::size_t e, const double* x, const double* dth, const double* g2,
                   const TriOut& out) {
  if (want_k)
    triangles<true>(t, mem, bend, b, e, x, dth, g2, out);
  else
    triangles<false>(t, mem, bend, b, e, x, dth, g2, out);
}

const char* isa() {
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
  __builtin_cpu_init();
  if (__builtin_cpu_supports("x86-64-v4")) return "x86-64-v4";
  if (__builtin_cpu_supports("x86-64-v3")) return "x86-64-v3";
  return "x86-64";
#else
  return "scalar";
#endif
}

}  // namespace colonsim::simd
