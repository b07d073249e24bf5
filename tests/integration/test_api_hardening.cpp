// Service hardening against a real daemon on 127.0.0.1: the slow-header attack, cross-site
// writes and DNS rebinding (Content-Type, Origin and Host rules), log injection, the loopback
// rule of --host, the one-daemon lock through a symlink, and a crash that must not cost the
// running job an attempt.
#include <algorithm>
#include <atomic>
#include <numeric>

#include <poll.h>

#include "integration/daemon.hpp"

using namespace colonsim::testing;

namespace {

constexpr const char* kSpec =
    R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "end_time_s": 0.2})";

int connect_loopback(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

/// Runs `argv` (the colonsim binary first) to its end, output to `log`; returns the exit status.
int run_to_end(std::vector<std::string> argv, const fs::path& log) {
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      dup2(fd, 1);
      dup2(fd, 2);
    }
    std::vector<char*> args;
    for (auto& a : argv) args.push_back(a.data());
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

// Issue: 70 connections each sending one header byte every 3 s made every /health probe time out
// for 20 s (64 pool threads, each held by one slow head). Here the attack runs for 12 s, a
// connection closed by the daemon is opened again at once, and a probe every 0.25 s must get 200
// within its 3 s timeout. The latencies are printed (target: within 100 ms).
TEST(Hardening, HealthAnswersDuringASlowHeaderAttack) {
  const fs::path dir = make_temp_dir("hard-slow");
  Daemon d(dir, {"--fake-runner"});
  ASSERT_TRUE(d.start()) << d.log();
  const std::string head =
      "GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Pad: " + std::string(200, 'a') +
      "\r\n\r\n";
  constexpr int kAttackers = 70;
  std::vector<int> fds(kAttackers, -1);
  std::vector<std::size_t> sent(kAttackers, 0);
  auto drip = [&](int i) {
    if (fds[i] < 0) {
      fds[i] = connect_loopback(d.port());
      sent[i] = 0;
    }
    if (fds[i] < 0) return;
    // Never the head's last byte: the attack never completes a request.
    const std::size_t k = std::min(sent[i], head.size() - 2);
    if (::send(fds[i], head.data() + k, 1, MSG_NOSIGNAL | MSG_DONTWAIT) != 1) {
      ::close(fds[i]);
      fds[i] = -1;
    } else {
      ++sent[i];
    }
  };
  for (int i = 0; i < kAttackers; ++i) drip(i);
  std::vector<double> ms;
  int failed = 0;
  const auto t0 = std::chrono::steady_clock::now();
  auto last_drip = t0;
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(12)) {
    if (std::chrono::steady_clock::now() - last_drip >= std::chrono::seconds(3)) {
      last_drip = std::chrono::steady_clock::now();
      for (int i = 0; i < kAttackers; ++i) drip(i);
    }
    httplib::Client c("127.0.0.1", d.port());
    c.set_connection_timeout(3, 0);
    c.set_read_timeout(3, 0);
    const auto p0 = std::chrono::steady_clock::now();
    auto r = c.Get("/health");
    const double dt =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - p0).count();
    if (r && r->status == 200)
      ms.push_back(dt);
    else
      ++failed;
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  for (int fd : fds)
    if (fd >= 0) ::close(fd);
  EXPECT_EQ(failed, 0) << "probes without an answer during the attack";
  ASSERT_FALSE(ms.empty());
  std::sort(ms.begin(), ms.end());
  std::printf("slow-header attack, %d connections: %zu probes, p50 %.2f ms, max %.2f ms\n",
              kAttackers, ms.size(), ms[ms.size() / 2], ms.back());
  EXPECT_TRUE(d.alive());
  fs::remove_all(dir);
}

// A head that has not arrived whole within --head-timeout-s gets 408 and the connection closes,
// however steadily its bytes drip (before: each byte restarted the 5 s read timeout).
TEST(Hardening, AHeadDrippedTooSlowlyGets408) {
  const fs::path dir = make_temp_dir("hard-408");
  Daemon d(dir, {"--fake-runner", "--head-timeout-s", "1.5"});
  ASSERT_TRUE(d.start()) << d.log();
  const int fd = connect_loopback(d.port());
  ASSERT_GE(fd, 0);
  const std::string head =
      "GET /health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Pad: " + std::string(100, 'a') + "\r\n\r\n";
  std::string answer;
  char buf[1024];
  for (std::size_t k = 0; k + 2 < head.size() && answer.empty(); ++k) {
    if (::send(fd, head.data() + k, 1, MSG_NOSIGNAL) != 1) break;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 250) > 0) {
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) break;
      answer.assign(buf, static_cast<std::size_t>(n));
    }
  }  // at most 100+ bytes at 4 per second: about 30 s before the head would be sent whole
  ::close(fd);
  EXPECT_EQ(answer.rfind("HTTP/1.1 408", 0), 0u) << answer;
  fs::remove_all(dir);
}

