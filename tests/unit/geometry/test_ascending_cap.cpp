// The closed ascending end (ColonSpec::ascending_end = "closed", docs/ascending_end.md): the
// hemispherical cap closes the tube (watertight, consistently oriented, inward normals like the
// tube's), its elements are as good as the tube's, its nodes are fixed with the ascending colon,
// and a scope pushed axially into it meets the wall through the rod-wall contact.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <set>
#include <utility>

#include "colonsim/contact.hpp"
#include "colonsim/geometry.hpp"
#include "colonsim/integrator.hpp"
#include "colonsim/rod.hpp"
#include "colonsim/scenario.hpp"

using namespace colonsim;
using namespace colonsim::geometry;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

ColonSpec closed_colon() {
  ColonSpec c;
  c.ascending_end = "closed";
  return c;
}

/// Directed-edge counts: (a, b) for each triangle edge a -> b.
std::map<std::pair<int, int>, int> directed_edges(const TriMesh& m) {
  std::map<std::pair<int, int>, int> e;
  for (const auto& T : m.tri)
    for (int k = 0; k < 3; ++k) ++e[{T[k], T[(k + 1) % 3]}];
  return e;
}

/// Longest edge over its height, lmax^2 / (2 A) (equilateral: 1.15; the tube's right triangles
/// with equal legs: 2).
double aspect(const TriMesh& m, int t) {
  const auto& T = m.tri[static_cast<size_t>(t)];
  double lmax = 0.0;
  for (int e = 0; e < 3; ++e) lmax = std::max(lmax, (m.x[T[e]] - m.x[T[(e + 1) % 3]]).norm());
  return lmax * lmax / (2.0 * triangle_area(m, t));
}

}  // namespace

TEST(AscendingCap, OpenEndIsTheDefaultAndHasNoCap) {
  EXPECT_EQ(ColonSpec{}.ascending_end, "open");
  const auto cm = build_colon_mesh(ColonSpec{}, 0.0, 8e-3).value();
  EXPECT_EQ(cm.cap_nodes, 0);
  EXPECT_EQ(cm.cap_triangles, 0);
  EXPECT_EQ(static_cast<int>(cm.mesh.x.size()), cm.rings * cm.nodes_around);
  EXPECT_TRUE(cm.mesh.node_sets.at("ascending_cap").empty());
  EXPECT_FALSE(cm.centerline.start_closed());
}

TEST(AscendingCap, UnknownEndIsRefused) {
  ColonSpec c;
  c.ascending_end = "cecum";
  const auto cl = build_centerline(c, 0.0);
  ASSERT_FALSE(cl.ok());
  EXPECT_EQ(cl.error().code, "invalid_model");
  EXPECT_FALSE(build_colon_mesh(c, 0.0, 8e-3).ok());
}

