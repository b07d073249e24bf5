#pragma once
// `colonsim serve --executor slurm [--partition P] [--work-dir SHARED_DIR]` (docs/deploy.md).
//
// Each claimed job gets WORK/job-<id>/a<attempt>/ with spec.json and a batch script, submitted
// with `sbatch --parsable --no-requeue --job-name colonsim-<id>`; the script runs
// `colonsim run --spec … --out …` on a compute node and writes status.json last. The daemon
// tails progress.jsonl for progress and SSE, polls all jobs with one `squeue --json`, imports
// out/ into the store when status.json appears, scancels on cancel, and lets a job that vanished
// from squeue without a status file (node failure, lost job) expire its lease, so the queue
// retries it up to max_attempts. WORK must be the same path on the daemon's host and every
// compute node (a shared filesystem).
//
// ExecutorOptions used: partition, work_dir (required), binary (default: this process's
// executable), threads_per_job (0 means 1), lease_s, progress_interval_s, poll_interval_s,
// result_label, and extra (--executor-opt KEY=VALUE):
//   max_jobs=N            jobs submitted to Slurm at once (default 256)
//   squeue_interval_s=S   period of the batched squeue poll (default 2)
//   lost_grace_s=S        how long a job may be absent from squeue without a status file
//                         before it counts as lost (default 15; covers shared-FS lag)
//   run_args="A B"        extra arguments for `colonsim run` (e.g. --fake-runner)
//   sbatch_args="A B"     extra arguments for sbatch (e.g. --mem=2G --time=30)
//   progress_flag=FLAG    `colonsim run` flag for the progress file (default: found in its --help)
// Only jobs of kind "simulation" are claimed. Throws std::runtime_error for a bad setup.
#include <memory>

#include "colonsim/jobs/executor.hpp"

namespace colonsim::jobs {

std::unique_ptr<Executor> make_slurm_executor(Store& store, const ExecutorOptions& opts);

}  // namespace colonsim::jobs
