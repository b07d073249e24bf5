// Lifecycle against a real daemon on 127.0.0.1: submit, poll, SSE, result and series, cancel,
// idempotency, pagination, studies and Table I. The data-path tests use `--fake-runner`, whose
// numbers are documented in colonsim/jobs/executor.hpp (fake_run); one test runs the real solver.
#include <atomic>
#include <set>
#include <sstream>
#include <utility>

#include "integration/daemon.hpp"

using namespace colonsim::testing;

namespace {

const std::string kShortJob =
    R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "end_time_s": 0.3})";
const std::string kLongJob =
    R"({"scope": "SDC", "beta_deg": 0, "material": "he2019", "end_time_s": 60})";

class Lifecycle : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(make_temp_dir("lifecycle"));
    daemon_ =
        new Daemon(*dir_, {"--fake-runner", "--workers", "2", "--progress-interval-s", "0.05"});
    ASSERT_TRUE(daemon_->start()) << daemon_->log();
  }
  static void TearDownTestSuite() {
    EXPECT_EQ(daemon_->stop(SIGINT), 0) << daemon_->log();
    delete daemon_;
    fs::remove_all(*dir_);
    delete dir_;
  }
  void TearDown() override {
    auto [st, h] = daemon_->get("/api/v1/health");
    EXPECT_EQ(st, 200);
  }
  static std::string submit(const std::string& body, const httplib::Headers& h = {}) {
    auto [st, j] = daemon_->post("/api/v1/jobs", body, h);
    EXPECT_EQ(st, 202) << j.dump();
    return j.value("id", "");
  }
  static fs::path* dir_;
  static Daemon* daemon_;
};
fs::path* Lifecycle::dir_ = nullptr;
Daemon* Lifecycle::daemon_ = nullptr;

}  // namespace

TEST_F(Lifecycle, SubmitAnswers202WithLocationAndTheJobResource) {
  auto r = daemon_->client().Post("/api/v1/jobs", kShortJob, "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202);
  const json j = json::parse(r->body);
  EXPECT_EQ(r->get_header_value("Location"), "/api/v1/jobs/" + j["id"].get<std::string>());
  EXPECT_TRUE(j["state"] == "queued" || j["state"] == "running");
  EXPECT_EQ(j["spec"]["scope"], "UTC");
  EXPECT_EQ(j["spec"]["beta_deg"], 30.0);
  EXPECT_EQ(j["spec"]["mesh"], "default");  // documented default filled in
  for (const char* k : {"fraction", "sim_time_s", "step", "eta_s"})
    EXPECT_TRUE(j["progress"].contains(k)) << k;
  EXPECT_TRUE(j.contains("created_at"));
}

TEST_F(Lifecycle, PolledJobSucceedsWithResultSeriesMeshAndFrames) {
  const std::string id = submit(kShortJob);
  const json done = daemon_->wait_terminal(id);
  ASSERT_EQ(done.value("state", ""), "succeeded") << done.dump();
  EXPECT_EQ(done["progress"]["fraction"], 1.0);
  auto [rs, res] = daemon_->get("/api/v1/jobs/" + id + "/result");
  ASSERT_EQ(rs, 200);
  // fake_run: 10 mm + 0.1 mm/deg · 30 deg + (13.3 − 9.2) mm = 17.1 mm (executor.hpp).
  EXPECT_NEAR(res["final_deformation_mm"].get<double>(), 17.1, 1e-9);
  EXPECT_NE(res.value("runner", "").find("fake"), std::string::npos);
  for (const char* k : {"final_lateral_deformation_mm", "max_deformation_mm",
                        "peak_insertion_force_n", "peak_wall_stretch", "max_kinetic_internal_ratio",
                        "energy_balance_error", "steps", "dt_s", "wall_time_s"})
    EXPECT_TRUE(res.contains(k)) << k;
  // fake_run ramps linearly to 17.1 mm at 0.3 s: over the last 0.1 s it rises by 17.1 / 3 mm.
  EXPECT_NEAR(res["final_deformation_range_mm"].get<double>(), 17.1 / 3.0, 1e-9);
  // Its drive pushes to the end: the insertion ends at 0.3 s, at the final value.
  EXPECT_NEAR(res["drive_stop_time_s"].get<double>(), 0.3, 1e-9);
  EXPECT_NEAR(res["drive_stop_deformation_mm"].get<double>(), 17.1, 1e-9);
  // fake_run's tip: 50 mm from the ascending end, in the ascending colon (executor.hpp).
  for (const char* when : {"drive_stop", "final"}) {
    EXPECT_NEAR(res[std::string(when) + "_tip_arc_length_mm"].get<double>(), 50.0, 1e-9) << when;
    EXPECT_EQ(res[std::string(when) + "_tip_region"], "ascending") << when;
  }

  // The penetration check and the added mass per body (RunSummary) are in the result: fake_run's
  // 0.1 mm against the default 2 mm wall is 0.05 of it, within the 0.1 tolerance (executor.hpp).
  const json& spec = done["spec"];
  EXPECT_NEAR(res.at("max_penetration_wall_fraction").get<double>(),
              res.at("max_penetration_mm").get<double>() /
                  spec.at("colon").at("wall_thickness_mm").get<double>(),
              1e-12);
  EXPECT_NEAR(res["max_penetration_wall_fraction"].get<double>(), 0.05, 1e-12);
  EXPECT_EQ(res.at("penetration_within_tolerance"), true);
  EXPECT_NEAR(
      res.at("added_mass_colon_kg").get<double>() + res.at("added_mass_scope_kg").get<double>(),
      res.at("added_mass_kg").get<double>(), 1e-15);
  EXPECT_NEAR(res.at("added_mass_fraction").get<double>(), 1e-3, 1e-15);

  auto [es, en] = daemon_->get("/api/v1/jobs/" + id + "/energies");
  ASSERT_EQ(es, 200);
  // Samples every 1 ms over 0.3 s: 301 rows.
  ASSERT_EQ(en["t_s"].size(), 301u);
  for (const char* k : {"colon_kinetic_j", "colon_internal_j", "scope_kinetic_j",
                        "scope_internal_j", "contact_j", "damping_j", "external_work_j"})
    EXPECT_EQ(en[k].size(), 301u) << k;
  for (std::size_t i = 1; i < en["t_s"].size(); ++i)
    ASSERT_GT(en["t_s"][i].get<double>(), en["t_s"][i - 1].get<double>());
  auto [ds, de] = daemon_->get("/api/v1/jobs/" + id + "/deformation");
  ASSERT_EQ(ds, 200);
  for (const char* k :
       {"t_s", "transverse_deformation_mm", "lateral_deformation_mm", "insertion_force_n"})
    EXPECT_EQ(de[k].size(), 301u) << k;
  EXPECT_NEAR(de["transverse_deformation_mm"].back().get<double>(), 17.1, 1e-9);

  auto [ms, mesh] = daemon_->get("/api/v1/jobs/" + id + "/mesh");
  ASSERT_EQ(ms, 200);
  EXPECT_EQ(mesh["colon"]["node_count"], 4);
  EXPECT_EQ(mesh["colon"]["triangles"].size(), 6u);
  EXPECT_EQ(mesh["scope"]["segments"].size(), 2u);
  EXPECT_TRUE(mesh["node_sets"].contains("transverse"));

  auto [fs_, fr] = daemon_->get("/api/v1/jobs/" + id + "/frames?t_s=0.1");
  ASSERT_EQ(fs_, 200);
  EXPECT_NEAR(fr["t_s"].get<double>(), 0.1, 0.011);
  EXPECT_EQ(fr["colon_nodes_mm"].size(), 12u);
  EXPECT_GT(fr["frame_times_s"].size(), 5u);
}

// The penetration is reported against the job's own wall: fake_run's 0.1 mm in a 0.5 mm wall is
// 0.2 of it, over the 0.1 tolerance (executor.hpp); the job still succeeds.
TEST_F(Lifecycle, ResultReportsThePenetrationAgainstTheJobsWallThickness) {
  const std::string id = submit(
      R"({"scope": "UTC", "beta_deg": 0, "material": "he2019", "end_time_s": 0.1,
          "colon": {"wall_thickness_mm": 0.5}})");
  const json done = daemon_->wait_terminal(id);
  ASSERT_EQ(done.value("state", ""), "succeeded") << done.dump();
  auto [rs, res] = daemon_->get("/api/v1/jobs/" + id + "/result");
  ASSERT_EQ(rs, 200);
  EXPECT_DOUBLE_EQ(done["spec"]["colon"]["wall_thickness_mm"].get<double>(), 0.5);
  EXPECT_NEAR(res.at("max_penetration_wall_fraction").get<double>(),
              res.at("max_penetration_mm").get<double>() / 0.5, 1e-12);
  EXPECT_NEAR(res["max_penetration_wall_fraction"].get<double>(), 0.2, 1e-12);
  EXPECT_EQ(res.at("penetration_within_tolerance"), false);
}

