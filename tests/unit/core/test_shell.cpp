// Shell element: internal forces against finite differences of the element energy; assembled
// nodal forces against the element kernels; stable-step bound against the true spectrum.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "colonsim/integrator.hpp"
#include "colonsim/shell.hpp"
#include "core/small_angle.hpp"

namespace colonsim {
namespace {

std::vector<Vec3> perturbed(const std::vector<Vec3>& x0, double scale) {
  std::vector<Vec3> x = x0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double a = static_cast<double>(i);
    x[i] += scale * Vec3(0.13 * std::sin(1.7 * a) + 0.05, 0.11 * std::cos(2.3 * a),
                         0.09 * std::sin(0.7 * a + 1.0));
    x[i].x() *= 1.2;
  }
  return x;
}

/// The plate's reference mesh mapped to a pre-stretched, bent state: equibiaxial stretch lambda
/// about the plate centre, then wrapped onto a cylinder of radius r (axis along y, through
/// (0, 0, r)); the mid-surface stretch is lambda along the arc and along y, the curvature 1/r.
std::vector<Vec3> stretched_cylinder(const std::vector<Vec3>& x0, double lx, double ly,
                                     double lambda, double r) {
  std::vector<Vec3> x(x0.size());
  for (std::size_t i = 0; i < x0.size(); ++i) {
    const double u = lambda * (x0[i].x() - 0.5 * lx), v = lambda * (x0[i].y() - 0.5 * ly);
    x[i] = Vec3(r * std::sin(u / r), v, r * (1.0 - std::cos(u / r)));
  }
  return x;
}

class ShellFd : public ::testing::TestWithParam<int> {};

TEST_P(ShellFd, ElementAndHingeForcesMatchFiniteDifferenceOfEnergy) {
  TriMesh mesh = make_plate_mesh(0.02, 0.01, 3, 2, PlatePattern::kColumns);
  distort_interior(mesh, 0.005, 0.2, 3);
  Model model;
  ShellParams p;
  if (GetParam() == 0)
    p.material = MooneyRivlin3{652.01, 42.8e3, 219.1e3};
  else
    p.material = SaintVenantKirchhoff{2e6, 0.3};
  auto shell = ShellBody::add_to(model, mesh, p);
  ASSERT_TRUE(shell.ok());
  const auto& sb = *shell.value();
  const std::vector<Vec3> x = perturbed(model.nodes.x0, 1e-3);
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
  ASSERT_GT(sb.num_bending(), 0u);
  for (std::size_t k = 0; k < sb.num_bending(); ++k) {
    Vec3 f[12];
    sb.bending_forces(k, x, f);
    const auto nodes = sb.bending_nodes(k);
    // Sum slots per node, then compare with -dW/dx of the item energy.
    for (int a = 0; a < 12; ++a) {
      if (nodes[a] < 0) continue;
      Vec3 fa = Vec3::Zero();
      for (int b = 0; b < 12; ++b)
        if (nodes[b] == nodes[a]) fa += f[b];
      double fmax = 1e-30;
      for (auto& v : f) fmax = std::max(fmax, v.norm());
      for (int d = 0; d < 3; ++d) {
        auto xp = x, xm = x;
        xp[nodes[a]][d] += h;
        xm[nodes[a]][d] -= h;
        const double fd = -(sb.bending_energy(k, xp) - sb.bending_energy(k, xm)) / (2 * h);
        EXPECT_NEAR(fa[d], fd, 1e-5 * fmax) << "bending item " << k;
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Materials, ShellFd, ::testing::Values(0, 1));

/// Membrane forces of element e against central differences of its energy, h = 1e-8 m.
void expect_membrane_fd(const ShellBody& sb, const std::vector<Vec3>& x, const char* what) {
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
        EXPECT_NEAR(f[a][d], fd, 1e-6 * fmax) << what << " element " << e;
      }
  }
}

TEST(ShellFdEffects, EffectMembraneForcesMatchFiniteDifferenceOfEnergy) {
  // Calibration effects in the element (parameters of tests/unit/effects/effect_test_models.hpp):
  // strain stiffening, anisotropy with a fibre off the element axes (projected into each
  // element's frame), Mullins at a fixed peak W_max set by an earlier, larger stretch.
  for (const MaterialEffect eff :
       {MaterialEffect::kStrainStiffening, MaterialEffect::kAnisotropy, MaterialEffect::kMullins}) {
    TriMesh mesh = make_plate_mesh(0.02, 0.01, 3, 2, PlatePattern::kColumns);
    distort_interior(mesh, 0.005, 0.2, 3);
    EffectMaterial em;
    em.base = MooneyRivlin3{652.01, 42.8e3, 219.1e3};
    em.effects = {eff};
    if (eff == MaterialEffect::kStrainStiffening) {
      em.k1_pa = 60e3;
      em.k2 = 1.5;
    } else if (eff == MaterialEffect::kAnisotropy) {
      em.k1_pa = 120e3;
      em.k2 = 0.5;
    } else {
      em.mullins_r = 1.8;
      em.mullins_m_pa = 8e3;
    }
    ShellParams p;
    p.material = em.base;
    p.effect = em;
    p.fibre_direction.assign(mesh.tri.size(), Vec3(1.0, 0.4, 0.2).normalized());
    Model model;
    auto shell = ShellBody::add_to(model, mesh, p);
    ASSERT_TRUE(shell.ok());
    ShellBody& sb = *shell.value();
    const std::vector<Vec3> x = perturbed(model.nodes.x0, 1e-3);  // stretch ~1.2 along x
    // The effect changes the forces (it is not silently off).
    ShellParams plain = p;
    plain.effect.reset();
    Model m0;
    auto base = ShellBody::add_to(m0, mesh, plain);
    ASSERT_TRUE(base.ok());
    if (eff == MaterialEffect::kMullins) {
      // Peak from x_big = x0 + 1.5 (x - x0), evaluated at t = 1 s and committed at t = 2 s.
      std::vector<Vec3> xb = model.nodes.x0;
      for (std::size_t i = 0; i < xb.size(); ++i) xb[i] += 1.5 * (x[i] - model.nodes.x0[i]);
      model.nodes.x = xb;
      StepContext ctx;
      ctx.nodes = &model.nodes;
      ctx.t_s = 1.0;
      ASSERT_TRUE(sb.prepare(ctx).ok());
      sb.compute_phase(ctx, 0, 0, sb.num_hinges());
      sb.compute_phase(ctx, 1, 0, sb.num_elements());
      ctx.t_s = 2.0;
      ASSERT_TRUE(sb.prepare(ctx).ok());
      for (std::size_t e = 0; e < sb.num_elements(); ++e) {
        ASSERT_GT(sb.effects().state(e)[0], 0.0);
        // Below the peak: the Mullins factor eta < 1 softens the element.
        Vec3 f[3], f0[3];
        sb.element_forces(e, x, f);
        base.value()->element_forces(e, x, f0);
        EXPECT_LT(f[1].norm(), f0[1].norm()) << e;
      }
    } else {
      double df = 0.0;
      for (std::size_t e = 0; e < sb.num_elements(); ++e) {
        Vec3 f[3], f0[3];
        sb.element_forces(e, x, f);
        base.value()->element_forces(e, x, f0);
        df = std::max(df, (f[1] - f0[1]).norm() / f0[1].norm());
      }
      EXPECT_GT(df, 1e-3) << static_cast<int>(eff);
    }
    expect_membrane_fd(sb, x, eff == MaterialEffect::kMullins ? "mullins" : "elastic effect");
  }
}

TEST(ShellKernels, SmallAngleSeriesMatchesAtan2ToRoundOff) {
  // The hinge angle uses t - t^3/3 + ... + t^13/13 for |y| <= x/64 (t = y/x), std::atan2 else.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> ut(-1.0 / 64.0, 1.0 / 64.0), ue(-3.0, 3.0);
  double worst = 0.0;
  auto check = [&](double y, double x) {
    const double a = kernels::angle_of(y, x), r = std::atan2(y, x);
    if (r == 0.0) {
      EXPECT_EQ(a, 0.0);
      return;
    }
    worst = std::max(worst, std::abs(a - r) / std::abs(r));
  };
  for (int k = 0; k < 200000; ++k) {
    const double x = std::pow(10.0, ue(rng));
    check(ut(rng) * x, x);
  }
  for (double x : {1e-300, 1e-3, 1.0, 7.0, 1e300}) {
    for (double t : {1.0 / 64.0, -1.0 / 64.0, 1e-8, -1e-12, 1e-200, 0.0}) check(t * x, x);
  }
  std::printf("small-angle series: worst relative error vs atan2 %.3g\n", worst);
  EXPECT_LE(worst, 2.0 * std::numeric_limits<double>::epsilon());
  // Outside the series' range, atan2 itself: larger angles, x <= 0.
  for (const auto& [y, x] : std::vector<std::pair<double, double>>{
           {0.02, 1.0}, {-1.0, 1.0}, {1.0, 0.0}, {0.001, -1.0}, {-0.0, -1.0}, {0.0, -1.0}})
    EXPECT_EQ(kernels::angle_of(y, x), std::atan2(y, x)) << y << " " << x;
}

TEST(ShellBody, AssembledForcesEqualSumOfElementKernelsAndEnergyIsTheirSum) {
  TriMesh mesh = make_cylinder_mesh(0.025, 0.05, 10, 4);
  Model model;
  auto shell = ShellBody::add_to(model, mesh, ShellParams{});
  ASSERT_TRUE(shell.ok());
  const auto& sb = *shell.value();
  model.nodes.x = perturbed(model.nodes.x0, 2e-3);
  std::vector<Vec3> ref(model.nodes.size(), Vec3::Zero());
  double w = 0;
  for (std::size_t e = 0; e < sb.num_elements(); ++e) {
    Vec3 f[3];
    sb.element_forces(e, model.nodes.x, f);
    for (int a = 0; a < 3; ++a) ref[sb.elements()[e].n[a]] += f[a];
    w += sb.element_energy(e, model.nodes.x);
  }
  for (std::size_t k = 0; k < sb.num_bending(); ++k) {
    Vec3 f[12];
    sb.bending_forces(k, model.nodes.x, f);
    const auto nodes = sb.bending_nodes(k);
    for (int a = 0; a < 12; ++a)
      if (nodes[a] >= 0) ref[nodes[a]] += f[a];
    w += sb.bending_energy(k, model.nodes.x);
  }
  IntegratorSettings s;
  s.chunk = 7;
  Integrator integ(model, s);
  ASSERT_TRUE(integ.initialize().ok());
  double fmax = 0;
  for (auto& v : ref) fmax = std::max(fmax, v.norm());
  for (std::size_t i = 0; i < ref.size(); ++i)
    EXPECT_NEAR((integ.nodal_forces()[i] - ref[i]).norm(), 0.0, 1e-12 * fmax);
  EXPECT_NEAR(integ.energies().internal_total(), w, 1e-12 * w);
}

TEST(ShellBody, ForcesEnergyAndStepAreBitIdenticalWhateverTheWorkChunks) {
  // The hinge phase runs in blocks of 8 hinges (dihedral_block) within each work chunk; chunks of
  // 1 (every hinge alone), 3, 7, 8 and 256 items must give the same forces, energy and stable
  // step, bit for bit (reference: chunk 1, the per-hinge evaluation).
  TriMesh mesh = make_cylinder_mesh(0.025, 0.05, 10, 4);
  std::vector<Vec3> f_ref;
  double w_ref = 0.0, dt_ref = 0.0;
  for (std::size_t chunk : {1, 3, 7, 8, 256}) {
    Model model;
    auto shell = ShellBody::add_to(model, mesh, ShellParams{});
    ASSERT_TRUE(shell.ok());
    ASSERT_GT(shell.value()->num_hinges(), 8u * 3u);
    model.nodes.x = perturbed(model.nodes.x0, 2e-3);
    IntegratorSettings s;
    s.chunk = chunk;
    Integrator integ(model, s);
    ASSERT_TRUE(integ.initialize().ok());
    const std::vector<Vec3>& f = integ.nodal_forces();
    if (chunk == 1) {
      f_ref = f;
      w_ref = integ.energies().internal_total();
      dt_ref = integ.dt();
      continue;
    }
    for (std::size_t i = 0; i < f.size(); ++i)
      for (int d = 0; d < 3; ++d) EXPECT_EQ(f[i][d], f_ref[i][d]) << "chunk " << chunk;
    EXPECT_EQ(integ.energies().internal_total(), w_ref) << "chunk " << chunk;
    EXPECT_EQ(integ.dt(), dt_ref) << "chunk " << chunk;
  }
}

TEST(ShellBody, PeakStretchIsTheLargestElementFieldStretch) {
  // ShellBody::peak_stretch (the run's per-sample wall stretch) against element_fields, exactly;
  // 1 in the reference state, > 1 once stretched.
  TriMesh mesh = make_cylinder_mesh(0.025, 0.05, 10, 4);
  Model model;
  auto shell = ShellBody::add_to(model, mesh, ShellParams{});
  ASSERT_TRUE(shell.ok());
  const auto& sb = *shell.value();
  auto field_max = [&](const std::vector<Vec3>& x) {
    double m = 1.0;
    for (const auto& f : sb.element_fields(x)) m = std::max(m, f.max_stretch);
    return m;
  };
  EXPECT_EQ(sb.peak_stretch(model.nodes.x0), field_max(model.nodes.x0));
  EXPECT_NEAR(sb.peak_stretch(model.nodes.x0), 1.0, 1e-12);
  const std::vector<Vec3> x = perturbed(model.nodes.x0, 2e-3);
  EXPECT_GT(field_max(x), 1.01);
  EXPECT_EQ(sb.peak_stretch(x), field_max(x));
}

TEST(ShellBody, StableStepIsBelowTheExactCentralDifferenceLimit) {
  // Exact limit: 2 / omega_max with omega_max^2 the largest eigenvalue of M^-1 K, K by finite
  // differences of the assembled forces.
  // States: MR3 and SVK slightly deformed; MR3 stretched 1.3 equibiaxially and bent to r = 25 mm
  // (bending scaled by s = 4.1, with the grad s terms of the bound).
  for (int mat = 0; mat < 3; ++mat) {
    TriMesh mesh = make_plate_mesh(0.02, 0.012, 4, 3, PlatePattern::kStructured);
    ShellParams p;
    if (mat == 1) p.material = SaintVenantKirchhoff{2e6, 0.3};
    p.thickness_m = 0.002;
    Model model;
    ASSERT_TRUE(ShellBody::add_to(model, mesh, p).ok());
    const std::vector<Vec3> x =
        mat == 2 ? perturbed(stretched_cylinder(model.nodes.x0, 0.02, 0.012, 1.3, 0.025), 3e-4)
                 : perturbed(model.nodes.x0, 1e-3);
    const int n = static_cast<int>(x.size());
    auto forces_at = [&](const std::vector<Vec3>& xx) {
      Model m2;
      (void)ShellBody::add_to(m2, mesh, p);
      m2.nodes.x = xx;
      Integrator it(m2, IntegratorSettings{});
      EXPECT_TRUE(it.initialize().ok());
      return std::make_pair(it.nodal_forces(), it.stable_dt());
    };
    Eigen::MatrixXd K(3 * n, 3 * n);
    const double h = 1e-8;
    for (int j = 0; j < 3 * n; ++j) {
      auto xp = x, xm = x;
      xp[j / 3][j % 3] += h;
      xm[j / 3][j % 3] -= h;
      const auto fp = forces_at(xp).first, fm = forces_at(xm).first;
      for (int i = 0; i < 3 * n; ++i) K(i, j) = -(fp[i / 3][i % 3] - fm[i / 3][i % 3]) / (2 * h);
    }
    K = 0.5 * (K + K.transpose()).eval();
    Eigen::VectorXd minv(3 * n);
    for (int i = 0; i < 3 * n; ++i) minv(i) = 1.0 / std::sqrt(model.nodes.mass[i / 3]);
    const Eigen::MatrixXd A = minv.asDiagonal() * K * minv.asDiagonal();
    const double w2 = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(A).eigenvalues().maxCoeff();
    const double dt_exact = 2.0 / std::sqrt(w2);
    const double dt_est = forces_at(x).second / IntegratorSettings{}.dt_safety;
    std::printf("state %d: dt estimate / exact limit %.3f\n", mat, dt_est / dt_exact);
    EXPECT_LE(dt_est, dt_exact) << "material " << mat;
    EXPECT_GE(dt_est, 0.3 * dt_exact) << "material " << mat;  // not needlessly conservative
  }
}

/// Closed-form bending stiffness (N m) of an incompressible MR3 sheet of reference thickness t0,
/// pre-stretched to (l1, l2), bent along 1 (cylindrical, direction 2 held), per current area:
/// D = t^3/12 (l1^2 d2W^/dl1^2 - l1 dW^/dl1), t = t0/(l1 l2), W^(l1, l2) = W(l1, l2, 1/(l1 l2))
/// (docs/solver.md, "Shell element"; at l = 1: 8 (C10 + C01) t0^3/12 = E t0^3/(12 (1 - nu^2))).
double mr3_sheet_bending_stiffness(const MooneyRivlin3& m, double l1, double l2, double t0) {
  const double i1 = l1 * l1 + l2 * l2 + 1.0 / (l1 * l1 * l2 * l2);
  const double i2 = 1.0 / (l1 * l1) + 1.0 / (l2 * l2) + l1 * l1 * l2 * l2;
  const double w1 = m.c10_pa + m.c11_pa * (i2 - 3.0), w2 = m.c01_pa + m.c11_pa * (i1 - 3.0);
  const double i1p = 2.0 * l1 - 2.0 / (l1 * l1 * l1 * l2 * l2);
  const double i1pp = 2.0 + 6.0 / (l1 * l1 * l1 * l1 * l2 * l2);
  const double i2p = -2.0 / (l1 * l1 * l1) + 2.0 * l1 * l2 * l2;
  const double i2pp = 6.0 / (l1 * l1 * l1 * l1) + 2.0 * l2 * l2;
  const double wp = w1 * i1p + w2 * i2p;
  const double wpp = w1 * i1pp + w2 * i2pp + 2.0 * m.c11_pa * i1p * i2p;
  const double t = t0 / (l1 * l2);
  return t * t * t / 12.0 * (l1 * l1 * wpp - l1 * wp);
}

TEST(ShellBending, PreStretchedSheetBendsWithTheTangentAtTheCurrentThickness) {
  // Verification against a closed form at large stretch. A flat MR3 (he2019) sheet 20 x 18.5 mm,
  // t0 = 2 mm, stretched equibiaxially to lambda = 1.3 (t = t0/lambda^2), then bent onto a
  // cylinder of radius 0.5 m: the bending energy per current area of the triangles with three
  // hinges must be 1/2 D(lambda) kappa^2 with D(lambda) of mr3_sheet_bending_stiffness
  // (4.12 x the small-strain D at 1.3, 0.21 of it from the thickness (lambda^-6), 19.9 from the
  // tangent). Both mesh patterns; lambda = 1 gives the small-strain D.
  const MooneyRivlin3 m{652.01, 42.8e3, 219.1e3};
  const double lx = 0.02, ly = 8 * 2.0 / std::sqrt(3.0) * 0.002, t0 = 0.002, r = 0.5;
  for (const PlatePattern pat : {PlatePattern::kColumns, PlatePattern::kStructured}) {
    const TriMesh mesh = make_plate_mesh(lx, ly, 10, 8, pat);
    ShellParams p;
    p.material = m;
    p.thickness_m = t0;
    Model model;
    auto shell = ShellBody::add_to(model, mesh, p);
    ASSERT_TRUE(shell.ok());
    const auto& sb = *shell.value();
    for (const double lambda : {1.0, 1.3}) {
      const std::vector<Vec3> x = stretched_cylinder(model.nodes.x0, lx, ly, lambda, r);
      double w = 0.0, area = 0.0;
      int n_in = 0;
      for (std::size_t b = 0; b < sb.num_bending(); ++b) {
        const auto nodes = sb.bending_nodes(b);
        if (std::find(nodes.begin(), nodes.end(), -1) != nodes.end()) continue;  // free edge
        const auto& e = sb.elements()[b].n;
        const Vec3& X0 = model.nodes.x0[e[0]];
        area += 0.5 * lambda * lambda *
                (model.nodes.x0[e[1]] - X0).cross(model.nodes.x0[e[2]] - X0).norm();
        w += sb.bending_energy(b, x);
        ++n_in;
      }
      ASSERT_GT(n_in, 50);
      const double d = mr3_sheet_bending_stiffness(m, lambda, lambda, t0);
      const double expect = 0.5 * d / (r * r);
      std::printf(
          "pattern %d lambda %.1f: W/A %.6e J/m^2, closed form %.6e (D %.4e N m, D0 %.4e)\n",
          static_cast<int>(pat), lambda, w / area, expect, d, sb.plate_stiffness_n_m());
      EXPECT_NEAR(w / area, expect, 1e-4 * expect) << static_cast<int>(pat) << " " << lambda;
    }
  }
}

TEST(ShellBending, ForcesMatchFiniteDifferencesOnAStretchedBentState) {
  // -dW/dx of the bending items, including the -W0 grad s term of the stretch-dependent
  // stiffness, at a large stretch and curvature (lambda 1.3 equibiaxial, r = 25 mm, plus a
  // perturbation): MR3 and MR3 + strain stiffening (s from the MR3 base).
  const double lx = 0.02, ly = 0.012;
  TriMesh mesh = make_plate_mesh(lx, ly, 5, 3, PlatePattern::kColumns);
  distort_interior(mesh, 0.004, 0.2, 5);
  for (int mat = 0; mat < 2; ++mat) {
    ShellParams p;
    p.material = MooneyRivlin3{652.01, 42.8e3, 219.1e3};
    if (mat == 1) {
      EffectMaterial em;
      em.base = std::get<MooneyRivlin3>(p.material);
      em.effects = {MaterialEffect::kStrainStiffening};
      em.k1_pa = 60e3;
      em.k2 = 1.5;
      p.effect = em;
    }
    Model model;
    auto shell = ShellBody::add_to(model, mesh, p);
    ASSERT_TRUE(shell.ok());
    const auto& sb = *shell.value();
    std::vector<Vec3> x = stretched_cylinder(model.nodes.x0, lx, ly, 1.3, 0.025);
    x = perturbed(x, 3e-4);
    const double h = 1e-8;
    double worst = 0.0;
    for (std::size_t k = 0; k < sb.num_bending(); ++k) {
      Vec3 f[12];
      sb.bending_forces(k, x, f);
      const auto nodes = sb.bending_nodes(k);
      double fmax = 1e-30;
      for (auto& v : f) fmax = std::max(fmax, v.norm());
      for (int a = 0; a < 12; ++a) {
        if (nodes[a] < 0) continue;
        Vec3 fa = Vec3::Zero();
        for (int b = 0; b < 12; ++b)
          if (nodes[b] == nodes[a]) fa += f[b];
        for (int d = 0; d < 3; ++d) {
          auto xp = x, xm = x;
          xp[nodes[a]][d] += h;
          xm[nodes[a]][d] -= h;
          const double fd = -(sb.bending_energy(k, xp) - sb.bending_energy(k, xm)) / (2 * h);
          worst = std::max(worst, std::abs(fa[d] - fd) / fmax);
          EXPECT_NEAR(fa[d], fd, 1e-6 * fmax) << "material " << mat << " item " << k;
        }
      }
    }
    std::printf("material %d: worst |f - fd| / max|f| = %.2e\n", mat, worst);
  }
}

TEST(ShellBody, RejectsDegenerateTriangles) {
  TriMesh m;
  m.x = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0)};
  m.tri = {{0, 1, 2}};
  Model model;
  auto r = ShellBody::add_to(model, m, ShellParams{});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "invalid_model");
}

}  // namespace
}  // namespace colonsim
