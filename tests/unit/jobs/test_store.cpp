// The SQLite job store: migrations, atomic claims, leases, recovery, outputs, pagination.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <set>
#include <thread>

#include <sqlite3.h>

#include "colonsim/jobs/run_files.hpp"
#include "colonsim/jobs/store.hpp"

namespace fs = std::filesystem;
using namespace colonsim;
using namespace colonsim::jobs;
using nlohmann::json;

namespace {

struct TempDb {
  fs::path dir;
  std::string path;
  TempDb() {
    std::string t = (fs::temp_directory_path() / "colonsim-store-XXXXXX").string();
    dir = mkdtemp(t.data());
    path = (dir / "jobs.db").string();
  }
  ~TempDb() { fs::remove_all(dir); }
};

SubmitRequest job(const std::string& key = "", const std::string& hash = "h") {
  SubmitRequest r;
  r.spec = {{"scope", "UTC"}, {"beta_deg", 30}};
  r.idempotency_key = key;
  r.request_hash = hash;
  return r;
}

int user_version(const std::string& path) {
  sqlite3* db = nullptr;
  sqlite3_open(path.c_str(), &db);
  sqlite3_stmt* s = nullptr;
  sqlite3_prepare_v2(db, "PRAGMA user_version", -1, &s, nullptr);
  sqlite3_step(s);
  const int v = sqlite3_column_int(s, 0);
  sqlite3_finalize(s);
  sqlite3_close(db);
  return v;
}

}  // namespace

TEST(Store, MigratesOnceAndReopensWithDataIntact) {
  TempDb t;
  JobId id = 0;
  {
    auto s = Store::open(t.path);
    id = s->submit(job()).id;
  }
  EXPECT_EQ(user_version(t.path), 5);
  auto s = Store::open(t.path);
  EXPECT_EQ(user_version(t.path), 5);
  ASSERT_TRUE(s->get(id));
  EXPECT_EQ(s->get(id)->state, JobState::queued);
  EXPECT_EQ(s->integrity_check(), "ok");
}

// A database of schema 1 (studies without idempotency keys, jobs without a dispatch key) is
// brought to 5 with its studies intact.
TEST(Store, MigratesASchemaOneDatabaseWithItsStudies) {
  TempDb t;
  JobId sid = 0;
  {
    auto s = Store::open(t.path);
    sid = s->create_study({{"scopes", {"UTC"}}}, "UTC", {job()}, "", "h").id;
  }
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(t.path.c_str(), &db), SQLITE_OK);
    EXPECT_EQ(sqlite3_exec(db,
                           "DROP INDEX studies_idempotency; "
                           "DROP INDEX jobs_dispatch; "
                           "DROP INDEX jobs_state_id; "
                           "ALTER TABLE jobs DROP COLUMN dispatch_key; "
                           "ALTER TABLE jobs DROP COLUMN daemon_crashes; "
                           "ALTER TABLE studies DROP COLUMN idempotency_key; "
                           "ALTER TABLE studies DROP COLUMN request_hash; "
                           "PRAGMA user_version = 1;",
                           nullptr, nullptr, nullptr),
              SQLITE_OK)
        << sqlite3_errmsg(db);
    sqlite3_close(db);
  }
  ASSERT_EQ(user_version(t.path), 1);
  auto s = Store::open(t.path);
  EXPECT_EQ(user_version(t.path), 5);
  ASSERT_TRUE(s->study(sid));
  EXPECT_EQ(s->study(sid)->job_ids.size(), 1u);
  const auto a = s->create_study({{"scopes", {"UTC"}}}, "UTC", {job()}, "k", "h");
  EXPECT_TRUE(a.created);
  EXPECT_EQ(s->integrity_check(), "ok");
}

TEST(Store, ConcurrentClaimsHandEachJobToExactlyOneWorker) {
  TempDb t;
  auto s = Store::open(t.path);
  constexpr int kJobs = 40;
  for (int i = 0; i < kJobs; ++i) s->submit(job());
  std::mutex mu;
  std::multiset<JobId> claimed;
  std::vector<std::thread> threads;
  for (int w = 0; w < 4; ++w) {
    threads.emplace_back([&, w] {
      const std::string worker = std::to_string(w);
      while (auto l = s->claim("local", worker, {"simulation"}, 30)) {
        std::lock_guard lock(mu);
        claimed.insert(l->id);
      }
    });
  }
  for (auto& th : threads) th.join();
  EXPECT_EQ(claimed.size(), static_cast<std::size_t>(kJobs));
  EXPECT_EQ(std::set<JobId>(claimed.begin(), claimed.end()).size(),
            static_cast<std::size_t>(kJobs));
  EXPECT_EQ(s->queue_depth(), 0);
}

