// HTTP layer. This TU includes httplib.h: never include Eigen/Ceres (or colonsim/mesh.hpp) here.
#include "api.hpp"

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <regex>
#include <string_view>
#include <thread>
#include <unordered_map>

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <arpa/inet.h>
#include <netinet/in.h>

#include <httplib.h>
#include <nlohmann/json.hpp>
#include <sqlite3.h>
#include <spdlog/spdlog.h>

#include "colonsim/jobs/calibration_io.hpp"
#include "colonsim/jobs/calibration_jobs.hpp"
#include "colonsim/jobs/run_files.hpp"
#include "colonsim/jobs/spec.hpp"
#include "colonsim/jobs/study.hpp"
#include "colonsim/jobs/study_overview.hpp"
#include "colonsim/jobs/vtk_export.hpp"
#include "colonsim/openapi.hpp"
#include "colonsim/version.hpp"
#include "guard.hpp"

namespace colonsim::server {

using jobs::JobId;
using jobs::JobState;
using nlohmann::json;

namespace {

using Clock = std::chrono::steady_clock;
constexpr const char* kProblem = "application/problem+json";
constexpr const char* kJson = "application/json";

thread_local Clock::time_point t_request_start{};

const char* status_title(int status) {
  switch (status) {
    case 400:
      return "Bad Request";
    case 401:
      return "Unauthorized";
    case 403:
      return "Forbidden";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 409:
      return "Conflict";
    case 411:
      return "Length Required";
    case 413:
      return "Payload Too Large";
    case 414:
      return "URI Too Long";
    case 415:
      return "Unsupported Media Type";
    case 422:
      return "Unprocessable Content";
    case 429:
      return "Too Many Requests";
    case 500:
      return "Internal Server Error";
    case 503:
      return "Service Unavailable";
    default:
      return status < 500 ? "Client Error" : "Server Error";
  }
}

/// `extra`: further members (RFC 9457 §3.2 extensions), e.g. {"existing": "/api/v1/jobs/12"}.
void problem(httplib::Response& res, int status, const std::string& detail,
             const std::vector<jobs::FieldError>& errors = {}, const std::string& type = "",
             const json& extra = json::object()) {
  json p = {{"type", type.empty() ? "about:blank" : "https://colonsim.invalid/problems/" + type},
            {"title", status_title(status)},
            {"status", status},
            {"detail", detail}};
  for (const auto& [k, v] : extra.items()) p[k] = v;
  if (!errors.empty()) {
    // The first kMaxErrors only: 600 000 unknown keys in a 7 MB body gave a 29 MB answer.
    constexpr std::size_t kMaxErrors = 100;
    json e = json::array();
    for (std::size_t i = 0; i < std::min(errors.size(), kMaxErrors); ++i)
      e.push_back({{"pointer", errors[i].pointer}, {"message", errors[i].message}});
    p["errors"] = e;
    if (errors.size() > kMaxErrors) p["errors_total"] = errors.size();
  }
  res.status = status;
  res.set_content(p.dump(-1, ' ', false, json::error_handler_t::replace), kProblem);
}

/// errors[].pointer is "/" + name: a pointer into the query parameters taken as one object,
/// so clients read every 400 the same way (interfaces.md); errors[].parameter names it too.
void param_problem(httplib::Response& res, const std::string& name, const std::string& message) {
  json p = {{"type", "https://colonsim.invalid/problems/invalid-parameter"},
            {"title", status_title(400)},
            {"status", 400},
            {"detail", "invalid query parameter " + name},
            {"errors",
             json::array({{{"pointer", "/" + name}, {"parameter", name}, {"message", message}}})}};
  res.status = 400;
  res.set_content(p.dump(-1, ' ', false, json::error_handler_t::replace), kProblem);
}

void send_json(httplib::Response& res, const json& body, int status = 200) {
  res.status = status;
  res.set_content(body.dump(-1, ' ', false, json::error_handler_t::replace), kJson);
}

json time_or_null(double t) {
  return t > 0 ? json(jobs::format_time(t)) : json(nullptr);
}

/// What became of a cancel request: null when none was made; "pending" while the job still
/// runs; "cancelled"; "too_late" when the run ended (succeeded or failed) before its worker saw
/// the request, so a 202 cancel can be told from a cancel that took effect.
json cancel_outcome(const jobs::JobRecord& r) {
  if (r.state == JobState::cancelled) return "cancelled";
  if (!r.cancel_requested) return nullptr;
  if (r.state == JobState::succeeded || r.state == JobState::failed) return "too_late";
  return "pending";
}

json job_resource(const jobs::JobRecord& r) {
  json j = {{"id", std::to_string(r.id)},
            {"kind", r.kind},
            {"state", jobs::to_string(r.state)},
            {"spec", r.spec},
            {"progress",
             {{"fraction", r.progress.fraction},
              {"sim_time_s", r.progress.sim_time_s},
              {"step", r.progress.step},
              {"eta_s", r.progress.eta_s}}},
            {"priority", r.priority},
            {"attempt", r.attempt},
            {"max_attempts", r.max_attempts},
            {"cancel_requested", r.cancel_requested},
            {"cancel_outcome", cancel_outcome(r)},
            {"created_at", time_or_null(r.created_at)},
            {"started_at", time_or_null(r.started_at)},
            {"finished_at", time_or_null(r.finished_at)},
            {"updated_at", time_or_null(r.updated_at)},
            {"study_id", r.study_id ? json(std::to_string(*r.study_id)) : json(nullptr)},
            {"links",
             {{"self", "/api/v1/jobs/" + std::to_string(r.id)},
              {"events", "/api/v1/jobs/" + std::to_string(r.id) + "/events"},
              {"result", "/api/v1/jobs/" + std::to_string(r.id) + "/result"}}}};
  if (r.state == JobState::failed || r.state == JobState::cancelled)
    j["error"] = {{"code", r.error_code}, {"message", r.error_message}};
  return j;
}

std::optional<JobId> parse_id(const std::string& s) {
  if (s.empty() || s.size() > 18) return std::nullopt;
  JobId v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + (c - '0');
  }
  return v;
}

/// A decimal number as a query parameter: optional sign, digits with an optional fraction,
/// optional exponent. No white space, hex, inf or nan, which strtod would also take.
std::optional<double> parse_decimal(const std::string& s) {
  static const std::regex decimal_re(R"([+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?)");
  if (s.size() > 64 || !std::regex_match(s, decimal_re)) return std::nullopt;
  const double v = std::strtod(s.c_str(), nullptr);
  if (!std::isfinite(v)) return std::nullopt;
  return v;
}

/// The value of a Content-Length header without its surrounding white space, when it is one
/// decimal number of at most 18 digits.
bool valid_content_length(std::string v) {
  const auto b = v.find_first_not_of(" \t");
  const auto e = v.find_last_not_of(" \t");
  v = b == std::string::npos ? std::string() : v.substr(b, e - b + 1);
  return !v.empty() && v.size() <= 18 && v.find_first_not_of("0123456789") == std::string::npos;
}

/// Methods that httplib routes; it answers any other (TRACE, CONNECT, ...) with a bare 400.
bool routed_method(const std::string& m) {
  return m == "GET" || m == "HEAD" || m == "POST" || m == "PUT" || m == "DELETE" ||
         m == "OPTIONS" || m == "PATCH";
}

bool valid_idempotency_key(const std::string& k) {
  if (k.empty() || k.size() > 200) return false;
  for (unsigned char c : k)
    if (c < 0x21 || c > 0x7e) return false;
  return true;
}

/// The credentials of an Authorization header `Bearer <token>`; the scheme is case-insensitive
/// (RFC 9110 §11.1), one or more spaces follow it. nullopt for another scheme.
std::optional<std::string> bearer_token(const std::string& auth) {
  constexpr std::string_view kScheme = "bearer";
  if (auth.size() <= kScheme.size() || auth[kScheme.size()] != ' ') return std::nullopt;
  for (std::size_t i = 0; i < kScheme.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(auth[i])) != kScheme[i]) return std::nullopt;
  const auto start = auth.find_first_not_of(' ', kScheme.size());
  return start == std::string::npos ? std::string() : auth.substr(start);
}

bool constant_time_equal(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= a[i] ^ b[i % (b.empty() ? 1 : b.size())];
  return diff == 0 && !b.empty();
}

/// `v` with each number written one way, for request digests: RFC 8259 reads 30, 30.0 and 3e1 as
/// the same number. Integral values within ±2^53 become integers; other numbers stay doubles.
json canonical_numbers(const json& v) {
  if (v.is_object()) {
    json out = json::object();
    for (const auto& [k, x] : v.items()) out[k] = canonical_numbers(x);
    return out;
  }
  if (v.is_array()) {
    json out = json::array();
    for (const auto& x : v) out.push_back(canonical_numbers(x));
    return out;
  }
  if (!v.is_number()) return v;
  constexpr double kExact = 9007199254740992.0;  // 2^53
  const auto d = v.get<double>();
  if (std::abs(d) <= kExact && d == std::trunc(d)) return json(static_cast<std::int64_t>(d));
  return json(d);
}

/// Digest of a request body for Idempotency-Key checks; equal for equal JSON values.
std::string request_digest(const json& body) {
  return jobs::json_digest(canonical_numbers(body));
}

/// Bodies of GET /jobs/{id}, each valid while Store::generation() equals the value read before
/// the store read it came from: a hit is byte-for-byte what a fresh read would give.
class JobBodyCache {
 public:
  using Body = std::shared_ptr<const std::string>;
  Body find(JobId id, std::uint64_t generation) {
    std::lock_guard lock(mu_);
    const auto it = map_.find(id);
    if (it == map_.end() || it->second.generation != generation) return nullptr;
    return it->second.body;
  }
  void put(JobId id, std::uint64_t generation, Body body) {
    std::lock_guard lock(mu_);
    if (map_.size() >= kMaxEntries && !map_.contains(id)) map_.clear();
    auto& e = map_[id];
    if (e.body && e.generation > generation) return;  // keep the newer one
    e = {generation, std::move(body)};
  }

