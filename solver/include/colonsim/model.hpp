#pragma once
// The multi-body model the explicit integrator advances (docs/solver.md, "Model interface").
//
// A Model is a flat node array shared by every body (colon shell, scope rod, ...), a list of
// force contributors (shell elements, rod elements, contact, loads) and the kinematic
// constraints. Contributors are evaluated by the integrator in three phases per force
// evaluation, so that the result never depends on the thread count:
//   1. prepare()            serial: broad phase, pair lists, buffer sizes;
//   2. compute(begin, end)  parallel over items [begin, end), writing only per-item slots
//                           (or compute_phase(p, begin, end) for p < num_phases(), with a
//                           barrier between phases);
//   3. finish()             serial: fixed-order reductions (energy, failure flags);
//   4. gather(n0, n1, out)  parallel over nodes [n0, n1): adds per-item slots to the nodes in
//                           an order that depends only on the data (SlotGather does this).
// Changes to this header are additive only.
#include <cstddef>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "colonsim/result.hpp"
#include "colonsim/state_io.hpp"

namespace colonsim {

using Vec3 = Eigen::Vector3d;

/// Every node of every body. SoA: one flat array per field, all of length size().
struct NodeArrays {
  std::vector<Vec3> x0;      ///< (n) m, reference positions
  std::vector<Vec3> x;       ///< (n) m, current positions
  std::vector<Vec3> v;       ///< (n) m/s, velocities (half-step velocity inside the integrator)
  std::vector<double> mass;  ///< (n) kg, lumped mass, > 0 (mass scaling adds to it)
  std::vector<int> body;     ///< (n) body id of the node, index into Model::body_names

  [[nodiscard]] std::size_t size() const { return x.size(); }
};

/// Read-only view of the state at one force evaluation.
struct StepContext {
  double t_s = 0.0;    ///< s, time of this evaluation
  double dt_s = 0.0;   ///< s, the step that follows (initial estimate at t = 0)
  long long step = 0;  ///< steps taken so far
  /// true: gather() must fill ForceTarget::stiffness (and ForceTarget::damping_rate)
  bool want_stiffness = false;
  const NodeArrays* nodes = nullptr;  ///< positions x are current; velocities v are v(t - dt/2)
  /// (n) 1/kg or nullptr: the inverse mass the next velocity update uses, 0 on nodes whose
  /// velocity is prescribed (fixed or driven in all components). Set by the Integrator.
  const double* inverse_mass = nullptr;
};

/// Where gather() adds its nodal forces. Arrays are indexed by global node id (size n).
struct ForceTarget {
  Vec3* conservative = nullptr;  ///< N, forces derived from a potential (elastic, penalty, loads)
  Vec3* dissipative = nullptr;   ///< N, velocity-dependent forces (contact damping, friction)
  /// N/m or nullptr. When StepContext::want_stiffness: add, for every node of every item, an
  /// upper bound of that item's largest stiffness eigenvalue (e.g. 2k for a spring of
  /// stiffness k). The integrator takes dt = safety * 2 / sqrt(max_i k_i / m_i).
  double* stiffness = nullptr;
  /// 1/s or nullptr. When StepContext::want_stiffness: add, for every node of every item whose
  /// force is a damper evaluated explicitly from v(n-1/2) (f = -c v), an upper bound of the item's
  /// largest damping eigenvalue divided by the node's mass (alpha for f = -alpha m v). The step
  /// then obeys dt <= 2 / (sqrt(omega^2 + (r/2)^2) + r/2), r this rate (BLM 2014 §6.2:
  /// dt <= (2/omega)(sqrt(1 + zeta^2) - zeta), zeta = r / (2 omega)).
  double* damping_rate = nullptr;
  /// W or nullptr: for a dissipative force relative to a moving frame (RelativeDamping's
  /// f = -alpha m (v - u), u = v_d tau the prescribed sliding), the power f . u that the frame's
  /// prescribed motion delivers through it, per node. The force is unchanged (it stays in
  /// `dissipative`); the integrator books this power as external work and the rest of the
  /// force's work as damping, so the damping is the dissipation -f . (v - u) = alpha m |v - u|^2
  /// of the relative motion (0 for a scope sliding exactly at the drive's speed).
  double* drive_power = nullptr;
};

/// How the integrator books a contributor's energy.
enum class ForceKind {
  kInternal,  ///< strain energy of one body: potential_energy() -> internal energy of body()
  kContact,   ///< interaction: potential_energy() -> contact energy
  kExternal,  ///< applied load: its work is integrated by the integrator (trapezoidal rule)
};

/// Something that produces nodal forces: elements of a body, contact, a load.
/// Implementations keep their scratch in per-item slots, never in shared mutable members
/// touched by compute().
class ForceContributor {
 public:
  virtual ~ForceContributor() = default;
  [[nodiscard]] virtual std::string name() const = 0;
  [[nodiscard]] virtual ForceKind kind() const = 0;
  /// Body id whose internal energy this is (kInternal only); -1 otherwise.
  [[nodiscard]] virtual int body() const { return -1; }