TEST_F(Lifecycle, SseStreamsProgressThenTheFinalStateAndResumes) {
  const std::string id =
      submit(R"({"scope": "PDC", "beta_deg": 45, "material": "he2019", "end_time_s": 0.5})");
  std::string buf;
  auto r = daemon_->client().Get(("/api/v1/jobs/" + id + "/events").c_str(),
                                 [&](const char* d, size_t n) {
                                   buf.append(d, n);
                                   return true;
                                 });
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_NE(r->get_header_value("Content-Type").find("text/event-stream"), std::string::npos);
  std::vector<long> ids;
  std::vector<std::string> events;
  std::istringstream in(buf);
  std::string line, last_data;
  while (std::getline(in, line)) {
    if (line.rfind("id: ", 0) == 0) ids.push_back(std::stol(line.substr(4)));
    if (line.rfind("event: ", 0) == 0) events.push_back(line.substr(7));
    if (line.rfind("data: ", 0) == 0) last_data = line.substr(6);
  }
  ASSERT_GE(events.size(), 2u) << buf;
  EXPECT_EQ(events.front(), "progress");
  EXPECT_EQ(events.back(), "state");
  for (std::size_t i = 1; i < ids.size(); ++i) EXPECT_GT(ids[i], ids[i - 1]);
  const json final_event = json::parse(last_data);
  EXPECT_EQ(final_event["state"], "succeeded");
  // The final event carries the result's warnings (it had none: a client watching the stream
  // did not learn that the numbers were not to be trusted), the same objects as the result.
  auto [rs, res] = daemon_->get("/api/v1/jobs/" + id + "/result");
  ASSERT_EQ(rs, 200);
  ASSERT_TRUE(res.at("warnings").is_array()) << res.dump();
  ASSERT_TRUE(final_event.contains("result_warnings")) << last_data;
  EXPECT_EQ(final_event["result_warnings"], res["warnings"]) << last_data;

  // Resuming after the last id still ends with the final state (the client learns it ended).
  std::string again;
  httplib::Headers h = {{"Last-Event-ID", std::to_string(ids.back())}};
  auto r2 = daemon_->client().Get(("/api/v1/jobs/" + id + "/events").c_str(), h,
                                  [&](const char* d, size_t n) {
                                    again.append(d, n);
                                    return true;
                                  });
  ASSERT_TRUE(r2);
  EXPECT_NE(again.find("event: state"), std::string::npos);
  EXPECT_EQ(again.find("event: progress"), std::string::npos) << again;
}

TEST_F(Lifecycle, SseResumeWithLastEventIdSkipsEventsAlreadySeen) {
  const std::string id =
      submit(R"({"scope": "PDC", "beta_deg": 0, "material": "he2019", "end_time_s": 2})");
  ASSERT_TRUE(daemon_->wait_state(id, "running"));
  long first_id = -1;
  {
    std::string buf;
    daemon_->client().Get(("/api/v1/jobs/" + id + "/events").c_str(), [&](const char* d, size_t n) {
      buf.append(d, n);
      return buf.find("\n\n") == std::string::npos;  // stop after the first event
    });
    ASSERT_EQ(buf.rfind("id: ", 0), 0u) << buf;
    first_id = std::stol(buf.substr(4));
  }
  std::string buf;
  httplib::Headers h = {{"Last-Event-ID", std::to_string(first_id)}};
  daemon_->client().Get(("/api/v1/jobs/" + id + "/events").c_str(), h,
                        [&](const char* d, size_t n) {
                          buf.append(d, n);
                          return buf.find("\n\n") == std::string::npos;
                        });
  ASSERT_EQ(buf.rfind("id: ", 0), 0u) << buf;
  EXPECT_GT(std::stol(buf.substr(4)), first_id);
  daemon_->post("/api/v1/jobs/" + id + "/cancel", "");
}

TEST_F(Lifecycle, CancelStopsARunningJobAndAQueuedOneAtOnce) {
  const std::string running = submit(kLongJob);
  ASSERT_TRUE(daemon_->wait_state(running, "running"));
  auto [cs, cj] = daemon_->post("/api/v1/jobs/" + running + "/cancel", "");
  EXPECT_EQ(cs, 202);
  const json done = daemon_->wait_terminal(running, 20);
  EXPECT_EQ(done.value("state", ""), "cancelled");
  EXPECT_LT(done["progress"]["fraction"].get<double>(), 1.0);
  EXPECT_EQ(done["error"]["code"], "cancelled");
  auto [rs, rj] = daemon_->get("/api/v1/jobs/" + running + "/result");
  EXPECT_EQ(rs, 409);
  EXPECT_TRUE(is_problem(rj, 409));
  // Cancelling again is harmless.
  EXPECT_EQ(daemon_->post("/api/v1/jobs/" + running + "/cancel", "").first, 202);
}