 private:
  static constexpr std::size_t kMaxEntries = 1024;
  struct Entry {
    std::uint64_t generation = 0;
    Body body;
  };
  std::mutex mu_;
  std::unordered_map<JobId, Entry> map_;
};

/// httplib's server with its accept loop kept and its connection handling replaced: each
/// accepted socket goes to the connection gate (guard.hpp), which hands it to the thread pool only
/// once a whole request head has arrived; the pool thread serves that one request
/// (process_request) and gives a kept connection back to the gate. A slow client thus holds a
/// file descriptor in the gate, never a pool thread.
class GuardedServer : public httplib::Server {
 public:
  std::function<void(socket_t)> on_accept;
  bool serve_request(httplib::Stream& strm, bool close_connection, bool& connection_closed) {
    return process_request(strm, close_connection, connection_closed, nullptr);
  }

 private:
  bool process_and_close_socket(socket_t sock) override {
    on_accept(sock);
    return true;
  }
};

/// Runs httplib's per-connection task at once on the accept thread: it only hands the socket to
/// the gate (GuardedServer::process_and_close_socket).
class InlineQueue final : public httplib::TaskQueue {
 public:
  void enqueue(std::function<void()> fn) override { fn(); }
  void shutdown() override {}
};

/// A connection's socket as httplib reads it: the bytes the gate read first, then the socket,
/// each read and write bounded by its timeout.
class ConnStream final : public httplib::Stream {
 public:
  ConnStream(guard::Conn& c, int read_timeout_s, int write_timeout_s)
      : c_(c), read_ms_(read_timeout_s * 1000), write_ms_(write_timeout_s * 1000) {}
  [[nodiscard]] bool is_readable() const override {
    return c_.pos < c_.buf.size() || wait(POLLIN, read_ms_);
  }
  [[nodiscard]] bool is_writable() const override { return wait(POLLOUT, write_ms_); }
  ssize_t read(char* ptr, size_t size) override {
    if (c_.pos >= c_.buf.size()) {
      c_.buf.clear();
      c_.pos = 0;
      if (!wait(POLLIN, read_ms_)) return -1;
      if (size >= kChunk) return ::recv(c_.fd, ptr, size, 0);
      char tmp[kChunk];
      const ssize_t n = ::recv(c_.fd, tmp, sizeof tmp, 0);
      if (n <= 0) return n;
      c_.buf.assign(tmp, static_cast<std::size_t>(n));
    }
    const std::size_t n = std::min(size, c_.buf.size() - c_.pos);
    std::memcpy(ptr, c_.buf.data() + c_.pos, n);
    c_.pos += n;
    return static_cast<ssize_t>(n);
  }
  ssize_t write(const char* ptr, size_t size) override {
    if (!wait(POLLOUT, write_ms_)) return -1;
    return ::send(c_.fd, ptr, size, MSG_NOSIGNAL);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    name(::getpeername, ip, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    name(::getsockname, ip, port);
  }
  [[nodiscard]] socket_t socket() const override { return c_.fd; }

 private:
  static constexpr std::size_t kChunk = 4096;
  [[nodiscard]] bool wait(short events, int ms) const {
    pollfd p{c_.fd, events, 0};
    int rc = 0;
    do {
      rc = ::poll(&p, 1, ms);
    } while (rc < 0 && errno == EINTR);
    return rc > 0 && (p.revents & (events | POLLHUP | POLLERR)) != 0;
  }
  template <class F>
  void name(F f, std::string& ip, int& port) const {
    sockaddr_storage ss{};
    socklen_t len = sizeof ss;
    ip.clear();
    port = 0;
    if (f(c_.fd, reinterpret_cast<sockaddr*>(&ss), &len) != 0) return;
    char buf[INET6_ADDRSTRLEN] = "";
    if (ss.ss_family == AF_INET) {
      const auto* a = reinterpret_cast<const sockaddr_in*>(&ss);
      inet_ntop(AF_INET, &a->sin_addr, buf, sizeof buf);
      port = ntohs(a->sin_port);
    } else if (ss.ss_family == AF_INET6) {
      const auto* a = reinterpret_cast<const sockaddr_in6*>(&ss);
      inet_ntop(AF_INET6, &a->sin6_addr, buf, sizeof buf);
      port = ntohs(a->sin6_port);
    }
    ip = buf;
  }
  guard::Conn& c_;
  int read_ms_, write_ms_;
};

/// Bodies of list pages (GET /jobs, /calibrations) by request target, each valid while
/// Store::generation() is at least the value read before the store read it came from, as for
/// JobBodyCache. Concurrent requests for the same page and generation wait for the one that
/// computes it, so that a write (a progress update invalidates every page) costs one store read
/// per page, not one per client.
class PageCache {
 public:
  using Body = std::shared_ptr<const std::string>;
  template <class Make>
  Body get(const std::string& key, std::uint64_t generation, Make make) {
    std::shared_future<Body> f;
    std::promise<Body> p;
    bool mine = false;
    {
      std::lock_guard lock(mu_);
      const auto it = map_.find(key);
      if (it != map_.end() && it->second.generation >= generation) {
        f = it->second.body;
      } else {
        if (map_.size() >= kMaxEntries) map_.clear();
        f = p.get_future().share();
        map_[key] = {generation, f};
        mine = true;
      }
    }
    if (mine) {
      try {
        p.set_value(make());
      } catch (...) {
        p.set_exception(std::current_exception());
        std::lock_guard lock(mu_);
        const auto it = map_.find(key);
        if (it != map_.end() && it->second.generation == generation) map_.erase(it);
      }
    }
    return f.get();
  }

 private:
  static constexpr std::size_t kMaxEntries = 256;
  struct Entry {
    std::uint64_t generation = 0;
    std::shared_future<Body> body;
  };
  std::mutex mu_;
  std::unordered_map<std::string, Entry> map_;
};

}  // namespace

struct ApiServer::Impl {
  ApiConfig cfg;
  jobs::Store& store;
  jobs::Executor& executor;
  GuardedServer http;
  std::unique_ptr<httplib::ThreadPool> pool;
  std::unique_ptr<guard::ConnectionGate> gate;
  std::atomic<bool> shutting_down{false};
  std::atomic<bool> serving_stopped{false};
  std::atomic<int> sse_open{0};
  socket_t listen_fd = INVALID_SOCKET;
  const Clock::time_point started = Clock::now();
  JobBodyCache job_cache;
  PageCache page_cache;
  /// A simulation job's "warnings" and "resolved", by id: derived from its stored spec, which
  /// never changes, and kept once the spec parsed (a calibration:<id> it names has then
  /// succeeded, and a succeeded calibration's result never changes).
  std::mutex derived_mu;
  std::unordered_map<JobId, std::shared_ptr<const std::pair<json, json>>> derived;

  /// Methods served per route pattern: a known path asked with another method gets 405 + Allow.
  struct Route {
    std::string pattern;
    std::regex re;
    bool get = false, post = false;
    std::function<void(Impl*, const httplib::Request&, httplib::Response&)> post_fn;
    std::vector<std::string> get_params;  ///< query parameters of its GET; POST takes none
  };
  std::vector<Route> routes;

  Route& note_route(const std::string& pattern, bool get, bool post) {
    auto it = std::find_if(routes.begin(), routes.end(),
                           [&](const Route& r) { return r.pattern == pattern; });
    if (it == routes.end())
      it = routes.insert(routes.end(), Route{pattern, std::regex(pattern), false, false, {}, {}});
    it->get = it->get || get;
    it->post = it->post || post;
    return *it;
  }

  /// A query parameter that the route of `req` does not take (the first by name), and that
  /// route's parameters; nullopt when every parameter is known, or when no route serves the
  /// path and method (404 and 405 are answered later). A typo (`?pagesize=5`, `frames?t=0.1`)
  /// would otherwise be ignored silently, as a typo in a body is not.
  std::optional<std::pair<std::string, std::string>> unknown_param(
      const httplib::Request& req) const {
    if (req.params.empty()) return std::nullopt;
    for (const auto& r : routes) {
      if (!std::regex_match(req.path, r.re)) continue;
      const bool get = req.method == "GET" || req.method == "HEAD";
      if (!(get ? r.get : req.method == "POST" && r.post)) return std::nullopt;
      const std::vector<std::string> none;
      const auto& known = get ? r.get_params : none;
      for (const auto& param : req.params) {
        const std::string& name = param.first;
        if (std::find(known.begin(), known.end(), name) != known.end()) continue;
        std::string takes;
        for (const auto& k : known) takes += (takes.empty() ? "" : ", ") + k;
        return std::make_pair(name, takes);
      }
      return std::nullopt;
    }
    return std::nullopt;
  }

  /// A POST route serves `path`.
  bool post_route(const std::string& path) const {
    return std::any_of(routes.begin(), routes.end(),
                       [&](const Route& r) { return r.post && std::regex_match(path, r.re); });
  }

  /// The Allow header value for `path`; "" when no route matches it.
  std::string allowed_methods(const std::string& path) const {
    for (const auto& r : routes) {
      if (!std::regex_match(path, r.re)) continue;
      // httplib answers HEAD with the GET handler.
      return std::string(r.get ? "GET, HEAD" : "") + (r.get && r.post ? ", " : "") +
             (r.post ? "POST" : "");
    }
    return "";
  }

  /// With a token configured, everything under /api/ and the root /metrics needs it, except
  /// the liveness probes (/health, /api/v1/health), CORS preflights, and both metrics paths
  /// under --metrics-without-token. The dashboard's static files at / are public.
  bool needs_token(const httplib::Request& req) const {
    if (cfg.token.empty() || req.method == "OPTIONS") return false;
    const bool metrics = req.path == "/metrics" || req.path == "/api/v1/metrics";
    if (metrics) return !cfg.metrics_without_token;
    return req.path.rfind("/api/", 0) == 0 && req.path != "/api/v1/health";
  }