  /// Serial, once per force evaluation, before compute(). May resize per-item storage.
  virtual Result<Ok> prepare(const StepContext& /*ctx*/) { return Ok{}; }
  /// Number of independent work items for this evaluation (valid after prepare()).
  [[nodiscard]] virtual std::size_t num_items() const = 0;
  /// Evaluates items [begin, end) into per-item slots. Called concurrently on disjoint ranges;
  /// must write nothing but the slots of those items. Record failures in per-item flags.
  virtual void compute(const StepContext& ctx, std::size_t begin, std::size_t end) = 0;
  /// Number of compute phases (>= 1). Phase p of every item finishes before any item of phase
  /// p + 1 starts (a barrier), so phase p + 1 may read the slots phase p wrote (e.g. per-hinge
  /// angles, then per-triangle moments). The default is the single phase compute().
  [[nodiscard]] virtual int num_phases() const { return 1; }
  /// Number of items of phase p (valid after prepare()); the default is num_items().
  [[nodiscard]] virtual std::size_t phase_items(int /*phase*/) const { return num_items(); }
  /// Evaluates items [begin, end) of phase p, like compute(); the default calls compute().
  virtual void compute_phase(const StepContext& ctx, int /*phase*/, std::size_t begin,
                             std::size_t end) {
    compute(ctx, begin, end);
  }
  /// Serial, after every item is computed: reduce energies in a fixed order, report failures
  /// (Error codes from result.hpp: "element_inversion", "nan", "penetration", ...).
  virtual Result<Ok> finish(const StepContext& /*ctx*/) { return Ok{}; }
  /// Adds this contributor's forces on nodes [node_begin, node_end) to `out`. Called
  /// concurrently on disjoint node ranges; the per-node summation order must not depend on
  /// the ranges.
  virtual void gather(const StepContext& ctx, std::size_t node_begin, std::size_t node_end,
                      const ForceTarget& out) const = 0;
  /// J, potential energy at the last evaluation (kInternal, kContact). Ignored for kExternal.
  [[nodiscard]] virtual double potential_energy() const { return 0.0; }
  /// s, the largest stable step of this contributor's explicit forces on a relative velocity of
  /// several nodes (a contact dashpot), which ForceTarget::damping_rate can only bound with a
  /// large overestimate (a per-node Gershgorin sum). Called serially after every evaluation with
  /// want_stiffness, after mass scaling; inverse_mass (n, 1/kg) as in StepContext. The integrator
  /// takes kDampedStepFraction of it. Default: no limit.
  [[nodiscard]] virtual double stable_dt_limit_s(const double* /*inverse_mass*/) const {
    return std::numeric_limits<double>::infinity();
  }
  /// Checkpoints (colonsim/run.hpp, RunObserver::on_checkpoint): appends the state this
  /// contributor carries from one force evaluation to the next (material history, pair lists,
  /// the potential energy of the last evaluation) as raw bytes. Slots that every evaluation
  /// rewrites before reading are not state. Default: none.
  virtual void save_state(StateWriter& /*out*/) const {}
  /// Reads back what save_state wrote, into a contributor built from the same model and
  /// initialised (Integrator::initialize). False (in.ok() false) when the bytes do not fit.
  virtual bool restore_state(StateReader& in) { return in.ok(); }
};

/// Deterministic item-slot -> node scatter, for contributors whose items write nk nodal
/// force slots each. Build once from a fixed connectivity (or rebuild in prepare()).
class SlotGather {
 public:
  /// item_nodes: (n_items × nk) global node ids; a negative id means "no node".
  void build(std::size_t n_nodes, const std::vector<int>& item_nodes, int nk);
  /// f[i] += sum of slots[s] over the slots s of node i, in increasing s, for i in [n0, n1).
  /// slots: (n_items × nk) forces, laid out like item_nodes.
  void add_vec3(const Vec3* slots, std::size_t n0, std::size_t n1, Vec3* f) const;
  /// k[i] += sum of per_item[s / nk] over the slots s of node i (one scalar per item).
  void add_item_scalar(const double* per_item, std::size_t n0, std::size_t n1, double* k) const;
  /// k[i] += sum of per_slot[s] over the slots s of node i (one scalar per slot).
  void add_slot_scalar(const double* per_slot, std::size_t n0, std::size_t n1, double* k) const;
  [[nodiscard]] std::size_t memory_bytes() const;

