// The local executor with injected runners: outcomes, cancellation, shutdown, lost leases.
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

struct Fixture {
  fs::path dir;
  std::unique_ptr<Store> store;
  Fixture() {
    std::string t = (fs::temp_directory_path() / "colonsim-exec-XXXXXX").string();
    dir = mkdtemp(t.data());
    store = Store::open((dir / "jobs.db").string());
  }
  ~Fixture() { fs::remove_all(dir); }
  JobId submit() {
    SubmitRequest r;
    r.spec = spec_to_json(
        parse_job_spec(
            json::parse(
                R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "end_time_s": 0.2})"))
            .spec);
    return store->submit(r).id;
  }
  /// Waits ≤ 20 s for a terminal (or `want`) state.
  JobState wait(JobId id, std::optional<JobState> want = std::nullopt) {
    for (int i = 0; i < 2000; ++i) {
      const auto s = store->get(id)->state;
      if (want ? s == *want : is_terminal(s)) return s;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return store->get(id)->state;
  }
};

ExecutorOptions fast_options(int workers = 1) {
  ExecutorOptions o;
  o.workers = workers;
  o.threads_per_job = 1;
  o.poll_interval_s = 0.02;
  o.progress_interval_s = 0.01;
  o.lease_s = 2.0;
  return o;
}

/// Emits `steps` progress reports and samples, `step_ms` apart, honouring cancel.
Runner stepping_runner(int steps, int step_ms, std::atomic<int>* seen_threads = nullptr) {
  return [=](const JobSpec& spec, RunObserver& obs) -> Result<RunSummary> {
    if (seen_threads) *seen_threads = spec.threads;
    MeshInfo m;
    m.colon_nodes_m = {0, 0, 0};
    obs.on_mesh(m);
    for (int k = 1; k <= steps; ++k) {
      if (obs.cancel_requested()) return Error{"cancelled", "stopped"};
      std::this_thread::sleep_for(std::chrono::milliseconds(step_ms));
      Sample s;
      s.t_s = k * 1e-3;
      s.transverse_deformation_m = k * 1e-4;
      obs.on_sample(s);
      obs.on_progress({double(k) / steps, s.t_s, k, 0.0});
    }
    RunSummary r;
    r.final_deformation_m = 0.0123;
    r.steps = steps;
    return r;
  };
}

}  // namespace

TEST(LocalExecutor, RunsJobsAndStoresEverySampleAndTheSummary) {
  Fixture f;
  std::atomic<int> threads{0};
  auto o = fast_options(2);
  o.threads_per_job = 3;
  auto ex = make_local_executor(*f.store, o, stepping_runner(20, 2, &threads));
  const JobId a = f.submit(), b = f.submit();
  ex->start();
  EXPECT_EQ(f.wait(a), JobState::succeeded);
  EXPECT_EQ(f.wait(b), JobState::succeeded);
  ex->stop(1.0);
  EXPECT_EQ(threads.load(), 3);
  EXPECT_NEAR((*f.store->result(a))["final_deformation_mm"].get<double>(), 12.3, 1e-9);
  const json ser = f.store->series(a);
  ASSERT_EQ(ser["deformation"]["t_s"].size(), 20u);
  EXPECT_NEAR(ser["deformation"]["transverse_deformation_mm"][19].get<double>(), 2.0, 1e-9);
  EXPECT_TRUE(f.store->mesh(a));
}

TEST(LocalExecutor, SolverErrorBecomesFailedWithItsCode) {
  Fixture f;
  auto ex = make_local_executor(*f.store, fast_options(), [](const JobSpec&, RunObserver&) {
    return Result<RunSummary>(Error{"dt_collapse", "time step fell below 1e-9 s"});
  });
  const JobId id = f.submit();
  ex->start();
  EXPECT_EQ(f.wait(id), JobState::failed);
  EXPECT_EQ(f.store->get(id)->error_code, "dt_collapse");
  EXPECT_EQ(f.store->get(id)->error_message, "time step fell below 1e-9 s");
}

