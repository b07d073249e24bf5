#pragma once
// Penalty contact between the scope (capsules of radius d/2 along the rod) and the colon wall's
// inner surface (the triangulated mid-surface offset by t/2 towards the lumen).
//
// Per (segment, triangle) pair: gap g = dist(segment, triangle) − (r + t/2).
//   elastic   E = ½ k g² for g < 0, normal n from the triangle's closest point to the segment's
//   damping   f_d = −c v_n, c = 2 ζ sqrt(k m_eff), m_eff = m_rod m_wall / (m_rod + m_wall)
//   total normal force f_n = max(0, −k g − c v_n) (no adhesion)
//   friction, regularised: f_t = −μ f_n v_t / sqrt(|v_t|² + ε²); it creeps at
//             v_t = ε r / sqrt(1 − r²) under a tangential load r μ f_n, r < 1. Near v_t = 0 it is
//             a damper c = μ f_n / ε, explicit: ε is raised to dt μ f_n / μ_p (μ_p the pair's
//             effective mass) where that is larger, so that c ≤ μ_p / dt (it chattered before)
//   friction, stick (default): an elastic tangential spring with slip (the penalty Coulomb model of
//             LS-DYNA's contacts, Hallquist, LS-DYNA Theory Manual, "Friction"): per pair the
//             tangential displacement u_t += v_t dt (kept in the tangent plane), trial force
//             f* = −k_t u_t (k_t = the normal penalty's current tangent), f_t = f* if |f*| ≤ μ f_n,
//             else μ f_n f*/|f*| with u_t = −f_t/k_t. Below μ f_n the pair sticks (no creep); u_t
//             is reset when the pair separates.
// Forces go to the nodes with the closest points' barycentric weights (the distance gradient).
// Closest points: Ericson, "Real-Time Collision Detection" (2005), §5.1.5 and §5.1.9.
#include <array>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "colonsim/model.hpp"
#include "colonsim/verify.hpp"

namespace colonsim::contact {

/// Closest points of a segment (a0, a1) and a triangle (y0, y1, y2).
struct Closest {
  double distance = 0.0;       ///< m
  double s = 0.0;              ///< 1, point on the segment = (1 − s) a0 + s a1
  Eigen::Vector3d w{1, 0, 0};  ///< 1, barycentric weights of the triangle point
};

/// Point–triangle closest point; returns barycentric weights.
Eigen::Vector3d closest_point_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& y0,
                                       const Eigen::Vector3d& y1, const Eigen::Vector3d& y2);

/// Segment–segment closest parameters (s on p, u on q), each in [0, 1].
void closest_segment_segment(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                             const Eigen::Vector3d& q0, const Eigen::Vector3d& q1, double& s,
                             double& u);

/// Segment–triangle closest points (the segment is assumed not to cross the triangle).
Closest closest_segment_triangle(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                                 const Eigen::Vector3d& y0, const Eigen::Vector3d& y1,
                                 const Eigen::Vector3d& y2);

/// Penalty of penetration δ = −g ≥ 0 with hardening depth δ_h (m; 0 = linear):
/// U = k (δ²/2 + δ⁴/(4 δ_h²)) J, f = k (δ + δ³/δ_h²) N, tangent k (1 + 3 δ²/δ_h²) N/m.
struct Penalty {
  double energy_j = 0.0, force_n = 0.0, tangent_n_m = 0.0;
};
Penalty penalty(double penetration_m, double k, double hardening_depth_m);

/// Elastic penalty energy of one pair (J) and its gradient on the 2 + 3 nodes (may be null).
/// `offset` = r + t/2 (m), `k` N/m, `hardening_depth` m (see Penalty).
double pair_energy(const std::array<Eigen::Vector3d, 2>& a, const std::array<Eigen::Vector3d, 3>& y,
                   double offset, double k, std::array<Eigen::Vector3d, 2>* ga = nullptr,
                   std::array<Eigen::Vector3d, 3>* gy = nullptr, double hardening_depth = 0.0);

enum class FrictionLaw { kRegularized, kStick };

