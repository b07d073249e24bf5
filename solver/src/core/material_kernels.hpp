#pragma once
// Inline membrane responses (material.hpp membrane_response), shared by material.cpp and the
// element loops of shell.cpp so that the compiler can inline them there. Private to solver/.
#include <cmath>

#include "colonsim/material.hpp"

namespace colonsim::kernels {

// Variables c = (C11, C22, C12) with C12 = C21 counted once; S = J grad W, D = J H J,
// J = diag(2, 2, 1) (E11 = (C11-1)/2, 2E12 = C12).
inline bool response(const MooneyRivlin3& m, double c11, double c22, double c12, double& w,
                     double s[3], double* tangent) {
  const double d = c11 * c22 - c12 * c12;
  if (!(d > 0.0)) return false;
  const double id = 1.0 / d, id2 = id * id;
  const double tr = c11 + c22;
  const double i1 = tr + id, i2 = tr * id + d;
  const double a = i1 - 3.0, b = i2 - 3.0;
  w = m.c10_pa * a + m.c01_pa * b + m.c11_pa * a * b;
  const double w1 = m.c10_pa + m.c11_pa * b, w2 = m.c01_pa + m.c11_pa * a;
  const double gd[3] = {c22, c11, -2.0 * c12};  // grad d
  const double gt[3] = {1.0, 1.0, 0.0};         // grad tr
  double g1[3], g2[3];
  for (int k = 0; k < 3; ++k) {
    g1[k] = gt[k] - gd[k] * id2;
    g2[k] = gt[k] * id - tr * gd[k] * id2 + gd[k];
  }
  const double jv[3] = {2.0, 2.0, 1.0};
  for (int k = 0; k < 3; ++k) s[k] = jv[k] * (w1 * g1[k] + w2 * g2[k]);
  if (tangent != nullptr) {
    static constexpr double hd[3][3] = {{0, 1, 0}, {1, 0, 0}, {0, 0, -2}};  // Hessian of d
    const double id3 = id2 * id;
    for (int p = 0; p < 3; ++p) {
      for (int q = 0; q < 3; ++q) {
        const double h1 = 2.0 * gd[p] * gd[q] * id3 - hd[p][q] * id2;
        const double h2 = -(gt[p] * gd[q] + gd[p] * gt[q]) * id2 + 2.0 * tr * gd[p] * gd[q] * id3 -
                          tr * hd[p][q] * id2 + hd[p][q];
        const double h = w1 * h1 + w2 * h2 + m.c11_pa * (g1[p] * g2[q] + g2[p] * g1[q]);
        tangent[3 * p + q] = jv[p] * jv[q] * h;
      }
    }
  }
  return true;
}

inline bool response(const SaintVenantKirchhoff& m, double c11, double c22, double c12, double& w,
                     double s[3], double* tangent) {
  const double d = c11 * c22 - c12 * c12;
  if (!(d > 0.0)) return false;
  const double k = m.youngs_pa / (1.0 - m.poisson * m.poisson);
  const double e[3] = {0.5 * (c11 - 1.0), 0.5 * (c22 - 1.0), c12};
  const double g = 0.5 * (1.0 - m.poisson) * k;
  s[0] = k * (e[0] + m.poisson * e[1]);
  s[1] = k * (m.poisson * e[0] + e[1]);
  s[2] = g * e[2];
  w = 0.5 * (s[0] * e[0] + s[1] * e[1] + s[2] * e[2]);
  if (tangent != nullptr) {
    const double t[9] = {k, k * m.poisson, 0, k * m.poisson, k, 0, 0, 0, g};
    for (int i = 0; i < 9; ++i) tangent[i] = t[i];
  }
  return true;
}

/// The other base models (material_yeoh.cpp, material_ogden.cpp, material_gent.cpp): out of line.
inline bool response(const Yeoh3& m, double c11, double c22, double c12, double& w, double s[3],
                     double* tangent) {
  return membrane_response(m, c11, c22, c12, w, s, tangent);
}
inline bool response(const Ogden& m, double c11, double c22, double c12, double& w, double s[3],
                     double* tangent) {
  return membrane_response(m, c11, c22, c12, w, s, tangent);
}
inline bool response(const Gent& m, double c11, double c22, double c12, double& w, double s[3],
                     double* tangent) {
  return membrane_response(m, c11, c22, c12, w, s, tangent);
}

/// Bending stiffness ratio of the MR3 plane-stress membrane at C = (c11, c22, c12) (docs/solver.md,
/// "Shell element", bending at the current stretch):
///   s = (t/t0)^3 cbar(C) / cbar(I),  t/t0 = lambda3 = det C^-1/2,
///   cbar = (c_1111 + c_2222)/2 in the principal frame, c_aaaa = 4 lambda_a^4 d2W/dC_aa^2 the
///   spatial (push-forward) plane-stress tangent, which for MR3 is, with tr = tr C, d = det C:
///   cbar / 4 = K(tr, d) = 2 C10/d + C01 tr/d + C11 (4 tr/d^2 + tr^2/d - 3 tr/d - 6/d + d tr - 2),
///   K(2, 1) = 2 (C10 + C01) (cbar(I) = E/(1 - nu^2) = 8 (C10 + C01)).
/// g: ds/dE (Voigt, g_k = j_k ds/dc_k, j = (2, 2, 1), as S in response()); h (if non-null):
/// d2s/dE2 (3x3 row-major, j_p j_q d2s/dc_p dc_q). Returns false if det C <= 0.
inline bool bending_ratio(const MooneyRivlin3& m, double c11, double c22, double c12, double& s,
                          double g[3], double* h) {
  const double d = c11 * c22 - c12 * c12;
  if (!(d > 0.0)) return false;
  const double a = m.c10_pa, b = m.c01_pa, c = m.c11_pa;
  const double tr = c11 + c22, u = 1.0 / d, u2 = u * u, u3 = u2 * u;
  const double k = 2.0 * a * u + b * tr * u +
                   c * (4.0 * tr * u2 + tr * tr * u - 3.0 * tr * u - 6.0 * u + d * tr - 2.0);
  const double kt = b * u + c * (4.0 * u2 + 2.0 * tr * u - 3.0 * u + d);
  const double kd = -2.0 * a * u2 - b * tr * u2 +
                    c * (-8.0 * tr * u3 - tr * tr * u2 + 3.0 * tr * u2 + 6.0 * u2 + tr);
  const double k0 = 1.0 / (2.0 * (a + b));
  const double p = u * std::sqrt(u) * k0;  // d^-3/2 / K(I)
  const double pd = -1.5 * p * u;          // dp/dd
  s = p * k;
  const double st = p * kt, sd = pd * k + p * kd;
  const double gd[3] = {c22, c11, -2.0 * c12};  // grad d
  const double gt[3] = {1.0, 1.0, 0.0};         // grad tr
  const double jv[3] = {2.0, 2.0, 1.0};
  for (int q = 0; q < 3; ++q) g[q] = jv[q] * (st * gt[q] + sd * gd[q]);
  if (h != nullptr) {
    const double u4 = u2 * u2;
    const double ktt = 2.0 * c * u;
    const double ktd = -b * u2 + c * (-8.0 * u3 - 2.0 * tr * u2 + 3.0 * u2 + 1.0);
    const double kdd = 4.0 * a * u3 + 2.0 * b * tr * u3 +
                       c * (24.0 * tr * u4 + 2.0 * tr * tr * u3 - 6.0 * tr * u3 - 12.0 * u3);
    const double pdd = -2.5 * pd * u;  // d2p/dd2 = 15/4 d^-7/2 / K(I)
    const double stt = p * ktt, std_ = pd * kt + p * ktd;
    const double sdd = pdd * k + 2.0 * pd * kd + p * kdd;
    static constexpr double hd[3][3] = {{0, 1, 0}, {1, 0, 0}, {0, 0, -2}};  // Hessian of d
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        h[3 * i + j] = jv[i] * jv[j] *
                       (stt * gt[i] * gt[j] + std_ * (gt[i] * gd[j] + gd[i] * gt[j]) +
                        sdd * gd[i] * gd[j] + sd * hd[i][j]);
  }
  return std::isfinite(s);
}

}  // namespace colonsim::kernels