// GET /jobs/{id} answers from a cache while nothing was written (api.cpp, JobBodyCache): a poll
// right after a change must show it.
TEST_F(Lifecycle, PollRightAfterAChangeShowsIt) {
  const std::string id = submit(kLongJob);
  ASSERT_TRUE(daemon_->wait_state(id, "running"));
  auto [s1, a] = daemon_->get("/api/v1/jobs/" + id);
  auto [s2, b] = daemon_->get("/api/v1/jobs/" + id);
  ASSERT_EQ(s1, 200);
  ASSERT_EQ(s2, 200);
  EXPECT_EQ(a["spec"], b["spec"]);
  EXPECT_EQ(b["cancel_requested"], false);
  ASSERT_EQ(daemon_->post("/api/v1/jobs/" + id + "/cancel", "").first, 202);
  auto [s3, c] = daemon_->get("/api/v1/jobs/" + id);
  ASSERT_EQ(s3, 200);
  EXPECT_EQ(c["cancel_requested"], true) << c.dump();
  const json done = daemon_->wait_terminal(id, 20);
  EXPECT_EQ(done.value("state", ""), "cancelled");
  auto [s4, d] = daemon_->get("/api/v1/jobs/" + id);
  EXPECT_EQ(d, done);
}

// A job without samples (queued behind two running ones, then cancelled) still has every column
// of docs/api.md ("Series as CSV"), as empty arrays.
TEST_F(Lifecycle, SeriesOfAJobWithoutSamplesHaveEveryColumnEmpty) {
  const std::string a = submit(kLongJob), b = submit(kLongJob);
  ASSERT_TRUE(daemon_->wait_state(a, "running"));
  ASSERT_TRUE(daemon_->wait_state(b, "running"));
  const std::string queued = submit(kLongJob);
  ASSERT_EQ(daemon_->post("/api/v1/jobs/" + queued + "/cancel", "").first, 202);
  EXPECT_EQ(daemon_->wait_terminal(queued, 20).value("state", ""), "cancelled");
  const std::vector<std::pair<std::string, std::vector<std::string>>> groups = {
      {"energies",
       {"t_s", "colon_kinetic_j", "colon_internal_j", "scope_kinetic_j", "scope_internal_j",
        "contact_j", "damping_j", "external_work_j"}},
      {"deformation",
       {"t_s", "transverse_deformation_mm", "lateral_deformation_mm", "insertion_force_n"}}};
  for (const auto& [group, columns] : groups) {
    auto [st, j] = daemon_->get("/api/v1/jobs/" + queued + "/" + group);
    ASSERT_EQ(st, 200) << group;
    EXPECT_EQ(j.value("state", ""), "cancelled");
    for (const auto& c : columns) {
      ASSERT_TRUE(j.contains(c) && j[c].is_array()) << group << " " << c << ": " << j.dump();
      EXPECT_TRUE(j[c].empty()) << group << " " << c;
    }
  }
  for (const auto& id : {a, b}) daemon_->post("/api/v1/jobs/" + id + "/cancel", "");
  for (const auto& id : {a, b}) daemon_->wait_terminal(id, 20);
}

TEST_F(Lifecycle, CancellingAFinishedJobIsAConflict) {
  const std::string id = submit(kShortJob);
  ASSERT_EQ(daemon_->wait_terminal(id).value("state", ""), "succeeded");
  auto [st, j] = daemon_->post("/api/v1/jobs/" + id + "/cancel", "");
  EXPECT_EQ(st, 409);
  EXPECT_TRUE(is_problem(j, 409));
}

TEST_F(Lifecycle, SolverFailureEndsFailedWithCodeAndNoResult) {
  // fake_run fails with "unstable" halfway when contact.friction = 1.5 (executor.hpp).
  const std::string id = submit(
      R"({"scope": "UTC", "beta_deg": 0, "material": "he2019", "end_time_s": 0.2, "contact": {"friction": 1.5}})");
  const json done = daemon_->wait_terminal(id);
  ASSERT_EQ(done.value("state", ""), "failed");
  EXPECT_EQ(done["error"]["code"], "unstable");
  auto [st, j] = daemon_->get("/api/v1/jobs/" + id + "/result");
  EXPECT_EQ(st, 409);
  EXPECT_NE(j.value("detail", "").find("unstable"), std::string::npos);
}

TEST_F(Lifecycle, IdempotencyKeyGivesTheSameJobAndRejectsAnotherBody) {
  const httplib::Headers h = {{"Idempotency-Key", "lifecycle-key-1"}};
  const std::string a = submit(kShortJob, h);
  // Same JSON value with other whitespace and key order: same request.
  const std::string b =
      submit(R"({ "material": "he2019", "end_time_s": 0.3, "beta_deg": 30, "scope": "UTC" })", h);
  EXPECT_EQ(a, b);
  auto [st, j] = daemon_->post("/api/v1/jobs", kLongJob, h);
  EXPECT_EQ(st, 422);
  EXPECT_TRUE(is_problem(j, 422));
  const std::string c = submit(kShortJob, {{"Idempotency-Key", "lifecycle-key-2"}});
  EXPECT_NE(a, c);
}

// RFC 8259: 30, 30.0 and 3e1 are one number, so a retry that writes it otherwise is the same
// request; another value is another request.
TEST_F(Lifecycle, IdempotencyKeyComparesNumbersByValue) {
  const httplib::Headers h = {{"Idempotency-Key", "lifecycle-numbers"}};
  const std::string a =
      submit(R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "end_time_s": 0.3})", h);
  for (const char* same :
       {R"({"scope": "UTC", "beta_deg": 30.0, "material": "he2019", "end_time_s": 0.3})",
        R"({"scope": "UTC", "beta_deg": 3e1, "material": "he2019", "end_time_s": 3.0e-1})",
        R"({"scope": "UTC", "beta_deg": 30.000, "material": "he2019", "end_time_s": 0.30})"}) {
    auto r = daemon_->client().Post("/api/v1/jobs", h, same, "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 202) << same << " -> " << r->body;
    EXPECT_EQ(json::parse(r->body, nullptr, false).value("id", ""), a) << same;
    EXPECT_EQ(r->get_header_value("Idempotent-Replayed"), "true") << same;
  }
  for (const char* other :
       {R"({"scope": "UTC", "beta_deg": 30.5, "material": "he2019", "end_time_s": 0.3})",
        R"({"scope": "UTC", "beta_deg": 31, "material": "he2019", "end_time_s": 0.3})",
        R"({"scope": "UTC", "beta_deg": "30", "material": "he2019", "end_time_s": 0.3})"}) {
    auto [st, j] = daemon_->post("/api/v1/jobs", other, h);
    EXPECT_EQ(st, 422) << other << " -> " << j.dump();
  }
  // Studies alike.
  const httplib::Headers k = {{"Idempotency-Key", "lifecycle-study-numbers"}};
  auto [s1, first] = daemon_->post(
      "/api/v1/studies", R"({"scopes": ["UTC"], "betas_deg": [0, 30], "end_time_s": 0.1})", k);
  ASSERT_EQ(s1, 202) << first.dump();
  auto [s2, again] = daemon_->post(
      "/api/v1/studies", R"({"scopes": ["UTC"], "betas_deg": [0.0, 30.0], "end_time_s": 1e-1})", k);
  EXPECT_EQ(s2, 202) << again.dump();
  EXPECT_EQ(again.value("id", ""), first.value("id", "?"));
  auto [s3, other] = daemon_->post(
      "/api/v1/studies", R"({"scopes": ["UTC"], "betas_deg": [0, 31], "end_time_s": 0.1})", k);
  EXPECT_EQ(s3, 422) << other.dump();
  daemon_->wait_terminal(a);
  for (const auto& id : first.value("job_ids", json::array())) daemon_->wait_terminal(id);
}