 private:
  int nk_ = 1;
  std::vector<int> offset_;  ///< (n_nodes + 1) CSR offsets into slot_
  std::vector<int> slot_;    ///< slot indices, sorted per node
};

/// Velocity component along `direction` held at zero on `nodes` while t in [t0_s, t1_s)
/// (the scenario's "birth and death" lateral constraint).
struct DirectionConstraint {
  std::string name;
  std::vector<int> nodes;                                 ///< global node ids
  Vec3 direction = Vec3::UnitX();                         ///< unit vector, 1
  double t0_s = 0.0;                                      ///< s
  double t1_s = std::numeric_limits<double>::infinity();  ///< s
};

/// Nodes driven with a prescribed velocity (e.g. the scope's proximal end). The integrator
/// reports the reaction force the driver applies (Integrator::reaction_force).
struct PrescribedVelocity {
  std::string name;
  std::vector<int> nodes;                        ///< global node ids
  std::function<Vec3(double t_s)> velocity_m_s;  ///< m/s, velocity at time t
  /// Zero: all three components prescribed. Otherwise a unit vector: only the velocity
  /// component along it is prescribed (velocity_m_s(t) is projected on it).
  Vec3 axis = Vec3::Zero();
  /// Optional, m: prescribed displacement u(t) from x0. When set it replaces velocity_m_s and
  /// the step velocity is (u(t + dt) - u(t)) / dt, so u is met exactly at every step.
  std::function<Vec3(double t_s)> displacement_m = nullptr;
};

/// The whole model. Built once; the integrator mutates only nodes.x, nodes.v (and nodes.mass
/// when mass scaling is on).
struct Model {
  NodeArrays nodes;
  std::vector<std::string> body_names;                    ///< (n_bodies)
  std::vector<std::shared_ptr<ForceContributor>> forces;  ///< evaluated in this order
  std::vector<int> fixed_nodes;                           ///< global ids, v = 0 for all t
  std::vector<DirectionConstraint> direction_constraints;
  std::vector<PrescribedVelocity> prescribed;

  /// Adds a body; returns its id.
  int add_body(std::string name);
  /// Appends nodes of `body` at reference positions x0 (m), at rest, with lumped masses
  /// (kg, same length as x0). Returns the global id of the first node.
  int add_nodes(int body, const std::vector<Vec3>& x0, const std::vector<double>& mass);
};

}  // namespace colonsim
