#pragma once
// The run API: run(spec, observer) -> summary or error. Pure: the observer is the only way out.
#include <array>
#include <map>
#include <string>
#include <vector>

#include "colonsim/job_spec.hpp"
#include "colonsim/result.hpp"

namespace colonsim {

struct Progress {
  double fraction = 0.0;    ///< 1, of end_time_s
  double sim_time_s = 0.0;  ///< s
  long long step = 0;
  double eta_s = 0.0;  ///< s, wall-clock estimate to finish
};

/// One time-series sample (docs/reproduction.md, The scenario, what a run reports). Energies in J,
/// lengths in m, forces in N.
struct Sample {
  double t_s = 0.0;
  double colon_kinetic_j = 0.0, colon_internal_j = 0.0;
  double scope_kinetic_j = 0.0, scope_internal_j = 0.0;
  double contact_j = 0.0, damping_j = 0.0, external_work_j = 0.0;
  double energy_balance_error = 0.0;       ///< 1, EnergyReport::balance_error at t_s
  double transverse_deformation_m = 0.0;   ///< m, max |u| over transverse-colon nodes
  double lateral_deformation_m = 0.0;      ///< m, max in-plane lateral |u| over transverse nodes
  double insertion_force_n = 0.0;          ///< N, axial reaction at the driven proximal end
  double contact_force_n = 0.0;            ///< N, sum of contact normal force magnitudes
  double peak_wall_stretch = 1.0;          ///< 1, max principal stretch of any wall element
  double max_penetration_m = 0.0;          ///< m
  std::array<double, 3> tip_position_m{};  ///< m
  /// J, scope kinetic energy relative to the prescribed sliding: ½ Σ m_i |v_i − v_d(t) τ_i|²,
  /// v_d the drive speed, τ_i the unit rod tangent at node i (docs/reproduction.md).
  double scope_kinetic_relative_j = 0.0;
};

/// Meshes for the 3D view and for scripts.
struct MeshInfo {
  std::vector<double> colon_nodes_m;                  ///< (n_colon × 3) m, reference positions
  std::vector<int> colon_triangles;                   ///< (n_tri × 3) node indices
  std::vector<double> scope_nodes_m;                  ///< (n_scope × 3) m, reference positions
  std::vector<int> scope_segments;                    ///< (n_seg × 2) node indices
  std::map<std::string, std::vector<int>> node_sets;  ///< colon node sets by name
};

/// Node positions at one instant.
struct Frame {
  double t_s = 0.0;
  std::vector<double> colon_nodes_m;  ///< (n_colon × 3) m
  std::vector<double> scope_nodes_m;  ///< (n_scope × 3) m
};

/// Receives what a run produces. Called on the run's own thread.
class RunObserver {
 public:
  virtual ~RunObserver() = default;
  virtual void on_mesh(const MeshInfo& /*mesh*/) {}
  virtual void on_progress(const Progress& /*p*/) {}
  virtual void on_sample(const Sample& /*s*/) {}
  virtual void on_frame(const Frame& /*f*/) {}
  /// Polled at least every 100 ms of wall time; true stops the run with Error{"cancelled"}.
  [[nodiscard]] virtual bool cancel_requested() const { return false; }

