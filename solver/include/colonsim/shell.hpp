#pragma once
// Thin shell triangle: constant-strain hyperelastic membrane plus discrete hinge bending
// (docs/solver.md, "Shell element").
//   Membrane: W_e = A0 t0 W(C), C = F^T F, F = [x1-x0, x2-x0] Dm^-1 (3x2), Dm the reference
//             edge matrix in the element's reference tangent frame.
//   Bending:  rotation-free, from the dihedral angles theta_e of the triangle's edges (as in
//             Grinspun et al., "Discrete Shells", SCA 2003), combined per triangle into a constant
//             curvature as in Onate & Zarate's rotation-free triangle (IJNME 47, 2000):
//             W_T = s_T(C_T) s_b A_T / 2 dth^T G_T dth,  dth_e = theta_e - theta0_e,
//             G_T = (L_T D_b^-1 L_T^T)^-1,  theta = L_T kappa exactly for quadratic
//             deflections (L_T from the reference geometry), D_b = D [[1,nu,0],[nu,1,0],
//             [0,0,(1-nu)/2]], D = E t^3 / (12 (1 - nu^2)). A free edge (no hinge) drops its row:
//             the energy is then minimal over the unconstrained curvature (M_nn = 0).
//             s_T = (t/t0)^3 cbar(C_T)/cbar(I) (mr3_bending_ratio, C_T of the triangle's membrane,
//             t/t0 = lambda3) for MR3 (or an effect's MR3 base); s_T = 1 for SVK. The forces are
//             -grad W_T, including -W0_T grad s_T on the triangle's nodes.
#include <array>
#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "colonsim/material.hpp"
#include "colonsim/material_effects.hpp"
#include "colonsim/mesh.hpp"
#include "colonsim/model.hpp"
#include "colonsim/result.hpp"

namespace colonsim {

struct ShellParams {
  ShellMaterial material = MooneyRivlin3{};
  double density_kg_m3 = 1040.0;  ///< kg/m^3
  double thickness_m = 0.002;     ///< m
  double bending_scale = 1.0;     ///< 1, s_b: 1 = calibrated to D, 0 = membrane only
  std::string body_name = "colon";
  /// When set, the membrane uses this material (MR3 plus a calibration effect, with
  /// per-element history; colonsim/material_effects.hpp) instead of `material`, and the
  /// bending stiffness its small-strain modulus at F = I, scaled at the current stretch by the
  /// ratio s_T of its MR3 base (the effect itself does not enter s_T).
  std::optional<EffectMaterial> effect;
  /// (n_tri) unit reference fibre directions, projected on each triangle (anisotropy).
  std::vector<Vec3> fibre_direction;
};

/// Per-element reference data of the membrane (56 bytes).
struct MembraneRef {
  std::array<int, 3> n;  ///< global node ids
  double dinv[4];        ///< Dm^-1, row-major (1/m)
  double vol;            ///< m^3, A0 t0
};

/// Per-element reference factors of the membrane stiffness bound (ShellBody internals): the
/// shape-gradient sums a, b, c (1/m^2) and lam, the largest eigenvalue of [[a, b], [b, c]] (1/m^2).
struct MembraneBound {
  double a, b, c, lam;
};

/// Per-hinge reference data: edge (n0, n1), wings n2 (side of triangle a), n3.
struct HingeRef {
  std::array<int, 4> n;  ///< global node ids
  double cos0;           ///< 1, cos theta0
  double sin0;           ///< 1, sin theta0
  double theta0;         ///< rad, reference dihedral angle
};

/// Per-triangle bending data (one per triangle, aligned with the membrane elements).
struct BendRef {
  std::array<int, 3> hinge;  ///< hinge ids of the triangle's edges, -1 on a free edge
  double g[6];               ///< J, s_b A_T G_T (symmetric: 00, 11, 22, 01, 02, 12)
  double gmax;               ///< J, upper bound of the largest eigenvalue of s_b A_T G_T
};

class ShellBody : public ForceContributor {
 public:
  /// Adds the mesh's nodes to `model` as a new body with lumped masses rho t A / 3, builds the
  /// elements and hinges, and appends the body to model.forces. Errors: "invalid_model"
  /// (degenerate triangle, non-manifold edge, bad parameters).
  static Result<std::shared_ptr<ShellBody>> add_to(Model& model, const TriMesh& mesh,
                                                   const ShellParams& params);

