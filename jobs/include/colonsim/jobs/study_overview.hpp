#pragma once
// A study's overview (GET /studies/{id} "grid", GET /studies/{id}/events): one cell per
// (β, scope) with its state, progress, ETA, final value and warnings, and the study's ETA.
#include <map>
#include <optional>

#include <nlohmann/json.hpp>

#include "colonsim/jobs/store.hpp"
#include "colonsim/jobs/study.hpp"

namespace colonsim::jobs {

/// What the grid reads of a job beyond StudyJob: the store's progress and times.
struct StudyJobTimes {
  double eta_s = 0.0;        ///< s, the running job's own wall-clock estimate (Progress::eta_s)
  double started_at = 0.0;   ///< Unix s, 0 before it started
  double finished_at = 0.0;  ///< Unix s, 0 before it ended
};

/// The study's ETA, s: 0 once no job is queued or running; null while none has an estimate (all
/// queued). Estimate: the running jobs' own ETAs plus, for each queued job, the mean duration of
/// the jobs that succeeded (or, before any has, the running jobs' elapsed + ETA), shared among
/// the jobs running now. Jobs start longest first, so the mean of the first ones overestimates.
std::optional<double> study_eta_s(const std::vector<StudyJob>& jobs,
                                  const std::map<JobId, StudyJobTimes>& times, double now_s);

/// {"betas_deg", "scopes", "cells": [{"beta_deg", "scope", "job_ids" (by replica), "state",
/// "fraction", "eta_s", "final_deformation_mm", "warnings"}], "running_job_ids"}. Cells β-major
/// in the request's order, then its scopes' order. A cell's state is its jobs' when they agree;
/// "running" while one runs or some are queued beside finished ones; else "failed" or
/// "cancelled" when one is. fraction: mean over its jobs (1 once ended); eta_s: the longest ETA
/// of its running jobs, 0 when all ended, null while none runs; final_deformation_mm (mm): the
/// replica-0 run's when it succeeded, else null; warnings: the result warning codes of its jobs.
nlohmann::json study_grid(const StudyRecord& study, const std::vector<StudyJob>& jobs,
                          const std::map<JobId, StudyJobTimes>& times);

}  // namespace colonsim::jobs