// A study's jobs are claimed in their dispatch ranks (longest run first), while its job_ids stay
// in submission order and jobs submitted before or after the study keep their place.
TEST(Store, StudyJobsAreClaimedInDispatchOrderBetweenEarlierAndLaterJobs) {
  TempDb t;
  auto s = Store::open(t.path);
  const JobId before = s->submit(job()).id;
  std::vector<SubmitRequest> jobs(4, job());
  const int ranks[] = {2, 0, 3, 1};  // job i is claimed ranks[i]-th
  for (size_t i = 0; i < jobs.size(); ++i) jobs[i].dispatch_rank = ranks[i];
  const JobId sid = s->create_study({{"scopes", {"UTC"}}}, "UTC", jobs, "", "h").id;
  const JobId after = s->submit(job()).id;
  const auto ids = s->study(sid)->job_ids;
  ASSERT_EQ(ids.size(), 4u);
  EXPECT_TRUE(std::is_sorted(ids.begin(), ids.end()));
  std::vector<JobId> claimed;
  while (auto l = s->claim("local", "w", {"simulation"}, 30)) claimed.push_back(l->id);
  const std::vector<JobId> want = {before, ids[1], ids[3], ids[0], ids[2], after};
  EXPECT_EQ(claimed, want);
}

TEST(Store, ClaimTakesHigherPriorityThenOlderFirst) {
  TempDb t;
  auto s = Store::open(t.path);
  const JobId a = s->submit(job()).id;
  auto hi = job();
  hi.priority = 5;
  const JobId b = s->submit(hi).id;
  const JobId c = s->submit(job()).id;
  EXPECT_EQ(s->claim("local", "w", {"simulation"}, 30)->id, b);
  EXPECT_EQ(s->claim("local", "w", {"simulation"}, 30)->id, a);
  EXPECT_EQ(s->claim("local", "w", {"simulation"}, 30)->id, c);
  EXPECT_FALSE(s->claim("local", "w", {"simulation"}, 30));
}

TEST(Store, ClaimOnlyTakesRequestedKinds) {
  TempDb t;
  auto s = Store::open(t.path);
  auto cal = job();
  cal.kind = "calibration";
  s->submit(cal);
  EXPECT_FALSE(s->claim("local", "w", {"simulation"}, 30));
  EXPECT_TRUE(s->claim("local", "w", {"simulation", "calibration"}, 30));
}

TEST(Store, ExpiredLeaseRequeuesAndStaleWorkerCannotWrite) {
  TempDb t;
  auto s = Store::open(t.path);
  const JobId id = s->submit(job()).id;
  auto stale = s->claim("local", "w1", {"simulation"}, 0.05);
  ASSERT_TRUE(stale);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(s->requeue_expired(), 1);
  EXPECT_EQ(s->get(id)->state, JobState::queued);
  auto fresh = s->claim("local", "w2", {"simulation"}, 30);
  ASSERT_TRUE(fresh);
  EXPECT_EQ(fresh->attempt, 2);
  EXPECT_FALSE(s->heartbeat(*stale, 30));
  EXPECT_FALSE(s->record_progress(*stale, {0.5, 0.1, 10, 1}, {}, {}));
  EXPECT_FALSE(s->finish_succeeded(*stale, {{"final_deformation_mm", 1}}));
  EXPECT_TRUE(s->finish_succeeded(*fresh, {{"final_deformation_mm", 2}}));
  EXPECT_EQ((*s->result(id))["final_deformation_mm"], 2);
}

TEST(Store, FailsWithReasonAfterMaxAttempts) {
  TempDb t;
  auto s = Store::open(t.path);
  auto r = job();
  r.max_attempts = 2;
  const JobId id = s->submit(r).id;
  for (int i = 0; i < 2; ++i) {
    ASSERT_TRUE(s->claim("local", "w", {"simulation"}, 0.02));
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
    EXPECT_EQ(s->requeue_expired(), 1);
  }
  const auto rec = s->get(id);
  EXPECT_EQ(rec->state, JobState::failed);
  EXPECT_EQ(rec->error_code, "attempts_exhausted");
  EXPECT_NE(rec->error_message.find("2 attempts"), std::string::npos);
}

TEST(Store, RecoverOrphansTouchesOnlyTheNamedExecutor) {
  TempDb t;
  auto s = Store::open(t.path);
  const JobId a = s->submit(job()).id;
  const JobId b = s->submit(job()).id;
  ASSERT_TRUE(s->claim("local", "w", {"simulation"}, 30));
  ASSERT_TRUE(s->claim("slurm", "w", {"simulation"}, 30));
  EXPECT_EQ(s->recover_orphans("local"), 1);
  EXPECT_EQ(s->get(a)->state, JobState::queued);
  EXPECT_EQ(s->get(b)->state, JobState::running);
}

TEST(Store, ReleaseGivesTheAttemptBackAndDropsPartialOutputs) {
  TempDb t;
  auto s = Store::open(t.path);
  const JobId id = s->submit(job()).id;
  auto l = s->claim("local", "w", {"simulation"}, 30);
  Sample smp;
  smp.t_s = 0.1;
  ASSERT_TRUE(s->record_progress(*l, {0.3, 0.1, 3, 1}, {smp}, {}));
  ASSERT_TRUE(s->release(*l));
  const auto rec = s->get(id);
  EXPECT_EQ(rec->state, JobState::queued);
  EXPECT_EQ(rec->attempt, 0);
  EXPECT_TRUE(s->series(id)["energies"].empty());
}

