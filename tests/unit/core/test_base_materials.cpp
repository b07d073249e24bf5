// Base models Yeoh-3, Ogden-N, Gent and HGO (colonsim/material.hpp): the membrane's stress
// against finite differences of its energy, its tangent against finite differences of its
// stress, and the nominal stress of the homogeneous incompressible tests against closed forms
// written out here from their sources.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "colonsim/material.hpp"
#include "colonsim/shell.hpp"

namespace colonsim {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Constants. Ogden-3: Treloar's rubber, Ogden (1972) Table 1 in the mu/alpha form
// (mu = 0.63, 0.0012, -0.01 MPa; alpha = 1.3, 5.0, -2.0), here mu_p alpha_p / 2. HGO: the media
// of Holzapfel, Gasser & Ogden (2000) Table 1 (mu = 3.0 kPa so C10 = 1.5 kPa, k1 = 2.3632 kPa,
// k2 = 0.8393, fibre angle 29 deg). Yeoh and Gent: soft-tissue-scale sets.
const Yeoh3 kYeoh{12e3, -1.5e3, 0.8e3};
const Ogden kOgden1{1, {20e3, 0, 0}, {5.0, 0, 0}};
const Ogden kOgden2{2, {15e3, 2e3, 0}, {2.5, -3.0, 0}};
const Ogden kOgden3{
    3, {0.63e6 * 1.3 / 2, 0.0012e6 * 5.0 / 2, -0.01e6 * -2.0 / 2}, {1.3, 5.0, -2.0}};
const Gent kGent{20e3, 3.0};
const HolzapfelGasserOgden kHgo{1.5e3, 2.3632e3, 0.8393, 29.0 * kPi / 180.0};

using Response = std::function<bool(double, double, double, double&, double*, double*)>;

template <class M>
Response response_of(const M& m) {
  return [m](double c11, double c22, double c12, double& w, double* s, double* d) {
    return membrane_response(m, c11, c22, c12, w, s, d);
  };
}

struct Named {
  std::string name;
  Response r;
};
std::vector<Named> all_models() {
  return {{"yeoh", response_of(kYeoh)},     {"ogden1", response_of(kOgden1)},
          {"ogden2", response_of(kOgden2)}, {"ogden3", response_of(kOgden3)},
          {"gent", response_of(kGent)},     {"hgo", response_of(kHgo)}};
}

// C samples: general, compressed fibre direction, near-equal eigenvalues (Ogden's divided
// difference), and the reference state.
const double kC[][3] = {{1.69, 0.64, 0.1},
                        {0.85, 1.3, -0.2},
                        {1.2, 1.2 + 1e-9, 0.0},
                        {1.0, 1.0, 0.0},
                        {1.44, 0.9, 0.35}};

// HGO's fibre term has a kink at I4 = 1 (fibres carry no compression), which C = I sits on: a
// central difference straddles it, so HGO skips that state.
bool on_kink(const std::string& name, const double c[3]) {
  return name == "hgo" && c[0] == 1.0 && c[1] == 1.0 && c[2] == 0.0;
}

TEST(BaseMaterials, StressIsTwiceTheEnergyGradient) {
  for (const auto& [name, r] : all_models()) {
    for (const auto& c : kC) {
      if (on_kink(name, c)) continue;
      double w, s[3];
      ASSERT_TRUE(r(c[0], c[1], c[2], w, s, nullptr)) << name;
      const double jv[3] = {2.0, 2.0, 1.0};  // S = J dW/dc, c = (C11, C22, C12 counted once)
      for (int k = 0; k < 3; ++k) {
        const double h = 1e-6;
        double cp[3] = {c[0], c[1], c[2]}, cm[3] = {c[0], c[1], c[2]};
        cp[k] += h;
        cm[k] -= h;
        double wp, wm, sp[3], sm[3];
        r(cp[0], cp[1], cp[2], wp, sp, nullptr);
        r(cm[0], cm[1], cm[2], wm, sm, nullptr);
        const double fd = jv[k] * (wp - wm) / (2 * h);
        // Relative, with a floor of 1e-3 Pa for the round-off of W (~ 1e4-1e6 Pa) over 2h.
        const double scale = std::abs(s[0]) + std::abs(s[1]) + std::abs(s[2]) + 1e3;
        EXPECT_NEAR(s[k], fd, 1e-6 * scale) << name << " k=" << k << " c=" << c[0];
      }
    }
  }
}

TEST(BaseMaterials, TangentMatchesFiniteDifferenceOfStress) {
  for (const auto& [name, r] : all_models()) {
    for (const auto& c : kC) {
      if (on_kink(name, c)) continue;
      double w, s[3], d[9];
      ASSERT_TRUE(r(c[0], c[1], c[2], w, s, d)) << name;
      double dn = 0;
      for (double v : d) dn += v * v;
      dn = std::sqrt(dn);
      for (int q = 0; q < 3; ++q) {
        // E in Voigt form (E11, E22, 2 E12): dC11 = 2 dE11, dC12 = d(2 E12).
        const double h = 1e-6, step[3] = {2 * h, 2 * h, h};
        double cp[3] = {c[0], c[1], c[2]}, cm[3] = {c[0], c[1], c[2]};
        cp[q] += step[q];
        cm[q] -= step[q];
        double wp, wm, sp[3], sm[3];
        r(cp[0], cp[1], cp[2], wp, sp, nullptr);
        r(cm[0], cm[1], cm[2], wm, sm, nullptr);
        for (int p = 0; p < 3; ++p)
          EXPECT_NEAR(d[3 * p + q], (sp[p] - sm[p]) / (2 * h), 2e-6 * dn)
              << name << " p=" << p << " q=" << q << " c=" << c[0];
      }
    }
  }
}

TEST(BaseMaterials, SmallStrainTangentIsIncompressiblePlaneStressOfTheModulus) {
  const std::vector<std::pair<ShellMaterial, double>> cases = {
      {kYeoh, 6 * kYeoh.c10_pa},
      {kOgden3, 3 * (kOgden3.mu_pa[0] + kOgden3.mu_pa[1] + kOgden3.mu_pa[2])},
      {kGent, 3 * kGent.mu_pa}};
  for (const auto& [m, e] : cases) {
    EXPECT_NEAR(small_strain_modulus_pa(m), e, 1e-12 * e);
    EXPECT_EQ(small_strain_poisson(m), 0.5);
    const Eigen::Matrix3d D = tangent_voigt(m, Mat32::Identity());
    EXPECT_NEAR(D(0, 0), 4 * e / 3, 1e-9 * e);
    EXPECT_NEAR(D(0, 1), 2 * e / 3, 1e-9 * e);
    EXPECT_NEAR(D(2, 2), e / 3, 1e-9 * e);
  }
}

// ---- Closed forms of the nominal stress P = dW^/dl along the load (incompressible,
// sigma33 = 0). Kinematics: uniaxial l2 = l3 = l^-1/2; equibiaxial l2 = l, l3 = l^-2; pure shear
// l2 = 1, l3 = 1/l. For W(I1): P = 2 (l - l3^2/l) W1 (Holzapfel, "Nonlinear Solid Mechanics"
// 2000, §7.2), with I1 = l^2 + 2/l, 2 l^2 + l^-4, l^2 + 1 + l^-2 and l3^2/l = l^-2, l^-5, l^-3.
enum class Mode { uniaxial, equibiaxial, pure_shear };
const Mode kModes[] = {Mode::uniaxial, Mode::equibiaxial, Mode::pure_shear};

double lateral(Mode m, double l) {
  return m == Mode::uniaxial ? 1 / std::sqrt(l) : m == Mode::equibiaxial ? l : 1.0;
}
double i1_of(Mode m, double l) {
  switch (m) {
    case Mode::uniaxial:
      return l * l + 2 / l;
    case Mode::equibiaxial:
      return 2 * l * l + std::pow(l, -4);
    default:
      return l * l + 1 + 1 / (l * l);
  }
}
double factor(Mode m, double l) {  // 2 (l - l3^2 / l)
  const double k = m == Mode::uniaxial ? -2 : m == Mode::equibiaxial ? -5 : -3;
  return 2 * (l - std::pow(l, k));
}

// Yeoh (1993): W1 = C10 + 2 C20 (I1-3) + 3 C30 (I1-3)^2.
double yeoh_closed(Mode m, double l) {
  const double x = i1_of(m, l) - 3;
  return factor(m, l) * (kYeoh.c10_pa + 2 * kYeoh.c20_pa * x + 3 * kYeoh.c30_pa * x * x);
}
// Gent (1996): W1 = (mu/2) / (1 - (I1-3)/Jm).
double gent_closed(Mode m, double l) {
  const double x = i1_of(m, l) - 3;
  return factor(m, l) * 0.5 * kGent.mu_pa / (1 - x / kGent.jm);
}
// Ogden (1972), W = sum 2 mu_p/alpha_p^2 (l1^a + l2^a + l3^a - 3):
// P = sum (2 mu_p/alpha_p) (l^(a-1) - l^(-a/2-1)) uniaxial, (l^(a-1) - l^(-2a-1)) equibiaxial,
// (l^(a-1) - l^(-a-1)) pure shear (Holzapfel 2000, §7.2 and Ogden 1972 eq. 27).
double ogden_closed(const Ogden& o, Mode m, double l) {
  double p = 0;
  for (int k = 0; k < o.n; ++k) {
    const double a = o.alpha[k];
    const double e = m == Mode::uniaxial      ? -a / 2 - 1
                     : m == Mode::equibiaxial ? -2 * a - 1
                                              : -a - 1;
    p += 2 * o.mu_pa[k] / a * (std::pow(l, a - 1) - std::pow(l, e));
  }
  return p;
}
// HGO (2000), one family at theta from the load in the plane of the test: I4 = l^2 cos^2 +
// l2^2 sin^2; P = 2 C10 (l - l3^2/l) + 2 k1 (I4-1) exp(k2 (I4-1)^2) l cos^2 theta while I4 > 1.
// Uniaxial is written for theta = 0 (l2 = l^-1/2 by symmetry about the fibre) and theta = 90 deg
// (I4 = 1/l < 1: the fibres are slack, l2 = l^-1/2); equibiaxial and pure shear for any theta.
double hgo_closed(const HolzapfelGasserOgden& h, Mode m, double l) {
  const double c2 = std::pow(std::cos(h.fibre_angle_rad), 2);
  const double s2 = 1 - c2, l2 = lateral(m, l);
  const double x = l * l * c2 + l2 * l2 * s2 - 1;
  const double fibre = x > 0 ? 2 * h.k1_pa * x * std::exp(h.k2 * x * x) * l * c2 : 0.0;
  return factor(m, l) * h.c10_pa + fibre;
}

struct Closed {
  std::string name;
  BaseMaterial m;
  std::function<double(Mode, double)> p;
};
std::vector<Closed> closed_forms() {
  HolzapfelGasserOgden h0 = kHgo, h90 = kHgo;
  h0.fibre_angle_rad = 0.0;
  h90.fibre_angle_rad = 0.5 * kPi;
  return {{"yeoh", kYeoh, yeoh_closed},
          {"gent", kGent, gent_closed},
          {"ogden1", kOgden1, [](Mode m, double l) { return ogden_closed(kOgden1, m, l); }},
          {"ogden2", kOgden2, [](Mode m, double l) { return ogden_closed(kOgden2, m, l); }},
          {"ogden3", kOgden3, [](Mode m, double l) { return ogden_closed(kOgden3, m, l); }},
          {"hgo0", h0, [h0](Mode m, double l) { return hgo_closed(h0, m, l); }},
          {"hgo90", h90, [h90](Mode m, double l) { return hgo_closed(h90, m, l); }},
          {"hgo29", kHgo, [](Mode m, double l) { return hgo_closed(kHgo, m, l); }}};
}

TEST(BaseMaterials, HomogeneousTestsMatchClosedForms) {
  for (const auto& c : closed_forms()) {
    for (Mode mode : kModes) {
      if (c.name == "hgo29" && mode == Mode::uniaxial) continue;  // l2 is not l^-1/2 there
      for (double l : {0.8, 0.95, 1.05, 1.2, 1.45, 1.6}) {
        const double l2 = lateral(mode, l);
        const double want = c.p(mode, l);
        const double tol = 1e-10 * (std::abs(want) + 1.0);
        // The principal-stretch form the calibration uses.
        EXPECT_NEAR(principal_nominal_stress(c.m, l, l2), want, tol) << c.name << " l=" << l;
        // The membrane at C = diag(l^2, l2^2): P11 = l S11 (plane stress sigma33 = 0 built in).
        double w, s[3];
        std::visit(
            [&](const auto& mm) { membrane_response(mm, l * l, l2 * l2, 0.0, w, s, nullptr); },
            c.m);
        EXPECT_NEAR(l * s[0], want, 1e-9 * (std::abs(want) + 1.0)) << c.name << " l=" << l;
        // Its energy is the principal one, and P its derivative.
        EXPECT_NEAR(w, principal_energy(c.m, l, l2), 1e-9 * (std::abs(w) + 1.0)) << c.name;
      }
    }
  }
}

TEST(BaseMaterials, PrincipalStressIsTheEnergyDerivative) {
  for (const auto& c : closed_forms()) {
    for (double l1 : {0.9, 1.1, 1.4})
      for (double l2 : {0.85, 1.0, 1.25}) {
        const double h = 1e-6;
        const double fd =
            (principal_energy(c.m, l1 + h, l2) - principal_energy(c.m, l1 - h, l2)) / (2 * h);
        const double p = principal_nominal_stress(c.m, l1, l2);
        EXPECT_NEAR(p, fd, 1e-6 * (std::abs(p) + 1.0)) << c.name << " " << l1 << " " << l2;
      }
  }
}

TEST(BaseMaterials, GentRefusesStatesBeyondItsLimit) {
  const double l = 2.2;  // uniaxial I1 - 3 = l^2 + 2/l - 3 = 2.749 < Jm = 3
  double w, s[3];
  EXPECT_TRUE(membrane_response(kGent, l * l, 1 / l, 0, w, s, nullptr));
  const double l_over = 2.3;  // I1 - 3 = 3.16 > 3
  EXPECT_FALSE(membrane_response(kGent, l_over * l_over, 1 / l_over, 0, w, s, nullptr));
  EXPECT_TRUE(std::isnan(principal_nominal_stress(kGent, l_over, 1 / std::sqrt(l_over))));
}

TEST(BaseMaterials, HgoFibresCarryNoCompression) {
  // Equibiaxial compression: I4 < 1, the response is the neo-Hookean matrix alone.
  HolzapfelGasserOgden nh = kHgo;
  nh.k1_pa = 0.0;
  double w, s[3], wn, sn[3];
  membrane_response(kHgo, 0.81, 0.81, 0.0, w, s, nullptr);
  membrane_response(nh, 0.81, 0.81, 0.0, wn, sn, nullptr);
  for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(s[k], sn[k]);
  EXPECT_DOUBLE_EQ(w, wn);
}

// The shell takes Yeoh, Ogden and Gent through its membrane kernel: nodal forces of every element
// are minus the gradient of its energy, and a homogeneous uniaxial stretch of a plate gives the
// material's energy times the volume.
TEST(BaseMaterials, ShellMembraneForcesAreTheEnergyGradient) {
  for (const ShellMaterial& mat :
       {ShellMaterial{kYeoh}, ShellMaterial{kOgden3}, ShellMaterial{kGent}}) {
    TriMesh mesh = make_plate_mesh(0.02, 0.01, 3, 2, PlatePattern::kColumns);
    Model model;
    ShellParams p;
    p.material = mat;
    p.bending_scale = 0.0;
    auto shell = ShellBody::add_to(model, mesh, p);
    ASSERT_TRUE(shell.ok());
    const auto& sb = *shell.value();
    std::vector<Vec3> x = model.nodes.x0;
    const double l = 1.3;
    for (auto& v : x) v = Vec3(l * v.x(), v.y() / std::sqrt(l), v.z());
    double w = 0.0;
    for (std::size_t e = 0; e < sb.num_elements(); ++e) w += sb.element_energy(e, x);
    double we, s[3];
    std::visit([&](const auto& m) { membrane_response(m, l * l, 1 / l, 0, we, s, nullptr); }, mat);
    EXPECT_NEAR(w, we * 0.02 * 0.01 * p.thickness_m, 1e-9 * std::abs(w));
    for (std::size_t i = 0; i < x.size(); ++i)
      x[i] += 2e-4 * Vec3(std::sin(1.7 * i), std::cos(2.3 * i), 0.5 * std::sin(0.7 * i));
    const double h = 1e-8;
    for (std::size_t e = 0; e < sb.num_elements(); ++e) {
      Vec3 f[3];
      sb.element_forces(e, x, f);
      double fmax = 0;
      for (auto& v : f) fmax = std::max(fmax, v.norm());
      for (int a = 0; a < 3; ++a)
        for (int d = 0; d < 3; ++d) {
          auto xp = x, xm = x;
          xp[sb.elements()[e].n[a]][d] += h;
          xm[sb.elements()[e].n[a]][d] -= h;
          const double fd = -(sb.element_energy(e, xp) - sb.element_energy(e, xm)) / (2 * h);
          EXPECT_NEAR(f[a][d], fd, 1e-5 * fmax) << "element " << e;
        }
    }
  }
}

}  // namespace
}  // namespace colonsim