// Beyond the last stored frame the nearest is the last one, however far (1e308 included).
TEST_F(Lifecycle, FramesOutsideTheStoredTimesGiveTheNearestEndFrame) {
  const std::string id = submit(kShortJob);
  ASSERT_EQ(daemon_->wait_terminal(id).value("state", ""), "succeeded");
  auto [st, last] = daemon_->get("/api/v1/jobs/" + id + "/frames");
  ASSERT_EQ(st, 200) << last.dump();
  const json times = last["frame_times_s"];
  ASSERT_GT(times.size(), 2u);
  for (const char* t : {"1e308", "1e17", "1000", "-1e308", "-5"}) {
    auto [s, f] = daemon_->get("/api/v1/jobs/" + id + "/frames?t_s=" + t);
    ASSERT_EQ(s, 200) << t;
    const bool after = t[0] != '-';
    EXPECT_EQ(f["t_s"], after ? times.back() : times.front()) << t;
    if (after) {
      EXPECT_EQ(f["index"], last["index"]) << t;
    }
  }
}

TEST_F(Lifecycle, PaginationVisitsEveryJobOnceNewestFirst) {
  std::set<std::string> mine;
  for (int i = 0; i < 5; ++i) mine.insert(submit(kShortJob));
  // One cancelled job, so that the state filter below has something to find.
  const std::string cancelled = submit(kLongJob);
  mine.insert(cancelled);
  ASSERT_EQ(daemon_->post("/api/v1/jobs/" + cancelled + "/cancel", "").first, 202);
  ASSERT_EQ(daemon_->wait_terminal(cancelled, 20).value("state", ""), "cancelled");
  std::vector<long> seen;
  std::string token;
  for (int page = 0; page < 100; ++page) {
    auto [st, j] =
        daemon_->get("/api/v1/jobs?page_size=2" + (token.empty() ? "" : "&page_token=" + token));
    ASSERT_EQ(st, 200);
    EXPECT_LE(j["jobs"].size(), 2u);
    for (const auto& job : j["jobs"]) seen.push_back(std::stol(job["id"].get<std::string>()));
    if (j["next_page_token"].is_null()) break;
    token = j["next_page_token"].get<std::string>();
  }
  std::set<long> unique(seen.begin(), seen.end());
  EXPECT_EQ(unique.size(), seen.size());
  for (std::size_t i = 1; i < seen.size(); ++i) EXPECT_LT(seen[i], seen[i - 1]);
  for (const auto& id : mine) EXPECT_TRUE(unique.count(std::stol(id))) << id;
  auto [st, all] = daemon_->get("/api/v1/jobs?page_size=100");
  EXPECT_EQ(all["jobs"].size(), seen.size());
  auto [fs_, filtered] = daemon_->get("/api/v1/jobs?state=cancelled&page_size=100");
  ASSERT_EQ(fs_, 200);
  bool found = false;
  for (const auto& job : filtered["jobs"]) {
    EXPECT_EQ(job["state"], "cancelled");
    found = found || job["id"] == cancelled;
  }
  EXPECT_TRUE(found) << filtered.dump();
  EXPECT_LT(filtered["jobs"].size(), all["jobs"].size());
}

TEST_F(Lifecycle, PresetStudyGivesTableOneFromItsFinishedJobs) {
  auto [st, s] =
      daemon_->post("/api/v1/studies", R"({"preset": "he2019-table1", "end_time_s": 0.1})");
  ASSERT_EQ(st, 202) << s.dump();
  ASSERT_EQ(s["job_ids"].size(), 9u);
  const std::string sid = s["id"];
  for (const auto& jid : s["job_ids"])
    EXPECT_EQ(daemon_->wait_terminal(jid.get<std::string>()).value("state", ""), "succeeded");
  auto [ss, study] = daemon_->get("/api/v1/studies/" + sid);
  ASSERT_EQ(ss, 200);
  EXPECT_EQ(study["state"], "succeeded");
  EXPECT_EQ(study["progress"]["fraction"], 1.0);
  auto [ts, table] = daemon_->get("/api/v1/studies/" + sid + "/table");
  ASSERT_EQ(ts, 200);
  EXPECT_EQ(table["reference"], "SDC");
  ASSERT_EQ(table["rows"].size(), 3u);
  const double betas[] = {0, 30, 45};
  for (int i = 0; i < 3; ++i) {
    const json& row = table["rows"][i];
    EXPECT_EQ(row["beta_deg"], betas[i]);
    // fake_run: final = 10 + 0.1·β + (13.3 − d) mm, so UTC − SDC = 4.1 mm, PDC − SDC = 2.2 mm.
    EXPECT_NEAR(row["final_deformation_mm"]["SDC"].get<double>(), 10 + 0.1 * betas[i], 1e-9);
    EXPECT_NEAR(row["difference_mm"]["UTC"].get<double>(), 4.1, 1e-9);
    EXPECT_NEAR(row["difference_mm"]["PDC"].get<double>(), 2.2, 1e-9);
    EXPECT_FALSE(row["difference_mm"].contains("SDC"));
    EXPECT_TRUE(row.contains("paper_difference_mm"));
  }
  EXPECT_EQ(table["rows"][2]["paper_difference_mm"]["UTC"], -48.5);  // He et al. 2019, Table I
  // Trend criteria: the fake differences are constant in β (+4.1 / +2.2 mm), so nothing falls
  // (margin 0) and nothing is negative (margin −2.2 mm for the PDC); the paper's own Table I
  // meets all five criteria.
  const json& fin = table["trend"]["observables"]["final"];
  EXPECT_EQ(fin["holds"], false);
  ASSERT_EQ(fin["criteria"].size(), 5u);
  EXPECT_NEAR(fin["criteria"][0]["margin_mm"].get<double>(), 0.0, 1e-9);
  EXPECT_EQ(fin["criteria"][0]["holds"], false);
  EXPECT_NEAR(fin["criteria"][3]["margin_mm"].get<double>(), -2.2, 1e-9);
  EXPECT_EQ(table["trend"]["observables"]["paper"]["holds"], true);
}

