// The run summary does not depend on the output's sample interval (device review: with
// output.sample_interval_s 0.25 s the last 0.1 s held one sample, so final_deformation_range_mm
// read 0, "settled", while the scope was still being pushed).
#include <gtest/gtest.h>

#include <algorithm>
#include <vector>

#include "colonsim/run.hpp"

using namespace colonsim;

namespace {

struct Samples : RunObserver {
  std::vector<Sample> samples;
  void on_sample(const Sample& s) override { samples.push_back(s); }
};

/// SDC at β = 0 on a 10 mm mesh, pushed at 0.6 m/s for the whole run (m, s).
Result<RunSummary> pushed_run(double sample_interval_s, Samples& obs) {
  JobSpec js;
  js.scope.diameter_m = 13.3e-3;
  js.beta_rad = 0.0;
  js.mesh.element_size_m = 10e-3;
  js.motion = {{0.0, 0.6}, {0.2, 0.6}};
  js.release_time_s = 0.05;
  js.end_time_s = 0.16;
  js.output.sample_interval_s = sample_interval_s;
  js.output.frame_interval_s = 1.0;
  return run(js, obs);
}

}  // namespace

TEST(RunSampling, TheSummaryIsTheSameForACoarseOutputInterval) {
  Samples fine, coarse;
  const auto a = pushed_run(kSummaryIntervalS, fine);
  const auto b = pushed_run(0.05, coarse);
  ASSERT_TRUE(a.ok()) << a.error().code << ": " << a.error().message;
  ASSERT_TRUE(b.ok()) << b.error().code << ": " << b.error().message;
  // Outputs follow each interval: 0.16 s / 1e-3 s + 1, and 0, 0.05, 0.10, 0.15, 0.16.
  EXPECT_GE(fine.samples.size(), 160u);
  EXPECT_EQ(coarse.samples.size(), 5u);
  // Still pushed at the end: the last 0.1 s is not settled (the old summary of the coarse
  // output took max - min of the two samples 0.10 and 0.15 s in that window, or fewer).
  const RunSummary& x = a.value();
  const RunSummary& y = b.value();
  EXPECT_GT(x.final_deformation_range_m, 0.0);
  EXPECT_EQ(y.final_deformation_range_m, x.final_deformation_range_m);
  EXPECT_EQ(y.final_deformation_m, x.final_deformation_m);
  EXPECT_EQ(y.max_deformation_m, x.max_deformation_m);
  EXPECT_EQ(y.drive_stop_deformation_m, x.drive_stop_deformation_m);
  EXPECT_EQ(y.ratio_samples, x.ratio_samples);
  EXPECT_EQ(y.fraction_time_ratio_below_10pct, x.fraction_time_ratio_below_10pct);
  EXPECT_EQ(y.energy_balance_error, x.energy_balance_error);
  EXPECT_EQ(y.max_penetration_m, x.max_penetration_m);
  // Each coarse output sample reports the largest penetration since the one before.
  double fine_max = 0.0;
  for (const auto& s : fine.samples)
    if (s.t_s > 0.1 + 1e-9 && s.t_s <= 0.15 + 1e-9)
      fine_max = std::max(fine_max, s.max_penetration_m);
  EXPECT_EQ(coarse.samples[3].max_penetration_m, fine_max);
}