  /// The Host rule (no token: a loopback name or --allowed-host; DNS rebinding) and the Origin
  /// rule (only the daemon's own origin or --cors-origin; cross-site requests); true after a 403.
  bool refused_by_host_or_origin(const httplib::Request& req, httplib::Response& res) const {
    const std::string host = req.get_header_value("Host");
    if (cfg.token.empty() && !guard::host_allowed(host, cfg.allowed_hosts)) {
      problem(res, 403,
              "the Host header '" + host +
                  "' is not a loopback address or an --allowed-host of this daemon",
              {{"/Host", "must name 127.0.0.1, ::1, localhost or an --allowed-host"}},
              "host-not-allowed");
      return true;
    }
    if (req.has_header("Origin") &&
        !guard::origin_allowed(req.get_header_value("Origin"), host, cfg.cors_origin)) {
      problem(res, 403,
              "requests from origin '" + req.get_header_value("Origin") +
                  "' are refused: only the daemon's own origin" +
                  (cfg.cors_origin.empty() ? "" : " and " + cfg.cors_origin) + " may call it",
              {{"/Origin", "must be the daemon's own origin or its --cors-origin"}},
              "origin-not-allowed");
      return true;
    }
    return false;
  }

  /// A POST's body is JSON by its Content-Type, or the POST has no body and no Content-Type
  /// (`curl -X POST .../cancel`). A form or text/plain body, which any web page may send
  /// cross-site without a preflight, is not.
  static bool json_body_or_none(const httplib::Request& req) {
    if (req.has_header("Content-Type"))
      return guard::is_json_content_type(req.get_header_value("Content-Type"));
    const std::string len = req.get_header_value("Content-Length");
    return !req.has_header("Transfer-Encoding") &&
           len.find_first_not_of("0 \t") == std::string::npos;
  }

  /// A request that may carry a body but has neither Content-Length nor Transfer-Encoding, such
  /// as `curl -X POST URL`. Its body is empty (RFC 9112 §6.3, rule 7); httplib 0.11.4 would read
  /// it until the read timeout and answer 400.
  static bool has_no_body(const httplib::Request& req) {
    const std::string& m = req.method;
    return (m == "POST" || m == "PUT" || m == "PATCH" || m == "DELETE") &&
           !req.has_header("Content-Length") && !req.has_header("Transfer-Encoding");
  }

  /// Sends the response set in `res` as it is, then closes the connection: for answers given
  /// before the request's body was read (pre-routing). The chunked provider writes the whole
  /// body and then fails, which is how httplib 0.11.4 can be told to close.
  static void close_after(httplib::Response& res, bool write_body = true) {
    auto body = std::make_shared<const std::string>(std::move(res.body));
    res.body.clear();
    const std::string type = res.get_header_value("Content-Type");
    res.headers.erase("Content-Type");
    res.set_header("Connection", "close");
    auto provider = [body, write_body](std::size_t, httplib::DataSink& sink) {
      if (write_body) {
        sink.write(body->data(), body->size());
        sink.done();
      }
      return false;  // ends the connection
    };
    res.set_chunked_content_provider(type, provider);
  }

  /// A GET or HEAD that carries a body (Content-Length > 0 or Transfer-Encoding): 400, the body
  /// unread and the connection closed (pointer: the header, as for a bad Content-Length).
  static void body_not_allowed(const httplib::Request& req, httplib::Response& res,
                               const std::string& header) {
    const std::string method = req.method;
    problem(res, 400, "a " + method + " request has no body; the body was not read",
            {{header, "must be absent on " + method + " (Content-Length: 0 is fine)"}},
            "body-not-allowed");
    // httplib 0.11.4 writes no body for a HEAD, so close_after's provider would never run and
    // the connection would stay open: the request is answered as a GET whose provider writes
    // nothing (the client gets the headers alone, as for a HEAD) and then ends the connection.
    // `req` is the server's own non-const Request (httplib::Server::process_request).
    const bool head = method == "HEAD";
    if (head) const_cast<httplib::Request&>(req).method = "GET";  // NOLINT
    close_after(res, !head);
  }

  /// Routes a body-less request without reading a body: a POST route runs with an empty body;
  /// anything else gets 404, which the error handler turns into 405 + Allow on a known path.
  void serve_bodyless(const httplib::Request& req, httplib::Response& res) {
    if (req.method == "POST") {
      httplib::Request q = req;  // the handlers read the path's captures from q.matches
      for (const auto& r : routes) {
        if (!r.post_fn || !std::regex_match(q.path, q.matches, r.re)) continue;
        r.post_fn(this, q, res);
        return;
      }
    }
    res.status = 404;
  }

  /// One request of `c` (its head has arrived), then the connection goes back to the gate to
  /// wait for the next one, or is closed.
  void serve_connection(std::unique_ptr<guard::Conn> c) {
    ConnStream strm(*c, cfg.io_timeout_s, cfg.io_timeout_s);
    ++c->requests;
    const bool last = serving_stopped || c->requests >= std::max(1, cfg.keep_alive_max_requests);
    bool closed = false;
    const bool ok = http.serve_request(strm, last, closed);
    if (ok && !closed && !last && !serving_stopped) gate->again(std::move(c));
  }

  // Metrics: requests by status, latency histogram.
  std::mutex metrics_mu;
  std::map<int, long long> requests_by_status;
  static constexpr double kLatencyBounds[] = {0.001, 0.0025, 0.005, 0.01, 0.025,
                                              0.05,  0.1,    0.5,   1,    5};
  long long latency_counts[std::size(kLatencyBounds) + 1] = {};
  double latency_sum = 0.0;

  Impl(ApiConfig c, jobs::Store& s, jobs::Executor& e) : cfg(std::move(c)), store(s), executor(e) {
    setup();
  }

  void setup() {
    const int n_threads = std::max(2, cfg.http_threads);
    pool = std::make_unique<httplib::ThreadPool>(n_threads);
    guard::GateOptions gate_options;
    gate_options.head_timeout_s = cfg.head_timeout_s;
    gate_options.keep_alive_s = cfg.keep_alive_s;
    gate_options.per_address_max = cfg.per_address_max;
    gate = std::make_unique<guard::ConnectionGate>(
        gate_options, [this](std::unique_ptr<guard::Conn> c) {
          auto shared = std::make_shared<std::unique_ptr<guard::Conn>>(std::move(c));
          pool->enqueue([this, shared] { serve_connection(std::move(*shared)); });
        });
    http.on_accept = [this](socket_t sock) { gate->add(sock); };
    http.new_task_queue = [] { return new InlineQueue; };
    http.set_payload_max_length(cfg.payload_max_bytes);
    http.set_tcp_nodelay(true);  // headers and body go out in separate writes: no Nagle delay
    // SO_REUSEADDR only (httplib's default adds SO_REUSEPORT, which would let a second daemon
    // share the port); remember the socket to raise its listen backlog after bind.
    http.set_socket_options([this](socket_t sock) {
      int yes = 1;
      setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, reinterpret_cast<const char*>(&yes), sizeof yes);
      listen_fd = sock;
    });
    http.set_read_timeout(cfg.io_timeout_s, 0);
    http.set_write_timeout(cfg.io_timeout_s, 0);
    http.set_keep_alive_timeout(cfg.keep_alive_s);
    http.set_keep_alive_max_count(
        static_cast<std::size_t>(std::max(1, cfg.keep_alive_max_requests)));