// A job queued before numerics.mass_scaling_dt_s was limited to 1e-4 s (it took up to 1e-3 s)
// is parsed again when claimed: it ends failed, invalid_spec with the field's pointer and
// the limit, and never reaches the runner (not stuck in the queue, not a crash).
TEST(LocalExecutor, QueuedSpecThatTheLimitsNowRefuseFailsAsInvalidSpec) {
  Fixture f;
  std::atomic<int> runs{0};
  auto ex = make_local_executor(*f.store, fast_options(), [&runs](const JobSpec&, RunObserver&) {
    ++runs;
    return Result<RunSummary>(RunSummary{});
  });
  SubmitRequest r;
  r.spec = spec_to_json(
      parse_job_spec(json::parse(R"({"scope": "UTC", "beta_deg": 30, "material": "he2019"})"))
          .spec);
  r.spec["numerics"]["mass_scaling_dt_s"] = 5e-4;  // s: accepted up to 1e-3 s before
  const JobId id = f.store->submit(r).id;
  ex->start();
  ASSERT_EQ(f.wait(id), JobState::failed);
  const auto rec = f.store->get(id);
  EXPECT_EQ(rec->error_code, "invalid_spec");
  EXPECT_EQ(rec->error_message.rfind("/numerics/mass_scaling_dt_s: ", 0), 0u) << rec->error_message;
  EXPECT_NE(rec->error_message.find("between 0.0 and 0.0001 s"), std::string::npos)
      << rec->error_message;
  EXPECT_EQ(runs.load(), 0);
}

TEST(LocalExecutor, ExceptionInRunnerFailsTheJobNotTheProcess) {
  Fixture f;
  auto ex = make_local_executor(
      *f.store, fast_options(),
      [](const JobSpec&, RunObserver&) -> Result<RunSummary> { throw std::runtime_error("boom"); });
  const JobId id = f.submit();
  ex->start();
  EXPECT_EQ(f.wait(id), JobState::failed);
  EXPECT_EQ(f.store->get(id)->error_code, "internal_error");
}

TEST(LocalExecutor, CancelStopsARunningJob) {
  Fixture f;
  auto ex = make_local_executor(*f.store, fast_options(), stepping_runner(100000, 1));
  const JobId id = f.submit();
  ex->start();
  ASSERT_EQ(f.wait(id, JobState::running), JobState::running);
  f.store->request_cancel(id);
  ex->cancel(id);
  EXPECT_EQ(f.wait(id), JobState::cancelled);
  EXPECT_LT(f.store->get(id)->progress.fraction, 1.0);
}

TEST(LocalExecutor, CancelRecordedByAnotherProcessIsSeenThroughTheStore) {
  Fixture f;
  auto ex = make_local_executor(*f.store, fast_options(), stepping_runner(100000, 1));
  const JobId id = f.submit();
  ex->start();
  ASSERT_EQ(f.wait(id, JobState::running), JobState::running);
  f.store->request_cancel(id);  // no ex->cancel(): only the store knows
  EXPECT_EQ(f.wait(id), JobState::cancelled);
}

TEST(LocalExecutor, StopRequeuesRunningJobsWithoutUsingAnAttempt) {
  Fixture f;
  auto ex = make_local_executor(*f.store, fast_options(), stepping_runner(100000, 1));
  const JobId id = f.submit();
  ex->start();
  ASSERT_EQ(f.wait(id, JobState::running), JobState::running);
  ex->stop(0.0);
  const auto rec = f.store->get(id);
  EXPECT_EQ(rec->state, JobState::queued);
  EXPECT_EQ(rec->attempt, 0);
}

TEST(LocalExecutor, StopWithGraceLetsAShortJobFinish) {
  Fixture f;
  auto ex = make_local_executor(*f.store, fast_options(), stepping_runner(50, 2));
  const JobId id = f.submit();
  ex->start();
  ASSERT_EQ(f.wait(id, JobState::running), JobState::running);
  ex->stop(20.0);
  EXPECT_EQ(f.store->get(id)->state, JobState::succeeded);
}

