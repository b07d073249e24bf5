#pragma once
// Explicit central-difference integrator with lumped mass (docs/solver.md, "Integrator").
//   v(n+1/2) = [(1 - a h/2) v(n-1/2) + h f(n)/m] / (1 + a h/2),  h = (dt(n-1/2) + dt(n+1/2))/2
//   x(n+1)   = x(n) + dt(n+1/2) v(n+1/2)
// with mass-proportional damping a (1/s), then constraints on v(n+1/2). Belytschko, Liu &
// Moran, "Nonlinear Finite Elements for Continua and Structures", 2nd ed., §6.2.
// The only place in solver/ with `#pragma omp`.
#include <functional>
#include <limits>
#include <vector>

#include "colonsim/model.hpp"
#include "colonsim/result.hpp"

namespace colonsim {

/// 1, fraction of the damped stability limit 2 / (sqrt(omega^2 + (r/2)^2) + r/2) taken at nodes
/// with an explicit damper (ForceTarget::damping_rate); the step is the smaller of it and the
/// stiffness step dt_safety 2 / omega_max.
inline constexpr double kDampedStepFraction = 0.9;

struct IntegratorSettings {
  double dt_safety = 0.9;      ///< 1, fraction of the stable step 2/omega_max taken
  int dt_update_interval = 1;  ///< steps between stable-step recomputations (>= 1)
  double dt_max_s = std::numeric_limits<double>::infinity();  ///< s, upper bound on dt
  double dt_min_s = 1e-10;  ///< s, a stable step below this is Error{"dt_collapse"}
  /// s; > 0 adds nodal mass wherever the stable step of the stiffness alone would fall below it
  /// (mass scaling); explicit dampers (ForceTarget::damping_rate) then shorten the step below it.
  double mass_scaling_dt_s = 0.0;
  /// 1/s, mass-proportional damping f = -a m v (0: undamped). Averaged over v(n-1/2) and
  /// v(n+1/2), so it is stable at any a and does not enter the stable step (explicit dampers of
  /// contributors do, ForceTarget::damping_rate).
  double damping_per_s = 0.0;
  /// 1; mass scaling that has added more than this fraction of a body's own mass to the body is
  /// Error{"mass_scaling_excessive"} (infinity: no limit).
  double max_added_mass_fraction = std::numeric_limits<double>::infinity();
  /// 1; Error{"unstable"} when a body's kinetic energy KE = 1/2 m v(n-1/2).v(n+1/2) falls below
  /// -unstable_kinetic_factor x the energy scale max(|W|, |E_total|, |E0|). KE is negative when
  /// v flips sign every step; beyond the stable limit the flip grows geometrically (the
  /// bookkeeping may still balance, e.g. an explicit damper beyond alpha dt = 2). A stable mode
  /// near the limit flips too, but boundedly: omega dt = 1.9 gives KE down to -9.3 x the mode's
  /// energy, 1.99 -99 x. (The balance error is no test here: a start near the limit books an
  /// O(dt^2 f0^2/m) start-up offset, 90 % of the energy scale in the contact oscillator of
  /// `colonsim verify`.) 0 turns the check off.
  double unstable_kinetic_factor = 100.0;
  int threads = 1;               ///< OpenMP threads; results do not depend on it
  std::size_t chunk = 256;       ///< items per work chunk (fixed, not thread-dependent)
  std::size_t node_chunk = 128;  ///< nodes per work chunk of the node loops (fixed)
};

/// Energy accounting at one instant (J). Balance: KE + U + U_contact + D + E_ms - W_ext = E0.
struct EnergyReport {
  double t_s = 0.0;                ///< s
  std::vector<double> kinetic_j;   ///< (n_bodies) J, 1/2 m v(n-1/2).v(n+1/2)
  std::vector<double> internal_j;  ///< (n_bodies) J, strain energy of kInternal contributors
  double contact_j = 0.0;          ///< J, potential of kContact contributors
  double damping_j = 0.0;          ///< J, dissipated by mass damping and dissipative forces
  double external_work_j = 0.0;    ///< J, by kExternal loads and by constraint/drive reactions
  double mass_scaling_j = 0.0;     ///< J, kinetic energy removed by mass added to moving nodes
  double initial_j = 0.0;          ///< J, KE + U + U_contact at t = 0
  double imbalance_j = 0.0;        ///< J, |KE + U + Uc + D + E_ms - W - E0|
  double energy_scale_j = 0.0;     ///< J, max(|W|, |KE + U + Uc + D + E_ms|, |E0|)
  /// 1, imbalance_j / max(energy_scale_j, tiny)
  double balance_error = 0.0;
  [[nodiscard]] double kinetic_total() const;
  [[nodiscard]] double internal_total() const;
};

class Integrator {
 public:
  /// Keeps a reference to `model`; the model must outlive the integrator.
  Integrator(Model& model, IntegratorSettings settings);