    http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      t_request_start = Clock::now();
      if (!cfg.cors_origin.empty()) {
        res.set_header("Access-Control-Allow-Origin", cfg.cors_origin);
        res.set_header("Vary", "Origin");
      }
      // httplib 0.11.4 does not read the body of a GET or HEAD: it would be parsed as the next
      // request on the connection. Refused unread, and the connection closed.
      const bool bodiless_method = req.method == "GET" || req.method == "HEAD";
      if (bodiless_method && req.has_header("Transfer-Encoding")) {
        body_not_allowed(req, res, "/Transfer-Encoding");
        return httplib::Server::HandlerResponse::Handled;
      }
      // httplib 0.11.4 reads chunked bodies without payload_max_length: refuse them unread,
      // and close, or the unread chunks would be parsed as further requests.
      if (req.has_header("Transfer-Encoding")) {
        problem(res, 411, "a request body needs Content-Length (Transfer-Encoding is not accepted)",
                {}, "length-required");
        close_after(res);
        return httplib::Server::HandlerResponse::Handled;
      }
      // One Content-Length, a decimal number (RFC 9112 §6.3): httplib 0.11.4 would read "abc"
      // as 0 and parse the body as the next request, wait for "-5" as for 2^64 bytes, and take
      // the first of two different values. Refused unread, and the connection closed.
      if (req.has_header("Content-Length")) {
        const std::string first = req.get_header_value("Content-Length");
        bool ok = valid_content_length(first);
        for (std::size_t i = 1; ok && i < req.get_header_value_count("Content-Length"); ++i)
          ok = req.get_header_value("Content-Length", i) == first;
        if (!ok) {
          problem(res, 400, "the Content-Length header is invalid",
                  {{"/Content-Length", "must be given once, as a decimal number of bytes"}},
                  "bad-content-length");
          close_after(res);
          return httplib::Server::HandlerResponse::Handled;
        }
        if (bodiless_method && first.find_first_not_of("0 \t") != std::string::npos) {
          body_not_allowed(req, res, "/Content-Length");
          return httplib::Server::HandlerResponse::Handled;
        }
      }
      if (refused_by_host_or_origin(req, res)) return httplib::Server::HandlerResponse::Handled;
      if (needs_token(req)) {
        const auto token = bearer_token(req.get_header_value("Authorization"));
        if (!token || !constant_time_equal(*token, cfg.token)) {
          res.set_header("WWW-Authenticate", "Bearer realm=\"colonsim\"");
          problem(res, 401, "a bearer token is required (Authorization: Bearer <token>)");
          return httplib::Server::HandlerResponse::Handled;
        }
      }
      // A query parameter given twice would silently take its first value (?state=queued&
      // state=running listed the queued jobs only), as a key given twice in a body would.
      if (req.path.rfind("/api/", 0) == 0) {
        for (auto it = req.params.begin(); it != req.params.end();
             it = req.params.upper_bound(it->first)) {
          if (req.get_param_value_count(it->first) > 1) {
            param_problem(res, it->first, "is given more than once; give it once");
            return httplib::Server::HandlerResponse::Handled;
          }
        }
      }
      if (const auto unknown = unknown_param(req)) {
        const auto& [name, takes] = *unknown;
        param_problem(res, name,
                      "is not a query parameter of " + req.method + " " + req.path +
                          (takes.empty() ? " (it takes none)" : " (it takes " + takes + ")"));
        return httplib::Server::HandlerResponse::Handled;
      }
      if (req.method == "POST" && post_route(req.path) && !json_body_or_none(req)) {
        problem(res, 415, "a POST body must be JSON: send Content-Type: application/json", {},
                "unsupported-media-type");
        close_after(res);  // the body stays unread
        return httplib::Server::HandlerResponse::Handled;
      }
      if (has_no_body(req)) {
        serve_bodyless(req, res);
        return httplib::Server::HandlerResponse::Handled;
      }
      return httplib::Server::HandlerResponse::Unhandled;
    });

    http.set_error_handler([this](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty() || res.content_provider_) return;
      std::string detail;
      switch (res.status) {
        case 404:
          if (const std::string allow = allowed_methods(req.path); !allow.empty()) {
            res.set_header("Allow", allow);
            return problem(res, 405,
                           req.method + " is not allowed on " + req.path + " (" + allow + ")");
          }
          detail = "no resource at " + req.path;
          break;
        case 413:
          detail = "the request body exceeds the limit";
          break;
        case 400:
          // httplib answers a method it does not route (TRACE, CONNECT, or one it does not
          // know) with 400 before any handler: on a known path it is a 405 as for PUT.
          if (!routed_method(req.method)) {
            if (const std::string allow = allowed_methods(req.path); !allow.empty()) {
              res.set_header("Allow", allow);
              return problem(res, 405,
                             req.method + " is not allowed on " + req.path + " (" + allow + ")");
            }
            detail = "the request could not be read (method '" + req.method +
                     "' is not supported; use GET, HEAD or POST)";
            break;
          }
          detail = "the request could not be read";
          break;
        default:
          detail = status_title(res.status);
      }
      problem(res, res.status, detail);
    });

    http.set_exception_handler(
        [](const httplib::Request& req, httplib::Response& res, const std::exception_ptr& ep) {
          std::string what = "unknown";
          int status = 500;
          try {
            if (ep) std::rethrow_exception(ep);
          } catch (const jobs::StoreError& e) {
            what = e.what();
            status = 503;
            res.set_header("Retry-After", "1");
          } catch (const std::exception& e) {
            what = e.what();
          } catch (...) {  // NOLINT(bugprone-empty-catch): reported below
          }
          spdlog::error("{} {}: {}", guard::escape_log(req.method), guard::escape_log(req.path),
                        guard::escape_log(what));
          problem(res, status, status == 503 ? "the job store is busy; retry" : "internal error");
        });

    http.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
      const double ms =
          t_request_start == Clock::time_point{}
              ? 0.0
              : std::chrono::duration<double, std::milli>(Clock::now() - t_request_start).count();
      t_request_start = {};
      {
        std::lock_guard lock(metrics_mu);
        ++requests_by_status[res.status];
        std::size_t b = 0;
        while (b < std::size(kLatencyBounds) && ms / 1000.0 > kLatencyBounds[b]) ++b;
        ++latency_counts[b];
        latency_sum += ms / 1000.0;
      }
      // Method and path come from the client: escaped (guard::escape_log), as are all logged
      // request fields.
      spdlog::info("http {} {} {} {:.2f} ms {}", guard::escape_log(req.method),
                   guard::escape_log(req.path), res.status, ms, req.remote_addr);
    });

    if (!cfg.static_dir.empty() && std::filesystem::is_directory(cfg.static_dir)) {
      if (!http.set_mount_point("/", cfg.static_dir))
        spdlog::warn("cannot serve static files from {}", cfg.static_dir);
    }

    if (!cfg.cors_origin.empty()) {
      http.Options(R"(/api/v1/.*)", [](const httplib::Request&, httplib::Response& res) {
        res.set_header("Access-Control-Allow-Methods", "GET, POST, OPTIONS");
        res.set_header("Access-Control-Allow-Headers",
                       "Content-Type, Authorization, Idempotency-Key, Last-Event-ID");
        res.set_header("Access-Control-Max-Age", "600");
        res.status = 204;
      });
    }

    auto get = [this](const std::string& pattern, auto fn,
                      const std::vector<std::string>& params = {}) {
      note_route(pattern, true, false).get_params = params;
      http.Get(pattern, [this, fn](const httplib::Request& req, httplib::Response& res) {
        fn(this, req, res);
      });
    };
    auto post = [this](const std::string& pattern, auto fn) {
      note_route(pattern, false, true).post_fn = fn;
      http.Post(pattern, [this, fn](const httplib::Request& req, httplib::Response& res) {
        fn(this, req, res);
      });
    };

    for (const char* base : {"/api/v1", ""}) {
      const std::string b = base;
      get(b + "/health", [](Impl* s, const auto& q, auto& r) { s->health(q, r); });
      get(b + "/metrics", [](Impl* s, const auto& q, auto& r) { s->metrics(q, r); });
    }
    get("/api/v1/version", [](Impl* s, const auto& q, auto& r) { s->version(q, r); });
    get("/api/v1/openapi.json",
        [](Impl*, const auto&, auto& r) { r.set_content(kOpenApiJson, kJson); });
    post("/api/v1/jobs", [](Impl* s, const auto& q, auto& r) { s->submit_job(q, r); });
    get("/api/v1/jobs", [](Impl* s, const auto& q, auto& r) { s->list_jobs(q, r); },
        {"state", "kind", "scope", "beta_deg", "material", "mesh", "study_id", "page_size",
         "page_token"});
    get(R"(/api/v1/jobs/([^/]+))", [](Impl* s, const auto& q, auto& r) { s->get_job(q, r); });
    post(R"(/api/v1/jobs/([^/]+)/cancel)",
         [](Impl* s, const auto& q, auto& r) { s->cancel_job(q, r); });
    get(R"(/api/v1/jobs/([^/]+)/events)", [](Impl* s, const auto& q, auto& r) { s->events(q, r); });
    get(R"(/api/v1/jobs/([^/]+)/result)",
        [](Impl* s, const auto& q, auto& r) { s->job_result(q, r); });
    get(R"(/api/v1/jobs/([^/]+)/energies)",
        [](Impl* s, const auto& q, auto& r) { s->job_series(q, r, "energies"); }, {"format"});
    get(R"(/api/v1/jobs/([^/]+)/deformation)",
        [](Impl* s, const auto& q, auto& r) { s->job_series(q, r, "deformation"); }, {"format"});
    get(R"(/api/v1/jobs/([^/]+)/mesh)", [](Impl* s, const auto& q, auto& r) { s->job_mesh(q, r); });
    get(R"(/api/v1/jobs/([^/]+)/frames)",
        [](Impl* s, const auto& q, auto& r) { s->job_frames(q, r); }, {"t_s"});
    get(R"(/api/v1/jobs/([^/]+)/vtk)", [](Impl* s, const auto& q, auto& r) { s->job_vtk(q, r); });
    post("/api/v1/studies", [](Impl* s, const auto& q, auto& r) { s->submit_study(q, r); });
    get("/api/v1/studies", [](Impl* s, const auto& q, auto& r) { s->list_studies(q, r); },
        {"page_size", "page_token"});
    get(R"(/api/v1/studies/([^/]+))",
        [](Impl* s, const auto& q, auto& r) { s->get_study(q, r, false); });
    get(R"(/api/v1/studies/([^/]+)/events)",
        [](Impl* s, const auto& q, auto& r) { s->study_events(q, r); });
    get(R"(/api/v1/studies/([^/]+)/table)",
        [](Impl* s, const auto& q, auto& r) { s->get_study(q, r, true); }, {"format"});
    post("/api/v1/calibrations",
         [](Impl* s, const auto& q, auto& r) { s->submit_calibration(q, r); });
    get("/api/v1/calibrations", [](Impl* s, const auto& q, auto& r) { s->list_calibrations(q, r); },
        {"state", "page_size", "page_token"});
    get(R"(/api/v1/calibrations/([^/]+))",
        [](Impl* s, const auto& q, auto& r) { s->get_calibration(q, r); });
    post(R"(/api/v1/calibrations/([^/]+)/predict)",
         [](Impl* s, const auto& q, auto& r) { s->predict_calibration(q, r); });
    post(R"(/api/v1/studies/([^/]+)/cancel)",
         [](Impl* s, const auto& q, auto& r) { s->cancel_study(q, r); });
  }

  // ---- helpers

  /// The job resource; a simulation job also gets "warnings" (spec_warnings: plausible unit
  /// slips, pointers into its spec) and "resolved" (resolved_spec_to_json: presets and
  /// calibration:<id> replaced by their values), both from its stored spec parsed again as the
  /// executor parses it; "resolved" is null when that parse fails (the job fails with
  /// invalid_spec when it runs).
  json job_body(const jobs::JobRecord& r) {
    json j = job_resource(r);
    if (r.kind != "simulation") return j;
    {
      std::lock_guard lock(derived_mu);
      if (const auto it = derived.find(r.id); it != derived.end()) {
        j["warnings"] = it->second->first;
        j["resolved"] = it->second->second;
        return j;
      }
    }
    const auto parsed = jobs::parse_job_spec(r.spec, jobs::make_calibration_resolver(store));
    json w = json::array();
    if (parsed.ok())
      for (const auto& f : jobs::spec_warnings(parsed.spec))
        w.push_back({{"pointer", f.pointer}, {"message", f.message}});
    j["warnings"] = w;
    j["resolved"] = parsed.ok() ? jobs::resolved_spec_to_json(parsed.spec) : json(nullptr);
    if (parsed.ok()) {
      std::lock_guard lock(derived_mu);
      if (derived.size() >= 20000) derived.clear();
      derived[r.id] = std::make_shared<const std::pair<json, json>>(j["warnings"], j["resolved"]);
    }
    return j;
  }

  /// The data of the SSE "state" event: the job resource and, for a succeeded simulation job,
  /// "result_warnings": its result's "warnings" ({code, message}, as GET /jobs/{id}/result has
  /// them), so a client that only watches the stream learns that the numbers are not to be
  /// trusted. Not "warnings": in GET /jobs/{id} that name holds the submit-time warnings
  /// ({pointer, message}). Throws when the store is busy (the stream tries again).
  json final_event(const jobs::JobRecord& r) {
    json j = job_resource(r);
    if (r.kind != "simulation" || r.state != JobState::succeeded) return j;
    const auto res = store.result(r.id);
    j["result_warnings"] = res ? jobs::stored_result_warnings(*res) : json(nullptr);
    return j;
  }

  /// A study's submit-time warnings: those of its jobs (spec_warnings of each stored spec,
  /// parsed again as the executor parses it), in job order, each once; the pointers are the
  /// study request's too (/material/c10_pa, /motion). POST /studies, GET /studies/{id} and
  /// POST /studies/{id}/cancel give the same.
  json study_warnings(const jobs::StudyRecord& study) {
    json warnings = json::array();
    const auto resolver = jobs::make_calibration_resolver(store);
    for (JobId id : study.job_ids) {
      const auto rec = store.get(id);
      if (!rec || rec->kind != "simulation") continue;
      const auto parsed = jobs::parse_job_spec(rec->spec, resolver);
      if (!parsed.ok()) continue;
      for (const auto& f : jobs::spec_warnings(parsed.spec)) {
        const json w = {{"pointer", f.pointer}, {"message", f.message}};
        if (std::find(warnings.begin(), warnings.end(), w) == warnings.end()) warnings.push_back(w);
      }
    }
    return warnings;
  }

  /// The job named by the path's first capture, or a 404 problem.
  std::optional<jobs::JobRecord> path_job(const httplib::Request& req, httplib::Response& res) {
    const auto id = parse_id(req.matches.size() > 1 ? req.matches[1].str() : "");
    std::optional<jobs::JobRecord> rec;
    if (id) rec = store.get(*id);
    if (!rec)
      problem(res, 404,
              "no job with id '" + (req.matches.size() > 1 ? req.matches[1].str() : "") + "'", {},
              "unknown-job");
    return rec;
  }

  std::optional<json> read_body(const httplib::Request& req, httplib::Response& res) {
    std::string err, pointer;
    auto body = jobs::parse_json_body(req.body, err, pointer);
    if (!body) problem(res, 400, err, {{pointer, err}}, "malformed-json");
    return body;
  }

  // ---- handlers

  void health(const httplib::Request&, httplib::Response& res) {
    const auto st = executor.stats();
    send_json(res,
              {{"status", shutting_down ? "stopping" : "ok"},
               {"queue_depth", store.queue_depth()},
               {"executor",
                {{"name", executor.name()}, {"running", st.running}, {"capacity", st.capacity}}},
               {"uptime_s", std::chrono::duration<double>(Clock::now() - started).count()}});
  }

  void version(const httplib::Request&, httplib::Response& res) {
    send_json(res, {{"version", kVersion},
                    {"commit", kGitCommit},
                    {"api", "v1"},
                    {"sqlite", sqlite3_libversion()},
                    {"httplib", CPPHTTPLIB_VERSION},
                    {"compiler", __VERSION__},
                    {"executor", executor.name()}});
  }

  void metrics(const httplib::Request&, httplib::Response& res) {
    const auto st = store.stats();
    std::string out;
    auto line = [&](const std::string& s) { out += s + "\n"; };
    line("# HELP colonsim_jobs Jobs in the store by state.");
    line("# TYPE colonsim_jobs gauge");
    for (const auto& [state, n] : st.jobs_by_state)
      line("colonsim_jobs{state=\"" + state + "\"} " + std::to_string(n));
    line("# HELP colonsim_queue_depth Jobs waiting to be claimed.");
    line("# TYPE colonsim_queue_depth gauge");
    long long queued = 0;
    for (const auto& [state, n] : st.jobs_by_state)
      if (state == "queued") queued = n;
    line("colonsim_queue_depth " + std::to_string(queued));
    const auto es = executor.stats();
    line("# HELP colonsim_workers_busy Jobs running in this daemon's executor.");
    line("# TYPE colonsim_workers_busy gauge");
    line("colonsim_workers_busy " + std::to_string(es.running));
    line("# HELP colonsim_job_duration_seconds Wall time from claim to end of finished jobs.");
    line("# TYPE colonsim_job_duration_seconds histogram");
    for (const auto& [b, n] : st.duration_buckets) {
      const std::string le = std::isinf(b) ? "+Inf" : fmt::format("{}", b);
      line("colonsim_job_duration_seconds_bucket{le=\"" + le + "\"} " + std::to_string(n));
    }
    line(fmt::format("colonsim_job_duration_seconds_sum {}", st.duration_sum_s));
    line("colonsim_job_duration_seconds_count " + std::to_string(st.duration_count));
    std::lock_guard lock(metrics_mu);
    line("# HELP colonsim_http_requests_total HTTP requests answered, by status.");
    line("# TYPE colonsim_http_requests_total counter");
    for (const auto& [status, n] : requests_by_status)
      line("colonsim_http_requests_total{status=\"" + std::to_string(status) + "\"} " +
           std::to_string(n));
    line("# HELP colonsim_http_request_duration_seconds Request handling latency.");
    line("# TYPE colonsim_http_request_duration_seconds histogram");
    long long cum = 0;
    for (std::size_t i = 0; i <= std::size(kLatencyBounds); ++i) {
      cum += latency_counts[i];
      const std::string le =
          i < std::size(kLatencyBounds) ? fmt::format("{}", kLatencyBounds[i]) : "+Inf";
      line("colonsim_http_request_duration_seconds_bucket{le=\"" + le + "\"} " +
           std::to_string(cum));
    }
    line(fmt::format("colonsim_http_request_duration_seconds_sum {}", latency_sum));
    line("colonsim_http_request_duration_seconds_count " + std::to_string(cum));
    line("# HELP colonsim_sse_streams Open SSE streams.");
    line("# TYPE colonsim_sse_streams gauge");
    line("colonsim_sse_streams " + std::to_string(sse_open.load()));
    res.set_content(out, "text/plain; version=0.0.4");
  }

  /// Queues `sr` under an optional Idempotency-Key; the key is bound to the body's digest.
  jobs::SubmitOutcome submit_idempotent(jobs::SubmitRequest& sr, const std::string& key,
                                        const nlohmann::json& body) {
    sr.max_attempts = cfg.max_attempts;
    sr.idempotency_key = key;
    sr.request_hash = request_digest(body);
    return store.submit(sr);
  }

  /// errors[].pointer "/Idempotency-Key": into the headers taken as one object (as for query
  /// parameters, param_problem).
  static void bad_idempotency_key(httplib::Response& res) {
    problem(res, 400, "the Idempotency-Key header is invalid",
            {{"/Idempotency-Key", "must be 1 to 200 visible ASCII characters"}});
  }

  /// `what` and `path` name the resource the key was first used for ("job 12",
  /// "/api/v1/jobs/12"); the problem's `existing` member is its path.
  static void idempotency_conflict(httplib::Response& res, const std::string& key,
                                   const std::string& what, const std::string& path) {
    problem(res, 422,
            "Idempotency-Key '" + key + "' was used for a different request body: " + what + " (" +
                path + "); send that body again to get it, or use another key",
            {}, "idempotency-key-reused", {{"existing", path}});
  }

  void submit_job(const httplib::Request& req, httplib::Response& res) {
    if (shutting_down) return stopping(res);
    const std::string key = req.get_header_value("Idempotency-Key");
    if (req.has_header("Idempotency-Key") && !valid_idempotency_key(key))
      return bad_idempotency_key(res);
    auto body = read_body(req, res);
    if (!body) return;
    auto parsed = jobs::parse_job_spec(*body, jobs::make_calibration_resolver(store));
    if (!parsed.ok())
      return problem(res, 422, "the job spec is invalid", parsed.errors, "invalid-job-spec");
    jobs::SubmitRequest sr;
    sr.spec = jobs::spec_to_json(parsed.spec);
    const auto out = submit_idempotent(sr, key, *body);
    if (out.conflict)
      return idempotency_conflict(res, key, "job " + std::to_string(out.id),
                                  "/api/v1/jobs/" + std::to_string(out.id));
    if (out.created) executor.wake();
    const auto rec = store.get(out.id);
    res.set_header("Location", "/api/v1/jobs/" + std::to_string(out.id));
    if (!out.created) res.set_header("Idempotent-Replayed", "true");
    send_json(res, job_body(*rec), 202);
  }

  /// GET /jobs: ?kind=, ?state= and the spec filters (jobs::JobFilter), combined with AND.
  void list_jobs(const httplib::Request& req, httplib::Response& res) {
    jobs::JobFilter f;
    if (req.has_param("kind")) {
      f.kind = req.get_param_value("kind");
      if (f.kind != "simulation" && f.kind != "calibration")
        return param_problem(res, "kind", "must be simulation or calibration");
    }
    if (req.has_param("scope")) {
      f.scope = req.get_param_value("scope");
      if (*f.scope != "custom" && !jobs::scope_preset(*f.scope))
        return param_problem(res, "scope", "must be UTC, PDC, SDC or custom");
    }
    if (req.has_param("beta_deg")) {
      f.beta_deg = parse_decimal(req.get_param_value("beta_deg"));
      if (!f.beta_deg)
        return param_problem(res, "beta_deg", "must be a finite decimal number of degrees");
    }
    if (req.has_param("material")) {
      std::string m = req.get_param_value("material");
      if (m.rfind("calibration:", 0) == 0) {
        // As a spec names it: decimal digits, leading zeros dropped (calibration:042 -> 42).
        std::string id = m.substr(12);
        if (id.empty() || id.find_first_not_of("0123456789") != std::string::npos)
          return param_problem(res, "material",
                               "the id after calibration: must be decimal digits, as in "
                               "calibration:42");
        id.erase(0, std::min(id.find_first_not_of('0'), id.size() - 1));
        m = "calibration:" + id;
      } else if (m != "custom" && !jobs::material_preset(m)) {
        return param_problem(res, "material",
                             "must be he2019, he2019-initial, calibration:<id> or custom");
      }
      f.material = m;
    }
    if (req.has_param("mesh")) {
      f.mesh = req.get_param_value("mesh");
      if (*f.mesh != "custom" && !jobs::mesh_preset_size_m(*f.mesh))
        return param_problem(res, "mesh", "must be coarse, default, fine or custom");
    }
    if (req.has_param("study_id")) {
      f.study_id = parse_id(req.get_param_value("study_id"));
      if (!f.study_id) return param_problem(res, "study_id", "must be a study id (decimal digits)");
    }
    list_page(req, res, f, "jobs", [this](const jobs::JobRecord& r) { return job_body(r); });
  }

  /// GET /calibrations: the newest first, each as its report's summary (no fit data).
  void list_calibrations(const httplib::Request& req, httplib::Response& res) {
    jobs::JobFilter f;
    f.kind = "calibration";
    list_page(req, res, f, "calibrations", [this](const jobs::JobRecord& r) {
      const json full = calibration_resource(r);
      json out = json::object();
      for (const char* k :
           {"id", "kind", "state", "progress", "created_at", "started_at", "finished_at",
            "updated_at", "error", "selected_effect", "error_before_pa", "error_after_pa",
            "improvement_factor", "material_name", "material_refusal", "links"})
        if (full.contains(k)) out[k] = full[k];
      return out;
    });
  }

  /// One page of the jobs matching `filter` and ?state=, under `key`.
  template <class ToJson>
  void list_page(const httplib::Request& req, httplib::Response& res, jobs::JobFilter filter,
                 const char* key, ToJson to_json) {
    if (req.has_param("state")) {
      filter.state = jobs::parse_state(req.get_param_value("state"));
      if (!filter.state)
        return param_problem(res, "state",
                             "must be queued, running, succeeded, failed or cancelled");
    }
    int page_size = 20;
    std::optional<JobId> before;
    if (!page_params(req, res, page_size, before)) return;
    // The page's key: the path and its (validated, each once) parameters in name order.
    std::string cache_key = req.path;
    for (const auto& [name, value] : req.params) cache_key += "\n" + name + "=" + value;
    const std::uint64_t generation = store.generation();  // before the read (PageCache)
    const auto body = page_cache.get(cache_key, generation, [&] {
      const auto page = store.list_jobs(filter, page_size, before);
      json items = json::array();
      for (const auto& r : page.jobs) items.push_back(to_json(r));
      const json out = {
          {key, items},
          {"next_page_token",
           page.next_before ? json(std::to_string(*page.next_before)) : json(nullptr)}};
      return std::make_shared<const std::string>(
          out.dump(-1, ' ', false, json::error_handler_t::replace));
    });
    res.status = 200;
    res.set_content(*body, kJson);
  }

  /// page_size (1..100) and page_token query parameters; false after a 400 problem.
  static bool page_params(const httplib::Request& req, httplib::Response& res, int& page_size,
                          std::optional<JobId>& before) {
    if (req.has_param("page_size")) {
      const auto v = parse_id(req.get_param_value("page_size"));
      if (!v || *v < 1 || *v > 100) {
        param_problem(res, "page_size", "must be an integer from 1 to 100");
        return false;
      }
      page_size = static_cast<int>(*v);
    }
    if (req.has_param("page_token") && !req.get_param_value("page_token").empty()) {
      before = parse_id(req.get_param_value("page_token"));
      if (!before) {
        param_problem(res, "page_token", "must be a next_page_token from an earlier page");
        return false;
      }
    }
    return true;
  }

  void get_job(const httplib::Request& req, httplib::Response& res) {
    const std::uint64_t generation = store.generation();  // before the read (JobBodyCache)
    const auto id = parse_id(req.matches.size() > 1 ? req.matches[1].str() : "");
    if (id) {
      if (const auto body = job_cache.find(*id, generation)) {
        res.status = 200;
        res.set_content(*body, kJson);
        return;
      }
    }
    const auto rec = path_job(req, res);
    if (!rec) return;
    auto body = std::make_shared<const std::string>(
        job_body(*rec).dump(-1, ' ', false, json::error_handler_t::replace));
    res.status = 200;
    res.set_content(*body, kJson);
    job_cache.put(rec->id, generation, std::move(body));
  }

  /// The answer follows the state request_cancel saw: 409 when the job had ended, else 202.
  void cancel_job(const httplib::Request& req, httplib::Response& res) {
    auto rec = path_job(req, res);
    if (!rec) return;
    const auto state = store.request_cancel(rec->id);
    if (!state)
      return problem(res, 404, "no job with id '" + std::to_string(rec->id) + "'", {},
                     "unknown-job");
    if (*state == JobState::succeeded || *state == JobState::failed)
      return problem(res, 409, std::string("the job already ended: ") + jobs::to_string(*state), {},
                     "job-ended");
    executor.cancel(rec->id);
    auto now = store.get(rec->id);
    // Ended on its own since the cancel (its worker had not seen the flag): answer with the
    // state the cancel found, as the 202 says, not the later outcome.
    if (!now || (now->state != *state && now->state != JobState::cancelled)) {
      now = rec;
      now->state = *state;
      now->cancel_requested = true;
    }
    send_json(res, job_body(*now), 202);
  }

  void job_result(const httplib::Request& req, httplib::Response& res) {
    auto rec = path_job(req, res);
    if (!rec) return;
    if (rec->state != JobState::succeeded) {
      std::string detail = std::string("the job is ") + jobs::to_string(rec->state);
      if (!rec->error_code.empty()) detail += ": " + rec->error_code + ": " + rec->error_message;
      return problem(res, 409, detail + "; a result exists once it succeeded", {}, "no-result");
    }
    auto r = store.result(rec->id);
    if (!r) return problem(res, 409, "the job has no stored result", {}, "no-result");
    json out = *r;
    // A result stored before the warnings existed gets them derived, or null (not computed).
    if (rec->kind == "simulation") out["warnings"] = jobs::stored_result_warnings(out);
    out["job_id"] = std::to_string(rec->id);
    send_json(res, out);
  }

  /// ?format=json|csv into `csv`; without it, CSV when the Accept header names text/csv (and
  /// not application/json before it). False after a 400 problem (pointer /format).
  static bool wants_csv(const httplib::Request& req, httplib::Response& res, bool& csv) {
    if (req.has_param("format")) {
      const std::string f = req.get_param_value("format");
      if (f != "json" && f != "csv") {
        param_problem(res, "format", "must be json or csv");
        return false;
      }
      csv = f == "csv";
    } else {
      const std::string accept = req.get_header_value("Accept");
      const auto c = accept.find("text/csv");
      const auto j = accept.find("application/json");
      csv = c != std::string::npos && (j == std::string::npos || c < j);
    }
    return true;
  }

  /// ?format=json|csv; without it, CSV when the Accept header names text/csv (and not
  /// application/json before it). JSON: column arrays with job_id, state, complete. CSV: a
  /// header row and one row per sample, the columns of energies.csv / deformation.csv.
  void job_series(const httplib::Request& req, httplib::Response& res, const char* group) {
    bool csv = false;
    if (!wants_csv(req, res, csv)) return;
    auto rec = path_job(req, res);
    if (!rec) return;
    json cols = store.series(rec->id)[group];
    // No samples yet (queued, or cancelled before the first): the same columns, empty.
    json out = cols.is_object() && !cols.empty() ? cols : jobs::samples_to_columns({})[group];
    if (csv) {
      const bool energies = std::string(group) == "energies";
      res.status = 200;
      res.set_header("Content-Disposition",
                     "inline; filename=\"job-" + std::to_string(rec->id) + "-" + group + ".csv\"");
      res.set_header("Colonsim-Job-State", jobs::to_string(rec->state));
      res.set_content(jobs::columns_to_csv(
                          out, energies ? jobs::energies_columns() : jobs::deformation_columns()),
                      "text/csv; charset=utf-8");
      return;
    }
    out["job_id"] = std::to_string(rec->id);
    out["state"] = jobs::to_string(rec->state);
    out["complete"] = rec->state == JobState::succeeded;
    send_json(res, out);
  }

  /// 404 for a calibration job, which has no mesh or frames (it runs no simulation).
  static bool no_simulation(const jobs::JobRecord& rec, httplib::Response& res, const char* what) {
    if (rec.kind != "calibration") return false;
    problem(res, 404,
            "job " + std::to_string(rec.id) + " is a calibration: calibration jobs have no " + what,
            {}, "not-a-simulation");
    return true;
  }

  void job_mesh(const httplib::Request& req, httplib::Response& res) {
    auto rec = path_job(req, res);
    if (!rec || no_simulation(*rec, res, "mesh")) return;
    auto m = store.mesh(rec->id);
    if (!m)
      return problem(res, 409,
                     std::string("no mesh stored yet (job is ") + jobs::to_string(rec->state) + ")",
                     {}, "no-mesh");
    json out = *m;
    out["job_id"] = std::to_string(rec->id);
    send_json(res, out);
  }

  void job_frames(const httplib::Request& req, httplib::Response& res) {
    auto rec = path_job(req, res);
    if (!rec || no_simulation(*rec, res, "frames")) return;
    // The parameter is checked first: a bad t_s is a 400 whether or not frames exist yet.
    std::optional<double> t_asked;
    if (req.has_param("t_s")) {
      t_asked = parse_decimal(req.get_param_value("t_s"));
      if (!t_asked) return param_problem(res, "t_s", "must be a finite decimal number of seconds");
    }
    const auto times = store.frame_times(rec->id);
    if (times.empty()) return problem(res, 409, "no frames stored yet", {}, "no-frames");
    double t = t_asked.value_or(times.back());
    // Outside the stored times the nearest frame is an end one; the clamp also keeps the
    // store's |t_s - t| from rounding every distance to the same value (t_s=1e308).
    const auto [lo, hi] = std::minmax_element(times.begin(), times.end());
    t = std::clamp(t, *lo, *hi);
    auto f = store.frame_nearest(rec->id, t);
    if (!f) return problem(res, 409, "no frames stored yet", {}, "no-frames");
    send_json(res, {{"job_id", std::to_string(rec->id)},
                    {"t_s", f->t_s},
                    {"index", f->index},
                    {"frame_times_s", times},
                    {"colon_nodes_mm", f->colon_nodes_mm},
                    {"scope_nodes_mm", f->scope_nodes_mm}});
  }

  /// The ParaView series of the job's stored frames as a ZIP (jobs/vtk_export.hpp), built on
  /// request from the mesh and frames in the store.
  void job_vtk(const httplib::Request& req, httplib::Response& res) {
    auto rec = path_job(req, res);
    if (!rec || no_simulation(*rec, res, "frames")) return;
    if (!store.mesh(rec->id))
      return problem(res, 409,
                     std::string("no mesh stored yet (job is ") + jobs::to_string(rec->state) + ")",
                     {}, "no-mesh");
    if (store.frame_times(rec->id).empty())
      return problem(res, 409, "no frames stored yet", {}, "no-frames");
    auto zip = jobs::job_vtk_zip(store, rec->id);
    if (!zip) return problem(res, 409, zip.error().message, {}, "no-frames");
    res.set_header("Content-Disposition",
                   "attachment; filename=job-" + std::to_string(rec->id) + "-vtk.zip");
    res.set_content(zip.value(), "application/zip");
  }

  /// 503 while the daemon stops: a client retries against the restarted daemon.
  static void stopping(httplib::Response& res) {
    res.set_header("Retry-After", "5");
    problem(res, 503, "the daemon is shutting down");
  }

  void events(const httplib::Request& req, httplib::Response& res) {
    auto rec = path_job(req, res);
    if (!rec) return;
    if (shutting_down) return stopping(res);
    if (sse_open.fetch_add(1) >= cfg.sse_max) {
      sse_open.fetch_sub(1);
      res.set_header("Retry-After", "2");
      return problem(
          res, 503,
          "too many open event streams (" + std::to_string(cfg.sse_max) + "); retry later", {},
          "sse-capacity");
    }
    std::int64_t last_id = -1;
    if (req.has_header("Last-Event-ID")) {
      if (auto v = parse_id(req.get_header_value("Last-Event-ID"))) last_id = *v;
    }
    const JobId id = rec->id;
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Accel-Buffering", "no");
    struct StreamState {
      std::int64_t last_id;
      Clock::time_point last_write = Clock::now();
      bool first = true;
    };
    auto st = std::make_shared<StreamState>(StreamState{last_id});
    res.set_chunked_content_provider(
        "text/event-stream",
        [this, id, st](std::size_t, httplib::DataSink& sink) {
          if (shutting_down) {
            const std::string bye = "event: shutdown\ndata: {}\n\n";
            sink.write(bye.data(), bye.size());
            sink.done();
            return true;
          }
          if (!st->first)
            std::this_thread::sleep_for(std::chrono::duration<double>(cfg.sse_poll_s));
          st->first = false;
          std::optional<jobs::JobRecord> r;
          try {
            r = store.get(id);
          } catch (const std::exception&) {
            return true;  // busy store: try again next round
          }
          if (!r) {
            sink.done();
            return true;
          }
          const bool terminal = jobs::is_terminal(r->state);
          if (r->event_seq > st->last_id || terminal) {
            json data;
            if (terminal) {
              try {
                data = final_event(*r);
              } catch (const std::exception&) {
                return true;  // busy store: try again next round
              }
            } else {
              data = {{"id", std::to_string(r->id)},
                      {"state", jobs::to_string(r->state)},
                      {"cancel_requested", r->cancel_requested},
                      {"progress",
                       {{"fraction", r->progress.fraction},
                        {"sim_time_s", r->progress.sim_time_s},
                        {"step", r->progress.step},
                        {"eta_s", r->progress.eta_s}}}};
            }
            const std::string msg = "id: " + std::to_string(r->event_seq) +
                                    "\nevent: " + (terminal ? "state" : "progress") +
                                    "\ndata: " + data.dump() + "\n\n";
            if (!sink.write(msg.data(), msg.size())) return false;
            st->last_id = r->event_seq;
            st->last_write = Clock::now();
            if (terminal) {
              sink.done();
              return true;
            }
          } else if (std::chrono::duration<double>(Clock::now() - st->last_write).count() > 10.0) {
            const std::string ping = ": keep-alive\n\n";
            if (!sink.write(ping.data(), ping.size())) return false;
            st->last_write = Clock::now();
          }
          return sink.is_writable();
        },
        [this](bool) { sse_open.fetch_sub(1); });
  }

  /// The calibration named by the path, or a 404 problem.
  std::optional<jobs::JobRecord> path_calibration(const httplib::Request& req,
                                                  httplib::Response& res) {
    const std::string raw = req.matches.size() > 1 ? req.matches[1].str() : "";
    const auto id = parse_id(raw);
    std::optional<jobs::JobRecord> rec;
    if (id) rec = store.get(*id);
    if (!rec || rec->kind != "calibration") {
      problem(res, 404, "no calibration with id '" + raw + "'", {}, "unknown-calibration");
      return std::nullopt;
    }
    return rec;
  }

  /// The report's fields (once succeeded) with the job's id, state, progress and timestamps.
  json calibration_resource(const jobs::JobRecord& rec) {
    json out = json::object();
    json refusal = nullptr;  // material_refusal: null when a job may name it
    if (rec.state == JobState::succeeded) {
      auto r = store.result(rec.id);
      const std::string why = jobs::calibration_material_refusal(r ? *r : json(nullptr), rec.spec,
                                                                 std::to_string(rec.id));
      if (!why.empty()) refusal = why;
      if (r && r->is_object()) out = std::move(*r);
    }
    json job = job_resource(rec);
    for (const char* k :
         {"id", "kind", "state", "progress", "attempt", "max_attempts", "cancel_requested",
          "cancel_outcome", "created_at", "started_at", "finished_at", "updated_at", "error"})
      if (job.contains(k)) out[k] = job[k];
    out["links"] = {{"self", "/api/v1/calibrations/" + std::to_string(rec.id)},
                    {"predict", "/api/v1/calibrations/" + std::to_string(rec.id) + "/predict"}};
    if (rec.state == JobState::succeeded) {
      out["material_name"] = "calibration:" + std::to_string(rec.id);
      // Why POST /jobs would refuse "calibration:<id>" (the 422's message at /material).
      out["material_refusal"] = std::move(refusal);
    }
    return out;
  }

  void submit_calibration(const httplib::Request& req, httplib::Response& res) {
    if (shutting_down) return stopping(res);
    const std::string key = req.get_header_value("Idempotency-Key");
    if (req.has_header("Idempotency-Key") && !valid_idempotency_key(key))
      return bad_idempotency_key(res);
    auto body = read_body(req, res);
    if (!body) return;
    const auto parsed = jobs::parse_calibration_request(*body);
    if (!parsed.ok())
      return problem(res, 422, "the calibration request is invalid", parsed.errors,
                     "invalid-calibration");
    jobs::SubmitRequest sr;
    sr.kind = "calibration";
    sr.spec = *body;
    const auto out = submit_idempotent(sr, key, *body);
    if (out.conflict)
      return idempotency_conflict(res, key, "calibration " + std::to_string(out.id),
                                  "/api/v1/calibrations/" + std::to_string(out.id));
    const auto rec = store.get(out.id);
    if (out.created) executor.wake();
    res.set_header("Location", "/api/v1/calibrations/" + std::to_string(out.id));
    if (!out.created) res.set_header("Idempotent-Replayed", "true");
    send_json(res, calibration_resource(*rec), 202);
  }

  void get_calibration(const httplib::Request& req, httplib::Response& res) {
    if (auto rec = path_calibration(req, res)) send_json(res, calibration_resource(*rec));
  }

  void predict_calibration(const httplib::Request& req, httplib::Response& res) {
    auto rec = path_calibration(req, res);
    if (!rec) return;
    auto body = read_body(req, res);
    if (!body) return;
    if (rec->state != JobState::succeeded)
      return problem(res, 409,
                     std::string("the calibration is ") + jobs::to_string(rec->state) +
                         "; predictions need a finished report",
                     {}, "no-report");
    const auto report = store.result(rec->id);
    if (!report) return problem(res, 409, "the calibration has no stored report", {}, "no-report");
    const auto p = jobs::predict(*report, *body);
    if (!p.ok()) {
      if (p.no_material)
        return problem(res, 409, "the report has no usable material: " + p.errors.front().message,
                       {}, "no-material");
      return problem(res, 422, "the protocol is invalid", p.errors, "invalid-protocol");
    }
    send_json(res, p.body);
  }

  void submit_study(const httplib::Request& req, httplib::Response& res) {
    if (shutting_down) return stopping(res);
    const std::string key = req.get_header_value("Idempotency-Key");
    if (req.has_header("Idempotency-Key") && !valid_idempotency_key(key))
      return bad_idempotency_key(res);
    auto body = read_body(req, res);
    if (!body) return;
    auto sp = jobs::parse_study_request(*body, jobs::make_calibration_resolver(store));
    if (!sp.ok())
      return problem(res, 422, "the study request is invalid", sp.errors, "invalid-study");
    std::vector<jobs::SubmitRequest> jobs_req;
    for (const auto& spec : sp.job_specs) {
      jobs::SubmitRequest r;
      r.spec = spec;
      r.max_attempts = cfg.max_attempts;
      r.request_hash = jobs::json_digest(spec);
      jobs_req.push_back(r);
    }
    // Longest run first; job_ids keep the documented order.
    for (size_t k = 0; k < sp.dispatch_order.size(); ++k)
      jobs_req[sp.dispatch_order[k]].dispatch_rank = static_cast<int>(k);
    const auto made =
        store.create_study(sp.normalized, sp.reference, jobs_req, key, request_digest(*body));
    if (made.conflict)
      return idempotency_conflict(res, key, "study " + std::to_string(made.id),
                                  "/api/v1/studies/" + std::to_string(made.id));
    if (made.created) executor.wake();
    const auto study = store.study(made.id);
    json out = jobs::study_status(*study, jobs::load_study_jobs(store, *study));
    out["warnings"] = study_warnings(*study);
    res.set_header("Location", "/api/v1/studies/" + std::to_string(made.id));
    if (!made.created) res.set_header("Idempotent-Replayed", "true");
    send_json(res, out, 202);
  }

  void list_studies(const httplib::Request& req, httplib::Response& res) {
    int page_size = 20;
    std::optional<JobId> before;
    if (!page_params(req, res, page_size, before)) return;
    const auto page = store.list_studies(page_size, before);
    json items = json::array();
    for (const auto& st : page.studies)
      items.push_back(jobs::study_status(st, jobs::load_study_jobs(store, st)));
    send_json(res, {{"studies", items},
                    {"next_page_token",
                     page.next_before ? json(std::to_string(*page.next_before)) : json(nullptr)}});
  }

  /// GET /studies/{id} and, with `table`, GET /studies/{id}/table (?format=json|csv as the job
  /// series: wants_csv).
  void get_study(const httplib::Request& req, httplib::Response& res, bool table) {
    bool csv = false;
    if (table && !wants_csv(req, res, csv)) return;
    const std::string raw = req.matches.size() > 1 ? req.matches[1].str() : "";
    const auto id = parse_id(raw);
    std::optional<jobs::StudyRecord> study;
    if (id) study = store.study(*id);
    if (!study) return problem(res, 404, "no study with id '" + raw + "'", {}, "unknown-study");
    const auto js = jobs::load_study_jobs(store, *study);
    if (table && csv) {
      res.status = 200;
      res.set_header("Content-Disposition",
                     "inline; filename=\"study-" + std::to_string(study->id) + "-table.csv\"");
      res.set_content(jobs::study_table_to_csv(jobs::study_table(*study, js)),
                      "text/csv; charset=utf-8");
      return;
    }
    if (table) return send_json(res, jobs::study_table(*study, js));
    json out = study_overview(*study, js);
    out["warnings"] = study_warnings(*study);
    send_json(res, out);
  }

  /// GET /studies/{id} without its submit-time warnings: study_status with the β × scope "grid"
  /// (jobs::study_grid) and the study's ETA in progress.eta_s (jobs::study_eta_s). `seq`, when
  /// given, gets the sum of the jobs' event_seq: it grows on every change of one of them (the
  /// study stream's event ids).
  json study_overview(const jobs::StudyRecord& study, const std::vector<jobs::StudyJob>& js,
                      std::int64_t* seq = nullptr) {
    std::map<JobId, jobs::StudyJobTimes> times;
    std::int64_t sum = 0;
    for (JobId j : study.job_ids)
      if (const auto r = store.get(j)) {
        times[j] = {r->progress.eta_s, r->started_at, r->finished_at};
        sum += r->event_seq;
      }
    if (seq != nullptr) *seq = sum;
    const double now =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    json out = jobs::study_status(study, js);
    const auto eta = jobs::study_eta_s(js, times, now);
    out["progress"]["eta_s"] = eta ? json(*eta) : json(nullptr);
    out["grid"] = jobs::study_grid(study, js, times);
    return out;
  }

  /// GET /studies/{id}/events: the study's overview (study_overview) as SSE, bounded as the job
  /// streams (cfg.sse_max open streams, shared with them): an event "progress" whenever one of
  /// its jobs changes, then "state" once every job has ended, and the stream ends. Event ids are
  /// the sum of the jobs' event_seq (Last-Event-ID: no event until a job changes after it).
  void study_events(const httplib::Request& req, httplib::Response& res) {
    const std::string raw = req.matches.size() > 1 ? req.matches[1].str() : "";
    const auto id = parse_id(raw);
    std::optional<jobs::StudyRecord> study;
    if (id) study = store.study(*id);
    if (!study) return problem(res, 404, "no study with id '" + raw + "'", {}, "unknown-study");
    if (shutting_down) return stopping(res);
    if (sse_open.fetch_add(1) >= cfg.sse_max) {
      sse_open.fetch_sub(1);
      res.set_header("Retry-After", "2");
      return problem(
          res, 503,
          "too many open event streams (" + std::to_string(cfg.sse_max) + "); retry later", {},
          "sse-capacity");
    }
    std::int64_t last_id = -1;
    if (req.has_header("Last-Event-ID")) {
      if (auto v = parse_id(req.get_header_value("Last-Event-ID"))) last_id = *v;
    }
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Accel-Buffering", "no");
    struct StreamState {
      std::int64_t last_id;
      Clock::time_point last_write = Clock::now();
      bool first = true;
    };
    auto st = std::make_shared<StreamState>(StreamState{last_id});
    const jobs::StudyRecord rec = *study;
    res.set_chunked_content_provider(
        "text/event-stream",
        [this, rec, st](std::size_t, httplib::DataSink& sink) {
          if (shutting_down) {
            const std::string bye = "event: shutdown\ndata: {}\n\n";
            sink.write(bye.data(), bye.size());
            sink.done();
            return true;
          }
          if (!st->first)
            std::this_thread::sleep_for(std::chrono::duration<double>(cfg.sse_poll_s));
          st->first = false;
          json data;
          std::int64_t seq = 0;
          try {
            data = study_overview(rec, jobs::load_study_jobs(store, rec), &seq);
          } catch (const std::exception&) {
            return true;  // busy store: try again next round
          }
          const std::string state = data.value("state", "");
          const bool terminal = state != "queued" && state != "running";
          if (seq > st->last_id || terminal) {
            const std::string msg = "id: " + std::to_string(seq) +
                                    "\nevent: " + (terminal ? "state" : "progress") +
                                    "\ndata: " + data.dump() + "\n\n";
            if (!sink.write(msg.data(), msg.size())) return false;
            st->last_id = seq;
            st->last_write = Clock::now();
            if (terminal) {
              sink.done();
              return true;
            }
          } else if (std::chrono::duration<double>(Clock::now() - st->last_write).count() > 10.0) {
            const std::string ping = ": keep-alive\n\n";
            if (!sink.write(ping.data(), ping.size())) return false;
            st->last_write = Clock::now();
          }
          return sink.is_writable();
        },
        [this](bool) { sse_open.fetch_sub(1); });
  }

  void cancel_study(const httplib::Request& req, httplib::Response& res) {
    const std::string raw = req.matches.size() > 1 ? req.matches[1].str() : "";
    const auto id = parse_id(raw);
    std::optional<jobs::StudyRecord> study;
    if (id) study = store.study(*id);
    if (!study) return problem(res, 404, "no study with id '" + raw + "'", {}, "unknown-study");
    for (JobId j : study->job_ids) {
      store.request_cancel(j);
      executor.cancel(j);
    }
    json out = jobs::study_status(*study, jobs::load_study_jobs(store, *study));
    out["warnings"] = study_warnings(*study);
    send_json(res, out, 202);
  }
};