TEST(LocalExecutor, WorkerThatLostItsLeaseWritesNoOutcome) {
  Fixture f;
  auto ex = make_local_executor(*f.store, fast_options(), stepping_runner(100000, 1));
  const JobId id = f.submit();
  ex->start();
  ASSERT_EQ(f.wait(id, JobState::running), JobState::running);
  // Another daemon decides this worker is dead and takes the job over in one statement.
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open((f.dir / "jobs.db").c_str(), &db), SQLITE_OK);
    sqlite3_busy_timeout(db, 5000);
    const std::string q =
        "UPDATE jobs SET worker_id = 'w-other', attempt = attempt + 1 WHERE id = " +
        std::to_string(id);
    ASSERT_EQ(sqlite3_exec(db, q.c_str(), nullptr, nullptr, nullptr), SQLITE_OK);
    sqlite3_close(db);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ex->stop(0.0);
  const auto rec = f.store->get(id);
  EXPECT_EQ(rec->state, JobState::running);
  EXPECT_EQ(rec->worker_id, "w-other");
  EXPECT_TRUE(f.store->finish_succeeded(Lease{id, "w-other", rec->attempt},
                                        {{"final_deformation_mm", 1.0}}));
}

TEST(FakeRunner, ProducesTheDocumentedSyntheticNumbers) {
  struct Obs : RunObserver {
    int samples = 0, frames = 0;
    void on_sample(const Sample&) override { ++samples; }
    void on_frame(const Frame&) override { ++frames; }
  } obs;
  auto p = parse_job_spec(
      json::parse(R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "end_time_s": 0.05})"));
  ASSERT_TRUE(p.ok());
  auto r = fake_run(p.spec, obs);
  ASSERT_TRUE(r.ok());
  // Documented in executor.hpp: 10 mm + 0.1 mm/deg · 30 deg + (13.3 − 9.2) mm = 17.1 mm.
  EXPECT_NEAR(r.value().final_deformation_m, 17.1e-3, 1e-12);
  EXPECT_EQ(obs.samples, 51);
  EXPECT_GT(obs.frames, 0);
}

namespace {
// The codes of result_warnings for fake_run's summary of `body`.
std::vector<std::string> fake_codes(const std::string& body) {
  struct Obs : RunObserver {
  } obs;
  auto p = parse_job_spec(json::parse(body));
  EXPECT_TRUE(p.ok()) << body;
  auto r = fake_run(p.spec, obs);
  EXPECT_TRUE(r.ok()) << body;
  std::vector<std::string> out;
  if (r.ok())
    for (const auto& w : result_warnings(r.value())) out.push_back(w.at("code"));
  return out;
}
// A push at 600 mm/s for 0.1 s (60 mm, as the default profile's first push), stopped by 0.12 s,
// then a rest to 0.3 s: the drive stops 0.18 s before the end.
const std::string kPushThenRest = R"({"scope": "UTC", "beta_deg": 30, "material": "he2019",
    "end_time_s": 0.3, "motion": [{"t_s": 0, "velocity_mm_s": 600}, {"t_s": 0.1, "velocity_mm_s": 600},
                                  {"t_s": 0.12, "velocity_mm_s": 0}, {"t_s": 0.3, "velocity_mm_s": 0}]})";
}  // namespace

// Every fake job warned (no_contact, not_settled, not_quasi_static): a warning box in the
// dashboard meant nothing in tests. A push that stops and rests is now a trusted run; a warning
// comes from the spec, as documented in executor.hpp.
TEST(FakeRunner, WarnsOfNothingUnlessTheSpecAsksForIt) {
  using Codes = std::vector<std::string>;
  EXPECT_EQ(fake_codes(kPushThenRest), Codes{});
  // The regularized law creeps after the drive stop (2 mm/s: 0.2 mm over the last 0.1 s).
  std::string creeping = kPushThenRest;
  creeping.insert(creeping.rfind('}'),
                  R"(, "contact": {"friction": 0.2, "friction_law": "regularized"})");
  EXPECT_EQ(fake_codes(creeping), Codes{"not_settled"});
  // The drive still pushes at the end (the default profile cut at 0.3 s): not settled either.
  EXPECT_EQ(fake_codes(R"({"scope": "UTC", "beta_deg": 30, "material": "he2019",
      "end_time_s": 0.3})"),
            Codes{"not_settled"});
  // 0.6 mm/s (m/s typed as mm/s) advances 0.18 mm: the scope never reaches the wall.
  EXPECT_EQ(fake_codes(R"({"scope": "UTC", "beta_deg": 30, "material": "he2019",
      "end_time_s": 0.3, "motion": [{"t_s": 0, "velocity_mm_s": 0.6}]})"),
            (Codes{"no_contact", "not_quasi_static"}));
}