  /// Evaluates forces at t = 0 and the first stable step. Call once before step().
  Result<Ok> initialize();
  /// One central-difference step. Errors: "nan", "element_inversion", "dt_collapse",
  /// "unstable", "mass_scaling_excessive", and any error a contributor returns.
  Result<Ok> step();
  /// Steps until time() >= t_end_s. `after_step` (optional) runs after each step; returning
  /// false stops early with Ok.
  Result<Ok> advance_to(double t_end_s, const std::function<bool()>& after_step = {});

  [[nodiscard]] double time() const { return t_; }
  [[nodiscard]] double dt() const { return dt_; }                ///< s, current step
  [[nodiscard]] double stable_dt() const { return dt_stable_; }  ///< s, last estimate x safety
  [[nodiscard]] long long steps() const { return steps_; }
  /// 1, the most OpenMP threads one of the integrator's parallel regions got so far (0 before
  /// the first force evaluation). IntegratorSettings::threads is a request: OMP_THREAD_LIMIT,
  /// OMP_DYNAMIC or a nested region can give fewer; the thread-independence tests check this.
  [[nodiscard]] int threads_used() const { return threads_used_; }
  [[nodiscard]] double added_mass_kg() const { return added_mass_; }
  /// (n_bodies) kg, mass added by mass scaling to each body
  [[nodiscard]] const std::vector<double>& added_mass_by_body_kg() const { return added_body_; }
  /// (n_bodies) kg, each body's lumped mass before mass scaling
  [[nodiscard]] const std::vector<double>& body_mass_kg() const { return body_mass_; }
  /// Energies at the start t(n) = time() - dt of the last step (KE needs v(n+1/2)).
  [[nodiscard]] EnergyReport energies() const;
  /// N, total force the driver applies to the nodes of Model::prescribed[i] at the current
  /// step: sum of m (1 + a h/2) (v_constrained - v_free) / h over its nodes, projected on its axis
  /// when the axis is set. In a static state this is minus the sum of the nodal forces.
  [[nodiscard]] Vec3 reaction_force(std::size_t prescribed_index) const;
  /// N, current total conservative + dissipative force on node i (no constraint reactions).
  [[nodiscard]] const std::vector<Vec3>& nodal_forces() const { return f_; }

  /// Checkpoints: appends the complete state after the last step (the model's positions,
  /// velocities and masses, every force evaluation buffer and energy accumulator, the steps and
  /// the stable step, then each contributor's ForceContributor::save_state) as raw bytes.
  void save_state(StateWriter& out) const;
  /// Restores what save_state wrote, on an integrator of the same model after initialize(): the
  /// steps that follow are bit-identical to those of the integrator that saved. Error
  /// "invalid_checkpoint" when the bytes do not fit this model (the state is then undefined:
  /// build the model again).
  Result<Ok> restore_state(StateReader& in);

 private:
  Result<Ok> evaluate_forces(bool want_stiffness);
  /// Mass scaling and the stable step; `conserve_momentum` rescales the velocity of a node that
  /// gets mass (false at t = 0, where E0 is measured afterwards).
  Result<Ok> update_stable_dt(bool conserve_momentum);
  void fill_potentials(EnergyReport& e) const;
  /// inv_mass_ = 1 / mass, 0 on fixed or fully driven nodes (StepContext::inverse_mass).
  void update_inverse_mass();

  Model& m_;
  IntegratorSettings s_;
  double t_ = 0.0, dt_ = 0.0, dt_prev_ = 0.0, dt_stable_ = 0.0, added_mass_ = 0.0;
  long long steps_ = 0;
  int threads_used_ = 0;  ///< see threads_used()
  bool initialized_ = false;
  std::vector<Vec3> f_, fc_, fd_, fext_, fext_prev_, fdis_prev_, r_prev_;
  /// (n) W, ForceTarget::drive_power at the evaluations n and n-1
  std::vector<double> pdrv_, pdrv_prev_;
  std::vector<Vec3> dx_prev_;            ///< (n) m, x(n) - x(n-1) of the last position update
  std::vector<int> cons_off_, cons_op_;  ///< per-node constraint ops (CSR), see initialize()
  std::vector<char> dir_active_;         ///< (n_direction_constraints) active this step
  std::vector<Vec3> presc_v_;            ///< (n_prescribed) m/s, prescribed velocity this step
  std::vector<double> k_;
  std::vector<double> rate_;  ///< (n) 1/s, explicit damping rate bound per node (damping_rate)
  std::vector<double> added_body_, body_mass_;  ///< (n_bodies) kg
  std::vector<char> constrained_;
  std::vector<double> inv_mass_;  ///< (n) 1/kg, see update_inverse_mass()
  std::vector<double> chunk_scratch_;
  double damping_j_ = 0.0, ext_work_j_ = 0.0, e0_ = 0.0, mass_scaling_j_ = 0.0;
  EnergyReport last_;
};

}  // namespace colonsim