  [[nodiscard]] std::string name() const override { return params_.body_name; }
  [[nodiscard]] ForceKind kind() const override { return ForceKind::kInternal; }
  [[nodiscard]] int body() const override { return body_; }
  /// Three phases per force evaluation: 0 = hinges (angle change and its gradient), 1 = triangles
  /// (membrane forces, bending moments mu_T = s_b A_T G_T dtheta, energies, stiffness bounds),
  /// 2 = hinges (each hinge's force (mu_a + mu_b) grad theta, once). gather() adds the membrane
  /// slots and minus the hinge slots per node in a fixed order. compute() is phase 1 only.
  [[nodiscard]] std::size_t num_items() const override { return mem_.size(); }
  [[nodiscard]] int num_phases() const override { return 3; }
  [[nodiscard]] std::size_t phase_items(int phase) const override {
    return phase == 1 ? mem_.size() : hinge_.size();
  }
  void compute(const StepContext& ctx, std::size_t begin, std::size_t end) override;
  void compute_phase(const StepContext& ctx, int phase, std::size_t begin,
                     std::size_t end) override;
  /// Commits the effect history when the time moves on (serial).
  Result<Ok> prepare(const StepContext& ctx) override;
  Result<Ok> finish(const StepContext& ctx) override;
  void gather(const StepContext& ctx, std::size_t node_begin, std::size_t node_end,
              const ForceTarget& out) const override;
  [[nodiscard]] double potential_energy() const override { return energy_; }
  /// The last evaluation's energy and the effect history (checkpoints).
  void save_state(StateWriter& out) const override {
    out.f64(energy_);
    effects_.save_state(out);
  }
  bool restore_state(StateReader& in) override {
    return in.f64(energy_) && effects_.restore_state(in);
  }

  [[nodiscard]] int first_node() const { return first_node_; }  ///< global id of mesh node 0
  [[nodiscard]] std::size_t num_elements() const { return mem_.size(); }
  [[nodiscard]] std::size_t num_hinges() const { return hinge_.size(); }
  [[nodiscard]] double plate_stiffness_n_m() const { return d_plate_; }  ///< N m, D
  [[nodiscard]] const std::vector<MembraneRef>& elements() const { return mem_; }
  [[nodiscard]] const std::vector<HingeRef>& hinges() const { return hinge_; }
  /// Effect material, fibre directions and per-element history (inactive without one).
  [[nodiscard]] const EffectField& effects() const { return effects_; }
  [[nodiscard]] std::size_t num_bending() const { return bend_.size(); }
  /// Node ids of bending item b (triangle b): (3 edges x 4 hinge nodes), -1 where an edge is
  /// free.
  [[nodiscard]] std::array<int, 12> bending_nodes(std::size_t b) const;
  /// Vectorised kernels (core/shell_simd.hpp) for the hinges and the MR3 membrane with bending;
  /// on by default. Off, or for another material, an effect material or a shell without
  /// bending, the scalar reference kernels run. Both give the same forces bit for bit.
  void set_fast_kernels(bool on) { fast_enabled_ = on; }
  /// True when the vectorised kernels run (enabled and applicable).
  [[nodiscard]] bool fast_kernels() const { return fast_enabled_ && fast_ != nullptr; }
  /// The instruction set of the vectorised kernels on this CPU ("x86-64-v4", "x86-64-v3",
  /// "x86-64").
  [[nodiscard]] static const char* fast_kernels_isa();
  /// Bytes of reference data, slots and gather tables, per element.
  [[nodiscard]] double memory_bytes_per_element() const;

  /// J, membrane energy of element e at positions x (global array). For tests.
  [[nodiscard]] double element_energy(std::size_t e, const std::vector<Vec3>& x) const;
  /// J, bending energy of triangle b at positions x.
  [[nodiscard]] double bending_energy(std::size_t b, const std::vector<Vec3>& x) const;
  /// N, nodal forces of element e (3 nodes) / bending item b (bending_nodes(b)) at x: -dW/dx.
  void element_forces(std::size_t e, const std::vector<Vec3>& x, Vec3 f[3]) const;
  void bending_forces(std::size_t b, const std::vector<Vec3>& x, Vec3 f[12]) const;

  /// Per-element fields at x: largest in-plane principal stretch (1), and Cauchy stress
  /// principal values (Pa) of the membrane.
  struct ElementField {
    double max_stretch = 1.0;
    double min_stretch = 1.0;
    double cauchy_max_pa = 0.0;
    double cauchy_min_pa = 0.0;
  };
  [[nodiscard]] std::vector<ElementField> element_fields(const std::vector<Vec3>& x) const;
  /// 1, the largest of 1 and every element's max_stretch at x (element_fields' value, without its
  /// stresses: the run samples it every kSummaryIntervalS).
  [[nodiscard]] double peak_stretch(const std::vector<Vec3>& x) const;