TEST(AscendingCap, CapClosesTheTubeWatertightWithConsistentOrientation) {
  for (double bdeg : {0.0, 45.0}) {
    for (double h : {8e-3, 5e-3}) {
      const auto open = build_colon_mesh(ColonSpec{}, bdeg * kDeg, h).value();
      const auto cm = build_colon_mesh(closed_colon(), bdeg * kDeg, h).value();
      const TriMesh& m = cm.mesh;
      // The tube part is unchanged: same nodes and triangles, the cap appended after them.
      ASSERT_EQ(m.x.size(), open.mesh.x.size() + static_cast<size_t>(cm.cap_nodes));
      ASSERT_EQ(m.tri.size(), open.mesh.tri.size() + static_cast<size_t>(cm.cap_triangles));
      for (size_t i = 0; i < open.mesh.x.size(); ++i) EXPECT_EQ(m.x[i], open.mesh.x[i]);
      for (size_t t = 0; t < open.mesh.tri.size(); ++t) EXPECT_EQ(m.tri[t], open.mesh.tri[t]);
      // Every directed edge once; an interior edge has its reverse (the two triangles agree on
      // the orientation); the only edges without a reverse are the splenic ring's.
      const auto e = directed_edges(m);
      const std::set<int> splenic(m.node_sets.at("splenic_edge").begin(),
                                  m.node_sets.at("splenic_edge").end());
      int boundary = 0;
      for (const auto& [ab, n] : e) {
        EXPECT_EQ(n, 1) << ab.first << "->" << ab.second;
        if (!e.count({ab.second, ab.first})) {
          ++boundary;
          EXPECT_TRUE(splenic.count(ab.first) && splenic.count(ab.second))
              << "open edge " << ab.first << "-" << ab.second << " off the splenic end";
        }
      }
      EXPECT_EQ(boundary, cm.nodes_around);
      // A disc: V - E + F = 1 (the open tube, an annulus, has 0).
      const int V = static_cast<int>(m.x.size()), F = static_cast<int>(m.tri.size());
      const int E = static_cast<int>(e.size() + boundary) / 2;
      EXPECT_EQ(V - E + F, 1) << bdeg << " " << h;
      // No node unused.
      std::vector<int> used(m.x.size(), 0);
      for (const auto& T : m.tri)
        for (int k : T) used[k] = 1;
      EXPECT_EQ(std::count(used.begin(), used.end(), 0), 0);
    }
  }
}

TEST(AscendingCap, CapIsAHemisphereWithInwardNormalsAndTheTubesElementQuality) {
  for (double h : {8e-3, 5e-3, 3e-3}) {
    const auto cm = build_colon_mesh(closed_colon(), 30 * kDeg, h).value();
    const TriMesh& m = cm.mesh;
    const double r = cm.mid_radius_m;
    const Eigen::Vector3d c0 = cm.centerline.point(0.0), t0 = cm.centerline.tangent(0.0);
    const int tube_nodes = cm.rings * cm.nodes_around;
    // Cap nodes on the sphere of radius r about the end point, on the far side of the end plane.
    for (int i = tube_nodes; i < static_cast<int>(m.x.size()); ++i) {
      EXPECT_NEAR((m.x[i] - c0).norm(), r, 1e-12);
      EXPECT_LT((m.x[i] - c0).dot(t0), 0.0);
      EXPECT_LE(cm.node_s[i], 0.0);
      EXPECT_NEAR((m.x[i] - cm.centerline.point(cm.node_s[i])).norm(), r, 1e-12);
    }
    const int tube_tris = static_cast<int>(m.tri.size()) - cm.cap_triangles;
    double tube_aspect = 0.0, cap_aspect = 0.0, tube_min_area = 1e9, cap_min_area = 1e9;
    double cap_area = 0.0;
    for (int t = 0; t < static_cast<int>(m.tri.size()); ++t) {
      const auto& T = m.tri[t];
      const Eigen::Vector3d cen = (m.x[T[0]] + m.x[T[1]] + m.x[T[2]]) / 3.0;
      const double a = triangle_area(m, t);
      if (t < tube_tris) {
        tube_aspect = std::max(tube_aspect, aspect(m, t));
        tube_min_area = std::min(tube_min_area, a);
      } else {
        // Inward, as the tube's normals point towards the centre line: towards the centre.
        EXPECT_GT(triangle_normal(m, t).dot(c0 - cen), 0.0) << t;
        cap_aspect = std::max(cap_aspect, aspect(m, t));
        cap_min_area = std::min(cap_min_area, a);
        cap_area += a;
      }
    }
    // Comparable quality: the cap's worst triangle is no more elongated than the tube's worst,
    // and no smaller than half the tube's smallest.
    EXPECT_LE(cap_aspect, tube_aspect) << h;
    EXPECT_GE(cap_min_area, 0.5 * tube_min_area) << h;
    // The facets' area approaches the hemisphere's 2 pi r^2 from below (chords).
    const double ref = 2.0 * std::numbers::pi * r * r;
    EXPECT_LT(cap_area, ref);
    EXPECT_GT(cap_area, (1.0 - 0.6 * (h / r) * (h / r)) * ref) << h;
  }
}

