// The Cauchy stress that ShellBody::element_fields reports (the VTK fields cauchy_max_kpa and
// cauchy_min_kpa) for every base model the calibration can deliver, against the closed-form
// Cauchy stress of the incompressible solid in homogeneous uniaxial, equibiaxial and pure-shear
// tension:
// sigma_11 = l1 P11(l1, l2) (J = l1 l2 l3 = 1, P11 = dW^/dl1 with sigma_33 = 0, the closed forms
// of colonsim/material.hpp principal_nominal_stress; Ogden 1984, "Non-linear elastic
// deformations", principal-stretch form of an incompressible solid). A flat plate is stretched
// homogeneously in its plane; the largest principal Cauchy stress of every element is sigma_11 (the
// stretch l1 >= l2), the smallest the through-thickness 0 (plane stress).
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "colonsim/material.hpp"
#include "colonsim/material_effects.hpp"
#include "colonsim/shell.hpp"

namespace {

using namespace colonsim;

struct Case {
  std::string name;
  ShellParams params;   // the shell's material
  BaseMaterial closed;  // the same solid for principal_nominal_stress
};

std::vector<Case> cases() {
  std::vector<Case> out;
  {
    const MooneyRivlin3 m{652.01, 42.8e3, 219.1e3};  // he2019
    ShellParams p;
    p.material = m;
    out.push_back({"mooney-rivlin-3", p, m});
  }
  {
    const Yeoh3 m{12e3, 3e3, 0.8e3};
    ShellParams p;
    p.material = m;
    out.push_back({"yeoh-3", p, m});
  }
  {
    Ogden m;
    m.n = 2;
    m.mu_pa = {9e3, 2e3, 0.0};
    m.alpha = {3.0, -2.0, 2.0};
    ShellParams p;
    p.material = m;
    out.push_back({"ogden-2", p, m});
  }
  {
    const Gent m{25e3, 2.5};
    ShellParams p;
    p.material = m;
    out.push_back({"gent", p, m});
  }
  {
    // HGO: the shell takes it as the effect material (MR3 C10 + the anisotropy fibre term),
    // fibre along the plate's x axis (axis 1).
    HolzapfelGasserOgden h;
    h.c10_pa = 8e3;
    h.k1_pa = 40e3;
    h.k2 = 0.8;
    h.fibre_angle_rad = 0.0;
    EffectMaterial em;
    em.base = MooneyRivlin3{h.c10_pa, 0.0, 0.0};
    em.effects = {MaterialEffect::kAnisotropy};
    em.k1_pa = h.k1_pa;
    em.k2 = h.k2;
    ShellParams p;
    p.material = em.base;
    p.effect = em;
    out.push_back({"hgo", p, h});
  }
  return out;
}

}  // namespace

// Checks: element_fields' largest Cauchy stress equals l1 P11 for every base model in uniaxial,
// equibiaxial and pure-shear (l2 = 1) tension, relative 1e-9, and the smallest is the
// through-thickness 0. Before, the non-MR3 models were divided by l1 l2 (off by the factor l3).
TEST(ElementFieldCauchy, EveryIncompressibleModelMatchesTheClosedForm) {
  const TriMesh mesh = make_plate_mesh(0.02, 0.01, 3, 2, PlatePattern::kColumns);
  for (const Case& c : cases()) {
    ShellParams p = c.params;
    p.fibre_direction.assign(mesh.tri.size(), Vec3(1.0, 0.0, 0.0));
    Model model;
    auto shell = ShellBody::add_to(model, mesh, p);
    ASSERT_TRUE(shell.ok()) << c.name << ": " << shell.error().message;
    for (const std::string mode : {"uniaxial", "equibiaxial", "pure shear"}) {
      for (const double l1 : {1.1, 1.3, 1.45}) {
        const double l2 = mode == "equibiaxial"  ? l1
                          : mode == "pure shear" ? 1.0
                                                 : 1.0 / std::sqrt(l1);
        std::vector<Vec3> x = model.nodes.x0;
        for (auto& v : x) v = Vec3(l1 * v.x(), l2 * v.y(), v.z());
        const double sigma = l1 * principal_nominal_stress(c.closed, l1, l2);
        ASSERT_TRUE(std::isfinite(sigma) && sigma > 0) << c.name;
        const auto fields = shell.value()->element_fields(x);
        ASSERT_EQ(fields.size(), mesh.tri.size());
        for (const auto& f : fields) {
          EXPECT_NEAR(f.cauchy_max_pa, sigma, 1e-9 * sigma)
              << c.name << " " << mode << " l1 " << l1;
          EXPECT_NEAR(f.cauchy_min_pa, 0.0, 1e-9 * sigma) << c.name;
        }
        if (l1 == 1.3) {
          std::printf("%-16s %-11s l1 %.2f: sigma11 %.6g Pa (element %.6g)\n", c.name.c_str(),
                      mode.c_str(), l1, sigma, fields[0].cauchy_max_pa);
        }
      }
    }
  }
}
