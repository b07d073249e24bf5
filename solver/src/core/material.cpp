#include "colonsim/material.hpp"

#include "core/material_invariants.hpp"
#include "core/material_kernels.hpp"

#include <cmath>
#include <limits>

namespace colonsim {

Result<MooneyRivlin3> mooney_rivlin_set(const std::string& name) {
  if (name == "he2019") return MooneyRivlin3{652.01, 42.8e3, 219.1e3};
  if (name == "he2019-initial") return MooneyRivlin3{0.03e6, 0.03e6, 1.25e6};
  return Error{"invalid_model", "unknown Mooney-Rivlin material set '" + name + "'"};
}

namespace {
struct SmallStrainModulus {
  double operator()(const MooneyRivlin3& m) const { return 6.0 * (m.c10_pa + m.c01_pa); }
  double operator()(const SaintVenantKirchhoff& m) const { return m.youngs_pa; }
  double operator()(const Yeoh3& m) const { return 6.0 * m.c10_pa; }
  double operator()(const Ogden& m) const {
    double mu = 0.0;
    for (int p = 0; p < m.n; ++p) mu += m.mu_pa[p];
    return 3.0 * mu;
  }
  double operator()(const Gent& m) const { return 3.0 * m.mu_pa; }
  double operator()(const HolzapfelGasserOgden& m) const { return 6.0 * m.c10_pa; }
};
}  // namespace

double small_strain_modulus_pa(const ShellMaterial& m) {
  return std::visit(SmallStrainModulus{}, m);
}

double base_small_strain_modulus_pa(const BaseMaterial& m) {
  return std::visit(SmallStrainModulus{}, m);
}

double small_strain_poisson(const ShellMaterial& m) {
  if (const auto* sv = std::get_if<SaintVenantKirchhoff>(&m)) return sv->poisson;
  return 0.5;  // the incompressible models
}

double principal_energy(const BaseMaterial& m, double l1, double l2) {
  struct V {
    double l1, l2;
    double operator()(const MooneyRivlin3& mr) const {
      const double l3 = 1.0 / (l1 * l2);
      const double i1 = l1 * l1 + l2 * l2 + l3 * l3;
      const double i2 = 1.0 / (l1 * l1) + 1.0 / (l2 * l2) + 1.0 / (l3 * l3);
      return mr.c10_pa * (i1 - 3.0) + mr.c01_pa * (i2 - 3.0) + mr.c11_pa * (i1 - 3.0) * (i2 - 3.0);
    }
    double operator()(const Yeoh3& y) const { return detail::yeoh_energy(y, l1, l2); }
    double operator()(const Ogden& o) const { return detail::ogden_energy(o, l1, l2); }
    double operator()(const Gent& g) const { return detail::gent_energy(g, l1, l2); }
    double operator()(const HolzapfelGasserOgden& h) const { return detail::hgo_energy(h, l1, l2); }
  };
  return std::visit(V{l1, l2}, m);
}

double principal_nominal_stress(const BaseMaterial& m, double l1, double l2) {
  struct V {
    double l1, l2;
    double operator()(const MooneyRivlin3& mr) const {
      return mr3_membrane_cauchy_pa(mr, l1, l2)(0) / l1;  // sigma1 = l1 P1
    }
    double operator()(const Yeoh3& y) const { return detail::yeoh_nominal(y, l1, l2); }
    double operator()(const Ogden& o) const { return detail::ogden_nominal(o, l1, l2); }
    double operator()(const Gent& g) const { return detail::gent_nominal(g, l1, l2); }
    double operator()(const HolzapfelGasserOgden& h) const {
      return detail::hgo_nominal(h, l1, l2);
    }
  };
  return std::visit(V{l1, l2}, m);
}

bool membrane_response(const MooneyRivlin3& m, double c11, double c22, double c12, double& w,
                       double s[3], double* tangent) {
  return kernels::response(m, c11, c22, c12, w, s, tangent);
}

bool membrane_response(const SaintVenantKirchhoff& m, double c11, double c22, double c12, double& w,
                       double s[3], double* tangent) {
  return kernels::response(m, c11, c22, c12, w, s, tangent);
}

bool mr3_bending_ratio(const MooneyRivlin3& m, double c11, double c22, double c12, double& s,
                       double g[3], double* hessian) {
  return kernels::bending_ratio(m, c11, c22, c12, s, g, hessian);
}

// c_1111 = 4 x^2 d2W/dx^2 at (x, y) = (l1^2, l2^2), W = C10 a + C01 b + C11 a b with
// a = x + y + 1/(x y) - 3, b = 1/x + 1/y + x y - 3:
// 8 (W1/(x y) + W2/x + C11 (x^2 y + 1/(x^2 y) - 2)).
double mr3_spatial_tangent_pa(const MooneyRivlin3& m, double l1, double l2) {
  const double x = l1 * l1, y = l2 * l2;
  const double a = x + y + 1.0 / (x * y) - 3.0, b = 1.0 / x + 1.0 / y + x * y - 3.0;
  const double w1 = m.c10_pa + m.c11_pa * b, w2 = m.c01_pa + m.c11_pa * a;
  return 8.0 * (w1 / (x * y) + w2 / x + m.c11_pa * (x * x * y + 1.0 / (x * x * y) - 2.0));
}

namespace {
struct Resp {
  bool ok;
  double w;
  double s[3];
  double d[9];
};
Resp respond(const ShellMaterial& m, const Mat32& F, bool tangent) {
  const Eigen::Matrix2d c = F.transpose() * F;
  Resp r{};
  r.ok = std::visit(
      [&](const auto& mat) {
        return membrane_response(mat, c(0, 0), c(1, 1), c(0, 1), r.w, r.s, tangent ? r.d : nullptr);
      },
      m);
  if (!r.ok) r.w = std::numeric_limits<double>::infinity();
  return r;
}
}  // namespace

double energy(const ShellMaterial& m, const Mat32& F) {
  return respond(m, F, false).w;
}

Eigen::Matrix2d second_pk_stress(const ShellMaterial& m, const Mat32& F) {
  const Resp r = respond(m, F, false);
  Eigen::Matrix2d s;
  s << r.s[0], r.s[2], r.s[2], r.s[1];
  return s;
}

Mat32 first_pk_stress(const ShellMaterial& m, const Mat32& F) {
  return F * second_pk_stress(m, F);
}

Eigen::Matrix3d tangent_voigt(const ShellMaterial& m, const Mat32& F) {
  const Resp r = respond(m, F, true);
  return Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r.d);
}

