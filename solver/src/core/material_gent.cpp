// Gent (1996) base model, plane-stress incompressible membrane (colonsim/material.hpp).
#include <cmath>
#include <limits>

#include "colonsim/material.hpp"
#include "core/material_invariants.hpp"

namespace colonsim {

namespace {
/// f(x) = -(mu Jm/2) ln(1 - x/Jm) of x = I1 - 3: f' = (mu/2)/(1 - x/Jm),
/// f'' = (mu/(2 Jm))/(1 - x/Jm)^2. false at or beyond the limit x >= Jm.
bool gent_f(const Gent& m, double x, double& f, double& f1, double& f2) {
  if (!(x < m.jm) || !(m.jm > 0.0)) return false;
  const double a = 1.0 - x / m.jm;
  f = -0.5 * m.mu_pa * m.jm * std::log1p(-x / m.jm);
  f1 = 0.5 * m.mu_pa / a;
  f2 = 0.5 * m.mu_pa / (m.jm * a * a);
  return true;
}
}  // namespace

bool membrane_response(const Gent& m, double c11, double c22, double c12, double& w, double s[3],
                       double* tangent) {
  double i1, g[3], h[3][3];
  invariants::clear(w, s, tangent);
  if (!invariants::i1_of(c11, c22, c12, i1, g, h)) return false;
  double f, f1, f2;
  if (!gent_f(m, i1 - 3.0, f, f1, f2)) {
    w = std::numeric_limits<double>::infinity();
    return false;
  }
  invariants::add_term(f, f1, f2, g, h, w, s, tangent);
  return true;
}

namespace detail {
double gent_energy(const Gent& m, double l1, double l2) {
  double f, f1, f2;
  return gent_f(m, invariants::i1_principal(l1, l2) - 3.0, f, f1, f2) ? f : std::nan("");
}
double gent_nominal(const Gent& m, double l1, double l2) {
  double f, f1, f2;
  return gent_f(m, invariants::i1_principal(l1, l2) - 3.0, f, f1, f2)
             ? f1 * invariants::di1_dl1(l1, l2)
             : std::nan("");
}
}  // namespace detail

}  // namespace colonsim
