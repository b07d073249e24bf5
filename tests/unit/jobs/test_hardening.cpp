// Store and executor hardening: progress writes that fail are retried with their samples kept
// and end the job as store_unavailable when the store stays down; leases judged on the steady
// clock and an executor's own jobs never requeued by its own sweep; a daemon crash requeues a
// job without using up an attempt, up to kMaxDaemonCrashes.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <thread>

#include <sqlite3.h>

#include "colonsim/jobs/executor.hpp"
#include "colonsim/jobs/spec.hpp"
#include "colonsim/jobs/store.hpp"

namespace fs = std::filesystem;
using namespace colonsim;
using namespace colonsim::jobs;
using nlohmann::json;

namespace {

/// Forwards to a real store; record_progress throws StoreError (as a write busy past the busy
/// timeout does) while `progress_failures` is above 0 (counting down), or always when it is -1.
class FlakyStore : public Store {
 public:
  explicit FlakyStore(std::unique_ptr<Store> s) : s_(std::move(s)) {}
  std::atomic<int> progress_failures{0};
  std::atomic<int> progress_calls{0};

  bool record_progress(const Lease& l, const Progress& p, const std::vector<Sample>& samples,
                       const std::vector<StoredFrame>& frames) override {
    ++progress_calls;
    int n = progress_failures.load();
    if (n == -1 || (n > 0 && progress_failures.compare_exchange_strong(n, n - 1)))
      throw StoreError("sqlite step: database is locked");
    return s_->record_progress(l, p, samples, frames);
  }

  SubmitOutcome submit(const SubmitRequest& r) override { return s_->submit(r); }
  std::optional<JobRecord> get(JobId id) override { return s_->get(id); }
  JobPage list_jobs(const JobFilter& f, int n, std::optional<JobId> before) override {
    return s_->list_jobs(f, n, before);
  }
  std::vector<JobRecord> jobs_in_state(JobState st, const std::string& ex) override {
    return s_->jobs_in_state(st, ex);
  }
  std::optional<Lease> claim(const std::string& ex, const std::string& w,
                             const std::vector<std::string>& kinds, double lease_s) override {
    return s_->claim(ex, w, kinds, lease_s);
  }
  bool heartbeat(const Lease& l, double lease_s) override { return s_->heartbeat(l, lease_s); }
  bool set_executor_ref(const Lease& l, const std::string& ref) override {
    return s_->set_executor_ref(l, ref);
  }
  bool append_series(const Lease& l, const json& c) override { return s_->append_series(l, c); }
  bool put_mesh(const Lease& l, const json& m) override { return s_->put_mesh(l, m); }
  bool finish_succeeded(const Lease& l, const json& r) override {
    return s_->finish_succeeded(l, r);
  }
  bool finish_failed(const Lease& l, const std::string& c, const std::string& m) override {
    return s_->finish_failed(l, c, m);
  }
  bool finish_cancelled(const Lease& l) override { return s_->finish_cancelled(l); }
  bool release(const Lease& l) override { return s_->release(l); }
  std::optional<JobState> request_cancel(JobId id) override { return s_->request_cancel(id); }
  std::vector<Lease> cancel_requests(const std::string& ex) override {
    return s_->cancel_requests(ex);
  }
  using Store::requeue_expired;
  int requeue_expired(const std::string& own) override { return s_->requeue_expired(own); }
  int recover_orphans(const std::string& ex) override { return s_->recover_orphans(ex); }
  std::optional<json> result(JobId id) override { return s_->result(id); }
  json series(JobId id) override { return s_->series(id); }
  std::optional<json> mesh(JobId id) override { return s_->mesh(id); }
  std::vector<double> frame_times(JobId id) override { return s_->frame_times(id); }
  std::optional<StoredFrame> frame_nearest(JobId id, double t) override {
    return s_->frame_nearest(id, t);
  }
  SubmitOutcome create_study(const json& req, const std::string& ref,
                             const std::vector<SubmitRequest>& j, const std::string& key,
                             const std::string& hash) override {
    return s_->create_study(req, ref, j, key, hash);
  }
  std::optional<StudyRecord> study(JobId id) override { return s_->study(id); }
  StudyPage list_studies(int n, std::optional<JobId> before) override {
    return s_->list_studies(n, before);
  }
  StoreStats stats() override { return s_->stats(); }
  long long queue_depth() override { return s_->queue_depth(); }
  std::string integrity_check() override { return s_->integrity_check(); }
  [[nodiscard]] std::uint64_t generation() const override { return s_->generation(); }

