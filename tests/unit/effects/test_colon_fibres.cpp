// Fibre directions of the colon tube (colonsim/calibration_shell.hpp): axial along the centre
// line, circumferential around it, both in each triangle's plane. Reference: the centre-line
// tangent of the ring geometry (colonsim/geometry.hpp) and the radial direction from the centre
// line, of which the circumferential fibre is the in-plane normal.
#include <cmath>
#include <cstdio>
#include <numbers>

#include <gtest/gtest.h>

#include "colonsim/calibration_shell.hpp"

namespace cal = colonsim::calibration;
namespace geo = colonsim::geometry;

TEST(ColonFibres, AxialFollowsTheCentreLineAndCircumferentialGoesAroundIt) {
  colonsim::ColonSpec spec;
  auto cm = geo::build_colon_mesh(spec, 45.0 * std::numbers::pi / 180.0, 0.008);
  ASSERT_TRUE(cm.ok());
  const geo::ColonMesh& c = cm.value();
  const auto ax = cal::colon_fibre_directions(c, colonsim::FibreAxis::kAxial);
  const auto ci = cal::colon_fibre_directions(c, colonsim::FibreAxis::kCircumferential);
  ASSERT_EQ(ax.size(), c.mesh.tri.size());
  double worst_ax = 1.0, worst_ci = 0.0, worst_plane = 0.0;
  for (std::size_t t = 0; t < c.mesh.tri.size(); ++t) {
    const auto& tr = c.mesh.tri[t];
    const double s = (c.node_s[tr[0]] + c.node_s[tr[1]] + c.node_s[tr[2]]) / 3.0;
    const Eigen::Vector3d tan = c.centerline.tangent(s);
    const Eigen::Vector3d n = geo::triangle_normal(c.mesh, static_cast<int>(t));
    const Eigen::Vector3d centroid = (c.mesh.x[tr[0]] + c.mesh.x[tr[1]] + c.mesh.x[tr[2]]) / 3.0;
    Eigen::Vector3d radial = centroid - c.centerline.point(s);
    radial -= radial.dot(tan) * tan;
    radial.normalize();
    EXPECT_NEAR(ax[t].norm(), 1.0, 1e-12);
    EXPECT_NEAR(ci[t].norm(), 1.0, 1e-12);
    worst_plane = std::max({worst_plane, std::abs(ax[t].dot(n)), std::abs(ci[t].dot(n))});
    worst_ax = std::min(worst_ax, std::abs(ax[t].dot(tan)));
    worst_ci = std::max({worst_ci, std::abs(ci[t].dot(tan)), std::abs(ci[t].dot(radial))});
  }
  std::printf("axial: min |a.t| %.4f; circumferential: max |a.t|, |a.r| %.4f; plane %.1e\n",
              worst_ax, worst_ci, worst_plane);
  // Facets of an 8 mm mesh on a 26 mm radius tube turn by half a facet angle (pi/n ~ 0.1 rad).
  EXPECT_GT(worst_ax, 0.99);
  EXPECT_LT(worst_ci, 0.12);
  EXPECT_LT(worst_plane, 1e-12);
}

TEST(ColonFibres, ShellEffectCarriesTheMaterialAndFibresOnlyForAnisotropy) {
  colonsim::ColonSpec spec;
  auto cm = geo::build_colon_mesh(spec, 0.0, 0.008);
  ASSERT_TRUE(cm.ok());
  colonsim::MaterialSpec m;  // he2019, no effect
  auto none = cal::shell_effect(m, cm.value());
  ASSERT_TRUE(none.ok());
  EXPECT_FALSE(none.value().material.has_value());
  m.effects = {"anisotropy"};
  m.k1_pa = 1e5;
  m.k2 = 2.0;
  m.fibre_axis = "circumferential";
  auto an = cal::shell_effect(m, cm.value());
  ASSERT_TRUE(an.ok());
  ASSERT_TRUE(an.value().material.has_value());
  EXPECT_EQ(an.value().material->fibre_axis, colonsim::FibreAxis::kCircumferential);
  EXPECT_EQ(an.value().fibre_direction.size(), cm.value().mesh.tri.size());
  m.effects = {"strain_stiffening"};
  auto st = cal::shell_effect(m, cm.value());
  ASSERT_TRUE(st.ok());
  EXPECT_TRUE(st.value().fibre_direction.empty());
  m.effects = {"compliance"};
  EXPECT_FALSE(cal::shell_effect(m, cm.value()).ok());
}
