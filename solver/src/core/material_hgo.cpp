// Holzapfel-Gasser-Ogden (2000) base model with one fibre family, plane-stress incompressible
// membrane (colonsim/material.hpp).
#include <cmath>

#include "colonsim/material.hpp"
#include "core/material_invariants.hpp"

namespace colonsim {

namespace {
/// Fibre term f(x) = k1/(2 k2) [exp(k2 x^2) - 1] of x = I4 - 1 > 0 (0 otherwise: the fibres
/// carry no compression), f' = k1 x e^{k2 x^2}, f'' = k1 (1 + 2 k2 x^2) e^{k2 x^2}; the limit
/// k1 x^2/2 as k2 -> 0.
void fibre_f(const HolzapfelGasserOgden& m, double x, double& f, double& f1, double& f2) {
  if (!(x > 0.0)) {
    f = f1 = f2 = 0.0;
    return;
  }
  const double e = std::exp(m.k2 * x * x);
  f = std::abs(m.k2) < 1e-12 ? 0.5 * m.k1_pa * x * x
                             : m.k1_pa / (2.0 * m.k2) * std::expm1(m.k2 * x * x);
  f1 = m.k1_pa * x * e;
  f2 = m.k1_pa * (1.0 + 2.0 * m.k2 * x * x) * e;
}
}  // namespace

bool membrane_response(const HolzapfelGasserOgden& m, double c11, double c22, double c12, double& w,
                       double s[3], double* tangent) {
  double i1, g[3], h[3][3];
  invariants::clear(w, s, tangent);
  if (!invariants::i1_of(c11, c22, c12, i1, g, h)) return false;
  invariants::add_term(m.c10_pa * (i1 - 3.0), m.c10_pa, 0.0, g, h, w, s, tangent);
  const double a1 = std::cos(m.fibre_angle_rad), a2 = std::sin(m.fibre_angle_rad);
  const double g4[3] = {a1 * a1, a2 * a2, 2.0 * a1 * a2};  // I4 = a.C.a is linear in c
  const double i4 = g4[0] * c11 + g4[1] * c22 + g4[2] * c12;
  double f, f1, f2;
  fibre_f(m, i4 - 1.0, f, f1, f2);
  invariants::add_term(f, f1, f2, g4, nullptr, w, s, tangent);
  return std::isfinite(w);
}

namespace detail {
/// I4 = l1^2 cos^2 theta + l2^2 sin^2 theta in principal stretches along the material's axes.
double hgo_energy(const HolzapfelGasserOgden& m, double l1, double l2) {
  const double c = std::cos(m.fibre_angle_rad), s = std::sin(m.fibre_angle_rad);
  double f, f1, f2;
  fibre_f(m, l1 * l1 * c * c + l2 * l2 * s * s - 1.0, f, f1, f2);
  return m.c10_pa * (invariants::i1_principal(l1, l2) - 3.0) + f;
}
double hgo_nominal(const HolzapfelGasserOgden& m, double l1, double l2) {
  const double c = std::cos(m.fibre_angle_rad), s = std::sin(m.fibre_angle_rad);
  double f, f1, f2;
  fibre_f(m, l1 * l1 * c * c + l2 * l2 * s * s - 1.0, f, f1, f2);
  return m.c10_pa * invariants::di1_dl1(l1, l2) + f1 * 2.0 * l1 * c * c;
}
}  // namespace detail

}  // namespace colonsim
