// The local executor: N worker threads in this process, one job each, plus one housekeeping
// thread (heartbeats, cancel requests from the store, expired-lease requeue).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <thread>
#include <unistd.h>

#include <spdlog/spdlog.h>

#include "colonsim/jobs/calibration_io.hpp"
#include "colonsim/jobs/calibration_jobs.hpp"
#include "colonsim/jobs/checkpoint.hpp"
#include "colonsim/jobs/executor.hpp"
#include "colonsim/jobs/spec.hpp"

namespace colonsim::jobs {

namespace {

using Clock = std::chrono::steady_clock;

/// s between sweeps of the checkpoint directory for files of ended jobs.
constexpr double kCheckpointSweepS = 60.0;

enum StopReason : int { kRun = 0, kCancel = 1, kShutdown = 2, kLeaseLost = 3, kStoreDown = 4 };

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// Where and how often a job's checkpoints are written (colonsim/jobs/checkpoint.hpp).
struct CheckpointSetup {
  std::filesystem::path dir;
  CheckpointTag tag;
  double interval_s = 30.0;  ///< s of wall time
};

/// Buffers what a run emits and writes it to the store at intervals. A write that fails (the
/// store busy past its timeout, the disk full) keeps everything buffered and is tried again at
/// the next interval, so no sample or frame is lost; when the store has failed every write for
/// store_retry_s, the run is stopped (kStoreDown) and the job fails with store_unavailable.
class JobObserver final : public RunObserver {
 public:
  enum class Flush { ok, lease_lost, store_down };

  /// `ck`: checkpoints of this job, or null for none.
  JobObserver(Store& store, const Lease& lease, double interval_s, double retry_s,
              std::atomic<int>& stop, const CheckpointSetup* ck = nullptr)
      : store_(store),
        lease_(lease),
        interval_s_(interval_s),
        retry_s_(retry_s),
        stop_(stop),
        ck_(ck) {}

  void on_mesh(const MeshInfo& mesh) override {
    mesh_ = mesh_to_json(mesh);
    flush();
  }
  void on_progress(const Progress& p) override {
    progress_ = p;
    maybe_flush();
  }
  void on_sample(const Sample& s) override {
    samples_.push_back(s);
    maybe_flush();
  }
  void on_frame(const Frame& f) override {
    frames_.push_back(frame_to_stored(next_frame_++, f));
    maybe_flush();
  }
  [[nodiscard]] bool cancel_requested() const override { return stop_.load() != kRun; }

  // Checkpoints: every ck_->interval_s of wall time while the job runs, and once more when a
  // shutdown interrupts it (the run polls checkpoint_due before cancel_requested), so that a
  // released job loses nothing. Never after the lease is lost: the job is another's then.
  [[nodiscard]] bool wants_checkpoints() const override { return ck_ != nullptr; }
  bool checkpoint_due() override {
    if (ck_ == nullptr) return false;
    const int why = stop_.load();
    if (why == kShutdown) return !shutdown_checkpoint_;
    return why == kRun && seconds_since(last_checkpoint_) >= ck_->interval_s;
  }
  void on_checkpoint(std::string&& state) override {
    last_checkpoint_ = Clock::now();
    const int why = stop_.load();
    if (why == kShutdown) shutdown_checkpoint_ = true;
    if (why != kRun && why != kShutdown) return;
    try {
      const auto t0 = Clock::now();
      write_checkpoint(ck_->dir, ck_->tag, state);
      spdlog::debug("job {}: checkpoint at {:.1f} % ({} bytes, {:.3f} s)", lease_.id,
                    100.0 * progress_.fraction, state.size(), seconds_since(t0));
    } catch (const std::exception& e) {
      spdlog::warn("job {}: checkpoint not written (the previous one is kept): {}", lease_.id,
                   e.what());
    }
  }
  std::string resume_state() override {
    if (ck_ == nullptr) return {};
    std::string why;
    std::optional<std::string> state;
    try {
      state = read_checkpoint(ck_->dir, ck_->tag, why);
    } catch (const std::exception& e) {
      why = e.what();
    }
    if (state) {
      spdlog::info("job {}: resuming from its checkpoint ({} bytes)", lease_.id, state->size());
      return std::move(*state);
    }
    if (!why.empty()) refuse(why);
    return {};
  }
  void on_resume_refused(const std::string& why) override { refuse(why); }
  void on_resumed(const Progress& p) override {
    progress_ = p;
    spdlog::info("job {}: resumed at {:.1f} % (t = {:.4f} s, step {})", lease_.id,
                 100.0 * p.fraction, p.sim_time_s, p.step);
    flush();  // the resumed fraction and the outputs so far are visible at once
  }