// A running job whose cancel was requested and which is then released (the daemon stopped
// before its worker saw the request) ends cancelled. Before, it went back to the queue with
// cancel_requested set, which claim() skips: it stayed "queued" for ever.
TEST(Store, ReleasingAJobWhoseCancelWasRequestedCancelsIt) {
  TempDb t;
  auto s = Store::open(t.path);
  const JobId id = s->submit(job()).id;
  auto l = s->claim("local", "w", {"simulation"}, 30);
  ASSERT_TRUE(l);
  EXPECT_EQ(s->request_cancel(id), JobState::running);
  ASSERT_TRUE(s->release(*l));
  const auto rec = s->get(id);
  EXPECT_EQ(rec->state, JobState::cancelled);
  EXPECT_EQ(rec->error_code, "cancelled");
  EXPECT_GT(rec->finished_at, 0.0);
  EXPECT_EQ(s->queue_depth(), 0);
  EXPECT_FALSE(s->release(*l));  // the lease is gone
}

// A database where an earlier release() left such a job queued with its cancel requested:
// the next daemon's start-up (recover_orphans) cancels it.
TEST(Store, StartUpCancelsAQueuedJobWhoseCancelWasRequested) {
  TempDb t;
  JobId id = 0;
  {
    auto s = Store::open(t.path);
    id = s->submit(job()).id;
  }
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(t.path.c_str(), &db), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(db, "UPDATE jobs SET cancel_requested = 1", nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(db);
  auto s = Store::open(t.path);
  EXPECT_EQ(s->get(id)->state, JobState::queued);
  EXPECT_EQ(s->recover_orphans("local"), 1);
  EXPECT_EQ(s->get(id)->state, JobState::cancelled);
  EXPECT_EQ(s->queue_depth(), 0);
}

TEST(Store, IdempotencyKeyReturnsSameJobOrConflict) {
  TempDb t;
  auto s = Store::open(t.path);
  const auto a = s->submit(job("k1", "body-1"));
  const auto b = s->submit(job("k1", "body-1"));
  const auto c = s->submit(job("k1", "body-2"));
  EXPECT_TRUE(a.created);
  EXPECT_FALSE(b.created);
  EXPECT_FALSE(b.conflict);
  EXPECT_EQ(a.id, b.id);
  EXPECT_TRUE(c.conflict);
  EXPECT_EQ(s->list(std::nullopt, 100, std::nullopt, "").jobs.size(), 1u);
}

// Calibrations have their own keys, as studies have: a simulation job's key used again for a
// calibration queues the calibration (before: 422 "was used for a different request body").
// Within a kind a key still replays or conflicts.
TEST(Store, CalibrationsHaveTheirOwnIdempotencyKeys) {
  TempDb t;
  auto s = Store::open(t.path);
  const auto sim = s->submit(job("shared", "sim-body"));
  SubmitRequest cal = job("shared", "calibration-body");
  cal.kind = "calibration";
  const auto a = s->submit(cal);
  EXPECT_TRUE(a.created);
  EXPECT_FALSE(a.conflict);
  EXPECT_NE(a.id, sim.id);
  const auto again = s->submit(cal);
  EXPECT_FALSE(again.created);
  EXPECT_EQ(again.id, a.id);
  cal.request_hash = "another-body";
  const auto other = s->submit(cal);
  EXPECT_TRUE(other.conflict);
  EXPECT_EQ(other.id, a.id);  // the earlier calibration, which the API's 422 names
  const auto sim_again = s->submit(job("shared", "sim-body"));
  EXPECT_FALSE(sim_again.created);
  EXPECT_EQ(sim_again.id, sim.id);
  EXPECT_EQ(s->get(a.id)->idempotency_key, "shared");  // read back as given
}

// A database of schema 3 whose calibration jobs hold keys in the shared column: the migration
// moves them to the calibrations' space, so a retried calibration still replays and the key is
// free for a simulation job.
TEST(Store, MigratesSharedCalibrationKeysToTheirOwnSpace) {
  TempDb t;
  JobId cal_id = 0;
  {
    auto s = Store::open(t.path);
    SubmitRequest cal = job("", "calibration-body");
    cal.kind = "calibration";
    cal_id = s->submit(cal).id;
  }
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(t.path.c_str(), &db), SQLITE_OK);
    const std::string sql =
        "UPDATE jobs SET idempotency_key = 'old-key' WHERE id = " + std::to_string(cal_id) +
        "; DROP INDEX jobs_state_id; ALTER TABLE jobs DROP COLUMN daemon_crashes; "
        "PRAGMA user_version = 3;";
    EXPECT_EQ(sqlite3_exec(db, sql.c_str(), nullptr, nullptr, nullptr), SQLITE_OK)
        << sqlite3_errmsg(db);
    sqlite3_close(db);
  }
  auto s = Store::open(t.path);
  EXPECT_EQ(user_version(t.path), 5);
  SubmitRequest cal = job("old-key", "calibration-body");
  cal.kind = "calibration";
  const auto replay = s->submit(cal);
  EXPECT_FALSE(replay.created);
  EXPECT_EQ(replay.id, cal_id);
  EXPECT_TRUE(s->submit(job("old-key", "sim-body")).created);
  EXPECT_EQ(s->integrity_check(), "ok");
}