TEST_F(Lifecycle, StudyWithReplicasRunsEachCellAgainAndReportsTheSpread) {
  auto [st, s] = daemon_->post(
      "/api/v1/studies",
      R"({"scopes": ["UTC", "SDC"], "betas_deg": [30], "replicas": 2, "end_time_s": 0.1})");
  ASSERT_EQ(st, 202) << s.dump();
  ASSERT_EQ(s["job_ids"].size(), 4u);
  for (const auto& jid : s["job_ids"])
    EXPECT_EQ(daemon_->wait_terminal(jid.get<std::string>()).value("state", ""), "succeeded");
  // Replica 1 (the last two jobs) runs with dt_safety 0.8 × 0.95.
  auto [js, job] = daemon_->get("/api/v1/jobs/" + s["job_ids"][3].get<std::string>());
  ASSERT_EQ(js, 200);
  EXPECT_DOUBLE_EQ(job["spec"]["numerics"]["dt_safety"].get<double>(), 0.76);
  auto [j0s, job0] = daemon_->get("/api/v1/jobs/" + s["job_ids"][0].get<std::string>());
  ASSERT_EQ(j0s, 200);
  EXPECT_DOUBLE_EQ(job["spec"]["numerics"]["mass_scaling_dt_s"].get<double>(),
                   0.95 * job0["spec"]["numerics"]["mass_scaling_dt_s"].get<double>());
  auto [ts, table] = daemon_->get("/api/v1/studies/" + s["id"].get<std::string>() + "/table");
  ASSERT_EQ(ts, 200);
  EXPECT_TRUE(table["complete"]);
  const json& row = table["rows"][0];
  // fake_run does not depend on the step: UTC − SDC = 13.3 − 9.2 = 4.1 mm in both replicas.
  const json& d = row["replicas"]["difference_mm"]["UTC"];
  EXPECT_EQ(row["replicas"]["n"], 2);
  ASSERT_EQ(d["values"].size(), 2u);
  // Both replicas found their jobs (replica index = position in job_ids / cells).
  for (const auto& v : d["values"]) EXPECT_TRUE(v.is_number()) << d.dump();
  EXPECT_NEAR(d["mean"].get<double>(), 4.1, 1e-9);
  EXPECT_NEAR(d["max"].get<double>() - d["min"].get<double>(), 0.0, 1e-12);
  EXPECT_NEAR(row["difference_mm"]["UTC"].get<double>(), 4.1, 1e-9);
}

