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

namespace {

/// Appends the hemispherical cap on the first ring (nodes 0 .. na−1, at angles 2π k / na about
/// the frame (nrm, ez)) to out.mesh: centre c0, outward axis a (away from the tube), radius r.
/// Returns the cap's node ids (off the first ring).
std::vector<int> add_cap(ColonMesh& out, const Eigen::Vector3d& c0, const Eigen::Vector3d& a,
                         const Eigen::Vector3d& nrm, const Eigen::Vector3d& ez, double r,
                         double h) {
  constexpr double kPi = std::numbers::pi;
  TriMesh& m = out.mesh;
  const int na = out.nodes_around;
  const double h_around = 2.0 * kPi * r / na;
  const int n_lat = std::max(2, static_cast<int>(std::ceil(0.5 * kPi * r / h - 1e-9)));
  // Each ring: node ids and their angles about the axis (increasing, first one in [0, 2π)).
  struct Ring {
    std::vector<int> id;
    std::vector<double> phi;
  };
  std::vector<Ring> rings(1);
  for (int k = 0; k < na; ++k) {
    rings[0].id.push_back(k);
    rings[0].phi.push_back(2.0 * kPi * k / na);
  }
  std::vector<int> cap_nodes;
  const size_t tri0 = m.tri.size();
  for (int i = 1; i < n_lat; ++i) {
    const double alpha = 0.5 * kPi * i / n_lat;
    const double rho = r * std::cos(alpha);
    const int prev = static_cast<int>(rings.back().id.size());
    const int n = std::clamp(static_cast<int>(std::lround(2.0 * kPi * rho / h_around)), 5, prev);
    // Half a spacing of phase per ring staggers rings of equal count.
    const double phase = (i % 2 == 1 ? 0.5 : 0.0) * 2.0 * kPi / n;
    Ring ring;
    for (int k = 0; k < n; ++k) {
      const double phi = phase + 2.0 * kPi * k / n;
      ring.id.push_back(static_cast<int>(m.x.size()));
      ring.phi.push_back(phi);
      m.x.push_back(c0 + r * std::sin(alpha) * a +
                    rho * (std::cos(phi) * nrm + std::sin(phi) * ez));
      out.node_s.push_back(-r * alpha);
      cap_nodes.push_back(ring.id.back());
    }
    rings.push_back(std::move(ring));
  }
  const int pole = static_cast<int>(m.x.size());
  m.x.push_back(c0 + r * a);
  out.node_s.push_back(-0.5 * kPi * r);
  cap_nodes.push_back(pole);

  // Stitching of rings A and B (both ordered by increasing angle): from the edge (A_0, B_j0),
  // B_j0 the B node nearest to A_0, each step adds the triangle whose new edge (A_i+1 to B_j,
  // or A_i to B_j+1) is the shorter, until both rings are walked round.
  for (size_t i = 0; i + 1 < rings.size(); ++i) {
    const Ring& A = rings[i];
    const Ring& B = rings[i + 1];
    const int nA = static_cast<int>(A.id.size()), nB = static_cast<int>(B.id.size());
    int jb = 0;
    for (int k = 1; k < nB; ++k)
      if ((m.x[B.id[k]] - m.x[A.id[0]]).norm() < (m.x[B.id[jb]] - m.x[A.id[0]]).norm()) jb = k;
    auto idA = [&](int k) { return A.id[k % nA]; };
    auto idB = [&](int k) { return B.id[(jb + k) % nB]; };
    auto dist = [&](int a, int b) { return (m.x[a] - m.x[b]).norm(); };
    int ia = 0, ib = 0;
    while (ia < nA || ib < nB) {
      const bool step_a =
          ib == nB || (ia < nA && dist(idA(ia + 1), idB(ib)) < dist(idA(ia), idB(ib + 1)));
      if (step_a) {
        m.tri.push_back({idA(ia), idA(ia + 1), idB(ib)});
        ++ia;
      } else {
        m.tri.push_back({idA(ia), idB(ib + 1), idB(ib)});
        ++ib;
      }
    }
  }
  const Ring& last = rings.back();
  const int nl = static_cast<int>(last.id.size());
  for (int k = 0; k < nl; ++k) m.tri.push_back({last.id[k], last.id[(k + 1) % nl], pole});
  // Inward normals (towards the cap's centre), as the tube's point towards its centre line.
  for (size_t t = tri0; t < m.tri.size(); ++t) {
    auto& T = m.tri[t];
    const Eigen::Vector3d n = (m.x[T[1]] - m.x[T[0]]).cross(m.x[T[2]] - m.x[T[0]]);
    if (n.dot(c0 - (m.x[T[0]] + m.x[T[1]] + m.x[T[2]]) / 3.0) < 0.0) std::swap(T[1], T[2]);
  }
  out.cap_nodes = static_cast<int>(cap_nodes.size());
  out.cap_triangles = static_cast<int>(m.tri.size() - tri0);
  return cap_nodes;
}

}  // namespace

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
  auto& cap = sets["ascending_cap"];
  if (c.start_closed()) {
    const Eigen::Vector3d t0 = c.tangent(0.0);
    for (int n : add_cap(out, c.point(0.0), -t0, ez.cross(t0).normalized(), ez, r, h)) {
      cap.insert(n);
      sets["ascending"].insert(n);
    }
  }
  for (auto& [name, set] : sets) m.node_sets[name] = std::vector<int>(set.begin(), set.end());
  return out;
}

}  // namespace colonsim::geometry