namespace {
void mr3_derivs(const MooneyRivlin3& m, double i1, double i2, double& w1, double& w2) {
  w1 = m.c10_pa + m.c11_pa * (i2 - 3.0);
  w2 = m.c01_pa + m.c11_pa * (i1 - 3.0);
}
}  // namespace

double mr3_uniaxial_nominal_stress_pa(const MooneyRivlin3& m, double l) {
  double w1, w2;
  mr3_derivs(m, l * l + 2.0 / l, 2.0 * l + 1.0 / (l * l), w1, w2);
  return 2.0 * (l - 1.0 / (l * l)) * (w1 + w2 / l);
}

double mr3_equibiaxial_nominal_stress_pa(const MooneyRivlin3& m, double l) {
  double w1, w2;
  mr3_derivs(m, 2.0 * l * l + std::pow(l, -4), std::pow(l, 4) + 2.0 / (l * l), w1, w2);
  return 2.0 * (l - std::pow(l, -5)) * (w1 + l * l * w2);
}

// sigma_i = l_i dW/dl_i - l3 dW/dl3 (incompressible, sigma3 = 0), with
// dI1/dl_i = 2 l_i, dI2/dl_i = 2 l_i (l_j^2 + l_k^2).
Eigen::Vector2d mr3_membrane_cauchy_pa(const MooneyRivlin3& m, double l1, double l2) {
  const double l3 = 1.0 / (l1 * l2);
  const double a = l1 * l1, b = l2 * l2, c = l3 * l3;
  double w1, w2;
  mr3_derivs(m, a + b + c, a * b + b * c + c * a, w1, w2);
  auto t = [&](double li2, double lj2, double lk2) { return 2.0 * li2 * (w1 + w2 * (lj2 + lk2)); };
  const double t3 = t(c, a, b);
  return {t(a, b, c) - t3, t(b, a, c) - t3};
}

}  // namespace colonsim
