// Colon centre line and tube mesh (docs/reproduction.md, The scenario, colon): lengths, node sets,
// element quality, normals.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "colonsim/geometry.hpp"

using namespace colonsim;
using namespace colonsim::geometry;

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
}

TEST(Centerline, LengthsMatchClosedFormForEachBeta) {
  ColonSpec c;
  for (double bdeg : {0.0, 30.0, 45.0, 60.0}) {
    auto cl = build_centerline(c, bdeg * kDeg);
    ASSERT_TRUE(cl.ok()) << cl.error().message;
    const double b = bdeg * kDeg;
    // docs/reproduction.md, The scenario, colon:
    // 0.10 + 0.05 (π/2 + β) + 2 (0.1 / cos β) − 2·0.05 tan β + 2β·0.05
    const double ref = 0.10 + 0.05 * (std::numbers::pi / 2 + b) +
                       (b > 0 ? 0.2 / std::cos(b) - 0.1 * std::tan(b) + 0.1 * b : 0.2);
    EXPECT_NEAR(cl.value().length(), ref, 1e-12) << bdeg;
    EXPECT_NEAR(centerline_length(c, b), ref, 1e-12);
  }
}

TEST(Centerline, SplenicEndLiesTwentyCentimetresFromHepaticFlexureEnd) {
  ColonSpec c;
  c.apex_radius_m = 0.05;
  for (double bdeg : {0.0, 30.0, 45.0}) {
    auto cl = build_centerline(c, bdeg * kDeg).value();
    // Hepatic flexure ends at arc start 0.10 + R(π/2+β); the splenic end is 0.2 m along +x from
    // the sharp-V construction, so its y equals the flexure end's y.
    const double s_hep = 0.10 + 0.05 * (std::numbers::pi / 2 + bdeg * kDeg);
    const Eigen::Vector3d h = cl.point(s_hep), sp = cl.point(cl.length());
    EXPECT_NEAR(sp.x() - h.x(), 0.20, 1e-12) << bdeg;
    EXPECT_NEAR(sp.y() - h.y(), 0.0, 1e-12) << bdeg;
    // Tangent continuity and the turn of the hepatic bend: heading −β after the flexure.
    const Eigen::Vector3d t = cl.tangent(s_hep + 1e-9);
    EXPECT_NEAR(std::atan2(t.y(), t.x()), -bdeg * kDeg, 1e-9);
  }
}

TEST(Centerline, ClosestArcLengthIsTheFootOfANormalOffset) {
  // A point offset from the centre line along its in-plane normal by less than the smallest
  // radius of curvature (0.05 m: flexure and apex) has that centre-line point as its foot, so
  // closest_s returns the s it was built from. Beyond the ends it clamps to 0 and to the length.
  ColonSpec c;
  for (double bdeg : {0.0, 30.0, 45.0, 60.0}) {
    const auto cl = build_centerline(c, bdeg * kDeg).value();
    for (double s = 0.0; s <= cl.length(); s += 0.005) {
      const Eigen::Vector3d t = cl.tangent(s), n(-t.y(), t.x(), 0.0);
      for (double off : {-0.02, 0.0, 0.02}) {
        const Eigen::Vector3d p = cl.point(s) + off * n + Eigen::Vector3d(0.0, 0.0, 0.01);
        EXPECT_NEAR(cl.closest_s(p), s, 1e-9) << bdeg << " s " << s << " offset " << off;
      }
    }
    const Eigen::Vector3d t0 = cl.tangent(0.0), t1 = cl.tangent(cl.length());
    EXPECT_DOUBLE_EQ(cl.closest_s(cl.point(0.0) - 0.03 * t0), 0.0);
    EXPECT_DOUBLE_EQ(cl.closest_s(cl.point(cl.length()) + 0.03 * t1), cl.length());
  }
}