struct Params {
  double stiffness_n_m = 1e4;       ///< N/m, per pair, at zero penetration
  double hardening_depth_m = 0.0;   ///< m, δ_h of the hardening penalty (0 = linear)
  double offset_m = 0.0;            ///< m, r_scope + t_wall / 2
  double damping_ratio = 0.0;       ///< 1, fraction of critical, per pair
  double friction = 0.0;            ///< 1, Coulomb μ
  double slip_velocity_m_s = 1e-3;  ///< m/s, ε of the regularised friction
  FrictionLaw friction_law = FrictionLaw::kStick;
  /// 1, stick law: k_t = factor × the normal penalty's tangent at the current penetration
  double tangential_stiffness_factor = 1.0;
  double margin_m = 3e-3;  ///< m, pair-list skin: pairs are rebuilt when motion exceeds it
  /// The dashpot's damped limit per active pair enters the stable step
  /// (RodWallContact::stable_dt_limit_s). Off: the step is the Gershgorin stiffness bound only
  /// (the scenario's default, docs/solver.md "Stable step with explicit dampers").
  bool dashpot_in_step = true;
};

/// Verification cases (colonsim verify, module "contact").
std::vector<VerifyCase> verify_cases();

/// Forces of one pair with damping and friction. x, v: the 2 segment nodes then the 3 triangle
/// nodes; m_rod, m_wall: lumped masses at the closest points (kg). Fills conservative (fc) and
/// dissipative (fd) nodal forces (N). Returns the gap g (m); forces are zero when g >= 0.
/// Stick law: `slip` is the pair's tangential displacement u_t (m, rod relative to wall),
/// advanced by dt_s (s) and updated in place; null or the regularised law ignore it.
/// Regularised law with dt_s > 0: ε is raised to dt_s μ f_n Σ w_i² / m_i where that is larger (the
/// explicit damper's deadbeat slope); inverse_mass (1/kg per node, 0 = rigid; null: 1 / m).
struct PairForces {
  double gap_m = 0.0;
  double energy_j = 0.0;                ///< J, penalty energy (Penalty) when g < 0
  double tangent_n_m = 0.0;             ///< N/m, penalty tangent stiffness (k at g >= 0)
  double normal_force_n = 0.0;          ///< N, f_n ≥ 0
  double damping_n_s_m = 0.0;           ///< N s/m, dashpot c = 2 ζ sqrt(k m_eff) when g < 0
  std::array<Eigen::Vector3d, 5> fc{};  ///< N, elastic penalty forces
  std::array<Eigen::Vector3d, 5> fd{};  ///< N, damping and friction forces
  Eigen::Vector3d w{1, 0, 0};           ///< triangle weights of the closest point
  double s = 0.0;                       ///< segment parameter of the closest point
};
PairForces pair_forces(const std::array<Eigen::Vector3d, 5>& x,
                       const std::array<Eigen::Vector3d, 5>& v, const std::array<double, 5>& m,
                       const Params& p, Eigen::Vector3d* slip = nullptr, double dt_s = 0.0,
                       const std::array<double, 5>* inverse_mass = nullptr);

/// s, the stable step of one pair's normal mode: stiffness k (N/m) and an explicit dashpot c
/// (N s/m) acting on the relative velocity v_n = Σ w_i v_i · n, whose effective mass is
/// 1 / inv_mass_kg, inv_mass_kg = Σ w_i² / m_i (1/kg; exact for a pair alone). Central differences
/// with the dashpot on v(n−½) are stable for dt² k/(4 μ) + dt c/(2 μ) < 1, i.e.
/// dt < 2 / (a + sqrt(a² + ω²)), ω² = k / μ, a = c / (2 μ) (Belytschko, Liu & Moran 2014, §6.2:
/// (2/ω)(sqrt(1 + ζ²) − ζ)).
double pair_damped_step_s(double k_n_m, double c_n_s_m, double inv_mass_kg);

/// Rod-vs-wall contact as a force contributor (kContact). A contact is counted once per pair of
/// closest features (rod node or segment interior; wall vertex, edge or face): when several
/// (segment, triangle) pairs resolve to the same features (a capsule against a shared vertex or
/// edge), only the first is kept, so the penalty does not multiply with the valence. Broad phase: a
/// uniform spatial hash of the rod's inflated segment boxes, queried by every wall triangle
/// (O(n_tri + n_seg)), kept as a Verlet pair list with skin margin_m: rebuilt when the largest rod
/// displacement plus the largest wall displacement since the last build exceeds the skin.
class RodWallContact : public ForceContributor {
 public:
  /// rod_first/n_rod: global ids of the rod nodes (segments i, i+1); wall_first: global id of
  /// wall node 0; triangles: wall connectivity in wall-local ids.
  RodWallContact(int rod_first, int n_rod, int wall_first,
                 const std::vector<std::array<int, 3>>& triangles, int n_wall, Params p);

