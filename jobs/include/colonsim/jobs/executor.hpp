#pragma once
// The executor seam: what runs the queued jobs of the store.
//
// An executor
//  1. claims queued jobs with Store::claim(name(), worker_id, kinds, lease_s) while it has
//     capacity (after start(), on wake(), and by polling about once a second);
//  2. keeps each claimed job's lease alive with Store::heartbeat() well before lease_s runs out
//     (a lost lease means the job was requeued elsewhere: stop it and write nothing more);
//  3. reports progress with Store::record_progress() at intervals (not on every step);
//  4. stores the outputs: in-process runs pass samples/frames to record_progress() and the mesh
//     to put_mesh(); out-of-process runs (`colonsim run --spec JOB.json --out DIR`) import DIR
//     with import_run_outputs() (colonsim/jobs/run_files.hpp), which appends the series and
//     returns the summary;
//  5. ends the job with exactly one of Store::finish_succeeded / finish_failed /
//     finish_cancelled, or Store::release() when it gives the job back on shutdown;
//  6. stops a job within 1 s of cancel(id) (and polls Store::cancel_requests(name()) so that
//     cancels recorded by other processes are seen too);
//  7. on stop(grace_s): claims nothing more, lets running jobs finish for up to grace_s, then
//     interrupts them and release()s them, and returns once its threads have exited.
// Crash recovery is the store's: at daemon start-up Store::recover_orphans(name()) requeues the
// jobs a dead process held (not counted as attempts), and Store::requeue_expired(own prefix)
// runs periodically for the jobs of others whose leases expired.
// A job's spec is JSON in API units (JobRecord::spec); parse it with parse_job_spec().
//
// Adding an executor without editing this module: provide the header
// colonsim/jobs/slurm_executor.hpp declaring
//   std::unique_ptr<Executor> make_slurm_executor(Store& store, const ExecutorOptions& opts);
// (and its jobs/src/slurm_*.cpp). `colonsim serve` detects the header with __has_include and
// offers `--executor slurm`; the flags --partition, --work-dir, --executor-opt KEY=VALUE and
// --binary land in ExecutorOptions. Throw std::runtime_error from the factory for a bad setup.
#include <functional>
#include <map>
#include <memory>
#include <string>

#include "colonsim/jobs/store.hpp"
#include "colonsim/run.hpp"

namespace colonsim::jobs {

/// Runs one job; colonsim::run by default, a fake in tests.
using Runner = std::function<Result<RunSummary>(const JobSpec&, RunObserver&)>;

struct ExecutorOptions {
  std::string name = "local";        ///< stored in JobRecord::executor
  int workers = 1;                   ///< jobs run at once
  int threads_per_job = 0;           ///< OpenMP threads per job; 0: max(1, cores / workers)
  double lease_s = 30.0;             ///< s, lease length; heartbeat every lease_s / 4
  double progress_interval_s = 0.5;  ///< s, between progress writes
  double poll_interval_s = 0.5;      ///< s, queue polling and housekeeping period
  /// s: a failing progress write is retried (its samples and frames kept) for this long; then the
  /// job fails with store_unavailable rather than succeed with a gap in its series.
  double store_retry_s = 60.0;
  std::string result_label;  ///< when not empty, added to each result as "runner"
  /// s of wall time between checkpoints of a running simulation job (colonsim/jobs/checkpoint.hpp);
  /// 0 turns them off. The local executor writes them to checkpoint_dir; a job requeued after a
  /// crash, a shutdown or a lost lease resumes from its last one.
  double checkpoint_interval_s = 30.0;
  std::string checkpoint_dir;  ///< "" turns checkpoints off
  // For out-of-process executors:
  std::string binary;     ///< path of the colonsim binary to run on compute nodes
  std::string partition;  ///< Slurm partition, "" for the default
  std::string work_dir;   ///< shared directory for specs, progress and outputs
  std::map<std::string, std::string> extra;  ///< --executor-opt KEY=VALUE
};

struct ExecutorStats {
  int running = 0;
  int capacity = 0;
};

class Executor {
 public:
  virtual ~Executor() = default;
  [[nodiscard]] virtual std::string name() const = 0;
  virtual void start() = 0;
  /// A job was queued: claim now rather than at the next poll.
  virtual void wake() = 0;
  /// The job's cancel_requested flag was set in the store: stop it within 1 s.
  virtual void cancel(JobId id) = 0;
  /// Claims nothing more; running jobs get grace_s to finish, then are released. Blocks.
  virtual void stop(double grace_s) = 0;
  [[nodiscard]] virtual ExecutorStats stats() const = 0;
};

/// Worker threads in this process calling `runner` (colonsim::run unless given).
std::unique_ptr<Executor> make_local_executor(Store& store, const ExecutorOptions& opts,
                                              Runner runner = {});

/// A synthetic run for tests of the queue, workers and API (`colonsim serve --fake-runner`).
/// Wall time ≈ 2 s per simulated second (end_time_s), polled for cancel every 10 ms; emits a
/// 2-node "mesh", progress, samples at output.sample_interval_s and frames. Its numbers are made
/// up, never physics, but shaped like a trusted run, so that its result warns of nothing unless
/// the spec asks for it: final deformation = 10 mm + 0.1 mm/deg·β + 1 mm/mm·(13.3 mm − d),
/// reached linearly at the profile's drive stop (scenario::drive_stop_time) and held during the
/// rest; a contact force of 100 N/m times the deformation (in contact from the first sample
/// after t = 0); colon kinetic / internal energy 0.05 while driving (quasi-static); the tip at
/// 50 mm along the centre line, in the ascending colon, at the drive stop and the end; a
/// penetration of 0.1 mm, reported against the spec's wall thickness as the solver does; 1 g of
/// added mass on the colon, added_mass_fraction 1e-3. Its result warns (result_warnings):
///  - not_settled when the drive still pushes within the last 0.1 s (a run ending before the
///    profile's rest: a 0.3 s run's range is a third of its final value), or when
///    contact.friction_law is "regularized" with friction > 0: the deformation then creeps at
///    2 mm/s after the drive stop, ending at the final value (that law creeps below the
///    Coulomb limit);
///  - no_contact and not_quasi_static when the motion advances less than kMinAdvanceWarningM
///    (10 mm, the /motion submit warning): no contact, 0 mm, no penetration;
///  - penetration_beyond_tolerance when colon.wall_thickness_mm < 1 mm (0.1 mm ≥ 10 % of it).
/// A spec with contact.friction == 1.5 fails with Error{"unstable"} halfway, for failure tests.
Result<RunSummary> fake_run(const JobSpec& spec, RunObserver& observer);
/// The "runner" label every result of fake_run carries, whichever executor ran it.
inline constexpr const char* kFakeRunnerLabel =
    "fake (synthetic numbers from --fake-runner; not physics)";

}  // namespace colonsim::jobs