  /// Writes everything buffered once.
  Flush flush() {
    last_flush_ = Clock::now();
    if (stop_.load() == kLeaseLost) return Flush::lease_lost;
    try {
      if (mesh_) {
        if (!store_.put_mesh(lease_, *mesh_)) return lost();
        mesh_.reset();
      }
      if (!store_.record_progress(lease_, progress_, samples_, frames_)) return lost();
      samples_.clear();
      frames_.clear();
      failing_since_.reset();
      return Flush::ok;
    } catch (const std::exception& e) {
      if (!failing_since_) failing_since_ = Clock::now();
      error_ = e.what();
      spdlog::warn("job {}: store write failed ({} samples, {} frames kept for the retry): {}",
                   lease_.id, samples_.size(), frames_.size(), e.what());
      if (seconds_since(*failing_since_) < retry_s_) return Flush::ok;
      int expected = kRun;
      stop_.compare_exchange_strong(expected, kStoreDown);
      return Flush::store_down;
    }
  }

  /// At the end of the run: writes what is buffered, trying again until the store has failed
  /// for store_retry_s.
  Flush flush_final() {
    while (true) {
      const Flush f = flush();
      if (f != Flush::ok || !failing_since_) return f;
      std::this_thread::sleep_for(
          std::chrono::duration<double>(std::clamp(interval_s_, 0.05, 1.0)));
    }
  }

  [[nodiscard]] bool store_down() const {
    return failing_since_ && seconds_since(*failing_since_) >= retry_s_;
  }
  [[nodiscard]] const std::string& last_error() const { return error_; }

 private:
  void maybe_flush() {
    if (seconds_since(last_flush_) >= interval_s_) flush();
  }
  Flush lost() {
    stop_.store(kLeaseLost);
    return Flush::lease_lost;
  }
  void refuse(const std::string& why) {
    spdlog::warn("job {}: checkpoint refused, the job starts from zero: {}", lease_.id, why);
    remove_checkpoint(ck_->dir, lease_.id);
  }

  Store& store_;
  Lease lease_;
  double interval_s_;
  double retry_s_;
  std::atomic<int>& stop_;
  Progress progress_;
  std::optional<nlohmann::json> mesh_;
  std::vector<Sample> samples_;
  std::vector<StoredFrame> frames_;
  int next_frame_ = 0;
  Clock::time_point last_flush_ = Clock::now();
  std::optional<Clock::time_point> failing_since_;
  std::string error_;
  const CheckpointSetup* ck_;
  Clock::time_point last_checkpoint_ = Clock::now();
  bool shutdown_checkpoint_ = false;
};

class LocalExecutor final : public Executor {
 public:
  LocalExecutor(Store& store, const ExecutorOptions& o, Runner runner)
      : store_(store), o_(o), runner_(std::move(runner)) {
    if (!runner_) runner_ = [](const JobSpec& s, RunObserver& ob) { return colonsim::run(s, ob); };
    o_.workers = std::max(1, o_.workers);
    if (o_.threads_per_job <= 0) {
      const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
      o_.threads_per_job = std::max(1, cores / o_.workers);
    }
    char host[256] = "host";
    gethostname(host, sizeof host - 1);
    id_prefix_ = std::string(host) + ":" + std::to_string(getpid()) + ":" + o_.name + ":";
  }

  ~LocalExecutor() override { stop(0.0); }

  [[nodiscard]] std::string name() const override { return o_.name; }

