#pragma once
// Test helper: a real `colonsim serve` process on 127.0.0.1 (free port, temp database), and an
// HTTP client for it. Every wait is bounded.
#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

namespace colonsim::testing {

namespace fs = std::filesystem;
using nlohmann::json;

inline fs::path make_temp_dir(const std::string& tag) {
  std::string tmpl = (fs::temp_directory_path() / ("colonsim-" + tag + "-XXXXXX")).string();
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  const char* d = mkdtemp(buf.data());
  return d ? fs::path(d) : fs::path();
}

class Daemon {
 public:
  /// Starts the daemon on `db` (a file in `dir`) with extra arguments. Does not wait.
  Daemon(fs::path dir, std::vector<std::string> extra, std::string db_name = "jobs.db")
      : dir_(std::move(dir)), extra_(std::move(extra)), db_((dir_ / db_name).string()) {}
  ~Daemon() { kill_hard(); }

  /// Starts and waits (≤ 30 s) until /health answers. False on failure.
  bool start() {
    port_file_ = dir_ / ("port-" + std::to_string(++starts_));
    fs::remove(port_file_);
    log_ = dir_ / ("daemon-" + std::to_string(starts_) + ".log");
    std::vector<std::string> args = {COLONSIM_BINARY,     "serve", "--port", "0", "--port-file",
                                     port_file_.string(), "--db",  db_};
    if (std::find(extra_.begin(), extra_.end(), "--host") == extra_.end()) {
      args.push_back("--host");
      args.push_back("127.0.0.1");
    }
    args.insert(args.end(), extra_.begin(), extra_.end());
    pid_ = fork();
    if (pid_ == 0) {
      const int fd = ::open(log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd >= 0) {
        dup2(fd, 1);
        dup2(fd, 2);
      }
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      _exit(127);
    }
    for (int i = 0; i < 300; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return false;
      }
      std::ifstream pf(port_file_);
      int p = 0;
      if (pf >> p && p > 0) {
        port_ = p;
        auto r = client().Get("/api/v1/health");
        if (r && r->status == 200) return true;
      }
    }
    return false;
  }

