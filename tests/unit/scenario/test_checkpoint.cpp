// Checkpoint and resume of run(spec, observer): a run resumed from a checkpoint taken mid-run
// gives, bit for bit, the summary, samples and frames of the same run without interruption, at
// any thread count; a checkpoint of another spec or damaged bytes is refused and the run starts
// from zero.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "colonsim/run.hpp"

using namespace colonsim;

namespace {

/// Records everything; takes one checkpoint at the first poll past `checkpoint_step` (0: none)
/// and resumes from `resume` when it is not empty.
struct Recorder : RunObserver {
  long long checkpoint_step = 0;
  std::string resume;
  std::vector<Sample> samples;
  std::vector<Frame> frames;
  std::vector<std::string> checkpoints;
  std::vector<long long> checkpoint_steps;
  std::string refused;
  bool resumed = false;
  Progress resumed_at, last_progress;
  int meshes = 0;

  void on_mesh(const MeshInfo&) override { ++meshes; }
  void on_sample(const Sample& s) override { samples.push_back(s); }
  void on_frame(const Frame& f) override { frames.push_back(f); }
  void on_progress(const Progress& p) override { last_progress = p; }
  [[nodiscard]] bool wants_checkpoints() const override { return checkpoint_step > 0; }
  bool checkpoint_due() override {
    return checkpoints.empty() && last_progress.step >= checkpoint_step;
  }
  void on_checkpoint(std::string&& state) override {
    checkpoints.push_back(std::move(state));
    checkpoint_steps.push_back(last_progress.step);
  }
  std::string resume_state() override { return resume; }
  void on_resume_refused(const std::string& why) override { refused = why; }
  void on_resumed(const Progress& p) override {
    resumed = true;
    resumed_at = p;
  }
};

/// UTC at β = 30° on the coarse mesh (8 mm), 3 mm wall, 100 mm inside (it touches the flexure
/// within 0.1 s), pushed at 0.6 m/s, sticking friction (the contact's slips are state), 0.12 s.
JobSpec pushed_spec() {
  JobSpec js;
  js.scope.name = "UTC";
  js.scope.diameter_m = 9.2e-3;
  js.beta_rad = 30.0 * 3.14159265358979323846 / 180.0;
  js.mesh.element_size_m = 8e-3;
  js.colon.wall_thickness_m = 3e-3;
  js.motion = {{0.0, 0.6}, {0.2, 0.6}};
  js.release_time_s = 0.05;
  js.end_time_s = 0.12;
  js.numerics.tip_inside_m = 0.1;
  js.contact.friction = 0.3;
  js.output.sample_interval_s = 1e-3;
  js.output.frame_interval_s = 0.02;
  js.threads = 1;
  return js;
}

/// The same with a viscoelastic wall (per-element QLV history).
JobSpec viscoelastic_spec() {
  JobSpec js = pushed_spec();
  js.material.effects = {"viscoelastic"};
  js.material.prony_g = {0.3, 0.2};
  js.material.prony_tau_s = {0.01, 0.1};
  return js;
}

bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

void expect_same_sample(const Sample& a, const Sample& b, std::size_t i) {
  const double* pa = &a.t_s;
  const double* pb = &b.t_s;
  for (std::size_t k = 0; k < sizeof(Sample) / sizeof(double); ++k)
    EXPECT_TRUE(same_bits(pa[k], pb[k]))
        << "sample " << i << " field " << k << ": " << pa[k] << " vs " << pb[k];
}

void expect_same_summary(const RunSummary& a, const RunSummary& b) {
  const double av[] = {a.final_deformation_m,
                       a.final_lateral_deformation_m,
                       a.max_deformation_m,
                       a.final_deformation_range_m,
                       a.drive_stop_deformation_m,
                       a.drive_stop_tip_s_m,
                       a.final_tip_s_m,
                       a.peak_insertion_force_n,
                       a.peak_contact_force_n,
                       a.peak_wall_stretch,
                       a.max_kinetic_internal_ratio,
                       a.fraction_time_ratio_below_10pct,
                       a.max_deformational_ratio,
                       a.fraction_time_deformational_ratio_below_10pct,
                       a.fraction_time_colon_ratio_below_10pct,
                       a.energy_balance_error,
                       a.max_penetration_m,
                       a.added_mass_kg,
                       a.mass_scaling_energy_j,
                       a.final_internal_energy_j,
                       a.final_external_work_j,
                       a.final_damping_j,
                       a.dt_s};
  const double bv[] = {b.final_deformation_m,
                       b.final_lateral_deformation_m,
                       b.max_deformation_m,
                       b.final_deformation_range_m,
                       b.drive_stop_deformation_m,
                       b.drive_stop_tip_s_m,
                       b.final_tip_s_m,
                       b.peak_insertion_force_n,
                       b.peak_contact_force_n,
                       b.peak_wall_stretch,
                       b.max_kinetic_internal_ratio,
                       b.fraction_time_ratio_below_10pct,
                       b.max_deformational_ratio,
                       b.fraction_time_deformational_ratio_below_10pct,
                       b.fraction_time_colon_ratio_below_10pct,
                       b.energy_balance_error,
                       b.max_penetration_m,
                       b.added_mass_kg,
                       b.mass_scaling_energy_j,
                       b.final_internal_energy_j,
                       b.final_external_work_j,
                       b.final_damping_j,
                       b.dt_s};
  for (std::size_t k = 0; k < std::size(av); ++k)
    EXPECT_TRUE(same_bits(av[k], bv[k]))
        << "summary field " << k << ": " << av[k] << " vs " << bv[k];
  EXPECT_EQ(a.steps, b.steps);
  EXPECT_EQ(a.ratio_samples, b.ratio_samples);
  EXPECT_EQ(a.final_tip_region, b.final_tip_region);
  EXPECT_EQ(a.drive_stop_tip_region, b.drive_stop_tip_region);
}

void expect_same_outputs(const Recorder& a, const Recorder& b) {
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t i = 0; i < a.samples.size(); ++i)
    expect_same_sample(a.samples[i], b.samples[i], i);
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (std::size_t i = 0; i < a.frames.size(); ++i) {
    EXPECT_TRUE(same_bits(a.frames[i].t_s, b.frames[i].t_s)) << "frame " << i;
    EXPECT_EQ(a.frames[i].colon_nodes_m, b.frames[i].colon_nodes_m) << "frame " << i;
    EXPECT_EQ(a.frames[i].scope_nodes_m, b.frames[i].scope_nodes_m) << "frame " << i;
  }
}