TEST(Centerline, RejectsApexArcThatDoesNotFit) {
  ColonSpec c;
  c.apex_radius_m = 0.2;
  EXPECT_FALSE(build_centerline(c, 60 * kDeg).ok());
  c.apex_radius_m = 0.01;  // below the tube radius: the tube would fold
  EXPECT_FALSE(build_centerline(c, 30 * kDeg).ok());
}

TEST(TubeMesh, NoDegenerateTrianglesAndNormalsPointIntoLumen) {
  ColonSpec c;
  for (double bdeg : {0.0, 45.0, 60.0}) {
    for (double h : {8e-3, 5e-3}) {
      auto r = build_colon_mesh(c, bdeg * kDeg, h);
      ASSERT_TRUE(r.ok()) << r.error().message;
      const auto& cm = r.value();
      const auto& m = cm.mesh;
      EXPECT_NEAR(cm.mid_radius_m, 0.026, 1e-15);
      double min_area = 1e9, max_aspect = 0;
      for (int t = 0; t < static_cast<int>(m.tri.size()); ++t) {
        const auto& T = m.tri[t];
        const double a = triangle_area(m, t);
        min_area = std::min(min_area, a);
        double lmax = 0;
        for (int e = 0; e < 3; ++e) lmax = std::max(lmax, (m.x[T[e]] - m.x[T[(e + 1) % 3]]).norm());
        max_aspect = std::max(max_aspect, lmax * lmax / (2 * a));  // longest edge / height
        // Inward: the normal points from the triangle towards the centre line.
        const Eigen::Vector3d cen = (m.x[T[0]] + m.x[T[1]] + m.x[T[2]]) / 3.0;
        const Eigen::Vector3d axis = cm.centerline.point(cm.node_s[T[0]]);
        EXPECT_LT(triangle_normal(m, t).dot(cen - axis), 0.0);
      }
      EXPECT_GT(min_area, 0.1 * h * h);
      EXPECT_LT(max_aspect, 4.0);
    }
  }
}

TEST(TubeMesh, NodeSetsCoverRegionsAndFreeEnd) {
  ColonSpec c;
  auto cm = build_colon_mesh(c, 30 * kDeg, 8e-3).value();
  const auto& ns = cm.mesh.node_sets;
  for (const char* name : {"ascending", "hepatic_flexure", "transverse", "splenic_edge"}) {
    ASSERT_TRUE(ns.count(name)) << name;
    EXPECT_FALSE(ns.at(name).empty()) << name;
  }
  EXPECT_EQ(static_cast<int>(ns.at("splenic_edge").size()), cm.nodes_around);
  for (int n : ns.at("splenic_edge")) EXPECT_NEAR(cm.node_s[n], cm.centerline.length(), 1e-12);
  // Every node is in at least one region set.
  std::vector<int> seen(cm.mesh.x.size(), 0);
  for (const char* name : {"ascending", "hepatic_flexure", "transverse"}) {
    for (int n : ns.at(name)) seen[n] = 1;
  }
  for (int s : seen) EXPECT_EQ(s, 1);
  // Each node lies at the mid-surface radius from its centre-line point.
  for (size_t i = 0; i < cm.mesh.x.size(); ++i) {
    EXPECT_NEAR((cm.mesh.x[i] - cm.centerline.point(cm.node_s[i])).norm(), 0.026, 1e-12);
  }
}

TEST(TubeMesh, ClosedTubeHasEulerCharacteristicOfAnnulus) {
  ColonSpec c;
  auto cm = build_colon_mesh(c, 0.0, 8e-3).value();
  const int V = static_cast<int>(cm.mesh.x.size()), F = static_cast<int>(cm.mesh.tri.size());
  // Open tube (annulus): V − E + F = 0 with E = (3F + boundary edges)/2, boundary = 2 rings.
  const int E = (3 * F + 2 * cm.nodes_around) / 2;
  EXPECT_EQ(V - E + F, 0);
}
