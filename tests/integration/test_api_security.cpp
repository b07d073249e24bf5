// Security and connection handling: bearer token, loopback default, static files without path
// traversal, CORS off unless asked, the SSE connection cap, streams ending when the daemon stops.
#include <atomic>

#include "integration/daemon.hpp"

using namespace colonsim::testing;

namespace {

std::string raw_get(int port, const std::string& target) {
  httplib::Client c("127.0.0.1", port);
  c.set_read_timeout(5, 0);
  auto r = c.Get(target.c_str());
  return r ? std::to_string(r->status) + "\n" + r->body : "no response";
}

}  // namespace

TEST(Security, NonLoopbackBindWithoutTokenRefusesToStart) {
  const fs::path dir = make_temp_dir("sec-bind");
  // Parsed and refused before any socket is bound. The later --db cannot be opened, so a
  // daemon that skipped the check would fail at the database, before it listens on every
  // interface without a token (and the message below would not name --token-file).
  Daemon d(dir, {"--host", "0.0.0.0", "--db", "/proc/colonsim-no-such-dir/jobs.db"});
  EXPECT_FALSE(d.start());
  EXPECT_NE(d.log().find("--token-file"), std::string::npos) << d.log();
  fs::remove_all(dir);
}

TEST(Security, TokenIsRequiredWhenConfigured) {
  const fs::path dir = make_temp_dir("sec-token");
  const std::string token = "test-token-0123456789abcdef";
  std::ofstream(dir / "token") << token << "\n";
  Daemon d(dir, {"--fake-runner", "--token-file", (dir / "token").string()});
  ASSERT_TRUE(d.start()) << d.log();
  auto [st, j] = d.get("/api/v1/jobs");
  EXPECT_EQ(st, 401);
  EXPECT_TRUE(is_problem(j, 401));
  auto c = d.client();
  c.set_bearer_token_auth(token.c_str());
  auto ok = c.Get("/api/v1/jobs");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200);
  c.set_bearer_token_auth("wrong-token-0123456789abcdef");
  auto bad = c.Get("/api/v1/jobs");
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 401);
  auto post = d.post("/api/v1/jobs", R"({"scope": "UTC", "beta_deg": 0, "material": "he2019"})");
  EXPECT_EQ(post.first, 401);
  EXPECT_EQ(d.get("/api/v1/health").first, 200);  // liveness stays open for probes
  EXPECT_EQ(d.get("/health").first, 200);
  // The root /metrics is the same document as /api/v1/metrics and needs the token as well
  // (before, it answered anyone while /api/v1/metrics asked for the token).
  for (const char* path : {"/metrics", "/api/v1/metrics"}) {
    auto anon = d.client().Get(path);
    ASSERT_TRUE(anon) << path;
    EXPECT_EQ(anon->status, 401) << path;
    EXPECT_EQ(anon->get_header_value("WWW-Authenticate"), "Bearer realm=\"colonsim\"") << path;
    auto with = c.Get(path, {{"Authorization", "Bearer " + token}});
    ASSERT_TRUE(with) << path;
    EXPECT_EQ(with->status, 200) << path;
    EXPECT_NE(with->body.find("colonsim_queue_depth"), std::string::npos) << path;
  }
  EXPECT_EQ(d.stop(SIGINT), 0);
  fs::remove_all(dir);
}

// --metrics-without-token opens both metrics paths, for a scraper that cannot send a token,
// and nothing else.
TEST(Security, MetricsWithoutTokenOpensOnlyTheMetrics) {
  const fs::path dir = make_temp_dir("sec-metrics");
  const std::string token = "test-token-0123456789abcdef";
  std::ofstream(dir / "token") << token << "\n";
  Daemon d(dir,
           {"--fake-runner", "--token-file", (dir / "token").string(), "--metrics-without-token"});
  ASSERT_TRUE(d.start()) << d.log();
  for (const char* path : {"/metrics", "/api/v1/metrics"}) {
    auto r = d.client().Get(path);
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, 200) << path;
    EXPECT_NE(r->body.find("colonsim_queue_depth"), std::string::npos) << path;
  }
  for (const char* path : {"/api/v1/jobs", "/api/v1/version", "/api/v1/openapi.json"})
    EXPECT_EQ(d.get(path).first, 401) << path;
  EXPECT_EQ(d.stop(SIGINT), 0);
  fs::remove_all(dir);
}

// RFC 9110 §11.1: the auth scheme is case-insensitive; one or more spaces follow it.
TEST(Security, BearerSchemeIsMatchedInAnyCase) {
  const fs::path dir = make_temp_dir("sec-scheme");
  const std::string token = "test-token-0123456789abcdef";
  std::ofstream(dir / "token") << token << "\n";
  Daemon d(dir, {"--fake-runner", "--token-file", (dir / "token").string()});
  ASSERT_TRUE(d.start()) << d.log();
  auto status = [&](const std::string& auth) {
    auto r = d.client().Get("/api/v1/jobs", {{"Authorization", auth}});
    return r ? r->status : 0;
  };
  for (const char* scheme : {"Bearer", "bearer", "BEARER", "bEaReR"}) {
    EXPECT_EQ(status(std::string(scheme) + " " + token), 200) << scheme;
    EXPECT_EQ(status(std::string(scheme) + "  " + token), 200) << scheme << " with two spaces";
  }
  for (const std::string& bad :
       std::vector<std::string>{"Bearer" + token, "Bearerx " + token, "Basic " + token, "Bearer",
                                "Bearer ", "", "bearer " + token + "x", "Token " + token})
    EXPECT_EQ(status(bad), 401) << "'" << bad << "'";
  EXPECT_EQ(d.stop(SIGINT), 0);
  fs::remove_all(dir);
}

