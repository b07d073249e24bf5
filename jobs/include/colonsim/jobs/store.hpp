#pragma once
// The durable job store: one SQLite file (WAL, synchronous=FULL, busy timeout, BEGIN IMMEDIATE
// for writes, migrations keyed by PRAGMA user_version, prepared statements only).
//
// Ownership of a running job is a Lease (id, worker_id, attempt). Every write a worker makes
// (progress, series, mesh, frames, outcome) is guarded by its lease: a worker that lost its lease
// (expired and requeued, or the job was recovered after a crash) writes nothing, so a job's
// outputs and outcome are recorded exactly once. Claiming a job deletes any partial outputs of an
// earlier attempt in the same transaction.
//
// Thread safety: all methods may be called from any thread. Writes go through one connection
// under a mutex; reads use a small pool of read-only connections (WAL readers never block).
// SQL failures throw StoreError; bad input never reaches this layer.
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "colonsim/run.hpp"

namespace colonsim::jobs {

using JobId = std::int64_t;

enum class JobState { queued, running, succeeded, failed, cancelled };
const char* to_string(JobState s);
std::optional<JobState> parse_state(const std::string& s);
inline bool is_terminal(JobState s) {
  return s == JobState::succeeded || s == JobState::failed || s == JobState::cancelled;
}

struct StoreError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Seconds since the Unix epoch (UTC), the store's clock.
double now_unix_s();
/// RFC 3339 UTC text of a Unix time, e.g. "2026-12-12T13:25:51.123Z"; "" for t <= 0.
std::string format_time(double t_unix_s);

struct JobRecord {
  JobId id = 0;
  std::string kind;  ///< "simulation" or "calibration"
  JobState state = JobState::queued;
  int priority = 0;  ///< higher is claimed first
  int attempt = 0;   ///< claims so far
  int max_attempts = 3;
  double lease_until = 0.0;  ///< Unix s; 0 when not running
  std::string worker_id;
  std::string executor;      ///< executor that claimed it ("local", "slurm", ...)
  std::string executor_ref;  ///< executor's own handle, e.g. the Slurm job id
  bool cancel_requested = false;
  std::string idempotency_key;
  nlohmann::json spec;  ///< normalized spec in API units (spec_to_json) or calibration body
  Progress progress;
  double created_at = 0.0, started_at = 0.0, finished_at = 0.0, updated_at = 0.0;  ///< Unix s
  std::string error_code, error_message;
  std::optional<JobId> study_id;
  std::int64_t event_seq = 0;  ///< increments on every progress or state change (SSE ids)
  /// Times the daemon running this job died (recover_orphans); not attempts (kMaxDaemonCrashes).
  int daemon_crashes = 0;
};

/// A job whose daemon died while it ran is requeued without using up an attempt; the
/// kMaxDaemonCrashes-th such death fails it (error code daemon_crashes), so that a job that
/// itself crashes the daemon stops being retried.
inline constexpr int kMaxDaemonCrashes = 5;

/// Proof of ownership of a running job.
struct Lease {
  JobId id = 0;
  std::string worker_id;
  int attempt = 0;
};

struct SubmitRequest {
  std::string kind = "simulation";
  nlohmann::json spec;  ///< stored as is; the worker re-parses it
  int priority = 0;
  int max_attempts = 3;
  std::string idempotency_key;  ///< "" for none
  std::string request_hash;     ///< digest of the request body, compared on key reuse
  std::optional<JobId> study_id;
  /// create_study only: position in the study's claim order (0 is claimed first); -1 keeps
  /// submission order. The study's job ids stay in submission order.
  int dispatch_rank = -1;
};

struct SubmitOutcome {
  JobId id = 0;
  bool created = false;   ///< false: an existing job with the same key and body
  bool conflict = false;  ///< true: the key exists with another body (HTTP 422); id is that job
};

struct JobPage {
  std::vector<JobRecord> jobs;
  std::optional<JobId> next_before;  ///< pass as `before` for the next page; nullopt at the end
};

/// GET /jobs filters, combined with AND; an unset member matches every job. The spec filters
/// read the stored (normalized) spec, so they match simulation jobs only.
struct JobFilter {
  std::optional<JobState> state;
  std::string kind;                     ///< "" for every kind, else "simulation" or "calibration"
  std::optional<std::string> scope;     ///< a preset name, or "custom": any custom scope object
  std::optional<double> beta_deg;       ///< deg, matched within kBetaFilterToleranceDeg
  std::optional<std::string> material;  ///< "he2019", "calibration:12", or "custom": any object
  std::optional<std::string> mesh;      ///< a preset name, or "custom": any mesh object
  std::optional<JobId> study_id;        ///< jobs created by this study
};

/// deg: JobFilter::beta_deg matches a job whose beta_deg is within this of it.
inline constexpr double kBetaFilterToleranceDeg = 1e-6;

struct StudyRecord {
  JobId id = 0;
  nlohmann::json request;   ///< the normalized study request
  std::string reference;    ///< reference scope name, e.g. "SDC"
  double created_at = 0.0;  ///< Unix s
  std::vector<JobId> job_ids;
};

struct StudyPage {
  std::vector<StudyRecord> studies;
  std::optional<JobId> next_before;  ///< pass as `before` for the next page; nullopt at the end
};

/// One stored frame, node positions in mm.
struct StoredFrame {
  int index = 0;
  double t_s = 0.0;
  std::vector<float> colon_nodes_mm;  ///< (n_colon × 3) mm
  std::vector<float> scope_nodes_mm;  ///< (n_scope × 3) mm
};

/// Counts for /metrics.
struct StoreStats {
  std::vector<std::pair<std::string, long long>> jobs_by_state;  ///< every state, 0 included
  /// Durations of finished jobs, s: cumulative counts per upper bound (last is +Inf), sum, count.
  std::vector<std::pair<double, long long>> duration_buckets;
  double duration_sum_s = 0.0;
  long long duration_count = 0;
};

/// mm: a final deformation is settled when its range over the run's last kFinalWindowS is at
/// most this (docs/reproduction.md: "every final value is settled: its range over the last
/// 0.1 s is <= 0.1 mm"); the result's not_settled warning and the study table use it.
inline constexpr double kSettledRangeMm = 0.1;
/// 1: a run is quasi-static when the colon's kinetic / internal energy ratio is under 10 % for
/// at least this fraction of the time from the first contact (docs/reproduction.md, The
/// scenario, contact and damping: "under 10 % for most of the run", He, Bai & Zhou 2019).
inline constexpr double kQuasiStaticMinFraction = 0.5;

/// The result's "warnings": [{"code", "message"}] for a run that succeeded numerically but
/// whose numbers should not be trusted, in this order: penetration_beyond_tolerance,
/// tip_outside, no_contact, not_settled, not_quasi_static (docs/api.md, "Result warnings").
/// Empty array when none.
nlohmann::json result_warnings(const RunSummary& s);
/// The "warnings" of a stored simulation result, as the API gives them: the stored array when the
/// result has one (every result stored since 2026-12-18); for an older result, result_warnings
/// of its stored summary fields when it has every one that result_warnings reads
/// (penetration_within_tolerance, max_penetration_mm, max_penetration_wall_fraction,
/// drive_stop_tip_region, final_tip_region, ratio_samples, peak_contact_force_n,
/// final_deformation_range_mm, fraction_time_ratio_below_10pct: then all five codes are
/// derived); else null ("not computed"), never an empty array that would read as "no warnings".
nlohmann::json stored_result_warnings(const nlohmann::json& result);
/// RunSummary in API units (GET /jobs/{id}/result), with "warnings" (result_warnings).
nlohmann::json summary_to_json(const RunSummary& s);
/// Column order of the energies and deformation series, as in energies.csv / deformation.csv
/// and the CSV of GET /jobs/{id}/energies and /deformation (samples_to_columns' names).
const std::vector<std::string>& energies_columns();
const std::vector<std::string>& deformation_columns();
/// Samples as column arrays in API units: {"energies": {...}, "deformation": {...}}.
nlohmann::json samples_to_columns(const std::vector<Sample>& samples);
/// MeshInfo in API units (GET /jobs/{id}/mesh).
nlohmann::json mesh_to_json(const MeshInfo& m);
StoredFrame frame_to_stored(int index, const Frame& f);

class Store {
 public:
  /// Opens (creating and migrating) the database. Throws StoreError.
  static std::unique_ptr<Store> open(const std::string& path);
  virtual ~Store() = default;

