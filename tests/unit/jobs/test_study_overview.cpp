// jobs::study_grid and jobs::study_eta_s (study_overview.hpp): a cell per (β, scope) from the
// study's jobs, replicas merged, and the study's ETA from the jobs' own.
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "colonsim/jobs/study_overview.hpp"

using namespace colonsim::jobs;
using nlohmann::json;

namespace {

StudyRecord two_by_two() {
  StudyRecord s;
  s.id = 1;
  s.reference = "SDC";
  s.request = {{"scopes", {"UTC", "SDC"}}, {"betas_deg", {0, 30}}, {"replicas", 2}};
  return s;
}

StudyJob job(JobId id, const char* scope, double beta, JobState st, double f, int replica = 0) {
  StudyJob j;
  j.id = id;
  j.scope = scope;
  j.beta_deg = beta;
  j.state = st;
  j.fraction = f;
  j.replica = replica;
  return j;
}

}  // namespace

TEST(StudyOverview, CellsFollowTheRequestAndMergeReplicas) {
  std::vector<StudyJob> js = {
      job(1, "UTC", 0, JobState::succeeded, 1),     job(2, "UTC", 30, JobState::running, 0.5),
      job(3, "SDC", 0, JobState::failed, 1),        job(4, "SDC", 30, JobState::queued, 0),
      job(5, "UTC", 0, JobState::running, 0.25, 1), job(6, "UTC", 30, JobState::queued, 0, 1),
      job(7, "SDC", 0, JobState::succeeded, 1, 1),  job(8, "SDC", 30, JobState::queued, 0, 1)};
  js[0].final_deformation_mm = 12.5;
  js[0].warnings = {"not_settled"};
  js[4].warnings = {"not_settled", "no_contact"};
  const std::map<JobId, StudyJobTimes> times = {{2, {40.0, 100.0, 0.0}}, {5, {15.0, 100.0, 0.0}}};
  const json g = study_grid(two_by_two(), js, times);
  EXPECT_EQ(g["betas_deg"], json::parse("[0.0, 30.0]"));
  EXPECT_EQ(g["scopes"], json::parse(R"(["UTC", "SDC"])"));
  ASSERT_EQ(g["cells"].size(), 4u);
  const json& u0 = g["cells"][0];  // β-major: (0, UTC), (0, SDC), (30, UTC), (30, SDC)
  EXPECT_EQ(u0["scope"], "UTC");
  EXPECT_EQ(u0["beta_deg"], 0.0);
  EXPECT_EQ(u0["job_ids"], json::parse(R"(["1", "5"])"));
  EXPECT_EQ(u0["state"], "running");  // one replica still runs
  EXPECT_DOUBLE_EQ(u0["fraction"].get<double>(), 0.625);
  EXPECT_EQ(u0["eta_s"], 15.0);
  EXPECT_EQ(u0["final_deformation_mm"], 12.5);  // replica 0's value
  EXPECT_EQ(u0["warnings"], json::parse(R"(["no_contact", "not_settled"])"));
  const json& s0 = g["cells"][1];
  EXPECT_EQ(s0["state"], "failed");  // failed + succeeded, none active
  EXPECT_EQ(s0["eta_s"], 0.0);
  EXPECT_TRUE(s0["final_deformation_mm"].is_null());
  const json& u30 = g["cells"][2];
  EXPECT_EQ(u30["state"], "running");
  EXPECT_EQ(u30["eta_s"], 40.0);
  const json& s30 = g["cells"][3];
  EXPECT_EQ(s30["state"], "queued");
  EXPECT_TRUE(s30["eta_s"].is_null());
  EXPECT_DOUBLE_EQ(s30["fraction"].get<double>(), 0.0);
  EXPECT_EQ(g["running_job_ids"], json::parse(R"(["2", "5"])"));
}

TEST(StudyOverview, TheStudyEtaSharesTheQueuedWorkAmongTheRunningJobs) {
  // Two ran 100 s each; two run with 30 s and 10 s left; four are queued: (30 + 10 + 4 × 100) / 2.
  std::vector<StudyJob> js = {
      job(1, "UTC", 0, JobState::succeeded, 1), job(2, "SDC", 0, JobState::succeeded, 1),
      job(3, "UTC", 30, JobState::running, 0.7), job(4, "SDC", 30, JobState::running, 0.9)};
  for (JobId i = 5; i <= 8; ++i) js.push_back(job(i, "UTC", 45, JobState::queued, 0));
  std::map<JobId, StudyJobTimes> t = {
      {1, {0, 1000, 1100}}, {2, {0, 1000, 1100}}, {3, {30, 1100, 0}}, {4, {10, 1100, 0}}};
  ASSERT_TRUE(study_eta_s(js, t, 1170).has_value());
  EXPECT_DOUBLE_EQ(*study_eta_s(js, t, 1170), (30 + 10 + 4 * 100) / 2.0);
  // Before any job has succeeded, the running jobs' elapsed + ETA stand for the mean duration:
  // (70 + 30) and (70 + 10), mean 90 s.
  js[0].state = js[1].state = JobState::queued;
  EXPECT_DOUBLE_EQ(*study_eta_s(js, t, 1170), (30 + 10 + 6 * 90) / 2.0);
  // Never less than the longest running job's own ETA.
  std::vector<StudyJob> one = {job(3, "UTC", 30, JobState::running, 0.1)};
  EXPECT_DOUBLE_EQ(*study_eta_s(one, {{3, {250, 1100, 0}}}, 1110), 250.0);
  // All queued: no estimate; all ended: 0.
  std::vector<StudyJob> queued = {job(1, "UTC", 0, JobState::queued, 0)};
  EXPECT_FALSE(study_eta_s(queued, {}, 0).has_value());
  std::vector<StudyJob> ended = {job(1, "UTC", 0, JobState::cancelled, 1)};
  EXPECT_EQ(study_eta_s(ended, {}, 0), 0.0);
}