TEST(Store, PagesNewestFirstWithoutGapsOrRepeats) {
  TempDb t;
  auto s = Store::open(t.path);
  std::vector<JobId> ids;
  for (int i = 0; i < 7; ++i) ids.push_back(s->submit(job()).id);
  std::vector<JobId> seen;
  std::optional<JobId> before;
  int pages = 0;
  do {
    auto p = s->list(std::nullopt, 3, before, "");
    for (const auto& r : p.jobs) seen.push_back(r.id);
    before = p.next_before;
    ++pages;
  } while (before && pages < 10);
  EXPECT_EQ(pages, 3);
  std::vector<JobId> expected(ids.rbegin(), ids.rend());
  EXPECT_EQ(seen, expected);
  EXPECT_EQ(s->list(JobState::running, 10, std::nullopt, "").jobs.size(), 0u);
}

TEST(Store, ListsOneKindOfJob) {
  TempDb t;
  auto s = Store::open(t.path);
  const JobId sim = s->submit(job()).id;
  SubmitRequest cal = job();
  cal.kind = "calibration";
  const JobId c = s->submit(cal).id;
  const auto cals = s->list(std::nullopt, 10, std::nullopt, "calibration").jobs;
  ASSERT_EQ(cals.size(), 1u);
  EXPECT_EQ(cals[0].id, c);
  const auto sims = s->list(std::nullopt, 10, std::nullopt, "simulation").jobs;
  ASSERT_EQ(sims.size(), 1u);
  EXPECT_EQ(sims[0].id, sim);
  EXPECT_EQ(s->list(std::nullopt, 10, std::nullopt, "").jobs.size(), 2u);
}

// GET /jobs?scope=&beta_deg=&material=&mesh=&study_id=: each filter matches the stored spec
// (a preset by name, "custom" any object), combined with AND and applied before paging.
TEST(Store, ListFiltersBySpecBeforePaging) {
  TempDb t;
  auto s = Store::open(t.path);
  auto spec = [](json scope, double beta, json material, json mesh) {
    SubmitRequest r;
    r.spec = {{"scope", scope}, {"beta_deg", beta}, {"material", material}, {"mesh", mesh}};
    return r;
  };
  const json custom_scope = {{"diameter_mm", 10.0}};
  const json custom_material = {{"c10_pa", 1.0}};
  const json custom_mesh = {{"element_size_mm", 6.0}};
  const JobId a = s->submit(spec("UTC", 30, "he2019", "coarse")).id;
  const JobId b = s->submit(spec("SDC", 30, "calibration:12", "coarse")).id;
  const JobId c = s->submit(spec(custom_scope, 45, custom_material, custom_mesh)).id;
  const JobId d = s->submit(spec("UTC", 30.0000005, "he2019", "default")).id;  // 5e-7 deg off
  const JobId e = s->submit(spec("UTC", 30.00001, "he2019", "coarse")).id;     // 1e-5 deg off
  SubmitRequest cal;
  cal.kind = "calibration";
  cal.spec = {{"protocol", "x"}};  // no scope, beta_deg, material or mesh
  const JobId f = s->submit(cal).id;
  const JobId sid =
      s->create_study({{"scopes", {"PDC"}}}, "PDC",
                      {spec("PDC", 0, "he2019", "coarse"), spec("PDC", 10, "he2019", "coarse")}, "",
                      "h")
          .id;
  const auto st = s->study(sid);
  ASSERT_TRUE(st);
  ASSERT_EQ(st->job_ids.size(), 2u);
  const JobId g = st->job_ids[0], h = st->job_ids[1];
  auto ids = [&](const JobFilter& flt, int page_size = 100) {
    std::vector<JobId> out;
    std::optional<JobId> before;
    int pages = 0;
    do {
      const auto p = s->list_jobs(flt, page_size, before);
      EXPECT_LE(static_cast<int>(p.jobs.size()), page_size);
      for (const auto& r : p.jobs) out.push_back(r.id);
      before = p.next_before;
    } while (before && ++pages < 20);
    return out;
  };
  JobFilter flt;
  EXPECT_EQ(ids(flt).size(), 8u);
  flt.scope = "UTC";
  EXPECT_EQ(ids(flt), (std::vector<JobId>{e, d, a}));
  flt.scope = "custom";
  EXPECT_EQ(ids(flt), (std::vector<JobId>{c}));
  flt = {};
  flt.beta_deg = 30;  // within 1e-6 deg: 30.0000005 matches, 30.00001 does not
  EXPECT_EQ(ids(flt), (std::vector<JobId>{d, b, a}));
  flt = {};
  flt.material = "calibration:12";
  EXPECT_EQ(ids(flt), (std::vector<JobId>{b}));
  flt.material = "custom";
  EXPECT_EQ(ids(flt), (std::vector<JobId>{c}));
  flt = {};
  flt.mesh = "coarse";
  EXPECT_EQ(ids(flt), (std::vector<JobId>{h, g, e, b, a}));
  flt.mesh = "custom";
  EXPECT_EQ(ids(flt), (std::vector<JobId>{c}));
  flt = {};
  flt.study_id = sid;
  EXPECT_EQ(ids(flt), (std::vector<JobId>{h, g}));
  flt = {};
  flt.kind = "calibration";
  EXPECT_EQ(ids(flt), (std::vector<JobId>{f}));
  // Combined with AND, and paged over the filtered list: 2 per page, no gap or repeat.
  flt = {};
  flt.scope = "UTC";
  flt.mesh = "coarse";
  EXPECT_EQ(ids(flt), (std::vector<JobId>{e, a}));
  flt.beta_deg = 30;
  EXPECT_EQ(ids(flt), (std::vector<JobId>{a}));
  flt = {};
  flt.mesh = "coarse";
  EXPECT_EQ(ids(flt, 2), (std::vector<JobId>{h, g, e, b, a}));
  const auto first = s->list_jobs(flt, 2, std::nullopt);
  EXPECT_EQ(first.jobs.size(), 2u);
  ASSERT_TRUE(first.next_before);
  EXPECT_EQ(*first.next_before, g);
  flt.state = JobState::running;
  EXPECT_TRUE(ids(flt).empty());
}