TEST(AscendingCap, CapNodesAreAscendingAndTheSceneFixesThem) {
  JobSpec js;
  js.colon = closed_colon();
  js.mesh.element_size_m = 8e-3;
  js.motion = scenario::default_motion();
  auto sc = scenario::build_scene(js, scenario::default_settings());
  ASSERT_TRUE(sc.ok()) << sc.error().message;
  const auto& s = *sc.value();
  const auto& ns = s.colon.mesh.node_sets;
  const auto& cap = ns.at("ascending_cap");
  ASSERT_EQ(static_cast<int>(cap.size()), s.colon.cap_nodes);
  ASSERT_GT(cap.size(), 0u);
  const std::set<int> asc(ns.at("ascending").begin(), ns.at("ascending").end());
  const std::set<int> fixed(s.model.fixed_nodes.begin(), s.model.fixed_nodes.end());
  for (int n : cap) {
    EXPECT_TRUE(asc.count(n)) << n;
    EXPECT_TRUE(fixed.count(s.colon_first + n)) << n;
  }
  for (int n : ns.at("ascending_end")) EXPECT_TRUE(fixed.count(s.colon_first + n)) << n;
  // The cap is in the contact's wall: the colon shell has all its triangles.
  EXPECT_EQ(s.n_colon, static_cast<int>(s.colon.mesh.x.size()));
}

TEST(AscendingCap, PointsInsideTheCapAreInTheColon) {
  const auto open = build_centerline(ColonSpec{}, 0.0).value();
  const auto closed = build_centerline(closed_colon(), 0.0).value();
  ASSERT_TRUE(closed.start_closed());
  EXPECT_DOUBLE_EQ(closed.start_cap_radius(), 0.026);
  const Eigen::Vector3d inside(0.0, -0.015, 0.0), past(0.0, -0.03, 0.0), side(0.0, -0.02, 0.02);
  EXPECT_TRUE(open.beyond_ends(inside));
  EXPECT_EQ(open.region_of(inside), "outside");
  EXPECT_FALSE(closed.beyond_ends(inside));
  EXPECT_EQ(closed.region_of(inside), "ascending");
  EXPECT_TRUE(closed.beyond_ends(past));
  EXPECT_TRUE(closed.beyond_ends(side));  // 28 mm from the centre: past the cap
  // The splenic end stays open.
  const Eigen::Vector3d out =
      closed.point(closed.length()) + 0.03 * closed.tangent(closed.length());
  EXPECT_TRUE(closed.beyond_ends(out));
}