TEST(Hardening, CrossSiteWritesAreRefused) {
  const fs::path dir = make_temp_dir("hard-csrf");
  Daemon d(dir, {"--fake-runner"});
  ASSERT_TRUE(d.start()) << d.log();
  auto c = d.client();
  // The issue's request: a foreign page's text/plain POST.
  auto r = c.Post("/api/v1/jobs", {{"Origin", "https://evil.example"}}, kSpec, "text/plain");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403) << r->body;
  // Without Origin (a form from an old browser, curl without -H), still not JSON: 415.
  r = c.Post("/api/v1/jobs", kSpec, "text/plain");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 415) << r->body;
  EXPECT_TRUE(is_problem(json::parse(r->body, nullptr, false), 415));
  r = c.Post("/api/v1/studies", "{}", "application/x-www-form-urlencoded");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 415);
  // A foreign Origin is refused whatever the type.
  r = c.Post("/api/v1/jobs", {{"Origin", "https://evil.example"}}, kSpec, "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403);
  r = c.Post("/api/v1/jobs/1/cancel", {{"Origin", "null"}}, "", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 403);
  EXPECT_EQ(d.get("/api/v1/jobs").second["jobs"].size(), 0u) << "a refused POST created a job";
  // The daemon's own origin (the dashboard) and JSON: accepted.
  const std::string own = "http://127.0.0.1:" + std::to_string(d.port());
  r = c.Post("/api/v1/jobs", {{"Origin", own}}, kSpec, "application/json; charset=utf-8");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202) << r->body;
  // DNS rebinding: a page of evil.example whose name now points at 127.0.0.1.
  auto g = c.Get("/api/v1/jobs", {{"Host", "evil.example:" + std::to_string(d.port())}});
  ASSERT_TRUE(g);
  EXPECT_EQ(g->status, 403);
  g = c.Get("/", {{"Host", "evil.example"}});
  ASSERT_TRUE(g);
  EXPECT_EQ(g->status, 403);
  g = c.Get("/api/v1/jobs", {{"Host", "localhost:" + std::to_string(d.port())}});
  ASSERT_TRUE(g);
  EXPECT_EQ(g->status, 200);
  EXPECT_EQ(d.stop(SIGINT), 0);
  fs::remove_all(dir);
}

TEST(Hardening, AllowedHostAndTokenLiftTheHostRule) {
  const fs::path dir = make_temp_dir("hard-host");
  {
    Daemon d(dir, {"--fake-runner", "--allowed-host", "colonsim.lan"}, "a.db");
    ASSERT_TRUE(d.start()) << d.log();
    auto g = d.client().Get("/api/v1/health", {{"Host", "Colonsim.lan:8080"}});
    ASSERT_TRUE(g);
    EXPECT_EQ(g->status, 200);
    g = d.client().Get("/api/v1/health", {{"Host", "other.lan"}});
    ASSERT_TRUE(g);
    EXPECT_EQ(g->status, 403);
    EXPECT_EQ(d.stop(SIGINT), 0);
  }
  {
    const std::string token = "test-token-0123456789abcdef";
    std::ofstream(dir / "token") << token << "\n";
    Daemon d(dir, {"--fake-runner", "--token-file", (dir / "token").string()}, "b.db");
    ASSERT_TRUE(d.start()) << d.log();
    auto g = d.client().Get(
        "/api/v1/jobs", {{"Host", "colonsim.example.org"}, {"Authorization", "Bearer " + token}});
    ASSERT_TRUE(g);
    EXPECT_EQ(g->status, 200);
    EXPECT_EQ(d.stop(SIGINT), 0);
  }
  fs::remove_all(dir);
}