TEST(Store, CancelQueuedIsImmediateAndRunningIsFlagged) {
  TempDb t;
  auto s = Store::open(t.path);
  const JobId a = s->submit(job()).id;
  const JobId b = s->submit(job()).id;
  auto l = s->claim("local", "w", {"simulation"}, 30);
  ASSERT_EQ(l->id, a);
  EXPECT_EQ(s->request_cancel(b), JobState::cancelled);
  EXPECT_EQ(s->request_cancel(a), JobState::running);
  ASSERT_EQ(s->cancel_requests("local").size(), 1u);
  EXPECT_TRUE(s->finish_cancelled(*l));
  EXPECT_EQ(s->get(a)->state, JobState::cancelled);
  EXPECT_FALSE(s->request_cancel(12345));
  EXPECT_FALSE(s->claim("local", "w", {"simulation"}, 30));
}

TEST(Store, SeriesChunksConcatenateInOrderAndSurviveReopen) {
  TempDb t;
  JobId id = 0;
  {
    auto s = Store::open(t.path);
    id = s->submit(job()).id;
    auto l = s->claim("local", "w", {"simulation"}, 30);
    for (int chunk = 0; chunk < 3; ++chunk) {
      std::vector<Sample> v(2);
      for (int i = 0; i < 2; ++i) {
        v[i].t_s = chunk * 2 + i;
        v[i].transverse_deformation_m = 1e-3 * (chunk * 2 + i);
      }
      ASSERT_TRUE(s->record_progress(*l, {0.1 * chunk, 0, chunk, 0}, v, {}));
    }
    ASSERT_TRUE(s->put_mesh(*l, {{"colon", {{"node_count", 4}}}}));
    Frame f;
    f.t_s = 0.5;
    f.colon_nodes_m = {0.001, 0.002, 0.003};
    ASSERT_TRUE(s->record_progress(*l, {0.9, 0, 9, 0}, {}, {frame_to_stored(0, f)}));
    ASSERT_TRUE(s->finish_succeeded(*l, {{"final_deformation_mm", 5.0}}));
  }
  auto s = Store::open(t.path);
  const json ser = s->series(id);
  ASSERT_EQ(ser["energies"]["t_s"].size(), 6u);
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(ser["energies"]["t_s"][i].get<double>(), i);
    EXPECT_NEAR(ser["deformation"]["transverse_deformation_mm"][i].get<double>(), i, 1e-12);
  }
  EXPECT_EQ((*s->mesh(id))["colon"]["node_count"], 4);
  auto fr = s->frame_nearest(id, 10.0);
  ASSERT_TRUE(fr);
  EXPECT_FLOAT_EQ(fr->colon_nodes_mm[2], 3.0f);
  EXPECT_EQ(s->get(id)->progress.fraction, 1.0);
}

TEST(Store, StudiesGroupTheirJobs) {
  TempDb t;
  auto s = Store::open(t.path);
  const auto made = s->create_study({{"scopes", {"UTC"}}}, "UTC", {job(), job()}, "", "h");
  EXPECT_TRUE(made.created);
  const JobId sid = made.id;
  const auto st = s->study(sid);
  ASSERT_TRUE(st);
  EXPECT_EQ(st->job_ids.size(), 2u);
  EXPECT_EQ(*s->get(st->job_ids[0])->study_id, sid);
  EXPECT_FALSE(s->study(sid + 1));
}

TEST(Store, StudyIdempotencyKeyReplaysTheStudyOrConflicts) {
  TempDb t;
  auto s = Store::open(t.path);
  const auto a = s->create_study({{"scopes", {"UTC"}}}, "UTC", {job(), job()}, "key-1", "h1");
  const auto b = s->create_study({{"scopes", {"UTC"}}}, "UTC", {job(), job()}, "key-1", "h1");
  const auto c = s->create_study({{"scopes", {"PDC"}}}, "PDC", {job()}, "key-1", "h2");
  const auto d = s->create_study({{"scopes", {"UTC"}}}, "UTC", {job()}, "key-2", "h1");
  ASSERT_TRUE(a.created);
  EXPECT_FALSE(b.created);
  EXPECT_FALSE(b.conflict);
  EXPECT_EQ(b.id, a.id);
  EXPECT_TRUE(c.conflict);
  EXPECT_EQ(c.id, a.id);
  EXPECT_TRUE(d.created);
  EXPECT_NE(d.id, a.id);
  EXPECT_EQ(s->study(a.id)->job_ids.size(), 2u);  // the replays added no jobs
  // Study keys are apart from job keys.
  EXPECT_TRUE(s->submit(job("key-1")).created);
}