namespace {

/// A scope (80 mm, SDC section) on the ascending colon's axis, its tip 10 mm before the end
/// plane, pushed at 0.2 m/s along the axis towards the end; every colon node fixed. Returns the
/// contact's normal force at each step and the tip's advance past the end plane.
struct Push {
  std::vector<double> force_n, tip_past_end_m;
};

Push push_into_end(const ColonSpec& colon, double duration_s) {
  const auto cm = build_colon_mesh(colon, 0.0, 8e-3).value();
  Model m;
  const int wall = m.add_body("colon");
  const int n_wall = static_cast<int>(cm.mesh.x.size());
  const int wall_first = m.add_nodes(wall, cm.mesh.x, std::vector<double>(n_wall, 1e-3));
  for (int i = 0; i < n_wall; ++i) m.fixed_nodes.push_back(wall_first + i);
  ScopeSpec scope;  // SDC
  scope.length_m = 0.08;
  const Vec3 axis = -cm.centerline.tangent(0.0);  // towards the ascending end
  const rod::Section sec = rod::section_of(scope);
  const Vec3 tip = cm.centerline.point(0.0) - 0.010 * axis;
  rod::Rod r =
      rod::make_straight_rod(scope, tip - (scope.length_m - sec.radius_m) * axis, axis, 6e-3);
  const int body = m.add_body("scope");
  const int first = m.add_nodes(body, r.x0, r.mass);
  const int n_rod = static_cast<int>(r.x0.size());
  m.forces.push_back(std::make_shared<rod::RodForces>(std::move(r), body, first));
  contact::Params cp;
  cp.offset_m = sec.radius_m + 0.5 * colon.wall_thickness_m;
  cp.stiffness_n_m = 1e4;
  cp.damping_ratio = 0.5;
  auto c =
      std::make_shared<contact::RodWallContact>(first, n_rod, wall_first, cm.mesh.tri, n_wall, cp);
  m.forces.push_back(c);
  const double v = 0.2;  // m/s
  PrescribedVelocity drive;
  drive.name = "drive";
  drive.nodes = {first};
  drive.velocity_m_s = [v, axis](double) { return Vec3(v * axis); };
  m.prescribed.push_back(drive);
  for (int i = 0; i < n_rod; ++i) m.nodes.v[first + i] = v * axis;
  IntegratorSettings is;
  is.damping_per_s = 50.0;
  Integrator integ(m, is);
  EXPECT_TRUE(integ.initialize().ok());
  Push out;
  const Vec3 c0 = cm.centerline.point(0.0);
  while (integ.time() < duration_s) {
    const auto st = integ.step();
    EXPECT_TRUE(st.ok()) << st.error().message;
    if (!st.ok()) break;
    out.force_n.push_back(c->normal_force_n());
    out.tip_past_end_m.push_back((m.nodes.x[first + n_rod - 1] - c0).dot(axis));
  }
  return out;
}

}  // namespace

TEST(AscendingCap, ScopePushedIntoTheClosedEndMeetsResistanceAndNotAtTheOpenEnd) {
  // The tip node reaches the cap's pole at r - d/2 - t/2 = 26 - 6.65 - 1 = 18.35 mm past the end
  // plane, after 28.35 mm of the push (0.142 s at 0.2 m/s); the push runs 0.175 s (35 mm).
  const double contact_at = 0.026 - 0.00665 - 0.001;
  const Push open = push_into_end(ColonSpec{}, 0.175);
  const Push closed = push_into_end(closed_colon(), 0.175);
  ASSERT_FALSE(open.force_n.empty());
  ASSERT_FALSE(closed.force_n.empty());
  // Open: the tip leaves the tube on its axis and never touches the wall.
  EXPECT_EQ(*std::max_element(open.force_n.begin(), open.force_n.end()), 0.0);
  EXPECT_GT(open.tip_past_end_m.back(), contact_at + 0.005);
  // Closed: no force before the tip reaches the cap, then a force that grows with the push
  // and holds the tip at the cap (the penetration is the force over the pair stiffness).
  double before = 0.0, mid = 0.0, last = 0.0;
  const size_t n = closed.force_n.size();
  for (size_t i = 0; i < n; ++i) {
    if (closed.tip_past_end_m[i] < contact_at - 1e-3) before = std::max(before, closed.force_n[i]);
  }
  for (size_t i = n * 9 / 10; i < n; ++i) last = std::max(last, closed.force_n[i]);
  for (size_t i = n * 85 / 100 - n / 20; i < n * 85 / 100; ++i)
    mid = std::max(mid, closed.force_n[i]);
  EXPECT_EQ(before, 0.0);
  EXPECT_GT(mid, 0.5);
  EXPECT_GT(last, mid);
  // Held: the tip ends short of the open end's by most of the 6.65 mm overdrive, within the
  // penetration that the final force over the pair stiffness allows.
  EXPECT_LT(closed.tip_past_end_m.back(), open.tip_past_end_m.back() - 3e-3);
  EXPECT_LT(closed.tip_past_end_m.back() - contact_at, last / 1e4 + 0.5e-3)
      << closed.tip_past_end_m.back() << " " << last;
}
