#pragma once
// The insertion scenario (docs/reproduction.md, The scenario: colonoscope to what a run reports):
// colon shell + scope rod + contact + sheath + drive. run(spec, observer) in run.hpp is built from
// these pieces; they are public so that tests and verification can assemble and probe a scene.
#include <memory>
#include <vector>

#include "colonsim/contact.hpp"
#include "colonsim/geometry.hpp"
#include "colonsim/integrator.hpp"
#include "colonsim/job_spec.hpp"
#include "colonsim/model.hpp"
#include "colonsim/motion.hpp"
#include "colonsim/rod.hpp"
#include "colonsim/run.hpp"
#include "colonsim/shell.hpp"

namespace colonsim::scenario {

/// Numerical choices of the scenario: the job spec's `numerics` ([ours], documented in
/// docs/reproduction.md). run(spec) uses spec.numerics.
using Settings = NumericsSpec;
Settings default_settings();

/// The default proximal velocity profile ([ours], docs/reproduction.md, The scenario, loading):
/// push at 0.6 m/s, pause across the release at 0.6 s, push again, rest until JobSpec{}.end_time_s.
std::vector<MotionPoint> default_motion();

// motion_velocity and motion_advance (the profile's velocity and advance): colonsim/motion.hpp.
/// First time at which the advance reaches `distance_m` (s); +inf if never.
double motion_time_to_advance(const std::vector<MotionPoint>& profile, double distance_m,
                              double t_end_s);
/// End of the insertion (s): where the velocity, falling from > 0 to <= 0 for the last time
/// before t_end_s, reaches 0 (linear within the segment); t_end_s if the drive still pushes
/// then; 0 if it never pushes.
double drive_stop_time(const std::vector<MotionPoint>& profile, double t_end_s);

/// −α m v on the nodes [first, first + count): a dissipative contributor, explicit (from
/// v(n−½)); it reports α as its damping rate, which enters the stable step.
class MassDamping : public ForceContributor {
 public:
  MassDamping(int first, int count, double alpha_per_s, std::string name);
  [[nodiscard]] std::string name() const override { return name_; }
  [[nodiscard]] ForceKind kind() const override { return ForceKind::kExternal; }
  [[nodiscard]] std::size_t num_items() const override { return static_cast<size_t>(count_); }
  void compute(const StepContext& ctx, std::size_t begin, std::size_t end) override;
  void gather(const StepContext& ctx, std::size_t n0, std::size_t n1,
              const ForceTarget& out) const override;

 private:
  int first_, count_;
  double alpha_;
  std::string name_;
  std::vector<Vec3> f_;
};

/// −α m_i (v_i − v_d(t) τ_i) on the rod nodes [first, first + count): damps the scope's motion
/// relative to sliding along its own unit tangent τ_i at the drive speed v_d (dissipative,
/// explicit; its rate α enters the stable step like MassDamping's). Energy: the power f · v_d τ
/// the prescribed sliding delivers through it is external work (ForceTarget::drive_power), the
/// rest is damping: α m |v − v_d τ|², the dissipation of the relative motion only (a scope
/// sliding at the drive's speed dissipates nothing).
class RelativeDamping : public ForceContributor {
 public:
  RelativeDamping(int first, int count, double alpha_per_s, std::vector<MotionPoint> profile);
  [[nodiscard]] std::string name() const override { return "scope_relative_damping"; }
  [[nodiscard]] ForceKind kind() const override { return ForceKind::kExternal; }
  [[nodiscard]] std::size_t num_items() const override { return static_cast<size_t>(count_); }
  void compute(const StepContext& ctx, std::size_t begin, std::size_t end) override;
  void gather(const StepContext& ctx, std::size_t n0, std::size_t n1,
              const ForceTarget& out) const override;

 private:
  int first_, count_;
  double alpha_;
  std::vector<MotionPoint> profile_;
  std::vector<Vec3> f_;        ///< N, the force
  std::vector<double> power_;  ///< W, f . v_d tau per node (ForceTarget::drive_power)
};

/// An assembled scene: the model and the handles the run needs to observe it.
struct Scene {
  Model model;
  geometry::ColonMesh colon;
  std::shared_ptr<ShellBody> shell;
  std::shared_ptr<rod::RodForces> rod;
  std::shared_ptr<contact::RodWallContact> contact;
  int colon_body = 0, scope_body = 1;
  int colon_first = 0, scope_first = 0, n_colon = 0, n_scope = 0;
  Vec3 insertion_axis = Vec3::UnitX();  ///< unit, direction the drive pushes
  Vec3 entry_point = Vec3::Zero();      ///< m, centre of the splenic entry ring
  Vec3 lateral = Vec3::UnitY();         ///< unit, in-plane normal to the flexure line
  std::vector<int> transverse_nodes;    ///< global ids
  double contact_stiffness_n_m = 0.0;
  double element_size_m = 0.0;
};

/// run() with explicit settings (run() uses spec.numerics).
Result<RunSummary> run_with(const JobSpec& spec, const Settings& settings, RunObserver& observer);

/// Builds the scene of docs/reproduction.md, The scenario (colon to contact and damping) from a
/// job spec. Errors: "invalid_model".
Result<std::unique_ptr<Scene>> build_scene(const JobSpec& spec, const Settings& settings);

}  // namespace colonsim::scenario