TEST(Store, StatsCountEveryState) {
  TempDb t;
  auto s = Store::open(t.path);
  s->submit(job());
  const JobId b = s->submit(job()).id;
  s->request_cancel(b);
  const auto st = s->stats();
  ASSERT_EQ(st.jobs_by_state.size(), 5u);
  EXPECT_EQ(st.jobs_by_state[0], (std::pair<std::string, long long>{"queued", 1}));
  EXPECT_EQ(st.jobs_by_state[4], (std::pair<std::string, long long>{"cancelled", 1}));
}

TEST(Store, ListsStudiesNewestFirstInPagesWithTheirJobs) {
  TempDb t;
  auto s = Store::open(t.path);
  std::vector<JobId> sids;
  for (int i = 0; i < 3; ++i)
    sids.push_back(s->create_study({{"scopes", {"UTC"}}}, "UTC", {job(), job()}, "", "h").id);
  s->submit(job());  // a job outside any study
  const auto p1 = s->list_studies(2, std::nullopt);
  ASSERT_EQ(p1.studies.size(), 2u);
  EXPECT_EQ(p1.studies[0].id, sids[2]);
  EXPECT_EQ(p1.studies[1].id, sids[1]);
  EXPECT_EQ(p1.studies[0].job_ids.size(), 2u);
  EXPECT_EQ(p1.studies[0].reference, "UTC");
  ASSERT_TRUE(p1.next_before);
  const auto p2 = s->list_studies(2, p1.next_before);
  ASSERT_EQ(p2.studies.size(), 1u);
  EXPECT_EQ(p2.studies[0].id, sids[0]);
  EXPECT_FALSE(p2.next_before);
  EXPECT_TRUE(s->list_studies(5, sids[0]).studies.empty());
}

// The API's GET /jobs/{id} cache relies on this: every write moves the generation, reads never.
TEST(Store, GenerationMovesOnEveryWriteAndNeverOnReads) {
  TempDb t;
  auto s = Store::open(t.path);
  auto g = s->generation();
  auto moved = [&] {
    const auto now = s->generation();
    const bool m = now != g;
    g = now;
    return m;
  };
  const JobId id = s->submit(job()).id;
  EXPECT_TRUE(moved());
  s->get(id);
  s->list(std::nullopt, 10, std::nullopt, "");
  s->stats();
  s->series(id);
  EXPECT_FALSE(moved());
  const auto l = s->claim("local", "w", {"simulation"}, 30.0);
  ASSERT_TRUE(l);
  EXPECT_TRUE(moved());
  EXPECT_TRUE(s->record_progress(*l, {0.5, 0.1, 10, 1.0}, {}, {}));
  EXPECT_TRUE(moved());
  EXPECT_TRUE(s->heartbeat(*l, 30.0));
  EXPECT_TRUE(moved());
  s->request_cancel(id);
  EXPECT_TRUE(moved());
  EXPECT_TRUE(s->finish_cancelled(*l));
  EXPECT_TRUE(moved());
  EXPECT_FALSE(s->record_progress(*l, {0.6, 0.2, 20, 1.0}, {}, {}));  // lease gone: rolled back
  EXPECT_TRUE(moved());
  EXPECT_EQ(s->get(id)->state, JobState::cancelled);
}

// The run summary's penetration check and the added mass per body (RunSummary) go out in the
// job result (summary_to_json), each in API units: penetration in mm beside its fraction of the
// wall (1), the masses in kg.
TEST(SummaryJson, CarriesThePenetrationCheckAndTheAddedMassPerBody) {
  RunSummary s;
  s.max_penetration_m = 0.25e-3;            // m: 0.25 mm
  s.max_penetration_wall_fraction = 0.125;  // 0.25 mm of a 2 mm wall
  s.penetration_within_tolerance = false;   // 0.125 >= kPenetrationTolerance 0.1
  s.added_mass_kg = 0.04;                   // kg
  s.added_mass_colon_kg = 0.03;             // kg
  s.added_mass_scope_kg = 0.01;             // kg
  s.added_mass_fraction = 0.2;              // 1
  const json j = summary_to_json(s);
  EXPECT_DOUBLE_EQ(j.at("max_penetration_mm").get<double>(), 0.25);
  EXPECT_DOUBLE_EQ(j.at("max_penetration_wall_fraction").get<double>(), 0.125);
  ASSERT_TRUE(j.at("penetration_within_tolerance").is_boolean());
  EXPECT_FALSE(j.at("penetration_within_tolerance").get<bool>());
  EXPECT_DOUBLE_EQ(j.at("added_mass_kg").get<double>(), 0.04);
  EXPECT_DOUBLE_EQ(j.at("added_mass_colon_kg").get<double>(), 0.03);
  EXPECT_DOUBLE_EQ(j.at("added_mass_scope_kg").get<double>(), 0.01);
  EXPECT_DOUBLE_EQ(j.at("added_mass_fraction").get<double>(), 0.2);
  s.penetration_within_tolerance = true;
  EXPECT_TRUE(summary_to_json(s).at("penetration_within_tolerance").get<bool>());
  s.threads_used = 2;  // the integrator's count, so a client can see a 2-thread job got 2
  EXPECT_EQ(summary_to_json(s).at("threads_used").get<int>(), 2);
}