ApiServer::ApiServer(ApiConfig cfg, jobs::Store& store, jobs::Executor& executor)
    : impl_(std::make_unique<Impl>(std::move(cfg), store, executor)) {}

ApiServer::~ApiServer() {
  stop();
}

int ApiServer::bind() {
  auto& c = impl_->cfg;
  int port = -1;
  if (c.port == 0) {
    const int p = impl_->http.bind_to_any_port(c.host);
    if (p > 0) port = c.port = p;
  } else if (impl_->http.bind_to_port(c.host, c.port)) {
    port = c.port;
  }
  // httplib listens with a backlog of 5: bursts of new connections would wait for SYN retries.
  if (port > 0 && impl_->listen_fd != INVALID_SOCKET) ::listen(impl_->listen_fd, SOMAXCONN);
  return port;
}

bool ApiServer::run() {
  return impl_->http.listen_after_bind();
}

void ApiServer::begin_shutdown() {
  if (impl_) impl_->shutting_down = true;
}

void ApiServer::stop() {
  if (!impl_) return;
  impl_->shutting_down = true;
  // Let open streams send their "shutdown" event and end (bounded), then stop accepting.
  const auto t0 = Clock::now();
  while (impl_->sse_open.load() > 0 &&
         std::chrono::duration<double>(Clock::now() - t0).count() < 2 * impl_->cfg.sse_poll_s + 1.0)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  impl_->http.stop();
  if (impl_->serving_stopped.exchange(true)) return;
  impl_->gate->stop();
  impl_->pool->shutdown();  // serves the requests already handed over, then joins
}

}  // namespace colonsim::server