 private:
  std::unique_ptr<Store> s_;
};

struct Fixture {
  fs::path dir;
  std::string path;
  std::unique_ptr<FlakyStore> store;
  Fixture() {
    std::string t = (fs::temp_directory_path() / "colonsim-hardening-XXXXXX").string();
    dir = mkdtemp(t.data());
    path = (dir / "jobs.db").string();
    store = std::make_unique<FlakyStore>(Store::open(path));
  }
  ~Fixture() { fs::remove_all(dir); }
  JobId submit(int max_attempts = 3) {
    SubmitRequest r;
    r.spec = spec_to_json(
        parse_job_spec(
            json::parse(
                R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "end_time_s": 0.2})"))
            .spec);
    r.max_attempts = max_attempts;
    return store->submit(r).id;
  }
  /// Waits ≤ 30 s for a terminal (or `want`) state.
  JobState wait(JobId id, std::optional<JobState> want = std::nullopt) {
    for (int i = 0; i < 3000; ++i) {
      const auto s = store->get(id)->state;
      if (want ? s == *want : is_terminal(s)) return s;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return store->get(id)->state;
  }
  /// Runs `sql` on a connection of its own (another process's view of the file).
  void sql(const std::string& q) const {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(path.c_str(), &db), SQLITE_OK);
    sqlite3_busy_timeout(db, 10000);
    ASSERT_EQ(sqlite3_exec(db, q.c_str(), nullptr, nullptr, nullptr), SQLITE_OK)
        << sqlite3_errmsg(db);
    sqlite3_close(db);
  }
};

ExecutorOptions fast_options() {
  ExecutorOptions o;
  o.workers = 1;
  o.threads_per_job = 1;
  o.poll_interval_s = 0.02;
  o.progress_interval_s = 0.01;
  o.lease_s = 30.0;
  return o;
}

/// `steps` samples (t = k ms), `step_ms` apart, honouring cancel.
Runner stepping_runner(int steps, int step_ms) {
  return [=](const JobSpec&, RunObserver& obs) -> Result<RunSummary> {
    MeshInfo m;
    m.colon_nodes_m = {0, 0, 0};
    obs.on_mesh(m);
    for (int k = 1; k <= steps; ++k) {
      if (obs.cancel_requested()) return Error{"cancelled", "stopped"};
      std::this_thread::sleep_for(std::chrono::milliseconds(step_ms));
      Sample s;
      s.t_s = k * 1e-3;
      obs.on_sample(s);
      obs.on_progress({double(k) / steps, s.t_s, k, 0.0});
    }
    RunSummary r;
    r.steps = steps;
    return r;
  };
}

}  // namespace

// Before: a failed write cleared its buffers and the job succeeded with a gap in its series.
TEST(ExecutorHardening, FailedProgressWritesAreRetriedWithTheirSamplesKept) {
  Fixture f;
  f.store->progress_failures = 8;  // the store busy for a while mid-run
  auto ex = make_local_executor(*f.store, fast_options(), stepping_runner(60, 3));
  const JobId id = f.submit();
  ex->start();
  ASSERT_EQ(f.wait(id), JobState::succeeded);
  ex->stop(1.0);
  EXPECT_EQ(f.store->progress_failures.load(), 0);
  const json t = f.store->series(id)["energies"]["t_s"];
  ASSERT_EQ(t.size(), 60u) << "samples lost to the failed writes";
  for (std::size_t k = 0; k < t.size(); ++k) EXPECT_NEAR(t[k].get<double>(), (k + 1) * 1e-3, 1e-12);
}

