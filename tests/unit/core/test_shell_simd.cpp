// Vectorised shell kernels (core/shell_simd.hpp) against the scalar reference kernels of
// shell.cpp: the same nodal forces, energy and stable step on a distorted, stretched and bent
// mesh, whatever the work chunks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "colonsim/integrator.hpp"
#include "colonsim/shell.hpp"

namespace colonsim {
namespace {

struct Eval {
  std::vector<Vec3> f;
  double w = 0.0, dt = 0.0;
  bool fast = false;
};

/// A 40 x 30 mm plate of near-equilateral triangles, interior nodes moved by up to 30 % of the
/// spacing, then stretched (1.15 x 0.95), wrapped onto a cylinder of radius 25 mm and perturbed
/// node by node: every element strained differently, every hinge bent.
Eval evaluate(bool fast, std::size_t chunk, const ShellParams& params = ShellParams{}) {
  const double lx = 0.04, ly = 0.03, h = 0.004;
  TriMesh mesh = make_plate_mesh(lx, ly, 10, 9, PlatePattern::kColumns);
  distort_interior(mesh, h, 0.3, 11);
  Model model;
  auto shell = ShellBody::add_to(model, mesh, params);
  EXPECT_TRUE(shell.ok());
  shell.value()->set_fast_kernels(fast);
  for (std::size_t i = 0; i < model.nodes.size(); ++i) {
    const Vec3& p = model.nodes.x0[i];
    const double a = static_cast<double>(i), r = 0.025;
    const double u = 1.15 * (p.x() - 0.5 * lx), v = 0.95 * (p.y() - 0.5 * ly);
    model.nodes.x[i] = Vec3(r * std::sin(u / r), v, r * (1.0 - std::cos(u / r))) +
                       2e-4 * Vec3(std::sin(1.7 * a), std::cos(2.3 * a), std::sin(0.7 * a + 1.0));
  }
  IntegratorSettings s;
  s.chunk = chunk;
  Integrator integ(model, s);
  const auto r = integ.initialize();
  EXPECT_TRUE(r.ok()) << (r.ok() ? "" : r.error().message);
  Eval e;
  e.f = integ.nodal_forces();
  e.w = integ.energies().internal_total();
  e.dt = integ.dt();
  e.fast = shell.value()->fast_kernels();
  return e;
}

TEST(ShellSimd, FastKernelsGiveTheReferenceForcesEnergyAndStableStep) {
  const Eval ref = evaluate(false, 256);
  ASSERT_FALSE(ref.fast);
  double fmax = 0.0;
  for (const auto& v : ref.f) fmax = std::max(fmax, v.norm());
  ASSERT_GT(fmax, 0.0);
  ASSERT_GT(ref.w, 0.0);
  // Chunks of 1, 7 and 33 items: blocks of the vectorised loops that are partial and misaligned.
  for (std::size_t chunk : {1, 7, 33, 256}) {
    const Eval fast = evaluate(true, chunk);
    ASSERT_TRUE(fast.fast) << ShellBody::fast_kernels_isa();
    ASSERT_EQ(fast.f.size(), ref.f.size());
    double err = 0.0;
    for (std::size_t i = 0; i < ref.f.size(); ++i)
      err = std::max(err, (fast.f[i] - ref.f[i]).norm());
    EXPECT_LE(err, 1e-12 * fmax) << "chunk " << chunk << ", isa " << ShellBody::fast_kernels_isa();
    EXPECT_LE(std::abs(fast.w - ref.w), 1e-12 * ref.w) << "chunk " << chunk;
    // The stable step comes from the per-node stiffness bounds the kernels compute.
    EXPECT_LE(std::abs(fast.dt - ref.dt), 1e-12 * ref.dt) << "chunk " << chunk;
  }
}

TEST(ShellSimd, OtherMaterialsUseTheReferenceKernels) {
  ShellParams p;
  p.material = SaintVenantKirchhoff{1e5, 0.4};
  EXPECT_FALSE(evaluate(true, 256, p).fast);
  ShellParams nb;
  nb.bending_scale = 0.0;
  EXPECT_FALSE(evaluate(true, 256, nb).fast);
  EXPECT_TRUE(evaluate(true, 256).fast);
}

TEST(ShellSimd, NamesTheInstructionSetItRunsOn) {
  const std::string isa = ShellBody::fast_kernels_isa();
  EXPECT_TRUE(isa == "x86-64-v4" || isa == "x86-64-v3" || isa == "x86-64" || isa == "scalar")
      << isa;
}

}  // namespace
}  // namespace colonsim
