// Results stored before a field existed, read by today's daemon: rows rewritten in the old form
// in the daemon's own database (the daemon stopped), then read back through the API.
#include <sqlite3.h>

#include "integration/daemon.hpp"

using namespace colonsim::testing;

namespace {

// The stored summary of job `id` (results.summary), parsed; null when absent.
json read_summary(const std::string& db_path, long long id) {
  sqlite3* db = nullptr;
  json out;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* s = nullptr;
    if (sqlite3_prepare_v2(db, "SELECT summary FROM results WHERE job_id = ?", -1, &s, nullptr) ==
        SQLITE_OK) {
      sqlite3_bind_int64(s, 1, id);
      if (sqlite3_step(s) == SQLITE_ROW)
        out = json::parse(reinterpret_cast<const char*>(sqlite3_column_text(s, 0)));
    }
    sqlite3_finalize(s);
  }
  sqlite3_close(db);
  return out;
}

bool write_summary(const std::string& db_path, long long id, const json& summary) {
  sqlite3* db = nullptr;
  bool ok = false;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr) == SQLITE_OK) {
    sqlite3_stmt* s = nullptr;
    const std::string text = summary.dump();
    if (sqlite3_prepare_v2(db, "UPDATE results SET summary = ? WHERE job_id = ?", -1, &s,
                           nullptr) == SQLITE_OK) {
      sqlite3_bind_text(s, 1, text.c_str(), -1, SQLITE_TRANSIENT);
      sqlite3_bind_int64(s, 2, id);
      ok = sqlite3_step(s) == SQLITE_DONE && sqlite3_changes(db) == 1;
    }
    sqlite3_finalize(s);
  }
  sqlite3_close(db);
  return ok;
}

// The data of the stream's final "state" event.
json final_event(const Daemon& d, const std::string& id) {
  std::string buf;
  d.client().Get(("/api/v1/jobs/" + id + "/events").c_str(), [&](const char* p, size_t n) {
    buf.append(p, n);
    return true;
  });
  const auto at = buf.find("event: state\ndata: ");
  if (at == std::string::npos) return json();
  const auto from = at + std::string("event: state\ndata: ").size();
  return json::parse(buf.substr(from, buf.find('\n', from) - from), nullptr, false);
}

}  // namespace

// Results stored before 2026-12-18 have no "warnings": the result read as if it had none (and
// GET /studies/{id}/table listed none). Where the stored summary has every field
// jobs::result_warnings reads, the daemon derives them (the same objects as when stored today);
// a row older still (no tip regions, before 2026-12-17) gets "warnings": null, not an empty list.
TEST(OldResults, WarningsAreDerivedFromTheStoredSummaryOrNull) {
  const fs::path dir = make_temp_dir("old-results");
  Daemon d(dir, {"--fake-runner", "--workers", "2", "--progress-interval-s", "0.05"});
  ASSERT_TRUE(d.start()) << d.log();
  // fake_run pushes to the end of a 0.3 s run (executor.hpp): not settled, so it warns.
  auto [ss, study] =
      d.post("/api/v1/studies", R"({"scopes": ["UTC"], "betas_deg": [0], "end_time_s": 0.3})");
  ASSERT_EQ(ss, 202) << study.dump();
  const std::string derived = study["job_ids"][0].get<std::string>();
  auto [js, job] = d.post("/api/v1/jobs", R"({"scope": "UTC", "beta_deg": 0, "material":
      "he2019", "end_time_s": 0.3})");
  ASSERT_EQ(js, 202) << job.dump();
  const std::string older = job["id"].get<std::string>();
  for (const auto& id : {derived, older})
    ASSERT_EQ(d.wait_terminal(id).value("state", ""), "succeeded") << id;
  auto [rs, today] = d.get("/api/v1/jobs/" + derived + "/result");
  ASSERT_EQ(rs, 200);
  const json want = today.at("warnings");
  ASSERT_TRUE(want.is_array() && !want.empty()) << today.dump();
  ASSERT_EQ(d.stop(SIGTERM), 0) << d.log();

  // The old forms: no "warnings"; and, older, no tip regions either.
  json a = read_summary(d.db(), std::stoll(derived));
  json b = read_summary(d.db(), std::stoll(older));
  ASSERT_TRUE(a.contains("warnings") && b.contains("warnings")) << a.dump();
  a.erase("warnings");
  b.erase("warnings");
  b.erase("drive_stop_tip_region");
  b.erase("final_tip_region");
  ASSERT_TRUE(write_summary(d.db(), std::stoll(derived), a));
  ASSERT_TRUE(write_summary(d.db(), std::stoll(older), b));
  ASSERT_TRUE(d.start()) << d.log();

  auto [as, ra] = d.get("/api/v1/jobs/" + derived + "/result");
  ASSERT_EQ(as, 200);
  EXPECT_EQ(ra.value("warnings", json("absent")), want) << ra.dump();
  auto [bs, rb] = d.get("/api/v1/jobs/" + older + "/result");
  ASSERT_EQ(bs, 200);
  ASSERT_TRUE(rb.contains("warnings")) << rb.dump();
  EXPECT_TRUE(rb["warnings"].is_null()) << rb.dump();
  // The stream's final event and the study's table read them the same way.
  EXPECT_EQ(final_event(d, derived).value("result_warnings", json("absent")), want);
  const json eb = final_event(d, older);
  ASSERT_TRUE(eb.contains("result_warnings")) << eb.dump();
  EXPECT_TRUE(eb["result_warnings"].is_null()) << eb.dump();
  auto [ts, table] = d.get("/api/v1/studies/" + study["id"].get<std::string>() + "/table");
  ASSERT_EQ(ts, 200);
  json codes = json::array();
  for (const auto& w : want) codes.push_back(w.at("code"));
  EXPECT_EQ(table["rows"][0]["warnings"], json({{"UTC", codes}})) << table.dump();
  EXPECT_EQ(d.stop(SIGTERM), 0);
  fs::remove_all(dir);
}