  /// SIGKILL, no cleanup: what a crash looks like.
  void kill_hard() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      waitpid(pid_, nullptr, 0);
      pid_ = -1;
    }
  }

  /// Sends `sig` and waits ≤ timeout_s for the exit; returns the exit status or -1.
  int stop(int sig = SIGINT, double timeout_s = 30.0) {
    if (pid_ <= 0) return -1;
    ::kill(pid_, sig);
    const auto t0 = std::chrono::steady_clock::now();
    while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() <
           timeout_s) {
      int status = 0;
      if (waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1;
  }

  [[nodiscard]] bool alive() const { return pid_ > 0 && ::kill(pid_, 0) == 0; }

  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_connection_timeout(5, 0);
    c.set_read_timeout(10, 0);
    c.set_write_timeout(10, 0);
    return c;
  }

  /// GET returning parsed JSON (null when the request failed) and the status.
  std::pair<int, json> get(const std::string& path) const {
    auto r = client().Get(path.c_str());
    if (!r) return {0, json()};
    return {r->status, json::parse(r->body, nullptr, false)};
  }
  std::pair<int, json> post(const std::string& path, const std::string& body,
                            const httplib::Headers& headers = {}) const {
    auto r = client().Post(path.c_str(), headers, body, "application/json");
    if (!r) return {0, json()};
    return {r->status, json::parse(r->body, nullptr, false)};
  }

  /// Sends `request` (raw HTTP/1.1 text, e.g. a POST with no Content-Length, which no
  /// httplib::Client sends) and reads until the daemon closes (≤ 15 s per read, 60 s in all).
  /// Returns the status (0 on failure) and the whole response text.
  [[nodiscard]] std::pair<int, std::string> raw(const std::string& request) const {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) return {0, ""};
    timeval tv{15, 0};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(port_));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    std::string out;
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0 &&
        ::send(fd, request.data(), request.size(), 0) == static_cast<ssize_t>(request.size())) {
      char buf[4096];
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
      for (ssize_t n;
           std::chrono::steady_clock::now() < deadline && (n = ::recv(fd, buf, sizeof buf, 0)) > 0;)
        out.append(buf, n);
    }
    ::close(fd);
    int status = 0;
    if (out.rfind("HTTP/1.1 ", 0) == 0) status = std::atoi(out.c_str() + 9);
    return {status, out};
  }

  /// Sends `head` (request line and headers, ending in an empty line), then `body_bytes` of
  /// chunked body in 1 MiB chunks from another thread, while reading the answer until the daemon
  /// closes (≤ 15 s per read and write, 60 s of reading in all). Returns the status (0 on failure),
  /// the response text and the body bytes sent before the daemon stopped taking them (or all of
  /// them).
  struct Upload {
    int status = 0;
    std::string response;
    std::size_t body_sent = 0;
  };
  [[nodiscard]] Upload upload_chunked(const std::string& head, std::size_t body_bytes) const {
    Upload out;
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) return out;
    timeval tv{15, 0};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<uint16_t>(port_));
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
      ::close(fd);
      return out;
    }
    auto send_all = [fd](const std::string& s) {
      for (std::size_t off = 0; off < s.size();) {
        const ssize_t n = ::send(fd, s.data() + off, s.size() - off, MSG_NOSIGNAL);
        if (n <= 0) return false;
        off += static_cast<std::size_t>(n);
      }
      return true;
    };
    std::thread writer([&] {
      if (!send_all(head)) return;
      const std::size_t kChunk = 1u << 20;
      const std::string chunk(kChunk, ' ');
      char size_line[32];
      while (out.body_sent < body_bytes) {
        const std::size_t n = std::min(kChunk, body_bytes - out.body_sent);
        std::snprintf(size_line, sizeof size_line, "%zx\r\n", n);
        if (!send_all(size_line + chunk.substr(0, n) + "\r\n")) return;
        out.body_sent += n;
      }
      send_all("0\r\n\r\n");
    });
    char buf[4096];
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    for (ssize_t n;
         std::chrono::steady_clock::now() < deadline && (n = ::recv(fd, buf, sizeof buf, 0)) > 0;)
      out.response.append(buf, n);
    ::shutdown(fd, SHUT_RDWR);  // ends a writer still blocked in send
    writer.join();
    ::close(fd);
    if (out.response.rfind("HTTP/1.1 ", 0) == 0) out.status = std::atoi(out.response.c_str() + 9);
    return out;
  }

  /// Polls the job until it is in a terminal state (≤ timeout_s). Returns the job resource.
  json wait_terminal(const std::string& id, double timeout_s = 60.0) const {
    const auto t0 = std::chrono::steady_clock::now();
    json last;
    while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() <
           timeout_s) {
      auto [st, j] = get("/api/v1/jobs/" + id);
      if (st == 200) {
        last = j;
        const std::string s = j.value("state", "");
        if (s == "succeeded" || s == "failed" || s == "cancelled") return j;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return last;
  }

  /// Polls until the job's state is `state` (≤ timeout_s).
  bool wait_state(const std::string& id, const std::string& state, double timeout_s = 30.0) const {
    const auto t0 = std::chrono::steady_clock::now();
    while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() <
           timeout_s) {
      auto [st, j] = get("/api/v1/jobs/" + id);
      if (st == 200 && j.value("state", "") == state) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return false;
  }

  [[nodiscard]] std::string log() const {
    std::ifstream in(log_);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  [[nodiscard]] const std::string& db() const { return db_; }
  [[nodiscard]] int port() const { return port_; }

 private:
  fs::path dir_;
  std::vector<std::string> extra_;
  std::string db_;
  fs::path port_file_, log_;
  int starts_ = 0;
  pid_t pid_ = -1;
  int port_ = 0;
};

/// True when `body` is a problem+json document with `status`.
inline bool is_problem(const json& body, int status) {
  return body.is_object() && body.value("status", 0) == status && body.contains("title") &&
         body.contains("detail") && body.contains("type");
}

inline bool has_pointer(const json& problem, const std::string& pointer) {
  if (!problem.contains("errors")) return false;
  for (const auto& e : problem["errors"])
    if (e.value("pointer", "?") == pointer) return true;
  return false;
}

}  // namespace colonsim::testing