  /// Queues a job. With a non-empty `idempotency_key` a job of the same kind already under the
  /// key is returned instead (created = false; conflict = true when its request_hash differs).
  /// Each kind has its own keys: a simulation job's key may be used again for a calibration.
  virtual SubmitOutcome submit(const SubmitRequest& req) = 0;
  virtual std::optional<JobRecord> get(JobId id) = 0;
  /// Newest first. `before`: only ids below it. page_size in [1, 1000]. `kind`: "" for every
  /// kind, else "simulation" or "calibration".
  JobPage list(std::optional<JobState> state, int page_size, std::optional<JobId> before,
               const std::string& kind) {
    JobFilter f;
    f.state = state;
    f.kind = kind;
    return list_jobs(f, page_size, before);
  }
  /// Newest first, the jobs matching every member of `filter` (filtered before paging: a page
  /// holds page_size matching jobs). `before`: only ids below it. page_size in [1, 1000].
  virtual JobPage list_jobs(const JobFilter& filter, int page_size,
                            std::optional<JobId> before) = 0;
  /// Jobs in `state` (all when nullopt), oldest first. For executors' bookkeeping.
  virtual std::vector<JobRecord> jobs_in_state(JobState state, const std::string& executor) = 0;

  /// Atomically claims the best queued job of one of `kinds`: state running, attempt+1,
  /// lease_until = now + lease_s. Deletes partial outputs of earlier attempts.
  virtual std::optional<Lease> claim(const std::string& executor, const std::string& worker_id,
                                     const std::vector<std::string>& kinds, double lease_s) = 0;
  /// Extends the lease; false when it is no longer held.
  virtual bool heartbeat(const Lease& l, double lease_s) = 0;
  virtual bool set_executor_ref(const Lease& l, const std::string& ref) = 0;
  /// Progress, plus new series samples and frames, in one transaction. False when lease lost.
  virtual bool record_progress(const Lease& l, const Progress& p,
                               const std::vector<Sample>& new_samples,
                               const std::vector<StoredFrame>& new_frames) = 0;
  /// Appends series given as column arrays {"energies": {...}, "deformation": {...}}.
  virtual bool append_series(const Lease& l, const nlohmann::json& columns) = 0;
  virtual bool put_mesh(const Lease& l, const nlohmann::json& mesh) = 0;
  /// Final outcome. `result` is the summary in API units. False when lease lost.
  virtual bool finish_succeeded(const Lease& l, const nlohmann::json& result) = 0;
  virtual bool finish_failed(const Lease& l, const std::string& code,
                             const std::string& message) = 0;
  virtual bool finish_cancelled(const Lease& l) = 0;
  /// Gives the job back to the queue without using up an attempt (graceful shutdown).
  virtual bool release(const Lease& l) = 0;

