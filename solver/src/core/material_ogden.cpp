// Ogden (1972) base model, plane-stress incompressible membrane (colonsim/material.hpp).
//
// W is a symmetric function w(x1, x2) of the eigenvalues x_a = l_a^2 of C (2x2), x3 = 1/(x1 x2).
// In C's principal frame S_a = 2 w_a and, with engineering shear, the tangent dS/dE is
// [[4 w_11, 4 w_12, 0], [4 w_12, 4 w_22, 0], [0, 0, 2 (w_1 - w_2)/(x1 - x2)]] (Holzapfel,
// "Nonlinear Solid Mechanics" 2000, §6.6 spectral form of the elasticity tensor); the divided
// difference is evaluated without cancellation, so equal eigenvalues (C = I) are exact.
#include <algorithm>
#include <cmath>

#include "colonsim/material.hpp"

namespace colonsim {

namespace {

/// (x1^g - x2^g)/(x1 - x2), x1 >= x2 > 0, without cancellation: x2^(g-1) expm1(g u)/expm1(u),
/// u = ln(x1/x2); g x2^(g-1) at u = 0.
double divided_power(double x1, double x2, double g) {
  const double u = std::log(x1 / x2);
  const double base = std::pow(x2, g - 1.0);
  return u > 0.0 ? base * std::expm1(g * u) / std::expm1(u) : base * g;
}

struct Spectral {
  double w = 0.0, w1 = 0.0, w2 = 0.0, w11 = 0.0, w22 = 0.0, w12 = 0.0, dd = 0.0;
};

/// w(x1, x2) = sum 2 mu/alpha^2 (x1^b + x2^b + x3^b - 3), b = alpha/2; w_a, w_ab and
/// dd = (w_1 - w_2)/(x1 - x2).
Spectral ogden_spectral(const Ogden& m, double x1, double x2) {
  Spectral r;
  const double x3 = 1.0 / (x1 * x2);
  for (int p = 0; p < m.n; ++p) {
    const double mu = m.mu_pa[p], a = m.alpha[p], b = 0.5 * a;
    const double x3b = std::pow(x3, b), x1b = std::pow(x1, b), x2b = std::pow(x2, b);
    const double c = mu / a;  // 2 mu/alpha^2 * b
    r.w += 2.0 * mu / (a * a) * (x1b + x2b + x3b - 3.0);
    r.w1 += c * (x1b - x3b) / x1;
    r.w2 += c * (x2b - x3b) / x2;
    r.w11 += c * ((b - 1.0) * x1b + (b + 1.0) * x3b) / (x1 * x1);
    r.w22 += c * ((b - 1.0) * x2b + (b + 1.0) * x3b) / (x2 * x2);
    r.w12 += 0.5 * mu * x3b / (x1 * x2);
    r.dd += c * (divided_power(x1, x2, b - 1.0) + x3b / (x1 * x2));
  }
  return r;
}

}  // namespace

bool membrane_response(const Ogden& m, double c11, double c22, double c12, double& w, double s[3],
                       double* tangent) {
  const double d = c11 * c22 - c12 * c12;
  if (!(d > 0.0) || !(c11 > 0.0) || !(c22 > 0.0)) return false;
  const double mean = 0.5 * (c11 + c22);
  const double r = std::hypot(0.5 * (c11 - c22), c12);
  const double x1 = mean + r;
  const double x2 = d / x1;  // = mean - r without cancellation
  // Eigenvector of x1: (cos t, sin t), t = atan2(2 c12, c11 - c22)/2.
  const double t = 0.5 * std::atan2(2.0 * c12, c11 - c22);
  const double co = std::cos(t), si = std::sin(t);
  const Spectral sp = ogden_spectral(m, x1, x2);
  w = sp.w;
  const double s1 = 2.0 * sp.w1, s2 = 2.0 * sp.w2;
  // T maps principal-frame Voigt stress (11, 22, 12) to the C frame; E' = T^T E.
  const double cc = co * co, ss = si * si, cs = co * si;
  const double tm[3][3] = {{cc, ss, -2.0 * cs}, {ss, cc, 2.0 * cs}, {cs, -cs, cc - ss}};
  for (int k = 0; k < 3; ++k) s[k] = tm[k][0] * s1 + tm[k][1] * s2;
  if (tangent != nullptr) {
    const double dp[3][3] = {{4.0 * sp.w11, 4.0 * sp.w12, 0.0},
                             {4.0 * sp.w12, 4.0 * sp.w22, 0.0},
                             {0.0, 0.0, 2.0 * sp.dd}};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) {
        double v = 0.0;
        for (int k = 0; k < 3; ++k)
          for (int l = 0; l < 3; ++l) v += tm[i][k] * dp[k][l] * tm[j][l];
        tangent[3 * i + j] = v;
      }
  }
  return std::isfinite(w);
}

namespace detail {
double ogden_energy(const Ogden& m, double l1, double l2) {
  return ogden_spectral(m, std::max(l1, l2) * std::max(l1, l2), std::min(l1, l2) * std::min(l1, l2))
      .w;
}
/// dW^/dl1 = sum (2 mu/alpha) (l1^(alpha-1) - l3^alpha / l1).
double ogden_nominal(const Ogden& m, double l1, double l2) {
  const double l3 = 1.0 / (l1 * l2);
  double p = 0.0;
  for (int k = 0; k < m.n; ++k)
    p += 2.0 * m.mu_pa[k] / m.alpha[k] *
         (std::pow(l1, m.alpha[k] - 1.0) - std::pow(l3, m.alpha[k]) / l1);
  return p;
}
}  // namespace detail

}  // namespace colonsim