  // ---- Checkpoint and resume (docs/deploy.md, "Checkpoints") ----
  /// Asked once at the start: whether this run may be asked for checkpoints. The run then
  /// keeps the samples and frames it emitted, which every checkpoint holds.
  [[nodiscard]] virtual bool wants_checkpoints() const { return false; }
  /// Polled with cancel_requested (when wants_checkpoints): true makes the run call
  /// on_checkpoint now, between two steps.
  [[nodiscard]] virtual bool checkpoint_due() { return false; }
  /// The complete state of the run after its last step, as opaque bytes (the integrator's and
  /// every contributor's state, the output schedule, the summary so far, the samples and frames
  /// emitted so far), tagged with kRunCheckpointFormat and a fingerprint of the scene.
  virtual void on_checkpoint(std::string&& /*state*/) {}
  /// Asked once at the start: the bytes of an on_checkpoint of the same spec to resume from,
  /// or "" to start from zero. A resumed run emits on_mesh, then the checkpoint's samples and
  /// frames again, then on_resumed, then what follows, exactly as the run without interruption
  /// would have (bit for bit, at any thread count).
  virtual std::string resume_state() { return {}; }
  /// The resume state was refused (another format or scene, or damaged bytes): the run starts
  /// from zero.
  virtual void on_resume_refused(const std::string& /*reason*/) {}
  /// A resumed run has emitted the checkpoint's samples and frames; p is where it resumes.
  virtual void on_resumed(const Progress& p) { on_progress(p); }
};

/// Version of the bytes of RunObserver::on_checkpoint; a checkpoint of another version is
/// refused.
inline constexpr int kRunCheckpointFormat = 1;

/// Summary of a finished run (GET /jobs/{id}/result).
struct RunSummary {
  double final_deformation_m = 0.0;
  double final_lateral_deformation_m = 0.0;
  double max_deformation_m = 0.0;
  /// m, max - min of the transverse deformation over the samples in the last kFinalWindowS of
  /// the run: how far the final value is from settled (0 = settled).
  double final_deformation_range_m = 0.0;
  /// s, end of the insertion, scenario::drive_stop_time of the motion profile
  double drive_stop_time_s = 0.0;
  /// m, transverse deformation at drive_stop_time_s (linear between samples): the state at the
  /// end of the push, before the colon and scope relax in the rest
  double drive_stop_deformation_m = 0.0;
  /// m, centre-line arc length from the ascending end to the point nearest the scope tip, at
  /// drive_stop_time_s (linear between samples) and at the end: how far the tip got
  double drive_stop_tip_s_m = 0.0;
  double final_tip_s_m = 0.0;
  /// colon region of the tip then: "ascending", "hepatic_flexure" or "transverse", or "outside"
  /// when the tip is past an open end of the colon (geometry::Centerline::region_of)
  std::string drive_stop_tip_region;
  std::string final_tip_region;
  double peak_insertion_force_n = 0.0;
  double peak_contact_force_n = 0.0;
  double peak_wall_stretch = 1.0;
  double max_kinetic_internal_ratio = 0.0;       ///< 1
  double fraction_time_ratio_below_10pct = 0.0;  ///< 1
  /// 1, the same for (colon KE + scope KE relative to the drive sliding) / (colon + scope IE)
  double max_deformational_ratio = 0.0;
  double fraction_time_deformational_ratio_below_10pct = 0.0;  ///< 1
  double fraction_time_colon_ratio_below_10pct = 0.0;          ///< 1, colon KE / colon IE
  /// samples from the first contact on, over which the ratio maxima and fractions are taken;
  /// 0 when the scope never touched the wall (the fractions are then 1 and the maxima 0)
  long long ratio_samples = 0;
  /// 1, max over the samples of |E_total - W_ext - E0| / max over the samples of
  /// max(|W_ext|, |E_total|, |E0|): the imbalance relative to the run's energy scale
  double energy_balance_error = 0.0;
  double max_penetration_m = 0.0;
  /// 1, max_penetration_m / wall thickness, and whether it is below kPenetrationTolerance
  /// (issue 4: penetration under 10 % of the wall thickness in every study run)
  double max_penetration_wall_fraction = 0.0;
  bool penetration_within_tolerance = true;
  double added_mass_kg = 0.0;                                   ///< mass scaling, 0 when off
  double added_mass_colon_kg = 0.0, added_mass_scope_kg = 0.0;  ///< kg, per body
  /// 1, largest added mass / own mass over the bodies (the run fails with
  /// "mass_scaling_excessive" above NumericsSpec::max_added_mass_fraction)
  double added_mass_fraction = 0.0;
  /// J, kinetic energy removed by momentum-conserving mass scaling (in the energy balance)
  double mass_scaling_energy_j = 0.0;
  /// J, at the end of the run: the colon's + the scope's internal (strain) energy, the external
  /// work (drive and loads) and the dissipated energy (EnergyReport)
  double final_internal_energy_j = 0.0;
  double final_external_work_j = 0.0;
  double final_damping_j = 0.0;
  /// Whether the end's external work and damping are both within kEnergyPlausibleFactor of the
  /// internal energy (energies below kEnergyFloorJ count as that floor): a balance that closes
  /// on two terms far larger than what the colon stores means wrong bookkeeping or a run that
  /// dissipated far more than it deformed (sliding friction, chatter) — a result warning.
  bool energy_plausible = true;
  long long steps = 0;
  /// 1, Integrator::threads_used(): the most OpenMP threads a parallel region got (JobSpec::threads
  /// is a request); the result JSON's threads_used
  int threads_used = 0;
  double dt_s = 0.0;  ///< s, smallest stable step taken
  double wall_time_s = 0.0;
  int colon_nodes = 0, colon_triangles = 0, scope_nodes = 0;
};

/// 1, penetration tolerance as a fraction of the wall thickness (issue 4).
inline constexpr double kPenetrationTolerance = 0.1;

/// 1, a run whose summary energy_balance_error exceeds this fails with Error{"unstable"}.
inline constexpr double kMaxEnergyBalanceError = 0.05;

/// 1, see RunSummary::energy_plausible.
inline constexpr double kEnergyPlausibleFactor = 10.0;
/// J, the smallest internal energy the plausibility ratio divides by.
inline constexpr double kEnergyFloorJ = 1e-6;

/// Whether max(|external work|, |damping|) <= kEnergyPlausibleFactor x max(internal,
/// kEnergyFloorJ) (J each).
bool energy_is_plausible(double internal_j, double external_work_j, double damping_j);

/// s, window at the end of a run over which RunSummary::final_deformation_range_m is taken.
inline constexpr double kFinalWindowS = 0.1;
/// s, the longest interval between the samples the summary is computed from (100 in the final
/// window), whatever the output's sample_interval_s.
inline constexpr double kSummaryIntervalS = 1e-3;

/// max - min of values[i] over the samples with t[i] >= t.back() - window_s; 0 when empty.
/// t: sample times, s, ascending; values: same length, any unit.
double final_window_range(const std::vector<double>& t, const std::vector<double>& values,
                          double window_s);

/// values at tq, linear between the samples; the first / last value outside; 0 when empty.
/// t: sample times, s, ascending; values: same length, any unit.
double sample_at(const std::vector<double>& t, const std::vector<double>& values, double tq);

/// Runs the insertion scenario of docs/reproduction.md ("The scenario"). Never throws.
Result<RunSummary> run(const JobSpec& spec, RunObserver& observer);

}  // namespace colonsim
