// GET /studies/{id} gives the β × scope grid (each cell's state, progress, ETA, final value and
// warnings) and the study's ETA; GET /studies/{id}/events streams the same as SSE until every
// job has ended, bounded like the job streams (--fake-runner: 2 s of wall time per simulated s).
#include <algorithm>
#include <chrono>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "integration/daemon.hpp"

using namespace colonsim::testing;

namespace {

struct Event {
  long id = -1;
  std::string type;
  json data;
};

std::vector<Event> parse_events(const std::string& buf) {
  std::vector<Event> out;
  Event cur;
  std::istringstream in(buf);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("id: ", 0) == 0) cur.id = std::stol(line.substr(4));
    if (line.rfind("event: ", 0) == 0) cur.type = line.substr(7);
    if (line.rfind("data: ", 0) == 0) cur.data = json::parse(line.substr(6), nullptr, false);
    if (line.empty() && !cur.type.empty()) {
      out.push_back(cur);
      cur = Event{};
    }
  }
  return out;
}

}  // namespace

TEST(StudyOverview, TheGridFillsAndTheEventStreamEndsWithEveryCellDone) {
  const fs::path dir = make_temp_dir("study_overview");
  // One worker: the four jobs run one after the other, so the grid has queued, running and
  // finished cells at once. 0.3 s runs end while the drive still pushes: not_settled.
  Daemon d(dir, {"--fake-runner", "--workers", "1", "--progress-interval-s", "0.05"});
  ASSERT_TRUE(d.start()) << d.log();
  auto [ps, study] = d.post("/api/v1/studies",
                            R"({"scopes": ["UTC", "SDC"], "betas_deg": [0, 30],
                                "material": "he2019", "end_time_s": 0.3})");
  ASSERT_EQ(ps, 202) << study.dump();
  const std::string id = study["id"];

  auto [gs, g0] = d.get("/api/v1/studies/" + id);
  ASSERT_EQ(gs, 200) << g0.dump();
  const json& grid = g0["grid"];
  EXPECT_EQ(grid["betas_deg"], json::parse("[0.0, 30.0]"));
  EXPECT_EQ(grid["scopes"], json::parse(R"(["UTC", "SDC"])"));
  ASSERT_EQ(grid["cells"].size(), 4u) << grid.dump();
  EXPECT_EQ(grid["cells"][1]["beta_deg"], 0.0);
  EXPECT_EQ(grid["cells"][1]["scope"], "SDC");
  for (const auto& c : grid["cells"]) {
    ASSERT_EQ(c["job_ids"].size(), 1u);
    EXPECT_TRUE(c["state"] == "queued" || c["state"] == "running" || c["state"] == "succeeded")
        << c.dump();
  }
  ASSERT_TRUE(g0["progress"].contains("eta_s")) << g0.dump();

  std::string buf;
  auto r =
      d.client().Get(("/api/v1/studies/" + id + "/events").c_str(), [&](const char* p, size_t n) {
        buf.append(p, n);
        return true;
      });
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_NE(r->get_header_value("Content-Type").find("text/event-stream"), std::string::npos);
  const auto events = parse_events(buf);
  ASSERT_GE(events.size(), 2u) << buf;
  EXPECT_EQ(events.front().type, "progress");
  EXPECT_EQ(events.back().type, "state");
  for (std::size_t i = 1; i < events.size(); ++i) EXPECT_GT(events[i].id, events[i - 1].id);
  // While it ran, a cell was seen running with its own progress and ETA, and the study had an
  // ETA of more than 0 s.
  bool running_seen = false, study_eta_seen = false;
  for (const auto& e : events) {
    if (e.type != "progress") continue;
    for (const auto& c : e.data["grid"]["cells"])
      if (c["state"] == "running" && c["eta_s"].is_number()) running_seen = true;
    const json& eta = e.data["progress"]["eta_s"];
    if (eta.is_number() && eta.get<double>() > 0) study_eta_seen = true;
  }
  EXPECT_TRUE(running_seen) << buf;
  EXPECT_TRUE(study_eta_seen) << buf;
  // The last event: every cell succeeded, ETA 0, the final values of Table I, and its warnings.
  const json& last = events.back().data;
  EXPECT_EQ(last["state"], "succeeded");
  EXPECT_EQ(last["progress"]["eta_s"], 0.0);
  auto [ts, table] = d.get("/api/v1/studies/" + id + "/table");
  ASSERT_EQ(ts, 200);
  for (const auto& c : last["grid"]["cells"]) {
    EXPECT_EQ(c["state"], "succeeded");
    EXPECT_EQ(c["fraction"], 1.0);
    EXPECT_EQ(c["eta_s"], 0.0);
    const std::string s = c["scope"];
    const json* row = nullptr;
    for (const auto& rr : table["rows"])
      if (rr["beta_deg"] == c["beta_deg"]) row = &rr;
    ASSERT_NE(row, nullptr);
    EXPECT_EQ(c["final_deformation_mm"], (*row)["final_deformation_mm"][s]) << c.dump();
    EXPECT_EQ(c["warnings"], (*row)["warnings"][s]) << c.dump();
    EXPECT_NE(std::find(c["warnings"].begin(), c["warnings"].end(), "not_settled"),
              c["warnings"].end())
        << c.dump();
  }
  EXPECT_TRUE(last["grid"]["running_job_ids"].empty());
  // A finished study's stream sends its state at once and ends.
  std::string again;
  auto r2 =
      d.client().Get(("/api/v1/studies/" + id + "/events").c_str(), [&](const char* p, size_t n) {
        again.append(p, n);
        return true;
      });
  ASSERT_TRUE(r2);
  const auto ev2 = parse_events(again);
  ASSERT_EQ(ev2.size(), 1u) << again;
  EXPECT_EQ(ev2[0].type, "state");
  auto [ns, nf] = d.get("/api/v1/studies/999/events");
  EXPECT_EQ(ns, 404) << nf.dump();
  EXPECT_EQ(d.stop(SIGINT), 0) << d.log();
  fs::remove_all(dir);
}

TEST(StudyOverview, StudyStreamsShareTheOpenStreamLimit) {
  const fs::path dir = make_temp_dir("study_overview_cap");
  Daemon d(dir, {"--fake-runner", "--workers", "1", "--sse-max", "1"});
  ASSERT_TRUE(d.start()) << d.log();
  auto [ps, study] = d.post("/api/v1/studies",
                            R"({"scopes": ["UTC"], "betas_deg": [0], "material": "he2019",
                                "end_time_s": 3})");
  ASSERT_EQ(ps, 202) << study.dump();
  const std::string id = study["id"];
  // One stream open (the study's, 6 s long); a second one is a 503 with Retry-After.
  std::thread first([&] {
    auto c = d.client();
    c.set_read_timeout(30, 0);
    c.Get(("/api/v1/studies/" + id + "/events").c_str(), [&](const char*, size_t) { return true; });
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  auto r = d.client().Get(("/api/v1/studies/" + id + "/events").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503) << r->body;
  EXPECT_EQ(r->get_header_value("Retry-After"), "2");
  d.post("/api/v1/studies/" + id + "/cancel", "");
  first.join();
  EXPECT_EQ(d.stop(SIGINT), 0) << d.log();
  fs::remove_all(dir);
}
