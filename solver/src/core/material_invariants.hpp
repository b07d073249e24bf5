#pragma once
// Private to solver/src/core: the plane-stress incompressible membrane's invariants as functions
// of c = (C11, C22, C12 once) (colonsim/material.hpp), for the invariant-based base models.
#include <cmath>

#include "colonsim/material.hpp"

namespace colonsim::detail {
/// Principal-stretch energy W^(l1, l2) and nominal stress dW^/dl1 of each base model
/// (material_yeoh.cpp, material_ogden.cpp, material_gent.cpp, material_hgo.cpp).
double yeoh_energy(const Yeoh3& m, double l1, double l2);
double yeoh_nominal(const Yeoh3& m, double l1, double l2);
double ogden_energy(const Ogden& m, double l1, double l2);
double ogden_nominal(const Ogden& m, double l1, double l2);
double gent_energy(const Gent& m, double l1, double l2);
double gent_nominal(const Gent& m, double l1, double l2);
double hgo_energy(const HolzapfelGasserOgden& m, double l1, double l2);
double hgo_nominal(const HolzapfelGasserOgden& m, double l1, double l2);
}  // namespace colonsim::detail

namespace colonsim::invariants {

/// S = J grad W, D = J H J with J = diag(2, 2, 1) (E11 = (C11-1)/2, 2E12 = C12).
constexpr double kJv[3] = {2.0, 2.0, 1.0};

/// I1 = tr C + 1/det C of the plane-stress membrane (C33 = 1/det C), its gradient g and Hessian h
/// over c. false if det C <= 0.
inline bool i1_of(double c11, double c22, double c12, double& i1, double g[3], double h[3][3]) {
  const double d = c11 * c22 - c12 * c12;
  if (!(d > 0.0)) return false;
  const double id = 1.0 / d, id2 = id * id, id3 = id2 * id;
  i1 = c11 + c22 + id;
  const double gd[3] = {c22, c11, -2.0 * c12};                            // grad det C
  const double gt[3] = {1.0, 1.0, 0.0};                                   // grad tr C
  static constexpr double hd[3][3] = {{0, 1, 0}, {1, 0, 0}, {0, 0, -2}};  // Hessian of det C
  for (int k = 0; k < 3; ++k) g[k] = gt[k] - gd[k] * id2;
  for (int p = 0; p < 3; ++p)
    for (int q = 0; q < 3; ++q) h[p][q] = 2.0 * gd[p] * gd[q] * id3 - hd[p][q] * id2;
  return true;
}

/// Adds a term f(x) of an invariant x with gradient g and Hessian h (null: zero) over c:
/// w += f, s += J f' g, D += J (f'' g g^T + f' h) J.
inline void add_term(double f, double f1, double f2, const double g[3], const double (*h)[3],
                     double& w, double s[3], double* d) {
  w += f;
  for (int k = 0; k < 3; ++k) s[k] += kJv[k] * f1 * g[k];
  if (d == nullptr) return;
  for (int p = 0; p < 3; ++p)
    for (int q = 0; q < 3; ++q)
      d[3 * p + q] += kJv[p] * kJv[q] * (f2 * g[p] * g[q] + (h != nullptr ? f1 * h[p][q] : 0.0));
}

/// Zeroes the outputs.
inline void clear(double& w, double s[3], double* d) {
  w = 0.0;
  for (int k = 0; k < 3; ++k) s[k] = 0.0;
  if (d != nullptr)
    for (int k = 0; k < 9; ++k) d[k] = 0.0;
}

/// dI1/dl1 of the principal-stretch form, l3 = 1/(l1 l2): 2 (l1 - l3^2 / l1).
inline double di1_dl1(double l1, double l2) {
  const double l3 = 1.0 / (l1 * l2);
  return 2.0 * (l1 - l3 * l3 / l1);
}
inline double i1_principal(double l1, double l2) {
  const double l3 = 1.0 / (l1 * l2);
  return l1 * l1 + l2 * l2 + l3 * l3;
}

}  // namespace colonsim::invariants