// Before: the job ended succeeded with none of its series written.
TEST(ExecutorHardening, AStoreThatStaysDownFailsTheJobAsStoreUnavailable) {
  Fixture f;
  f.store->progress_failures = -1;
  auto o = fast_options();
  o.store_retry_s = 0.3;
  auto ex = make_local_executor(*f.store, o, stepping_runner(400, 5));
  const JobId id = f.submit();
  ex->start();
  ASSERT_EQ(f.wait(id), JobState::failed);
  ex->stop(1.0);
  const auto rec = f.store->get(id);
  EXPECT_EQ(rec->error_code, "store_unavailable");
  EXPECT_NE(rec->error_message.find("database is locked"), std::string::npos) << rec->error_message;
  EXPECT_FALSE(f.store->result(id));
}

// A step of the wall clock larger than the lease (simulated: every stored lease_until moved an
// hour into the past, which is what the sweep sees after the clock jumps an hour ahead). Before:
// the executor's own sweep requeued its running job; it lost the lease and ran again.
TEST(ExecutorHardening, AWallClockStepDoesNotRequeueARunningJob) {
  Fixture f;
  auto ex = make_local_executor(*f.store, fast_options(), stepping_runner(250, 10));
  const JobId id = f.submit();
  ex->start();
  ASSERT_EQ(f.wait(id, JobState::running), JobState::running);
  f.sql("UPDATE jobs SET lease_until = lease_until - 3600 WHERE state = 'running'");
  ASSERT_EQ(f.wait(id), JobState::succeeded);
  ex->stop(1.0);
  const auto rec = f.store->get(id);
  EXPECT_EQ(rec->attempt, 1) << "the job was requeued while it ran";
  EXPECT_EQ(f.store->series(id)["energies"]["t_s"].size(), 250u);
}

TEST(StoreHardening, LeasesItGrantedExpireOnTheSteadyClock) {
  Fixture f;
  const JobId id = f.submit();
  ASSERT_TRUE(f.store->claim("local", "w", {"simulation"}, 30));
  f.sql("UPDATE jobs SET lease_until = lease_until - 3600");
  EXPECT_EQ(f.store->requeue_expired(), 0);
  EXPECT_EQ(f.store->get(id)->state, JobState::running);
}

TEST(StoreHardening, ASweepSkipsTheJobsOfItsOwnWorkers) {
  Fixture f;
  const JobId id = f.submit();
  ASSERT_TRUE(f.store->claim("local", "host:42:local:0", {"simulation"}, 0.02));
  std::this_thread::sleep_for(std::chrono::milliseconds(80));
  EXPECT_EQ(f.store->requeue_expired("host:42:local:"), 0);
  EXPECT_EQ(f.store->get(id)->state, JobState::running);
  EXPECT_EQ(f.store->requeue_expired("host:43:local:"), 1);  // another daemon's sweep
  EXPECT_EQ(f.store->get(id)->state, JobState::queued);
}

// Before: each daemon crash used up an attempt; with max_attempts 1 the first crash failed the
// job for good (attempts_exhausted).
TEST(StoreHardening, ADaemonCrashDoesNotCostAnAttempt) {
  Fixture f;
  const JobId id = f.submit(/*max_attempts=*/1);
  for (int crash = 1; crash < kMaxDaemonCrashes; ++crash) {
    const auto l = f.store->claim("local", "w", {"simulation"}, 30);
    ASSERT_TRUE(l) << "crash " << crash;
    EXPECT_EQ(l->attempt, 1);
    EXPECT_EQ(f.store->recover_orphans("local"), 1);
    const auto rec = f.store->get(id);
    ASSERT_EQ(rec->state, JobState::queued) << rec->error_code;
    EXPECT_EQ(rec->attempt, 0);
    EXPECT_EQ(rec->daemon_crashes, crash);
  }
  // A job that takes down every daemon that runs it still stops.
  ASSERT_TRUE(f.store->claim("local", "w", {"simulation"}, 30));
  EXPECT_EQ(f.store->recover_orphans("local"), 1);
  const auto rec = f.store->get(id);
  EXPECT_EQ(rec->state, JobState::failed);
  EXPECT_EQ(rec->error_code, "daemon_crashes");
  EXPECT_EQ(rec->daemon_crashes, kMaxDaemonCrashes);
}
