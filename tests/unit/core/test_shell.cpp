// Shell element: internal forces against finite differences of the element energy; assembled
// nodal forces against the element kernels; stable-step bound against the true spectrum.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include "colonsim/integrator.hpp"
#include "colonsim/shell.hpp"

namespace colonsim {
namespace {

std::vector<Vec3> perturbed(const std::vector<Vec3>& x0, double scale) {
  std::vector<Vec3> x = x0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double a = static_cast<double>(i);
    x[i] += scale * Vec3(0.13 * std::sin(1.7 * a) + 0.2 * x0[i].x() / scale * 0.0 + 0.05,
                         0.11 * std::cos(2.3 * a), 0.09 * std::sin(0.7 * a + 1.0));
    x[i].x() *= 1.2;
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

TEST(ShellBody, StableStepIsBelowTheExactCentralDifferenceLimit) {
  // Exact limit: 2 / omega_max with omega_max^2 the largest eigenvalue of M^-1 K, K by finite
  // differences of the assembled forces.
  for (int mat = 0; mat < 2; ++mat) {
    TriMesh mesh = make_plate_mesh(0.02, 0.012, 4, 3, PlatePattern::kStructured);
    ShellParams p;
    if (mat == 1) p.material = SaintVenantKirchhoff{2e6, 0.3};
    p.thickness_m = 0.002;
    Model model;
    ASSERT_TRUE(ShellBody::add_to(model, mesh, p).ok());
    const std::vector<Vec3> x = perturbed(model.nodes.x0, 1e-3);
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
    EXPECT_LE(dt_est, dt_exact) << "material " << mat;
    EXPECT_GE(dt_est, 0.3 * dt_exact) << "material " << mat;  // not needlessly conservative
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