// "step_convergence": true runs every cell at the step × 1, 0.75, 0.5 and the table gives each
// difference its spread, tolerance and verdict, and the study a summary (JSON and CSV).
TEST_F(Lifecycle, StudyWithStepConvergenceGivesEachDifferenceAVerdict) {
  auto [st, s] = daemon_->post(
      "/api/v1/studies",
      R"({"scopes": ["UTC", "SDC"], "betas_deg": [30], "step_convergence": true, "end_time_s": 0.1})");
  ASSERT_EQ(st, 202) << s.dump();
  ASSERT_EQ(s["job_ids"].size(), 6u);
  EXPECT_EQ(s["request"]["step_convergence"], true);
  EXPECT_FALSE(s["request"].contains("replicas"));
  for (const auto& jid : s["job_ids"])
    EXPECT_EQ(daemon_->wait_terminal(jid.get<std::string>()).value("state", ""), "succeeded");
  // Replica-major: jobs 0-1 at the step × 1, 2-3 × 0.75, 4-5 × 0.5 (dt_safety 0.8 × factor).
  for (const auto& [i, f] : {std::pair<int, double>{0, 1.0}, {3, 0.75}, {5, 0.5}}) {
    auto [js, job] = daemon_->get("/api/v1/jobs/" + s["job_ids"][i].get<std::string>());
    ASSERT_EQ(js, 200);
    EXPECT_DOUBLE_EQ(job["spec"]["numerics"]["dt_safety"].get<double>(), 0.8 * f) << i;
  }
  const std::string sid = s["id"];
  auto [ts, table] = daemon_->get("/api/v1/studies/" + sid + "/table");
  ASSERT_EQ(ts, 200);
  EXPECT_TRUE(table["complete"]);
  // fake_run does not depend on the step: UTC − SDC = 4.1 mm at every step, spread 0.
  const json& d = table["rows"][0]["step_convergence"]["difference_mm"]["UTC"];
  ASSERT_EQ(d["values"].size(), 3u) << d.dump();
  for (const auto& v : d["values"]) EXPECT_NEAR(v.get<double>(), 4.1, 1e-9) << d.dump();
  EXPECT_NEAR(d["spread_mm"].get<double>(), 0.0, 1e-12);
  EXPECT_EQ(d["tolerance_mm"], 0.5);  // 2 % of 4.1 mm is below 0.5 mm
  EXPECT_EQ(d["converged"], true);
  const json& sum = table["step_convergence"];
  EXPECT_EQ(sum["cells_total"], 1);
  EXPECT_EQ(sum["cells_converged"], 1);
  EXPECT_EQ(sum["converged"], true);
  auto r = daemon_->client().Get(("/api/v1/studies/" + sid + "/table?format=csv").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  std::istringstream in(r->body);
  std::string header, utc;
  std::getline(in, header);
  std::getline(in, utc);
  EXPECT_TRUE(header.ends_with(",step_spread_mm,step_tolerance_mm,step_converged")) << header;
  EXPECT_TRUE(utc.ends_with(",0.5,true")) << utc;
  // Bad input: 422 at /step_convergence, no study made.
  for (
      const char* bad :
      {R"({"preset": "he2019-table1", "step_convergence": true, "replicas": 2})",
       R"({"preset": "he2019-table1", "step_convergence": "yes"})",
       R"({"preset": "he2019-table1", "step_convergence": true, "numerics": {"dt_safety": 0.09}})"}) {
    auto [bs, b] = daemon_->post("/api/v1/studies", bad);
    EXPECT_EQ(bs, 422) << bad;
    EXPECT_TRUE(has_pointer(b, "/step_convergence")) << b.dump();
  }
}

TEST_F(Lifecycle, CustomStudyValidatesAndReportsPointers) {
  auto [st, j] =
      daemon_->post("/api/v1/studies", R"({"scopes": ["UTC", "XYZ"], "betas_deg": [0, 90]})");
  EXPECT_EQ(st, 422);
  EXPECT_TRUE(has_pointer(j, "/scopes/1")) << j.dump();
  EXPECT_TRUE(has_pointer(j, "/betas_deg/1")) << j.dump();
  auto [s2, j2] = daemon_->post(
      "/api/v1/studies", R"({"scopes": ["UTC", "SDC"], "betas_deg": [10], "end_time_s": 0.1})");
  ASSERT_EQ(s2, 202) << j2.dump();
  EXPECT_EQ(j2["job_ids"].size(), 2u);
  EXPECT_EQ(daemon_->get("/api/v1/studies/999999").first, 404);
}

TEST_F(Lifecycle, StudiesListNewestFirstInPages) {
  std::vector<std::string> mine;
  for (int i = 0; i < 3; ++i) {
    auto [st, s] = daemon_->post("/api/v1/studies",
                                 R"({"scopes": ["UTC"], "betas_deg": [10], "end_time_s": 0.1})");
    ASSERT_EQ(st, 202) << s.dump();
    mine.push_back(s["id"]);
  }
  std::vector<long> seen;
  std::string token;
  for (int page = 0; page < 100; ++page) {
    auto [st, j] =
        daemon_->get("/api/v1/studies?page_size=2" + (token.empty() ? "" : "&page_token=" + token));
    ASSERT_EQ(st, 200) << j.dump();
    EXPECT_LE(j["studies"].size(), 2u);
    for (const auto& s : j["studies"]) {
      seen.push_back(std::stol(s["id"].get<std::string>()));
      EXPECT_TRUE(s.contains("state") && s.contains("progress") && s.contains("job_ids"));
    }
    if (j["next_page_token"].is_null()) break;
    token = j["next_page_token"].get<std::string>();
  }
  for (std::size_t i = 1; i < seen.size(); ++i) EXPECT_LT(seen[i], seen[i - 1]);
  ASSERT_GE(seen.size(), 3u);
  EXPECT_EQ(seen[0], std::stol(mine[2]));  // newest first
  EXPECT_EQ(seen[1], std::stol(mine[1]));
  EXPECT_EQ(seen[2], std::stol(mine[0]));
  EXPECT_EQ(daemon_->get("/api/v1/studies?page_size=0").first, 400);
  EXPECT_EQ(daemon_->get("/api/v1/studies?page_token=x").first, 400);
}

// A script that retries POST /studies with its Idempotency-Key gets the same study, not a second
// sweep; another body under the key is refused.
TEST_F(Lifecycle, StudyIdempotencyKeyReplaysTheStudy) {
  const httplib::Headers key = {{"Idempotency-Key", "lifecycle-study-key"}};
  const std::string body = R"({"scopes": ["UTC"], "betas_deg": [10], "end_time_s": 0.1})";
  auto first = daemon_->client().Post("/api/v1/studies", key, body, "application/json");
  auto again = daemon_->client().Post(
      "/api/v1/studies", key, R"({ "end_time_s": 0.1, "betas_deg": [10], "scopes": ["UTC"] })",
      "application/json");
  ASSERT_TRUE(first && again);
  ASSERT_EQ(first->status, 202) << first->body;
  ASSERT_EQ(again->status, 202) << again->body;
  EXPECT_FALSE(first->has_header("Idempotent-Replayed"));
  EXPECT_EQ(again->get_header_value("Idempotent-Replayed"), "true");
  const json a = json::parse(first->body), b = json::parse(again->body);
  EXPECT_EQ(a["id"], b["id"]);
  EXPECT_EQ(a["job_ids"], b["job_ids"]);
  EXPECT_EQ(again->get_header_value("Location"), "/api/v1/studies/" + a["id"].get<std::string>());
  auto [cs, conflict] = daemon_->post(
      "/api/v1/studies", R"({"scopes": ["PDC"], "betas_deg": [10], "end_time_s": 0.1})", key);
  EXPECT_EQ(cs, 422);
  EXPECT_TRUE(is_problem(conflict, 422)) << conflict.dump();
  auto [bs, bad] = daemon_->post("/api/v1/studies", body, {{"Idempotency-Key", "bad key"}});
  EXPECT_EQ(bs, 400);
  EXPECT_TRUE(has_pointer(bad, "/Idempotency-Key")) << bad.dump();
}

TEST_F(Lifecycle, HealthVersionOpenApiAndMetricsAnswer) {
  submit(kShortJob);  // at least one 202 for the request counter
  auto [hs, h] = daemon_->get("/api/v1/health");
  EXPECT_EQ(hs, 200);
  EXPECT_EQ(h["status"], "ok");
  auto [vs, v] = daemon_->get("/api/v1/version");
  EXPECT_EQ(vs, 200);
  EXPECT_TRUE(v.contains("version") && v.contains("commit"));
  auto [os, o] = daemon_->get("/api/v1/openapi.json");
  EXPECT_EQ(os, 200);
  EXPECT_EQ(o.value("openapi", ""), "3.1.0");
  auto r = daemon_->client().Get("/api/v1/metrics");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  for (const char* m :
       {"colonsim_jobs{state=\"succeeded\"}", "colonsim_queue_depth",
        "colonsim_job_duration_seconds_bucket", "colonsim_http_requests_total{status=\"202\"}"})
    EXPECT_NE(r->body.find(m), std::string::npos) << m;
}

// The real solver (colonsim::run): a coarse 0.02 s job succeeds, and its result is the solver's.
TEST(RealRunner, CoarseShortJobSucceedsWithTheSolversResult) {
  const fs::path dir = make_temp_dir("real");
  Daemon d(dir, {"--workers", "1"});
  ASSERT_TRUE(d.start()) << d.log();
  auto [st, j] = d.post(
      "/api/v1/jobs",
      R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "mesh": "coarse", "end_time_s": 0.02})");
  ASSERT_EQ(st, 202);
  const json done = d.wait_terminal(j["id"], 900);
  const std::string state = done.value("state", "");
  ASSERT_EQ(state, "succeeded") << done.dump();
  auto [rs, res] = d.get("/api/v1/jobs/" + j["id"].get<std::string>() + "/result");
  EXPECT_EQ(rs, 200);
  EXPECT_TRUE(res["final_deformation_mm"].is_number());
  EXPECT_FALSE(res.contains("runner"));
  EXPECT_GT(res["steps"].get<long long>(), 0);
  // 0.02 s at 0.6 m/s from 10 mm inside: the tip is still in the transverse colon.
  EXPECT_EQ(res["final_tip_region"], "transverse");
  EXPECT_TRUE(res["final_tip_arc_length_mm"].is_number());
  EXPECT_EQ(d.stop(SIGTERM), 0);
  fs::remove_all(dir);
}