  void start() override {
    std::lock_guard lock(mu_);
    if (started_) return;
    started_ = true;
    for (int i = 0; i < o_.workers; ++i) workers_.emplace_back([this, i] { worker_loop(i); });
    housekeeper_ = std::thread([this] { housekeeping_loop(); });
    spdlog::info("executor {}: {} workers × {} threads per job", o_.name, o_.workers,
                 o_.threads_per_job);
  }

  void wake() override { cv_.notify_all(); }

  void cancel(JobId id) override {
    std::lock_guard lock(mu_);
    auto it = active_.find(id);
    if (it != active_.end()) {
      int expected = kRun;
      it->second.stop->compare_exchange_strong(expected, kCancel);
    }
  }

  void stop(double grace_s) override {
    {
      std::unique_lock lock(mu_);
      if (!started_ || stopped_) return;
      stopping_ = true;
      cv_.notify_all();
      done_cv_.wait_for(lock, std::chrono::duration<double>(std::max(0.0, grace_s)),
                        [&] { return active_.empty(); });
      for (auto& [id, a] : active_) {
        int expected = kRun;
        a.stop->compare_exchange_strong(expected, kShutdown);
      }
    }
    for (auto& t : workers_) t.join();
    workers_.clear();
    {
      std::lock_guard lock(mu_);
      housekeeping_stop_ = true;
      stopped_ = true;
    }
    cv_.notify_all();
    if (housekeeper_.joinable()) housekeeper_.join();
    spdlog::info("executor {}: stopped", o_.name);
  }

  [[nodiscard]] ExecutorStats stats() const override {
    std::lock_guard lock(mu_);
    return {static_cast<int>(active_.size()), o_.workers};
  }

 private:
  struct Active {
    Lease lease;
    std::shared_ptr<std::atomic<int>> stop;
    Clock::time_point last_heartbeat;
  };

  void worker_loop(int index) {
    const std::string worker_id = id_prefix_ + std::to_string(index);
    while (true) {
      {
        std::lock_guard lock(mu_);
        if (stopping_) return;
      }
      std::optional<Lease> lease;
      try {
        lease = store_.claim(o_.name, worker_id, {"simulation", "calibration"}, o_.lease_s);
      } catch (const std::exception& e) {
        spdlog::error("executor {}: claim failed: {}", o_.name, e.what());
      }
      if (!lease) {
        std::unique_lock lock(mu_);
        cv_.wait_for(lock, std::chrono::duration<double>(o_.poll_interval_s));
        continue;
      }
      auto stop = std::make_shared<std::atomic<int>>(kRun);
      {
        std::lock_guard lock(mu_);
        active_[lease->id] = {*lease, stop, Clock::now()};
        if (stopping_) stop->store(kShutdown);
      }
      run_job(*lease, *stop);
      {
        std::lock_guard lock(mu_);
        active_.erase(lease->id);
      }
      done_cv_.notify_all();
    }
  }

  void run_job(const Lease& lease, std::atomic<int>& stop) {
    try {
      run_job_unguarded(lease, stop);
    } catch (const std::exception& e) {
      spdlog::error("job {}: {}", lease.id, e.what());
      try {
        if (store_.finish_failed(lease, "internal_error", e.what())) drop_checkpoint(lease.id);
      } catch (const std::exception& e2) {
        spdlog::error("job {}: cannot record failure: {}", lease.id, e2.what());
      }
    }
  }

