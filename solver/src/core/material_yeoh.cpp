// Yeoh (1993) base model, plane-stress incompressible membrane (colonsim/material.hpp).
#include "colonsim/material.hpp"
#include "core/material_invariants.hpp"

namespace colonsim {

namespace {
/// f(x) = C10 x + C20 x^2 + C30 x^3 of x = I1 - 3 and its derivatives.
void yeoh_f(const Yeoh3& m, double x, double& f, double& f1, double& f2) {
  f = x * (m.c10_pa + x * (m.c20_pa + x * m.c30_pa));
  f1 = m.c10_pa + x * (2.0 * m.c20_pa + 3.0 * x * m.c30_pa);
  f2 = 2.0 * m.c20_pa + 6.0 * x * m.c30_pa;
}
}  // namespace

bool membrane_response(const Yeoh3& m, double c11, double c22, double c12, double& w, double s[3],
                       double* tangent) {
  double i1, g[3], h[3][3];
  invariants::clear(w, s, tangent);
  if (!invariants::i1_of(c11, c22, c12, i1, g, h)) return false;
  double f, f1, f2;
  yeoh_f(m, i1 - 3.0, f, f1, f2);
  invariants::add_term(f, f1, f2, g, h, w, s, tangent);
  return true;
}

namespace detail {
double yeoh_energy(const Yeoh3& m, double l1, double l2) {
  double f, f1, f2;
  yeoh_f(m, invariants::i1_principal(l1, l2) - 3.0, f, f1, f2);
  return f;
}
double yeoh_nominal(const Yeoh3& m, double l1, double l2) {
  double f, f1, f2;
  yeoh_f(m, invariants::i1_principal(l1, l2) - 3.0, f, f1, f2);
  return f1 * invariants::di1_dl1(l1, l2);
}
}  // namespace detail

}  // namespace colonsim