// The solver's penetration check and the added mass per body reach the result (they stopped at
// RunSummary), consistent with the job's own wall: a scope that starts 100 mm inside touches the
// flexure within 0.1 s (coarse, 3 mm wall: 0.0095 mm, 0.0032 of the wall, ~2 s of wall time).
TEST(RealRunner, ResultCarriesThePenetrationCheckAgainstTheJobsWall) {
  const fs::path dir = make_temp_dir("real-pen");
  Daemon d(dir, {"--workers", "1"});
  ASSERT_TRUE(d.start()) << d.log();
  auto [st, j] = d.post("/api/v1/jobs", R"({"scope": "UTC", "beta_deg": 30, "material": "he2019",
      "mesh": "coarse", "end_time_s": 0.1, "release_time_s": 0.05,
      "colon": {"wall_thickness_mm": 3}, "numerics": {"tip_inside_mm": 100}})");
  ASSERT_EQ(st, 202) << j.dump();
  const json done = d.wait_terminal(j["id"], 900);
  ASSERT_EQ(done.value("state", ""), "succeeded") << done.dump();
  auto [rs, res] = d.get("/api/v1/jobs/" + j["id"].get<std::string>() + "/result");
  ASSERT_EQ(rs, 200);
  EXPECT_GT(res.at("ratio_samples").get<long long>(), 0) << "no contact: nothing to check";
  const double pen_mm = res.at("max_penetration_mm").get<double>();
  EXPECT_GT(pen_mm, 0.0);
  const double fraction = res.at("max_penetration_wall_fraction").get<double>();
  EXPECT_NEAR(fraction, pen_mm / 3.0, 1e-12 * fraction);
  EXPECT_EQ(res.at("penetration_within_tolerance").get<bool>(), fraction < 0.1);
  const double colon = res.at("added_mass_colon_kg").get<double>();
  const double scope = res.at("added_mass_scope_kg").get<double>();
  EXPECT_GE(colon, 0.0);
  EXPECT_GE(scope, 0.0);
  EXPECT_LE(colon + scope, res.at("added_mass_kg").get<double>() * (1.0 + 1e-12) + 1e-15);
  EXPECT_GE(res.at("added_mass_fraction").get<double>(), 0.0);
  EXPECT_LE(res.at("added_mass_fraction").get<double>(),
            done["spec"]["numerics"]["max_added_mass_fraction"].get<double>());
  EXPECT_EQ(d.stop(SIGTERM), 0);
  fs::remove_all(dir);
}

// Plausible unit slips were accepted in silence: the he2019 constants in kPa typed as Pa and a
// push of 0.6 mm/s (m/s as mm/s). POST /jobs answers 202 with "warnings" at their pointers,
// GET /jobs/{id} keeps them, and a clean spec has none.
TEST_F(Lifecycle, SubmitWarnsOfPlausibleUnitSlipsAndTheJobKeepsThem) {
  auto [st, j] =
      daemon_->post("/api/v1/jobs", R"({"scope": "UTC", "beta_deg": 30, "end_time_s": 0.3,
      "material": {"model": "mooney-rivlin-3", "c10_pa": 0.65201, "c01_pa": 42.8, "c11_pa": 219.1},
      "motion": [{"t_s": 0, "velocity_mm_s": 0.6}]})");
  ASSERT_EQ(st, 202) << j.dump();
  ASSERT_TRUE(j["warnings"].is_array()) << j.dump();
  ASSERT_EQ(j["warnings"].size(), 2u) << j.dump();
  EXPECT_EQ(j["warnings"][0]["pointer"], "/material/c10_pa");
  EXPECT_EQ(j["warnings"][1]["pointer"], "/motion");
  auto [gs, g] = daemon_->get("/api/v1/jobs/" + j["id"].get<std::string>());
  ASSERT_EQ(gs, 200);
  EXPECT_EQ(g["warnings"], j["warnings"]);
  auto [cs, c] = daemon_->post("/api/v1/jobs", kShortJob);
  ASSERT_EQ(cs, 202);
  EXPECT_EQ(c["warnings"], json::array());
  auto [ss, study] =
      daemon_->post("/api/v1/studies", R"({"scopes": ["UTC", "SDC"], "betas_deg": [0],
      "end_time_s": 0.3, "motion": [{"t_s": 0, "velocity_mm_s": 0.6}]})");
  ASSERT_EQ(ss, 202) << study.dump();
  ASSERT_EQ(study["warnings"].size(), 1u) << study.dump();  // once, not once per job
  EXPECT_EQ(study["warnings"][0]["pointer"], "/motion");
  // GET /studies/{id} had none (only the 202 did): it computes them again from the stored jobs,
  // the same objects in the same order, and a clean study has an empty list.
  const std::string sid = study["id"].get<std::string>();
  auto [gs2, got] = daemon_->get("/api/v1/studies/" + sid);
  ASSERT_EQ(gs2, 200);
  ASSERT_TRUE(got.contains("warnings")) << got.dump();
  EXPECT_EQ(got["warnings"], study["warnings"]);
  auto [cs2, clean] = daemon_->post("/api/v1/studies", R"({"scopes": ["UTC"], "betas_deg": [0],
      "end_time_s": 0.3})");
  ASSERT_EQ(cs2, 202) << clean.dump();
  auto [gs3, got_clean] = daemon_->get("/api/v1/studies/" + clean["id"].get<std::string>());
  ASSERT_EQ(gs3, 200);
  EXPECT_EQ(got_clean.at("warnings"), json::array()) << got_clean.dump();
  daemon_->post("/api/v1/studies/" + sid + "/cancel", "");
}

// GET /jobs/{id} echoed "scope": "PDC" and the material by name: "resolved" has both as objects,
// and submitting it again gives the same resolved spec.
TEST_F(Lifecycle, ResolvedSpecIsSelfContainedAndResubmitsToItself) {
  auto [st, j] = daemon_->post("/api/v1/jobs", kShortJob);
  ASSERT_EQ(st, 202);
  const json resolved = j.at("resolved");
  ASSERT_TRUE(resolved["scope"].is_object()) << resolved.dump();
  EXPECT_EQ(resolved["scope"]["diameter_mm"], 9.2);
  ASSERT_TRUE(resolved["material"].is_object()) << resolved.dump();
  EXPECT_EQ(resolved["material"]["c01_pa"], 42800.0);
  EXPECT_EQ(j["spec"]["scope"], "UTC");  // the spec as given stays
  auto [st2, j2] = daemon_->post("/api/v1/jobs", resolved.dump());
  ASSERT_EQ(st2, 202) << j2.dump();
  EXPECT_EQ(j2["resolved"], resolved);
}