  void run_job_unguarded(const Lease& lease, std::atomic<int>& stop) {
    const auto rec = store_.get(lease.id);
    if (!rec) return;
    if (rec->kind == "calibration") return run_calibration_job(lease, *rec, stop);
    const SpecParse parsed = parse_job_spec(rec->spec, make_calibration_resolver(store_));
    if (!parsed.ok()) {
      store_.finish_failed(lease, "invalid_spec",
                           parsed.errors.front().pointer + ": " + parsed.errors.front().message);
      return;
    }
    JobSpec spec = parsed.spec;
    spec.threads = o_.threads_per_job;
    spdlog::info("job {}: attempt {} started on {}", lease.id, lease.attempt, lease.worker_id);
    std::optional<CheckpointSetup> ck;
    if (checkpoints_on())
      ck = CheckpointSetup{o_.checkpoint_dir,
                           {binary_fingerprint(), json_digest(rec->spec), lease.id},
                           o_.checkpoint_interval_s};
    JobObserver obs(store_, lease, o_.progress_interval_s, o_.store_retry_s, stop,
                    ck ? &*ck : nullptr);
    const auto t0 = Clock::now();
    Result<RunSummary> r = Error{"internal_error", "runner did not return"};
    try {
      r = runner_(spec, obs);
    } catch (const std::exception& e) {
      r = Error{"internal_error", std::string("the run threw: ") + e.what()};
    }
    const auto flushed = obs.flush_final();
    const int why = stop.load();
    if (flushed == JobObserver::Flush::lease_lost || why == kLeaseLost) {
      spdlog::warn("job {}: lease lost; outcome discarded", lease.id);
      return;
    }
    if (flushed == JobObserver::Flush::store_down || why == kStoreDown) {
      // Its series would have a gap: never succeeded. The store may be back for this write.
      const std::string msg = "the job store failed every write for " +
                              fmt::format("{:g}", o_.store_retry_s) +
                              " s; the outputs are incomplete: " + obs.last_error();
      spdlog::error("job {}: {}", lease.id, msg);
      if (store_.finish_failed(lease, "store_unavailable", msg)) drop_checkpoint(lease.id);
      return;
    }
    // A job that ends drops its checkpoint; one given back to the queue (shutdown) keeps it.
    if (r.ok()) {
      nlohmann::json summary = summary_to_json(r.value());
      if (!o_.result_label.empty()) summary["runner"] = o_.result_label;
      if (store_.finish_succeeded(lease, summary)) drop_checkpoint(lease.id);
      spdlog::info("job {}: succeeded in {:.2f} s", lease.id, seconds_since(t0));
    } else if (why == kShutdown) {
      store_.release(lease);
      spdlog::info("job {}: interrupted by shutdown, back in the queue", lease.id);
    } else if (why == kCancel || r.error().code == "cancelled") {
      if (store_.finish_cancelled(lease)) drop_checkpoint(lease.id);
      spdlog::info("job {}: cancelled", lease.id);
    } else {
      if (store_.finish_failed(lease, r.error().code, r.error().message)) drop_checkpoint(lease.id);
      spdlog::info("job {}: failed: {}: {}", lease.id, r.error().code, r.error().message);
    }
  }

  [[nodiscard]] bool checkpoints_on() const {
    return o_.checkpoint_interval_s > 0.0 && !o_.checkpoint_dir.empty();
  }
  void drop_checkpoint(JobId id) {
    if (!o_.checkpoint_dir.empty()) remove_checkpoint(o_.checkpoint_dir, id);
  }
  /// Deletes the checkpoints of jobs that ended or are gone (ended without this executor: a
  /// queued job cancelled, a job failed by the crash count or by its attempts). The disk then
  /// holds at most one checkpoint per queued or running job.
  void sweep_checkpoints_now() {
    if (o_.checkpoint_dir.empty()) return;
    const int n = sweep_checkpoints(o_.checkpoint_dir, [&](JobId id) {
      const auto rec = store_.get(id);
      return rec && !is_terminal(rec->state);
    });
    if (n > 0) spdlog::info("executor {}: {} checkpoints of ended jobs deleted", o_.name, n);
  }