namespace {
/// A summary that warns of nothing: within the penetration tolerance, tip in the colon, in
/// contact, settled, quasi-static (the thresholds of result_warnings, store.hpp).
RunSummary trusted_summary() {
  RunSummary s;
  s.penetration_within_tolerance = true;
  s.max_penetration_m = 0.1e-3;            // m
  s.max_penetration_wall_fraction = 0.05;  // 1
  s.drive_stop_tip_region = "hepatic_flexure";
  s.final_tip_region = "transverse";
  s.ratio_samples = 1200;
  s.peak_contact_force_n = 1.5;             // N
  s.final_deformation_range_m = 0.05e-3;    // m: 0.05 mm <= kSettledRangeMm 0.1 mm
  s.fraction_time_ratio_below_10pct = 0.6;  // 1: >= kQuasiStaticMinFraction 0.5
  return s;
}

std::vector<std::string> codes(const RunSummary& s) {
  std::vector<std::string> out;
  const json j = summary_to_json(s);
  for (const auto& w : j.at("warnings")) {
    EXPECT_TRUE(w.at("message").is_string() && !w.at("message").get<std::string>().empty());
    out.push_back(w.at("code").get<std::string>());
  }
  return out;
}
using Codes = std::vector<std::string>;
}  // namespace

// A run that succeeded numerically but whose numbers should not be trusted said nothing (the
// device review: the he2019 constants in kPa as Pa, 0.733 mm of penetration in a 2 mm wall,
// tip "outside", "succeeded"). summary_to_json carries "warnings", one per code, each at both
// sides of its threshold.
TEST(ResultWarnings, NoneForATrustedRun) {
  const json w = summary_to_json(trusted_summary()).at("warnings");
  ASSERT_TRUE(w.is_array());
  EXPECT_TRUE(w.empty()) << w.dump();
}

TEST(ResultWarnings, PenetrationBeyondToleranceGivesTheMmAndThePercentOfTheWall) {
  RunSummary s = trusted_summary();
  s.max_penetration_m = 0.733e-3;            // m: the review's kPa run
  s.max_penetration_wall_fraction = 0.3665;  // of a 2 mm wall
  s.penetration_within_tolerance = false;
  EXPECT_EQ(codes(s), Codes{"penetration_beyond_tolerance"});
  const std::string m = summary_to_json(s)["warnings"][0]["message"];
  EXPECT_NE(m.find("0.733 mm"), std::string::npos) << m;
  EXPECT_NE(m.find("36.6 %"), std::string::npos) << m;  // 36.65 % to 3 digits
  s.penetration_within_tolerance = true;
  EXPECT_EQ(codes(s), Codes{});
}

TEST(ResultWarnings, TipOutsideAtTheDriveStopOrAtTheEnd) {
  RunSummary s = trusted_summary();
  s.final_tip_region = "outside";
  EXPECT_EQ(codes(s), Codes{"tip_outside"});
  s.final_tip_region = "transverse";
  s.drive_stop_tip_region = "outside";
  EXPECT_EQ(codes(s), Codes{"tip_outside"});
  s.drive_stop_tip_region = "transverse";
  EXPECT_EQ(codes(s), Codes{});
}

TEST(ResultWarnings, NoContactWhenNoSampleWasInContactOrTheForceStayedZero) {
  RunSummary s = trusted_summary();
  s.ratio_samples = 0;
  EXPECT_EQ(codes(s), Codes{"no_contact"});
  s.ratio_samples = 1;
  EXPECT_EQ(codes(s), Codes{});
  s.peak_contact_force_n = 0.0;
  EXPECT_EQ(codes(s), Codes{"no_contact"});
  s.peak_contact_force_n = 1e-6;  // N
  EXPECT_EQ(codes(s), Codes{});
}

TEST(ResultWarnings, NotSettledAboveTheTableIThreshold) {
  RunSummary s = trusted_summary();
  s.final_deformation_range_m = 0.11e-3;  // m: 0.11 mm > 0.1 mm
  EXPECT_EQ(codes(s), Codes{"not_settled"});
  s.final_deformation_range_m = 0.09e-3;  // m
  EXPECT_EQ(codes(s), Codes{});
  EXPECT_DOUBLE_EQ(kSettledRangeMm, 0.1);  // docs/reproduction.md: "<= 0.1 mm"
}

