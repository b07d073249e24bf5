#pragma once
// Inline membrane responses (material.hpp membrane_response), shared by material.cpp and the
// element loops of shell.cpp so that the compiler can inline them there. Private to solver/.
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

}  // namespace colonsim::kernels