  /// Cancels a queued job at once, or flags a running one. Returns the state after the call,
  /// nullopt for an unknown id.
  virtual std::optional<JobState> request_cancel(JobId id) = 0;
  /// Running jobs of `executor` with cancel_requested set.
  virtual std::vector<Lease> cancel_requests(const std::string& executor) = 0;

  /// Running jobs whose lease expired go back to the queue, or fail after max_attempts.
  /// Returns the number of jobs touched. A lease granted or renewed through this Store expires
  /// on the steady clock (a step of the wall clock expires none); any other by its stored
  /// lease_until (wall clock). Jobs whose worker_id starts with `own_worker_prefix` (an
  /// executor's own running jobs, whose liveness it knows) are never touched.
  virtual int requeue_expired(const std::string& own_worker_prefix) = 0;
  int requeue_expired() { return requeue_expired(std::string()); }
  /// At start-up of the only daemon on this database: every running job of `executor` was
  /// orphaned by a previous process that died. Requeued without using up an attempt, as
  /// release() does, and counted in daemon_crashes: the kMaxDaemonCrashes-th fails the job
  /// (daemon_crashes); a cancel requested before the death ends it cancelled.
  virtual int recover_orphans(const std::string& executor) = 0;

  virtual std::optional<nlohmann::json> result(JobId id) = 0;
  /// {"energies": {...}, "deformation": {...}} column arrays, concatenated in time order.
  virtual nlohmann::json series(JobId id) = 0;
  virtual std::optional<nlohmann::json> mesh(JobId id) = 0;
  /// Frame times, s, in order.
  virtual std::vector<double> frame_times(JobId id) = 0;
  virtual std::optional<StoredFrame> frame_nearest(JobId id, double t_s) = 0;

  /// A study and its jobs, in one transaction. With a non-empty `idempotency_key` (studies have
  /// their own key space, apart from the jobs'), a study already under the key is returned
  /// instead: created = false, conflict = true when its `request_hash` differs.
  virtual SubmitOutcome create_study(const nlohmann::json& request, const std::string& reference,
                                     const std::vector<SubmitRequest>& jobs,
                                     const std::string& idempotency_key,
                                     const std::string& request_hash) = 0;
  virtual std::optional<StudyRecord> study(JobId id) = 0;
  /// Newest first. `before`: only ids below it. page_size in [1, 1000].
  virtual StudyPage list_studies(int page_size, std::optional<JobId> before) = 0;

  virtual StoreStats stats() = 0;
  virtual long long queue_depth() = 0;
  /// PRAGMA integrity_check's first line ("ok" when healthy).
  virtual std::string integrity_check() = 0;

  /// Changes after every write transaction of this store ends (committed or not). A value read
  /// before a read that equals the value now proves nothing was written since: callers may keep
  /// what they derived from that read (the API's job cache). The daemon is the database's only
  /// writer (one daemon per file, by lock).
  [[nodiscard]] virtual std::uint64_t generation() const = 0;
};

}  // namespace colonsim::jobs