// Issue: the access log wrote the decoded path raw; one request forged a log record.
TEST(Hardening, ARequestCannotForgeALogRecord) {
  const fs::path dir = make_temp_dir("hard-log");
  // Plain log: a newline in the path would start a line of the attacker's choosing.
  {
    Daemon d(dir, {"--fake-runner"}, "a.db");
    ASSERT_TRUE(d.start()) << d.log();
    d.client().Get("/x%0A2026-01-01%2000:00:00.000%20error%20forged-record");
    EXPECT_EQ(d.stop(SIGINT), 0);
    const std::string log = d.log();
    EXPECT_EQ(log.find("\n2026-01-01 00:00:00.000 error forged-record"), std::string::npos) << log;
    EXPECT_NE(log.find("forged-record"), std::string::npos) << "the request was not logged";
  }
  // --log-json: every line is one JSON record, whatever the request held.
  {
    const fs::path port_file = dir / "port", log = dir / "json.log";
    const pid_t pid = fork();
    if (pid == 0) {
      const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      dup2(fd, 1);
      dup2(fd, 2);
      std::vector<std::string> argv = {
          COLONSIM_BINARY, "--log-json",       "serve", "--fake-runner",        "--port", "0",
          "--port-file",   port_file.string(), "--db",  (dir / "b.db").string()};
      std::vector<char*> args;
      for (auto& a : argv) args.push_back(a.data());
      args.push_back(nullptr);
      execv(args[0], args.data());
      _exit(127);
    }
    int port = 0;
    for (int i = 0; i < 300 && port == 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      std::ifstream pf(port_file);
      if (!(pf >> port)) port = 0;
    }
    ASSERT_GT(port, 0);
    httplib::Client c("127.0.0.1", port);
    c.set_read_timeout(5, 0);
    c.Get("/x%22%7D%0A%7B%22level%22:%22error%22,%22msg%22:%22forged%5C");
    ::kill(pid, SIGINT);
    waitpid(pid, nullptr, 0);
    std::istringstream in(slurp(log));
    int lines = 0;
    bool seen = false;
    for (std::string line; std::getline(in, line);) {
      ++lines;
      const json j = json::parse(line, nullptr, false);
      ASSERT_TRUE(j.is_object()) << "not one JSON record: " << line;
      const std::string msg = j.value("msg", "");
      if (msg.rfind("http GET /x", 0) == 0 && msg.find("forged") != std::string::npos) seen = true;
      EXPECT_NE(j.value("msg", "").find("forged"), 0u);
    }
    EXPECT_GT(lines, 2);
    EXPECT_TRUE(seen) << "the request's path is not in the log";
  }
  fs::remove_all(dir);
}

// Issue: --host 127.evil.invalid passed the no-token rule (a string prefix).
TEST(Hardening, TheLoopbackRuleReadsTheAddress) {
  const fs::path dir = make_temp_dir("hard-loop");
  const fs::path log = dir / "log";
  const int rc = run_to_end({COLONSIM_BINARY, "serve", "--host", "127.evil.invalid", "--port", "0",
                             "--db", (dir / "jobs.db").string()},
                            log);
  EXPECT_EQ(rc, 2) << slurp(log);
  EXPECT_NE(slurp(log).find("--token-file"), std::string::npos) << slurp(log);
  fs::remove_all(dir);
}

// Issue: a second daemon opened through a symlink to the same database started and requeued the
// first one's running job.
TEST(Hardening, OneDaemonPerDatabaseFileWhateverItsName) {
  const fs::path dir = make_temp_dir("hard-lock");
  Daemon a(dir, {"--fake-runner"}, "jobs.db");
  ASSERT_TRUE(a.start()) << a.log();
  fs::create_directory(dir / "other");
  fs::create_symlink(dir / "jobs.db", dir / "other" / "link.db");
  Daemon b(dir / "other", {"--fake-runner"}, "link.db");
  EXPECT_FALSE(b.start()) << "a second daemon started on the same file";
  EXPECT_NE(b.log().find("in use"), std::string::npos) << b.log();
  EXPECT_TRUE(a.alive());
  fs::remove_all(dir);
}

// Issue: three daemon crashes failed an innocent job for good (attempts_exhausted). With
// --max-attempts 1, one crash was enough.
TEST(Hardening, ADaemonCrashDoesNotCostTheRunningJobAnAttempt) {
  const fs::path dir = make_temp_dir("hard-crash");
  Daemon d(dir, {"--fake-runner", "--max-attempts", "1"});
  ASSERT_TRUE(d.start()) << d.log();
  auto [st, j] =
      d.post("/api/v1/jobs",
             R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "end_time_s": 30})");
  ASSERT_EQ(st, 202) << j.dump();
  const std::string id = j["id"];
  ASSERT_TRUE(d.wait_state(id, "running"));
  d.kill_hard();
  ASSERT_TRUE(d.start()) << d.log();
  ASSERT_TRUE(d.wait_state(id, "running")) << d.get("/api/v1/jobs/" + id).second.dump();
  const json rec = d.get("/api/v1/jobs/" + id).second;
  EXPECT_EQ(rec["attempt"], 1);
  EXPECT_EQ(d.post("/api/v1/jobs/" + id + "/cancel", "").first, 202);
  EXPECT_EQ(d.wait_terminal(id)["state"], "cancelled");
  EXPECT_EQ(d.stop(SIGINT), 0);
  fs::remove_all(dir);
}
