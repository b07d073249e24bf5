#pragma once
// Colonoscope as a position-only discrete elastic rod (docs/reproduction.md, The scenario,
// colonoscope).
//
// Energy (Bergou et al. 2008, "Discrete elastic rods", §4, with the twist term dropped):
//   stretch  E_s = ½ EA (|e_j| − l_j)² / l_j                              per segment j
//   bending  E_b = EI |κb_i|² / (2 l̄_i),  κb_i = 2 e_{i−1}×e_i / (|e_{i−1}||e_i| + e_{i−1}·e_i)
//            per interior node i, l̄_i = (l_{i−1} + l_i)/2, straight rest shape.
// |κb| = 2 tan(φ/2) for a turning angle φ, so E_b → EI φ²/(2 l̄) for small φ (Euler–Bernoulli).
// Twist is omitted: for an isotropic circular section, a straight rest shape and no applied
// torque, the twist energy decouples from bending and stays at zero (Bergou et al. 2008 §4.2,
// quasistatic twist with isotropic section). GJ is still computed and reported.
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "colonsim/job_spec.hpp"
#include "colonsim/model.hpp"
#include "colonsim/verify.hpp"

namespace colonsim::rod {

/// Section properties of a solid circular rod of diameter d.
struct Section {
  double radius_m = 0.0;        ///< m, d/2 (contact radius and hemispherical tip radius)
  double area_m2 = 0.0;         ///< m², π d²/4
  double ea_n = 0.0;            ///< N, E A
  double ei_nm2 = 0.0;          ///< N m², E π d⁴/64
  double gj_nm2 = 0.0;          ///< N m², G π d⁴/32, G = E / (2 (1 + ν))
  double mass_per_m = 0.0;      ///< kg/m, ρ A
  double wave_speed_m_s = 0.0;  ///< m/s, sqrt(E/ρ)
};

Section section_of(const ScopeSpec& scope);

/// A rod discretisation: reference nodes, segment rest lengths, lumped node masses.
struct Rod {
  Section section;
  std::vector<Eigen::Vector3d> x0;  ///< (n_nodes) m, reference positions; node 0 proximal
  std::vector<double> rest_length;  ///< (n_nodes − 1) m
  std::vector<double> mass;         ///< (n_nodes) kg, ρ A (l_{i−1} + l_i)/2
};

/// Straight rod from `proximal` along unit `axis`, total length L = scope.length_m; the last
/// node is the centre of the hemispherical tip, at L − d/2 from the proximal node.
/// Segment length close to `segment_m`.
Rod make_straight_rod(const ScopeSpec& scope, const Eigen::Vector3d& proximal,
                      const Eigen::Vector3d& axis, double segment_m);

/// Stretch energy of one segment (J) and its gradient g = ∂E/∂(x0, x1).
double stretch_energy(const Eigen::Vector3d& x0, const Eigen::Vector3d& x1, double rest_length,
                      double ea, Eigen::Vector3d* g0 = nullptr, Eigen::Vector3d* g1 = nullptr);

/// Bending energy at the middle node of (x0, x1, x2) (J) and its gradient (may be null).
double bend_energy(const Eigen::Vector3d& x0, const Eigen::Vector3d& x1, const Eigen::Vector3d& x2,
                   double voronoi_length, double ei, Eigen::Vector3d* g0 = nullptr,
                   Eigen::Vector3d* g1 = nullptr, Eigen::Vector3d* g2 = nullptr);

/// Total elastic energy (J); adds −∂E/∂x to f (same size as x) when f is not null.
double elastic_energy(const Rod& rod, const std::vector<Eigen::Vector3d>& x,
                      std::vector<Eigen::Vector3d>* f = nullptr);

/// Critical time step of the undamped rod, s: min over segments of l/c (axial) and
/// l²/(2 sqrt(EI/ρA)) (bending, from the 4th-difference operator's largest eigenvalue 16/l⁴).
double critical_dt(const Rod& rod);

/// Verification cases (colonsim verify, module "rod"): Euler buckling, elastica, wave speed.
std::vector<VerifyCase> verify_cases();

/// The rod's elastic forces as a contributor (kInternal of `body`). Items: the n − 1 stretch
/// segments, then the n − 2 bending hinges; each writes 3 nodal slots.
class RodForces : public ForceContributor {
 public:
  RodForces(Rod rod, int body, int first_node);
  [[nodiscard]] std::string name() const override { return "rod"; }
  [[nodiscard]] ForceKind kind() const override { return ForceKind::kInternal; }
  [[nodiscard]] int body() const override { return body_; }
  Result<Ok> prepare(const StepContext& ctx) override;
  [[nodiscard]] std::size_t num_items() const override { return nodes_.size() / 3; }
  void compute(const StepContext& ctx, std::size_t begin, std::size_t end) override;
  Result<Ok> finish(const StepContext& ctx) override;
  void gather(const StepContext& ctx, std::size_t n0, std::size_t n1,
              const ForceTarget& out) const override;
  [[nodiscard]] double potential_energy() const override { return energy_; }
  /// The last evaluation's energy (checkpoints); the rod has no history.
  void save_state(StateWriter& out) const override { out.f64(energy_); }
  bool restore_state(StateReader& in) override { return in.f64(energy_); }
  [[nodiscard]] const Rod& rod() const { return rod_; }

 private:
  Rod rod_;
  int body_, first_;
  std::vector<int> nodes_;    ///< (n_items × 3) global ids, −1 = none
  std::vector<double> kmax_;  ///< (n_items) N/m, stiffness bound per item
  std::vector<Vec3> slots_;   ///< (n_items × 3) N
  std::vector<double> e_;     ///< (n_items) J
  SlotGather gather_;
  bool built_ = false;
  double energy_ = 0.0;
};

}  // namespace colonsim::rod
