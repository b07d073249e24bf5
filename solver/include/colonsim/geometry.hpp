#pragma once
// Colon centre line and tube mesh (docs/reproduction.md, The scenario, colon).
//
// Frame: the centre line lies in the z = 0 plane. The ascending colon starts at the origin and
// runs along +y; the hepatic flexure turns clockwise (seen from +z) through 90° + β; the
// transverse colon is a V whose legs run at β below the +x direction and back up, ending at the
// splenic (free) end. The line joining the flexures is along +x, so "lateral"
// (docs/reproduction.md, The scenario, loading) is the y direction. Arc length s runs from the
// ascending end (s = 0) to the splenic end. The ascending end is open, or closed by a hemispherical
// cap (ColonSpec::ascending_end = "closed") centred on the end point and bulging along −y.
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "colonsim/job_spec.hpp"
#include "colonsim/mesh.hpp"
#include "colonsim/result.hpp"

namespace colonsim::geometry {

/// One piece of a planar centre line: a straight line (radius 0) or a circular arc.
struct CurvePiece {
  std::string region;      ///< "ascending", "hepatic_flexure" or "transverse"
  Eigen::Vector2d start;   ///< m, start point in the z = 0 plane
  double heading0 = 0.0;   ///< rad, tangent angle at the start, from +x
  double length = 0.0;     ///< m, arc length
  double curvature = 0.0;  ///< 1/m, signed (+ = counter-clockwise), 0 for a line
};

/// Planar centre line made of tangent-continuous pieces.
class Centerline {
 public:
  Centerline() = default;
  explicit Centerline(std::vector<CurvePiece> pieces);
  /// Marks the start (ascending) end as closed by a hemisphere of radius cap_radius_m centred on
  /// point(0); 0 opens it again.
  void close_start(double cap_radius_m) { start_cap_radius_ = cap_radius_m; }
  [[nodiscard]] bool start_closed() const { return start_cap_radius_ > 0.0; }
  /// m, radius of the start cap; 0 for an open start.
  [[nodiscard]] double start_cap_radius() const { return start_cap_radius_; }

  [[nodiscard]] double length() const { return total_; }
  [[nodiscard]] const std::vector<CurvePiece>& pieces() const { return pieces_; }
  /// Arc length at the start of piece i, m.
  [[nodiscard]] double piece_start(size_t i) const { return s0_[i]; }
  /// Position at arc length s (clamped to [0, length]), m, z = 0.
  [[nodiscard]] Eigen::Vector3d point(double s) const;
  /// Unit tangent at s (direction of increasing s).
  [[nodiscard]] Eigen::Vector3d tangent(double s) const;
  /// Region name at s.
  [[nodiscard]] const std::string& region(double s) const;
  /// Arc length of the centre-line point nearest to p (m; p's z ignored), m.
  [[nodiscard]] double closest_s(const Eigen::Vector3d& p) const;
  /// True when p (z ignored) lies past either open end: its nearest centre-line point is an end
  /// point and p is beyond the plane normal to the end tangent there (out of the tube's ends).
  /// Past a closed start, p is beyond only when it is also farther than the cap radius from
  /// point(0) (in 3D): a point inside the cap is in the ascending colon.
  [[nodiscard]] bool beyond_ends(const Eigen::Vector3d& p) const;
  /// region(closest_s(p)), or "outside" when beyond_ends(p).
  [[nodiscard]] std::string region_of(const Eigen::Vector3d& p) const;

 private:
  [[nodiscard]] size_t piece_index(double s) const;
  std::vector<CurvePiece> pieces_;
  std::vector<double> s0_;
  double total_ = 0.0;
  double start_cap_radius_ = 0.0;
};

/// Builds the colon centre line for droop angle beta (rad, in [0, 60°]). Pieces: ascending line,
/// hepatic arc R turning 90° + β, then for β > 0 leg, apex arc (radius apex_radius_m, turning
/// 2β), leg; for β = 0 one straight transverse piece of flexure_span_m.
/// Fails with "invalid_model" when the apex arc does not fit on the legs, or when
/// colon.ascending_end is neither "open" nor "closed". A closed ascending end closes the start
/// with the tube's mid-surface radius (Centerline::close_start).
Result<Centerline> build_centerline(const ColonSpec& colon, double beta_rad);

/// Exact centre-line length, m: L_asc + R (π/2 + β) + 2 (S/2)/cos β − 2 R_a tan β + 2 β R_a.
double centerline_length(const ColonSpec& colon, double beta_rad);

/// The swept tube. Mid-surface radius (inner_diameter + wall_thickness) / 2.
struct ColonMesh {
  TriMesh mesh;  ///< triangles ordered so that their normals point into the lumen
  Centerline centerline;
  /// (n_nodes) m, centre-line arc length of each node's ring; a cap node has minus its
  /// meridian arc length from the end ring (s ≤ 0; Centerline::point clamps it to the cap's
  /// centre, so every node lies at mid_radius_m from centerline.point(node_s))
  std::vector<double> node_s;
  double mid_radius_m = 0.0;  ///< m
  int nodes_around = 0;       ///< nodes per ring
  int rings = 0;              ///< rings along the centre line; the tube's nodes are the first
                              ///< rings · nodes_around, ring-major
  int cap_nodes = 0;          ///< nodes of the ascending cap after the tube's (0 when open)
  int cap_triangles = 0;      ///< triangles of the cap, listed after the tube's (0 when open)
};

/// Sweeps and triangulates the tube with target element size h (m). Node sets: "ascending",
/// "hepatic_flexure", "transverse" (rings whose s lies in the piece, boundary rings shared by
/// both neighbours), "splenic_edge" (the last ring, the free end), "ascending_end" (first ring),
/// "ascending_cap" (the cap's nodes off the first ring; empty when open).
/// Triangle normals point inward (towards the centre line): the ordering of each triangle is
/// counter-clockwise seen from inside the lumen (TriMesh convention).
///
/// Closed ascending end (colon.ascending_end = "closed"): a hemisphere of the mid-surface radius
/// r centred on the end point, meshed into the same shell. Its latitude rings are m =
/// ceil((π/2) r / h) steps apart in polar angle; ring i (latitude α_i = (π/2) i / m) carries
/// round(2π r cos α_i / h_c) nodes (h_c = 2π r / nodes_around, the tube's spacing around;
/// at least 5 and never more than the ring before), the pole one node. Consecutive rings are
/// joined by an angular merge (each triangle takes the next node in angle of either ring), the
/// pole by a fan. The first cap ring is the tube's first ring, so the cap shares its edges and
/// the shell is closed there. Cap nodes belong to "ascending" too: the scenario fixes all
/// ascending surface nodes (docs/reproduction.md, The scenario, colon), and the cap, the ascending
/// colon's blind end, with them.
Result<ColonMesh> build_colon_mesh(const ColonSpec& colon, double beta_rad, double element_size_m);

/// Unit normal (x1-x0)×(x2-x0)/|…| of triangle t.
Eigen::Vector3d triangle_normal(const TriMesh& m, int t);
/// Area of triangle t, m².
double triangle_area(const TriMesh& m, int t);

}  // namespace colonsim::geometry