TEST(ResultWarnings, NotQuasiStaticWhenTheRatioIsUnderTenPercentForLessThanHalfTheRun) {
  RunSummary s = trusted_summary();
  s.fraction_time_ratio_below_10pct = 0.49;
  EXPECT_EQ(codes(s), Codes{"not_quasi_static"});
  s.fraction_time_ratio_below_10pct = 0.5;
  EXPECT_EQ(codes(s), Codes{});
}

TEST(ResultWarnings, EnergyImplausibleWhenWorkOrDampingExceedsTenTimesTheStoredEnergy) {
  // docs/solver.md, "Energy accounting": the coarse SDC 30° run once reported 3400.6 J of damping
  // and 3400.8 J of external work for 9.3 mJ stored in the colon.
  EXPECT_TRUE(energy_is_plausible(9.3e-3, 9.3e-2, 0.0));    // exactly 10x: plausible
  EXPECT_FALSE(energy_is_plausible(9.3e-3, 9.31e-2, 0.0));  // just over
  EXPECT_FALSE(energy_is_plausible(9.3e-3, 1e-3, 3400.6));  // the damping alone
  EXPECT_TRUE(energy_is_plausible(0.0, 0.9e-5, 0.9e-5));    // under the 1e-6 J floor x 10
  EXPECT_FALSE(energy_is_plausible(0.0, 1.1e-5, 0.0));
  RunSummary s = trusted_summary();
  s.final_internal_energy_j = 9.3e-3;
  s.final_external_work_j = 3400.8;
  s.final_damping_j = 3400.6;
  s.energy_plausible =
      energy_is_plausible(s.final_internal_energy_j, s.final_external_work_j, s.final_damping_j);
  EXPECT_EQ(codes(s), Codes{"energy_implausible"});
  const json j = summary_to_json(s);
  EXPECT_FALSE(j.at("energy_plausible").get<bool>());
  EXPECT_DOUBLE_EQ(j.at("final_damping_j").get<double>(), 3400.6);
  s.energy_plausible = true;
  EXPECT_EQ(codes(s), Codes{});
}

TEST(ResultWarnings, SeveralInTheDocumentedOrder) {
  RunSummary s;  // defaults: no contact, 0 fraction, empty regions
  s.penetration_within_tolerance = false;
  s.final_tip_region = "outside";
  s.final_deformation_range_m = 1e-3;
  s.energy_plausible = false;
  EXPECT_EQ(codes(s), (Codes{"penetration_beyond_tolerance", "tip_outside", "no_contact",
                             "not_settled", "not_quasi_static", "energy_implausible"}));
}

// A result stored before 2026-12-18 has no "warnings" and read as if it had none. From the
// stored summary (API units) stored_result_warnings derives the same objects as the run's own,
// messages included, for each code; a row without one of the fields it reads gives null.
TEST(ResultWarnings, DerivedFromAStoredSummaryWithoutThem) {
  RunSummary s;  // every code: the review's kPa run, outside, no contact, unsettled, dynamic
  s.penetration_within_tolerance = false;
  s.max_penetration_m = 0.733e-3;            // m
  s.max_penetration_wall_fraction = 0.3665;  // 1
  s.final_tip_region = "outside";
  s.drive_stop_tip_region = "transverse";
  s.final_deformation_range_m = 1.234e-3;     // m
  s.fraction_time_ratio_below_10pct = 0.125;  // 1
  for (const RunSummary& run : {s, trusted_summary()}) {
    json old = summary_to_json(run);
    const json want = old.at("warnings");
    EXPECT_EQ(stored_result_warnings(old), want);  // stored today: as stored
    old.erase("warnings");
    EXPECT_EQ(stored_result_warnings(old), want) << old.dump();
  }
  ASSERT_EQ(summary_to_json(s)["warnings"].size(), 5u);
  for (const char* k :
       {"penetration_within_tolerance", "max_penetration_mm", "max_penetration_wall_fraction",
        "drive_stop_tip_region", "final_tip_region", "ratio_samples", "peak_contact_force_n",
        "final_deformation_range_mm", "fraction_time_ratio_below_10pct"}) {
    json old = summary_to_json(trusted_summary());
    old.erase("warnings");
    old.erase(k);
    EXPECT_TRUE(stored_result_warnings(old).is_null()) << k;
  }
}

// The series columns as CSV: a header row in the documented order, "nan" for a null cell.
TEST(SeriesCsv, ColumnsInTheDocumentedOrderThenOthersAndNanForNull) {
  std::vector<Sample> v(2);
  v[1].t_s = 0.001;
  v[1].transverse_deformation_m = 0.002;  // m
  v[1].tip_position_m = {0.1, 0.2, 0.3};  // m
  json cols = samples_to_columns(v)["deformation"];
  cols["insertion_force_n"][0] = nullptr;
  cols["extra"] = {1, 2};
  const std::string csv = columns_to_csv(cols, deformation_columns());
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "t_s,transverse_deformation_mm,lateral_deformation_mm,insertion_force_n,"
            "contact_force_n,peak_wall_stretch,max_penetration_mm,tip_x_mm,tip_y_mm,tip_z_mm,"
            "extra");
  EXPECT_NE(csv.find("\n0,0,0,nan,0,1,0,0,0,0,1\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find("\n0.001,2,0,0,0,1,0,100,200,300,2\n"), std::string::npos) << csv;
}
