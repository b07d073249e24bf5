// Materials: stress against finite differences of energy, tangent against finite differences
// of stress, closed forms against docs/solver.md, "Reference problems", and docs/reproduction.md,
// The scenario, tissue.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "colonsim/material.hpp"

namespace colonsim {
namespace {

Mat32 sample_f(int k) {
  Mat32 f;
  switch (k) {
    case 0:
      f << 1.3, 0.1, -0.05, 0.8, 0.2, -0.1;
      break;
    case 1:
      f << 0.9, 0.3, 0.1, 1.1, -0.3, 0.2;
      break;
    default:
      f << 1.6, 0.0, 0.0, 0.79, 0.0, 0.0;
      break;
  }
  return f;
}

std::vector<ShellMaterial> materials() {
  return {MooneyRivlin3{652.01, 42.8e3, 219.1e3}, MooneyRivlin3{0.03e6, 0.03e6, 1.25e6},
          SaintVenantKirchhoff{1e6, 0.3}};
}

TEST(ShellMaterial, FirstPiolaStressMatchesFiniteDifferenceOfEnergy) {
  for (const auto& m : materials()) {
    for (int k = 0; k < 3; ++k) {
      const Mat32 F = sample_f(k);
      const Mat32 P = first_pk_stress(m, F);
      const double h = 1e-6;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 2; ++j) {
          Mat32 fp = F, fm = F;
          fp(i, j) += h;
          fm(i, j) -= h;
          const double fd = (energy(m, fp) - energy(m, fm)) / (2 * h);
          EXPECT_NEAR(P(i, j), fd, 1e-6 * P.norm()) << "k=" << k << " i=" << i << " j=" << j;
        }
    }
  }
}

TEST(ShellMaterial, TangentMatchesFiniteDifferenceOfStress) {
  for (const auto& m : materials()) {
    for (int k = 0; k < 3; ++k) {
      const Mat32 F = sample_f(k);
      const Eigen::Matrix2d C = F.transpose() * F;
      const Eigen::Matrix3d D = tangent_voigt(m, F);
      // Perturb E in Voigt form (E11, E22, 2 E12) through C = I + 2E.
      for (int q = 0; q < 3; ++q) {
        const double h = 1e-6;
        auto s_at = [&](double sign) {
          Eigen::Matrix2d c = C;
          if (q == 0) c(0, 0) += 2 * sign * h;
          if (q == 1) c(1, 1) += 2 * sign * h;
          if (q == 2) {
            c(0, 1) += sign * h;
            c(1, 0) += sign * h;
          }
          double w, s[3];
          std::visit(
              [&](const auto& mm) {
                membrane_response(mm, c(0, 0), c(1, 1), c(0, 1), w, s, nullptr);
              },
              m);
          return Eigen::Vector3d(s[0], s[1], s[2]);
        };
        const Eigen::Vector3d fd = (s_at(1) - s_at(-1)) / (2 * h);
        for (int p = 0; p < 3; ++p) EXPECT_NEAR(D(p, q), fd(p), 1e-6 * D.norm()) << k << p << q;
      }
    }
  }
}

TEST(MooneyRivlin3, SmallStrainTangentIsIncompressiblePlaneStress) {
  const MooneyRivlin3 m{652.01, 42.8e3, 219.1e3};
  const double e = 6 * (m.c10_pa + m.c01_pa);
  const Eigen::Matrix3d D = tangent_voigt(m, Mat32::Identity());
  EXPECT_NEAR(D(0, 0), 4 * e / 3, 1e-9 * e);
  EXPECT_NEAR(D(0, 1), 2 * e / 3, 1e-9 * e);
  EXPECT_NEAR(D(2, 2), e / 3, 1e-9 * e);
  EXPECT_NEAR(second_pk_stress(m, Mat32::Identity()).norm(), 0.0, 1e-9 * e);
}

TEST(MooneyRivlin3, UniaxialClosedFormMatchesBenchmarkForces) {
  // docs/solver.md, Reference problems, "Uniaxial strip": 30 x 10 x 2 mm strip,
  // force = P * (10 mm * 2 mm).
  const MooneyRivlin3 m = mooney_rivlin_set("he2019").value();
  const double a0 = 10e-3 * 2e-3;
  EXPECT_NEAR(mr3_uniaxial_nominal_stress_pa(m, 1.2) * a0, 1.546737, 1e-5);
  EXPECT_NEAR(mr3_uniaxial_nominal_stress_pa(m, 1.4) * a0, 5.694715, 1e-5);
  EXPECT_NEAR(mr3_uniaxial_nominal_stress_pa(m, 1.6) * a0, 12.95131, 1e-4);
}

TEST(MooneyRivlin3, UniaxialTangentMatchesScenarioCheck) {
  // docs/reproduction.md, The scenario, tissue (He, Bai & Zhou 2019): dP/dlambda = 0.352 MPa
  // at 10 % strain, 2.19 MPa at 60 % strain.
  const MooneyRivlin3 m = mooney_rivlin_set("he2019").value();
  auto dp = [&](double l) {
    return (mr3_uniaxial_nominal_stress_pa(m, l + 1e-6) -
            mr3_uniaxial_nominal_stress_pa(m, l - 1e-6)) /
           2e-6;
  };
  EXPECT_NEAR(dp(1.1) / 1e6, 0.352, 0.0015);
  EXPECT_NEAR(dp(1.6) / 1e6, 2.19, 0.01);
}

TEST(MooneyRivlin3, PlaneStressMembraneReproducesUniaxialAndEquibiaxialClosedForms) {
  const MooneyRivlin3 m = mooney_rivlin_set("he2019").value();
  for (double l : {1.1, 1.3, 1.6}) {
    Mat32 F = Mat32::Zero();
    F(0, 0) = l;
    F(1, 1) = 1 / std::sqrt(l);
    const Mat32 P = first_pk_stress(m, F);
    EXPECT_NEAR(P(0, 0), mr3_uniaxial_nominal_stress_pa(m, l), 1e-9 * P(0, 0));
    EXPECT_NEAR(P(1, 1), 0.0, 1e-9 * P(0, 0));
    F(1, 1) = l;
    const Mat32 Pb = first_pk_stress(m, F);
    EXPECT_NEAR(Pb(0, 0), mr3_equibiaxial_nominal_stress_pa(m, l), 1e-9 * Pb(0, 0));
    const Eigen::Vector2d sig = mr3_membrane_cauchy_pa(m, l, l);
    EXPECT_NEAR(sig(0), Pb(0, 0) * l, 1e-9 * sig(0));
  }
}

TEST(MooneyRivlin3, BendingRatioDerivativesMatchFiniteDifferences) {
  // mr3_bending_ratio: g = ds/dE against central differences of s, the Hessian against central
  // differences of g, with E in Voigt form (E11, E22, 2 E12) through C = I + 2E.
  for (const MooneyRivlin3& m :
       {MooneyRivlin3{652.01, 42.8e3, 219.1e3}, MooneyRivlin3{0.03e6, 0.03e6, 1.25e6}}) {
    for (int k = 0; k < 3; ++k) {
      const Mat32 F = sample_f(k);
      const Eigen::Matrix2d C = F.transpose() * F;
      double s = 0, g[3], hs[9];
      ASSERT_TRUE(mr3_bending_ratio(m, C(0, 0), C(1, 1), C(0, 1), s, g, hs));
      const double h = 1e-6;
      for (int q = 0; q < 3; ++q) {
        auto at = [&](double sign, double gq[3]) {
          double c[3] = {C(0, 0), C(1, 1), C(0, 1)};
          c[q] += sign * (q < 2 ? 2.0 * h : h);
          double v = 0;
          EXPECT_TRUE(mr3_bending_ratio(m, c[0], c[1], c[2], v, gq, nullptr));
          return v;
        };
        double gp[3], gm[3];
        const double sp = at(1.0, gp), sm = at(-1.0, gm);
        const double gn = std::abs(g[0]) + std::abs(g[1]) + std::abs(g[2]);
        EXPECT_NEAR(g[q], (sp - sm) / (2 * h), 1e-7 * gn) << "k=" << k << " q=" << q;
        double hn = 0;
        for (double v : hs) hn = std::max(hn, std::abs(v));
        for (int p = 0; p < 3; ++p)
          EXPECT_NEAR(hs[3 * p + q], (gp[p] - gm[p]) / (2 * h), 1e-7 * hn)
              << "k=" << k << " p=" << p << " q=" << q;
      }
    }
  }
}

TEST(MooneyRivlin3, BendingRatioIsThicknessCubedTimesTheMeanSpatialTangent) {
  // s = lambda3^3 (c(l1, l2) + c(l2, l1)) / 2 / (8 (C10 + C01)); c = mr3_spatial_tangent_pa, itself
  // against lambda1^2 d2W^/dl1^2 - lambda1 dW^/dl1 by central differences of energy() at
  // F = diag(l1, l2). Principal axes rotated by 0.4 rad in the reference frame: s is invariant.
  const MooneyRivlin3 m{652.01, 42.8e3, 219.1e3};
  double s0 = 0, g0[3];
  ASSERT_TRUE(mr3_bending_ratio(m, 1.0, 1.0, 0.0, s0, g0, nullptr));
  EXPECT_NEAR(s0, 1.0, 1e-14);
  EXPECT_NEAR(mr3_spatial_tangent_pa(m, 1.0, 1.0), 8.0 * (m.c10_pa + m.c01_pa), 1e-9);
  const std::pair<double, double> cases[] = {{1.3, 1.3}, {1.3, 1.0}, {1.2, 0.9}, {0.8, 1.1}};
  for (const auto& [l1, l2] : cases) {
    auto w_hat = [&](double a) {
      Mat32 F = Mat32::Zero();
      F(0, 0) = a;
      F(1, 1) = l2;
      return energy(m, F);
    };
    const double h = 1e-4;
    const double w1 = (w_hat(l1 + h) - w_hat(l1 - h)) / (2 * h);
    const double w11 = (w_hat(l1 + h) - 2 * w_hat(l1) + w_hat(l1 - h)) / (h * h);
    const double c1 = mr3_spatial_tangent_pa(m, l1, l2);
    EXPECT_NEAR(c1, l1 * l1 * w11 - l1 * w1, 1e-6 * c1) << l1 << " " << l2;
    const double l3 = 1.0 / (l1 * l2);
    const double expect = l3 * l3 * l3 * 0.5 * (c1 + mr3_spatial_tangent_pa(m, l2, l1)) /
                          (8.0 * (m.c10_pa + m.c01_pa));
    const double ca = std::cos(0.4), sa = std::sin(0.4);
    Eigen::Matrix2d R, Lm;
    R << ca, -sa, sa, ca;
    Lm << l1 * l1, 0, 0, l2 * l2;
    const Eigen::Matrix2d C = R * Lm * R.transpose();
    double s = 0, g[3];
    ASSERT_TRUE(mr3_bending_ratio(m, C(0, 0), C(1, 1), C(0, 1), s, g, nullptr));
    EXPECT_NEAR(s, expect, 1e-12 * expect) << l1 << " " << l2;
  }
}

TEST(ShellMaterial, InvertedStateIsReported) {
  double w, s[3];
  EXPECT_FALSE(membrane_response(MooneyRivlin3{}, 1.0, 1.0, 1.0, w, s, nullptr));
  EXPECT_FALSE(mooney_rivlin_set("nope").ok());
}

}  // namespace
}  // namespace colonsim
