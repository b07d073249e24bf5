// Crash safety: kill -9 the daemon at several points, restart it on the same database, and check
// that every job completes exactly once, no queued job is lost, and the database is intact.
#include <set>

#include <sqlite3.h>

#include "integration/daemon.hpp"

using namespace colonsim::testing;

namespace {

// fake_run: 2 s of wall time per simulated second; 1.5 s of sim time = 3 s wall.
const std::string kJob =
    R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "end_time_s": 1.5})";
constexpr std::size_t kSamples = 1501;  // 1 ms samples over 1.5 s, t = 0 included

std::string integrity(const std::string& db_path) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK)
    return "cannot open";
  sqlite3_stmt* s = nullptr;
  std::string out = "no answer";
  if (sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &s, nullptr) == SQLITE_OK &&
      sqlite3_step(s) == SQLITE_ROW)
    out = reinterpret_cast<const char*>(sqlite3_column_text(s, 0));
  sqlite3_finalize(s);
  sqlite3_close(db);
  return out;
}

long long count_rows(const std::string& db_path, const std::string& sql) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* s = nullptr;
  long long n = -1;
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr) == SQLITE_OK &&
      sqlite3_step(s) == SQLITE_ROW)
    n = sqlite3_column_int64(s, 0);
  sqlite3_finalize(s);
  sqlite3_close(db);
  return n;
}

enum class KillPoint { AfterSubmit, EarlyInRun, LateInRun, TwiceInARow };

std::string name(KillPoint k) {
  switch (k) {
    case KillPoint::AfterSubmit:
      return "after-submit";
    case KillPoint::EarlyInRun:
      return "early-in-run";
    case KillPoint::LateInRun:
      return "late-in-run";
    case KillPoint::TwiceInARow:
      return "twice";
  }
  return "?";
}

bool wait_fraction(const Daemon& d, const std::string& id, double at_least, double timeout_s = 30) {
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < timeout_s) {
    auto [st, j] = d.get("/api/v1/jobs/" + id);
    if (st == 200 && j["state"] == "running" && j["progress"]["fraction"].get<double>() >= at_least)
      return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

void crash_and_recover(KillPoint kp) {
  SCOPED_TRACE(name(kp));
  const fs::path dir = make_temp_dir("crash-" + name(kp));
  Daemon d(dir, {"--fake-runner", "--workers", "1", "--max-attempts", "5", "--progress-interval-s",
                 "0.05"});
  ASSERT_TRUE(d.start()) << d.log();
  std::vector<std::string> ids;
  for (int i = 0; i < 3; ++i) {
    auto [st, j] = d.post("/api/v1/jobs", kJob);
    ASSERT_EQ(st, 202);
    ids.push_back(j["id"]);
  }
  switch (kp) {
    case KillPoint::AfterSubmit:
      break;
    case KillPoint::EarlyInRun:
      ASSERT_TRUE(wait_fraction(d, ids[0], 0.05));
      break;
    case KillPoint::LateInRun:
      ASSERT_TRUE(wait_fraction(d, ids[0], 0.7));
      break;
    case KillPoint::TwiceInARow:
      ASSERT_TRUE(wait_fraction(d, ids[0], 0.3));
      d.kill_hard();
      ASSERT_TRUE(d.start()) << d.log();
      ASSERT_TRUE(wait_fraction(d, ids[0], 0.3));
      break;
  }
  d.kill_hard();
  EXPECT_EQ(integrity(d.db()), "ok");
  ASSERT_TRUE(d.start()) << d.log();
  for (const auto& id : ids) {
    const json done = d.wait_terminal(id, 120);
    ASSERT_EQ(done.value("state", ""), "succeeded") << id << " " << done.dump() << d.log();
    auto [rs, res] = d.get("/api/v1/jobs/" + id + "/result");
    ASSERT_EQ(rs, 200);
    EXPECT_NEAR(res["final_deformation_mm"].get<double>(), 17.1, 1e-9);
    // Exactly once: one copy of every sample, strictly increasing in time.
    auto [es, en] = d.get("/api/v1/jobs/" + id + "/energies");
    ASSERT_EQ(en["t_s"].size(), kSamples) << id;
    for (std::size_t i = 1; i < en["t_s"].size(); ++i)
      ASSERT_GT(en["t_s"][i].get<double>(), en["t_s"][i - 1].get<double>());
  }
  // A kill does not cost the running job an attempt; it counts in daemon_crashes instead (right
  // after submit the job may not have started).
  const int attempts = d.get("/api/v1/jobs/" + ids[0]).second["attempt"].get<int>();
  EXPECT_EQ(attempts, 1);
  const long long crashes =
      count_rows(d.db(), "SELECT daemon_crashes FROM jobs WHERE id = " + ids[0]);
  if (kp == KillPoint::AfterSubmit)
    EXPECT_TRUE(crashes == 0 || crashes == 1) << crashes;
  else
    EXPECT_EQ(crashes, kp == KillPoint::TwiceInARow ? 2 : 1);
  auto [ls, list] = d.get("/api/v1/jobs?page_size=100");
  EXPECT_EQ(list["jobs"].size(), ids.size());  // none lost, none duplicated
  EXPECT_EQ(d.stop(SIGINT), 0);
  EXPECT_EQ(integrity(d.db()), "ok");
  EXPECT_EQ(count_rows(d.db(), "SELECT COUNT(*) FROM results"), static_cast<long long>(ids.size()));
  EXPECT_EQ(count_rows(d.db(), "SELECT COUNT(*) FROM jobs WHERE state != 'succeeded'"), 0);
  fs::remove_all(dir);
}

}  // namespace

TEST(Crash, KillAfterSubmitLosesNoQueuedJob) {
  crash_and_recover(KillPoint::AfterSubmit);
}
TEST(Crash, KillEarlyInARunCompletesItExactlyOnce) {
  crash_and_recover(KillPoint::EarlyInRun);
}
TEST(Crash, KillLateInARunCompletesItExactlyOnce) {
  crash_and_recover(KillPoint::LateInRun);
}
TEST(Crash, TwoKillsInARowStillCompleteExactlyOnce) {
  crash_and_recover(KillPoint::TwiceInARow);
}

TEST(Crash, SecondDaemonOnTheSameDatabaseIsRefused) {
  const fs::path dir = make_temp_dir("crash-lock");
  Daemon a(dir, {"--fake-runner"});
  ASSERT_TRUE(a.start()) << a.log();
  Daemon b(dir, {"--fake-runner"});
  EXPECT_FALSE(b.start());
  EXPECT_NE(b.log().find("in use"), std::string::npos) << b.log();
  EXPECT_EQ(a.stop(SIGTERM), 0);
  fs::remove_all(dir);
}