  void run_calibration_job(const Lease& lease, const JobRecord& rec, std::atomic<int>& stop) {
    const CalibrationParse parsed = parse_calibration_request(rec.spec);
    if (!parsed.ok()) {
      store_.finish_failed(lease, "invalid_request",
                           parsed.errors.front().pointer + ": " + parsed.errors.front().message);
      return;
    }
    spdlog::info("calibration {}: attempt {} started on {}", lease.id, lease.attempt,
                 lease.worker_id);
    auto last = Clock::now() - std::chrono::hours(1);
    const auto t0 = Clock::now();
    auto progress = [&](double fraction, const std::string&) {
      if (seconds_since(last) < o_.progress_interval_s) return;
      last = Clock::now();
      try {
        Progress p;
        p.fraction = std::clamp(fraction, 0.0, 1.0);
        const double el = seconds_since(t0);
        p.eta_s = p.fraction > 0 ? el * (1 - p.fraction) / p.fraction : 0.0;
        if (!store_.record_progress(lease, p, {}, {})) stop.store(kLeaseLost);
      } catch (const std::exception& e) {
        spdlog::warn("calibration {}: progress write failed: {}", lease.id, e.what());
      }
    };
    auto cancel = [&] { return stop.load() != kRun; };
    Result<nlohmann::json> r = run_calibration(parsed.request, progress, cancel);
    const int why = stop.load();
    if (why == kLeaseLost) return;
    if (r.ok()) {
      if (!store_.finish_succeeded(lease, r.value()))
        spdlog::warn("calibration {}: lease lost", lease.id);
    } else if (why == kShutdown) {
      store_.release(lease);
    } else if (why == kCancel || r.error().code == "cancelled") {
      store_.finish_cancelled(lease);
    } else {
      store_.finish_failed(lease, r.error().code, r.error().message);
    }
    spdlog::info("calibration {}: ended in {:.2f} s", lease.id, seconds_since(t0));
  }

  void housekeeping_loop() {
    auto last_requeue = Clock::now() - std::chrono::hours(1);
    auto last_sweep = Clock::now() - std::chrono::hours(1);
    const double heartbeat_s = std::max(0.05, o_.lease_s / 4.0);
    while (true) {
      {
        std::unique_lock lock(mu_);
        cv_.wait_for(lock, std::chrono::duration<double>(std::min(o_.poll_interval_s, 0.25)),
                     [&] { return housekeeping_stop_; });
        if (housekeeping_stop_) return;
      }
      try {
        std::vector<std::pair<Lease, std::shared_ptr<std::atomic<int>>>> due;
        {
          std::lock_guard lock(mu_);
          for (auto& [id, a] : active_) {
            if (seconds_since(a.last_heartbeat) >= heartbeat_s) {
              due.emplace_back(a.lease, a.stop);
              a.last_heartbeat = Clock::now();
            }
          }
        }
        for (auto& [lease, flag] : due) {
          if (!store_.heartbeat(lease, o_.lease_s)) flag->store(kLeaseLost);
        }
        for (const auto& l : store_.cancel_requests(o_.name)) cancel(l.id);
        if (seconds_since(last_sweep) >= kCheckpointSweepS) {
          last_sweep = Clock::now();
          sweep_checkpoints_now();
        }
        if (seconds_since(last_requeue) >= std::max(1.0, o_.poll_interval_s * 4)) {
          last_requeue = Clock::now();
          // Not its own running jobs: it knows they live (their heartbeats may be late when
          // the store is busy, and a wall clock step must not requeue them).
          if (const int n = store_.requeue_expired(id_prefix_); n > 0) {
            spdlog::warn("executor {}: {} jobs with expired leases requeued or failed", o_.name, n);
            cv_.notify_all();
          }
        }
      } catch (const std::exception& e) {
        spdlog::error("executor {}: housekeeping: {}", o_.name, e.what());
      }
    }
  }

  Store& store_;
  ExecutorOptions o_;
  Runner runner_;
  std::string id_prefix_;
  mutable std::mutex mu_;
  std::condition_variable cv_, done_cv_;
  bool started_ = false, stopping_ = false, stopped_ = false, housekeeping_stop_ = false;
  std::map<JobId, Active> active_;
  std::vector<std::thread> workers_;
  std::thread housekeeper_;
};

}  // namespace

std::unique_ptr<Executor> make_local_executor(Store& store, const ExecutorOptions& opts,
                                              Runner runner) {
  return std::make_unique<LocalExecutor>(store, opts, std::move(runner));
}

}  // namespace colonsim::jobs