// Export was JSON only: ?format=csv (or Accept: text/csv) answers text/csv with the columns of
// energies.csv / deformation.csv, the tip path included; an unknown format is a 400 naming it.
TEST_F(Lifecycle, SeriesAnswerCsvOnRequestWithTheCliColumns) {
  const std::string id = submit(kShortJob);
  ASSERT_EQ(daemon_->wait_terminal(id, 60).value("state", ""), "succeeded");
  auto [js, jd] = daemon_->get("/api/v1/jobs/" + id + "/deformation");
  ASSERT_EQ(js, 200);
  for (const char* c : {"tip_x_mm", "tip_y_mm", "tip_z_mm"})
    EXPECT_TRUE(jd.contains(c) && jd[c].is_array()) << c;
  auto cli = daemon_->client();
  auto r = cli.Get(("/api/v1/jobs/" + id + "/deformation?format=csv").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type").rfind("text/csv", 0), 0u);
  EXPECT_EQ(r->body.substr(0, r->body.find('\n')),
            "t_s,transverse_deformation_mm,lateral_deformation_mm,insertion_force_n,"
            "contact_force_n,peak_wall_stretch,max_penetration_mm,tip_x_mm,tip_y_mm,tip_z_mm");
  const auto rows = std::count(r->body.begin(), r->body.end(), '\n');
  EXPECT_EQ(rows, static_cast<long>(jd["t_s"].size()) + 1);
  auto e = cli.Get(("/api/v1/jobs/" + id + "/energies").c_str(), {{"Accept", "text/csv"}});
  ASSERT_TRUE(e);
  EXPECT_EQ(e->status, 200);
  EXPECT_EQ(e->get_header_value("Content-Type").rfind("text/csv", 0), 0u);
  EXPECT_EQ(e->body.substr(0, e->body.find('\n')),
            "t_s,colon_kinetic_j,colon_internal_j,scope_kinetic_j,scope_kinetic_relative_j,"
            "scope_internal_j,contact_j,damping_j,external_work_j,energy_balance_error");
  auto ej =
      cli.Get(("/api/v1/jobs/" + id + "/energies?format=json").c_str(), {{"Accept", "text/csv"}});
  ASSERT_TRUE(ej);
  EXPECT_EQ(ej->get_header_value("Content-Type").rfind("application/json", 0), 0u);
  auto [bs, bad] = daemon_->get("/api/v1/jobs/" + id + "/energies?format=xlsx");
  EXPECT_EQ(bs, 400);
  EXPECT_EQ(bad["errors"][0]["pointer"], "/format") << bad.dump();
}

// Table I as CSV for spreadsheets: ?format=csv or Accept: text/csv, as the job series; one row
// per (β, scope) cell, in the JSON table's order and with its numbers; a bad format is a 400.
TEST_F(Lifecycle, StudyTableAnswersCsvWithTheJsonTablesCells) {
  auto [st, s] = daemon_->post(
      "/api/v1/studies", R"({"scopes": ["UTC", "SDC"], "betas_deg": [0, 30], "end_time_s": 0.1})");
  ASSERT_EQ(st, 202) << s.dump();
  const std::string sid = s["id"];
  for (const auto& jid : s["job_ids"])
    EXPECT_EQ(daemon_->wait_terminal(jid.get<std::string>()).value("state", ""), "succeeded");
  auto [ts, table] = daemon_->get("/api/v1/studies/" + sid + "/table");
  ASSERT_EQ(ts, 200);
  auto cli = daemon_->client();
  auto r = cli.Get(("/api/v1/studies/" + sid + "/table?format=csv").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type").rfind("text/csv", 0), 0u);
  EXPECT_EQ(r->get_header_value("Content-Disposition"),
            "inline; filename=\"study-" + sid + "-table.csv\"");
  std::vector<std::vector<std::string>> rows;
  {
    std::istringstream in(r->body);
    std::string line;
    while (std::getline(in, line)) {
      std::vector<std::string> cells;
      std::istringstream ls(line);
      std::string c;
      while (std::getline(ls, c, ',')) cells.push_back(c);
      if (!line.empty() && line.back() == ',') cells.emplace_back();
      rows.push_back(cells);
    }
  }
  ASSERT_EQ(rows.size(), 5u) << r->body;
  EXPECT_EQ(rows[0][0], "beta_deg");
  EXPECT_EQ(rows[0][3], "difference_mm");
  EXPECT_EQ(rows[0][11], "job_id");
  const char* scopes[] = {"UTC", "SDC"};
  for (int i = 0; i < 4; ++i) {
    const json& row = table["rows"][i / 2];
    const std::string sc = scopes[i % 2];
    ASSERT_EQ(rows[i + 1].size(), 12u) << r->body;
    EXPECT_EQ(std::stod(rows[i + 1][0]), row["beta_deg"].get<double>());
    EXPECT_EQ(rows[i + 1][1], sc);
    EXPECT_EQ(std::stod(rows[i + 1][2]), row["final_deformation_mm"][sc].get<double>());
    EXPECT_EQ(rows[i + 1][11], row["job_ids"][sc]);
  }
  // fake_run: UTC − SDC = 13.3 − 9.2 = 4.1 mm (executor.hpp); the reference's own is empty.
  EXPECT_NEAR(std::stod(rows[1][3]), 4.1, 1e-9);
  EXPECT_EQ(rows[2][3], "");
  auto a = cli.Get(("/api/v1/studies/" + sid + "/table").c_str(), {{"Accept", "text/csv"}});
  ASSERT_TRUE(a);
  EXPECT_EQ(a->get_header_value("Content-Type").rfind("text/csv", 0), 0u);
  EXPECT_EQ(a->body, r->body);
  auto j =
      cli.Get(("/api/v1/studies/" + sid + "/table?format=json").c_str(), {{"Accept", "text/csv"}});
  ASSERT_TRUE(j);
  EXPECT_EQ(j->get_header_value("Content-Type").rfind("application/json", 0), 0u);
  auto [bs, bad] = daemon_->get("/api/v1/studies/" + sid + "/table?format=xlsx");
  EXPECT_EQ(bs, 400);
  EXPECT_EQ(bad["errors"][0]["pointer"], "/format") << bad.dump();
}

// The review's run: the he2019 constants in kPa typed as Pa (6(C10+C01) = 260.7 Pa) "succeeded"
// with 0.733 mm of penetration in a 2 mm wall and no word. On a short coarse run starting 100 mm
// inside (0.2 s, ~3 s of wall time here: 0.25 mm = 12.5 % of the wall) the result says so.
TEST(RealRunner, KpaMaterialRunWarnsOfThePenetration) {
  const fs::path dir = make_temp_dir("real-kpa");
  Daemon d(dir, {"--workers", "1"});
  ASSERT_TRUE(d.start()) << d.log();
  auto [st, j] = d.post("/api/v1/jobs", R"({"scope": "SDC", "beta_deg": 30, "mesh": "coarse",
      "end_time_s": 0.2, "release_time_s": 0.1, "numerics": {"tip_inside_mm": 100},
      "material": {"model": "mooney-rivlin-3", "c10_pa": 0.65201, "c01_pa": 42.8, "c11_pa": 219.1}})");
  ASSERT_EQ(st, 202) << j.dump();
  ASSERT_EQ(j["warnings"].size(), 1u) << j.dump();
  EXPECT_EQ(j["warnings"][0]["pointer"], "/material/c10_pa");
  const json done = d.wait_terminal(j["id"], 900);
  ASSERT_EQ(done.value("state", ""), "succeeded") << done.dump();
  auto [rs, res] = d.get("/api/v1/jobs/" + j["id"].get<std::string>() + "/result");
  ASSERT_EQ(rs, 200);
  ASSERT_FALSE(res.at("penetration_within_tolerance").get<bool>()) << res.dump();
  std::vector<std::string> codes;
  for (const auto& w : res.at("warnings")) codes.push_back(w.at("code"));
  ASSERT_FALSE(codes.empty()) << res.dump();
  EXPECT_EQ(codes[0], "penetration_beyond_tolerance") << res.dump();
  EXPECT_EQ(d.stop(SIGTERM), 0);
  fs::remove_all(dir);
}