TEST(Security, StaticFilesAreServedWithoutPathTraversal) {
  const fs::path dir = make_temp_dir("sec-static");
  fs::create_directories(dir / "www");
  std::ofstream(dir / "www" / "index.html") << "<html>dashboard</html>";
  std::ofstream(dir / "secret.txt") << "TOP-SECRET";
  Daemon d(dir, {"--fake-runner", "--static-dir", (dir / "www").string()});
  ASSERT_TRUE(d.start()) << d.log();
  EXPECT_NE(raw_get(d.port(), "/").find("dashboard"), std::string::npos);
  EXPECT_NE(raw_get(d.port(), "/index.html").find("dashboard"), std::string::npos);
  for (const char* t :
       {"/../secret.txt", "/%2e%2e/secret.txt", "/..%2fsecret.txt", "/www/../../secret.txt",
        "/../../../../etc/passwd", "/%2e%2e/%2e%2e/%2e%2e/etc/passwd"}) {
    const std::string r = raw_get(d.port(), t);
    EXPECT_EQ(r.find("TOP-SECRET"), std::string::npos) << t;
    EXPECT_EQ(r.find("root:"), std::string::npos) << t;
    EXPECT_NE(r.rfind("200", 0), 0u) << t << ": " << r;
  }
  EXPECT_TRUE(d.alive());
  EXPECT_EQ(d.stop(SIGINT), 0);
  fs::remove_all(dir);
}

TEST(Security, CorsIsOffUnlessAnOriginIsGiven) {
  const fs::path dir = make_temp_dir("sec-cors");
  {
    Daemon d(dir, {"--fake-runner"}, "a.db");
    ASSERT_TRUE(d.start()) << d.log();
    auto r = d.client().Get("/api/v1/health", {{"Origin", "http://evil.example"}});
    ASSERT_TRUE(r);
    EXPECT_FALSE(r->has_header("Access-Control-Allow-Origin"));
    EXPECT_EQ(d.stop(SIGINT), 0);
  }
  {
    Daemon d(dir, {"--fake-runner", "--cors-origin", "http://localhost:3000"}, "b.db");
    ASSERT_TRUE(d.start()) << d.log();
    auto r = d.client().Get("/api/v1/health", {{"Origin", "http://localhost:3000"}});
    ASSERT_TRUE(r);
    EXPECT_EQ(r->get_header_value("Access-Control-Allow-Origin"), "http://localhost:3000");
    auto pre = d.client().Options("/api/v1/jobs");
    ASSERT_TRUE(pre);
    EXPECT_EQ(pre->status, 204);
    EXPECT_EQ(d.stop(SIGINT), 0);
  }
  fs::remove_all(dir);
}

TEST(Security, SseCapAnswers503WithRetryAfterAndStreamsEndOnStop) {
  const fs::path dir = make_temp_dir("sec-sse");
  Daemon d(dir, {"--fake-runner", "--sse-max", "1", "--shutdown-grace-s", "0"});
  ASSERT_TRUE(d.start()) << d.log();
  auto [st, j] = d.post(
      "/api/v1/jobs", R"({"scope": "UTC", "beta_deg": 0, "material": "he2019", "end_time_s": 60})");
  ASSERT_EQ(st, 202);
  const std::string id = j["id"];
  ASSERT_TRUE(d.wait_state(id, "running"));
  std::atomic<bool> first_open{false}, first_ended{false};
  std::string first_body;
  std::thread t([&] {
    auto c = d.client();
    c.set_read_timeout(60, 0);
    c.Get(("/api/v1/jobs/" + id + "/events").c_str(), [&](const char* p, size_t n) {
      first_body.append(p, n);
      first_open = true;
      return true;
    });
    first_ended = true;
  });
  for (int i = 0; i < 500 && !first_open; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_TRUE(first_open);
  auto second = d.client().Get(("/api/v1/jobs/" + id + "/events").c_str());
  ASSERT_TRUE(second);
  EXPECT_EQ(second->status, 503);
  EXPECT_FALSE(second->get_header_value("Retry-After").empty());
  EXPECT_TRUE(is_problem(json::parse(second->body, nullptr, false), 503));
  // Stopping the daemon ends the open stream and requeues the running job.
  EXPECT_EQ(d.stop(SIGTERM), 0) << d.log();
  t.join();
  EXPECT_TRUE(first_ended);
  EXPECT_NE(first_body.find("event: shutdown"), std::string::npos) << first_body;
  ASSERT_TRUE(d.start()) << d.log();
  auto [gs, job] = d.get("/api/v1/jobs/" + id);
  EXPECT_TRUE(job["state"] == "queued" || job["state"] == "running") << job.dump();
  EXPECT_EQ(job["attempt"].get<int>() <= 1, true);
  d.post("/api/v1/jobs/" + id + "/cancel", "");
  EXPECT_EQ(d.stop(SIGINT), 0);
  fs::remove_all(dir);
}