  [[nodiscard]] std::string name() const override { return "rod_wall_contact"; }
  [[nodiscard]] ForceKind kind() const override { return ForceKind::kContact; }
  Result<Ok> prepare(const StepContext& ctx) override;
  [[nodiscard]] std::size_t num_items() const override { return pairs_.size(); }
  void compute(const StepContext& ctx, std::size_t begin, std::size_t end) override;
  Result<Ok> finish(const StepContext& ctx) override;
  void gather(const StepContext& ctx, std::size_t n0, std::size_t n1,
              const ForceTarget& out) const override;
  [[nodiscard]] double potential_energy() const override { return energy_; }
  /// s, with Params::dashpot_in_step: the damped limit of the active pairs' normal modes
  /// (pair_damped_step_s, each pair alone, fixed or driven nodes rigid), smallest over the pairs.
  /// Infinity otherwise, and without a dashpot (ζ = 0: the Gershgorin stiffness bound covers the
  /// pair).
  [[nodiscard]] double stable_dt_limit_s(const double* inverse_mass) const override;
  /// s, the smallest damped limit of the active pairs' normal modes, as stable_dt_limit_s, but
  /// whether or not Params::dashpot_in_step (infinity without a dashpot or an active pair).
  [[nodiscard]] double dashpot_pair_limit_s(const double* inverse_mass) const;

  /// The pair list, its reference positions, the stick law's slips and the last evaluation's
  /// totals (checkpoints).
  void save_state(StateWriter& out) const override;
  bool restore_state(StateReader& in) override;

  [[nodiscard]] const Params& params() const { return p_; }
  [[nodiscard]] double normal_force_n() const { return normal_force_; }
  [[nodiscard]] double max_penetration_m() const { return max_pen_; }
  [[nodiscard]] int active_pairs() const { return active_; }
  [[nodiscard]] long long rebuilds() const { return rebuilds_; }

  /// Candidate (segment, triangle) pairs from the hash, sorted; for testing against brute force.
  [[nodiscard]] std::vector<std::pair<int, int>> hashed_pairs(const std::vector<Vec3>& x) const;
  /// Candidate pairs by testing every box pair, sorted.
  [[nodiscard]] std::vector<std::pair<int, int>> brute_force_pairs(
      const std::vector<Vec3>& x) const;

 private:
  int rod_first_, n_rod_, wall_first_, n_wall_;
  std::vector<std::array<int, 3>> tri_;  ///< global ids
  Params p_;
  std::vector<std::pair<int, int>> pairs_;  ///< (segment, triangle)
  std::vector<Vec3> x_ref_;                 ///< (n_rod + n_wall) positions at the last build
  bool built_ = false;
  std::size_t n_nodes_ = 0;  ///< model nodes the gather table spans (set by the first build)
  SlotGather gather_;
  /// gather_ and the per-item slots sized for pairs_ over n_nodes model nodes.
  void size_for_pairs(std::size_t n_nodes);
  // Per-item slots (size pairs_).
  std::vector<std::array<Vec3, 5>> fc_, fd_;
  std::vector<double> e_item_, pen_item_, fn_item_, k_item_;
  std::vector<double> kn_item_, c_item_;  ///< N/m, N s/m: normal tangent k and dashpot c per pair
  std::vector<std::array<long long, 2>> feature_;  ///< (rod feature, wall feature) per pair
  std::vector<Vec3> slip_;  ///< m, stick law: tangential displacement u_t per pair (kept across
                            ///< pair-list rebuilds for the pairs that persist)
  std::vector<std::array<double, 5>> w_item_;  ///< |weights| of the closest points per pair
  /// (pairs × 5) N/m, Gershgorin row sum 2 k |w_i| of the pair's penalty stiffness at its nodes
  std::vector<std::array<double, 5>> k_slot_;
  double energy_ = 0.0, normal_force_ = 0.0, max_pen_ = 0.0;
  int active_ = 0;
  long long rebuilds_ = 0;
};

}  // namespace colonsim::contact