/// Runs `js` uninterrupted, then with a checkpoint at about half its steps, then resumed from
/// that checkpoint with `resume_threads` threads; all three must agree bit for bit.
void check_resume(const JobSpec& js, int resume_threads) {
  Recorder plain;
  const auto a = run(js, plain);
  ASSERT_TRUE(a.ok()) << a.error().code << ": " << a.error().message;
  EXPECT_GT(a.value().peak_contact_force_n, 0.0) << "the checkpoint should hold contact state";

  Recorder first;
  first.checkpoint_step = a.value().steps / 2;
  const auto b = run(js, first);
  ASSERT_TRUE(b.ok()) << b.error().code << ": " << b.error().message;
  ASSERT_EQ(first.checkpoints.size(), 1u) << "no poll after step " << first.checkpoint_step;
  expect_same_summary(a.value(), b.value());
  expect_same_outputs(plain, first);

  Recorder second;
  second.resume = first.checkpoints.front();
  JobSpec js2 = js;
  js2.threads = resume_threads;
  const auto c = run(js2, second);
  ASSERT_TRUE(c.ok()) << c.error().code << ": " << c.error().message;
  EXPECT_TRUE(second.refused.empty()) << second.refused;
  ASSERT_TRUE(second.resumed);
  EXPECT_EQ(second.resumed_at.step, first.checkpoint_steps.front());
  EXPECT_GT(second.resumed_at.fraction, 0.2);
  EXPECT_LT(second.resumed_at.fraction, 1.0);
  EXPECT_EQ(second.meshes, 1);
  expect_same_summary(a.value(), c.value());
  expect_same_outputs(plain, second);
}

}  // namespace

TEST(Checkpoint, ResumedRunIsBitIdenticalToTheUninterruptedOne) {
  check_resume(pushed_spec(), 1);
}

TEST(Checkpoint, ResumedOnTwoThreadsIsBitIdentical) {
  check_resume(pushed_spec(), 2);
}

TEST(Checkpoint, MaterialHistoryIsResumedBitIdentically) {
  check_resume(viscoelastic_spec(), 1);
}

TEST(Checkpoint, AnotherSpecOrDamagedBytesAreRefusedAndTheRunStartsFromZero) {
  JobSpec js = pushed_spec();
  js.end_time_s = 0.08;
  Recorder plain;
  const auto a = run(js, plain);
  ASSERT_TRUE(a.ok()) << a.error().code << ": " << a.error().message;
  Recorder first;
  first.checkpoint_step = a.value().steps / 2;
  ASSERT_TRUE(run(js, first).ok());
  ASSERT_EQ(first.checkpoints.size(), 1u);
  const std::string good = first.checkpoints.front();

  JobSpec other = js;
  other.end_time_s = 0.081;
  JobSpec other_material = js;
  other_material.material.c10_pa *= 2.0;
  const std::vector<std::pair<std::string, std::pair<JobSpec, std::string>>> cases = {
      {"other end time", {other, good}},
      {"other material", {other_material, good}},
      {"truncated", {js, good.substr(0, good.size() - 9)}},
      {"garbage", {js, std::string(64, 'x')}},
      {"trailing bytes", {js, good + "x"}},
  };
  for (const auto& [name, c] : cases) {
    SCOPED_TRACE(name);
    Recorder r;
    r.resume = c.second;
    const auto out = run(c.first, r);
    ASSERT_TRUE(out.ok()) << out.error().code << ": " << out.error().message;
    EXPECT_FALSE(r.refused.empty());
    EXPECT_FALSE(r.resumed);
    if (c.first.end_time_s == js.end_time_s && c.first.material.c10_pa == js.material.c10_pa) {
      // Started from zero: the run without a checkpoint, bit for bit.
      expect_same_summary(a.value(), out.value());
      expect_same_outputs(plain, r);
    }
  }
}
