#include <algorithm>
#include <cmath>
#include <numbers>
#include <set>

#include "colonsim/geometry.hpp"

namespace colonsim::geometry {

Eigen::Vector3d triangle_normal(const TriMesh& m, int t) {
  const auto& T = m.tri[static_cast<size_t>(t)];
  const Eigen::Vector3d n = (m.x[T[1]] - m.x[T[0]]).cross(m.x[T[2]] - m.x[T[0]]);
  return n.normalized();
}

double triangle_area(const TriMesh& m, int t) {
  const auto& T = m.tri[static_cast<size_t>(t)];
  return 0.5 * (m.x[T[1]] - m.x[T[0]]).cross(m.x[T[2]] - m.x[T[0]]).norm();
}

Result<ColonMesh> build_colon_mesh(const ColonSpec& colon, double beta, double h) {
  if (!(h > 0.0) || h > 0.05) return Error{"invalid_model", "element size must be in (0, 50] mm"};
  auto cl = build_centerline(colon, beta);
  if (!cl) return cl.error();
  ColonMesh out;
  out.centerline = cl.value();
  const Centerline& c = out.centerline;
  const double r = 0.5 * (colon.inner_diameter_m + colon.wall_thickness_m);
  out.mid_radius_m = r;
  const int na = std::max(8, static_cast<int>(std::lround(2.0 * std::numbers::pi * r / h)));
  out.nodes_around = na;

  // Ring arc lengths: each piece divided evenly, boundaries shared.
  std::vector<double> ring_s{0.0};
  std::vector<std::pair<int, int>> piece_rings;  // first, last ring of each piece
  for (size_t i = 0; i < c.pieces().size(); ++i) {
    const double len = c.pieces()[i].length;
    const int n = std::max(1, static_cast<int>(std::ceil(len / h - 1e-9)));
    const int first = static_cast<int>(ring_s.size()) - 1;
    for (int k = 1; k <= n; ++k) ring_s.push_back(c.piece_start(i) + len * k / n);
    piece_rings.emplace_back(first, static_cast<int>(ring_s.size()) - 1);
  }
  ring_s.back() = c.length();
  const int nr = static_cast<int>(ring_s.size());
  out.rings = nr;

  TriMesh& m = out.mesh;
  m.x.reserve(static_cast<size_t>(nr * na));
  const Eigen::Vector3d ez(0.0, 0.0, 1.0);
  for (int j = 0; j < nr; ++j) {
    const Eigen::Vector3d p = c.point(ring_s[j]);
    const Eigen::Vector3d t = c.tangent(ring_s[j]);
    const Eigen::Vector3d nrm = ez.cross(t).normalized();
    for (int k = 0; k < na; ++k) {
      const double phi = 2.0 * std::numbers::pi * k / na;
      m.x.push_back(p + r * (std::cos(phi) * nrm + std::sin(phi) * ez));
      out.node_s.push_back(ring_s[j]);
    }
  }
  auto id = [na](int j, int k) { return j * na + (k % na); };
  // Quad (a, b, c, d) = (j,k), (j,k+1), (j+1,k+1), (j+1,k). (b-a)x(c-a) points outward, so the
  // triangles are listed clockwise from outside = counter-clockwise from inside (inward normal).
  for (int j = 0; j + 1 < nr; ++j) {
    for (int k = 0; k < na; ++k) {
      const int a = id(j, k), b = id(j, k + 1), cc = id(j + 1, k + 1), d = id(j + 1, k);
      if ((j + k) % 2 == 0) {
        m.tri.push_back({a, cc, b});
        m.tri.push_back({a, d, cc});
      } else {
        m.tri.push_back({a, d, b});
        m.tri.push_back({b, d, cc});
      }
    }
  }
  std::map<std::string, std::set<int>> sets;
  for (size_t i = 0; i < c.pieces().size(); ++i) {
    auto& set = sets[c.pieces()[i].region];
    for (int j = piece_rings[i].first; j <= piece_rings[i].second; ++j) {
      for (int k = 0; k < na; ++k) set.insert(id(j, k));
    }
  }
  for (int k = 0; k < na; ++k) {
    sets["splenic_edge"].insert(id(nr - 1, k));
    sets["ascending_end"].insert(id(0, k));
  }
  for (auto& [name, set] : sets) m.node_sets[name] = std::vector<int>(set.begin(), set.end());
  return out;
}

}  // namespace colonsim::geometry