 private:
  ShellParams params_;
  int body_ = -1, first_node_ = 0;
  double d_plate_ = 0.0, energy_ = 0.0;
  std::vector<MembraneRef> mem_;
  std::vector<MembraneBound> mem_k_;  ///< (n_elem) reference factors of the stiffness bound
  std::vector<HingeRef> hinge_;
  std::vector<BendRef> bend_;
  std::vector<std::array<int, 2>> hinge_mu_;  ///< (n_hinge) indices into mu_ of its 2 triangles
  // Per-step slots (compute_phase), struct of arrays. Hinge slot s = j n_hinge + h (node j of
  // hinge h), membrane slot s = a n_elem + e (node a of element e); component k of a slot at
  // k 4 n_hinge + s (hinge_g_) and k 3 n_elem + s (mem_f_).
  std::vector<double> hinge_g_;    ///< (12 n_hinge) rad/m, grad theta (phase 0); N, times
                                   ///< mu_a + mu_b: the hinge's force with minus sign (phase 2)
  std::vector<double> hinge_dth_;  ///< (n_hinge + 1) rad, theta - theta0 in (-pi, pi] (phase 0)
  std::vector<double> hinge_g2_;   ///< (n_hinge + 1) rad^2/m^2, sum_j |grad_j theta|^2 (phase 0)
  std::vector<char> hinge_bad_;    ///< (n_hinge) 1 = degenerate (phase 0)
  std::vector<double> mem_f_;      ///< (9 n_elem) N, membrane nodal forces (phase 1)
  std::vector<double> mu_;         ///< (3 n_elem) N m, moments s_b A G dth, edge k at k n_elem + e
  std::vector<double> w_;          ///< (n_elem) J, membrane + bending energy (phase 1)
  std::vector<double> km_, kb_;    ///< (n_elem) N/m, membrane / bending eigenvalue bounds
  std::vector<char> bad_;          ///< (n_elem) 1 = inverted or collapsed (phase 1)
  // Gather tables (CSR over local node ids i = global - first_node_). Node i: membrane slots (3 e +
  // a) in [gf_off_[2i], gf_off_[2i+1]), hinge slots (4 h + j) in [gf_off_[2i+1], gf_off_[2i+2]),
  // both increasing; triangles whose bending stencil holds i in [gk_off_[i], gk_off_[i+1]).
  std::vector<int> gf_off_, gf_slot_, gk_off_, gk_tri_;
  EffectField effects_;  ///< active when params_.effect is set
  /// Bending scaled by s(C) = (t/t0)^3 cbar(C)/cbar(I) of this MR3 law (mr3_bending_ratio); false
  /// (SVK): s = 1.
  bool bend_mr3_ = false;
  MooneyRivlin3 bend_mat_{};
  struct FastKernels;                  ///< struct-of-arrays data of the vectorised kernels
  std::shared_ptr<FastKernels> fast_;  ///< null when they do not apply
  bool fast_enabled_ = true;
  void build_fast();
  void build_gather(std::size_t n_nodes);
  double bend_item(std::size_t b, const Vec3* x, Vec3 f[12], bool& ok) const;
  Result<Ok> build_bending(const TriMesh& mesh, int node_offset);
};

/// A follower pressure on a triangle mesh's nodes: f_node = p(t) A n / 3 per triangle, n the
/// unit normal of (x1-x0) x (x2-x0). Positive p pushes along n.
class PressureLoad : public ForceContributor {
 public:
  PressureLoad(std::vector<std::array<int, 3>> tri_global, std::size_t n_nodes,
               std::function<double(double t_s)> pressure_pa);
  [[nodiscard]] std::string name() const override { return "pressure"; }
  [[nodiscard]] ForceKind kind() const override { return ForceKind::kExternal; }
  [[nodiscard]] std::size_t num_items() const override { return tri_.size(); }
  void compute(const StepContext& ctx, std::size_t begin, std::size_t end) override;
  void gather(const StepContext& ctx, std::size_t node_begin, std::size_t node_end,
              const ForceTarget& out) const override;

 private:
  std::vector<std::array<int, 3>> tri_;
  std::function<double(double)> p_;
  std::vector<Vec3> slot_;
  SlotGather gather_;
};

// ---- Simple meshes for verification and benchmarks (the colon mesh is in geometry/) ----

/// Flat plate [0, lx] x [0, ly] in z = 0 with normals +z. Pattern kStructured: nx × ny
/// rectangles each cut by one diagonal. kColumns: columns of nodes at x = i lx / nx, alternate
/// columns offset by half a spacing in y (near-equilateral triangles when
/// ly/ny = 2/sqrt(3) lx/nx), straight edges x = 0 and x = lx.
/// Node sets: "left" (x = 0), "right" (x = lx), "bottom" (y = 0), "top" (y = ly),
/// "boundary", "interior".
enum class PlatePattern { kStructured, kColumns };
TriMesh make_plate_mesh(double lx, double ly, int nx, int ny, PlatePattern pattern);

/// Open circular cylinder, axis z from 0 to length, radius r: n_axial + 1 rings of n_circ
/// nodes, alternate rings rotated by half a spacing. Normals point outward.
/// Node sets: "end0", "end1", "mid" (ring nearest z = length/2).
TriMesh make_cylinder_mesh(double radius, double length, int n_circ, int n_axial);

/// Moves every interior node of `mesh` by up to `amplitude` (fraction of the local spacing
/// `h`, m) in x and y with a fixed pseudo-random sequence (seeded by `seed`).
void distort_interior(TriMesh& mesh, double h, double amplitude, unsigned seed);

}  // namespace colonsim
