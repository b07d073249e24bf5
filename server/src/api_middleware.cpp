// The middleware of the API: how connections reach the thread pool (the connection gate of
// guard.hpp), and the rules every request passes before a resource handler sees it, in this
// order: the body and Content-Length rules, the Host and Origin rules, the bearer token,
// repeated and unknown query parameters, the Content-Type of POSTs; then 404/405, the problem
// bodies of errors and exceptions, and the access log with the latency metrics.
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <functional>
#include <memory>
#include <string>

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <arpa/inet.h>
#include <netinet/in.h>

#include <spdlog/spdlog.h>

#include "api_internal.hpp"

namespace colonsim::server {

namespace {

thread_local Clock::time_point t_request_start{};

/// Methods that httplib routes; it answers any other (TRACE, CONNECT, ...) with a bare 400.
bool routed_method(const std::string& m) {
  return m == "GET" || m == "HEAD" || m == "POST" || m == "PUT" || m == "DELETE" ||
         m == "OPTIONS" || m == "PATCH";
}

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

}  // namespace

void ApiServer::Impl::install_middleware() {
  const int n_threads = std::max(2, cfg.http_threads);
  pool = std::make_unique<httplib::ThreadPool>(n_threads);
  guard::GateOptions gate_options;
  gate_options.head_timeout_s = cfg.head_timeout_s;
  gate_options.keep_alive_s = cfg.keep_alive_s;
  gate_options.per_address_max = cfg.per_address_max;
  gate =
      std::make_unique<guard::ConnectionGate>(gate_options, [this](std::unique_ptr<guard::Conn> c) {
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
  http.set_keep_alive_max_count(static_cast<std::size_t>(std::max(1, cfg.keep_alive_max_requests)));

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
      bool ok = guard::valid_content_length(first);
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
      const auto token = guard::bearer_token(req.get_header_value("Authorization"));
      if (!token || !guard::constant_time_equal(*token, cfg.token)) {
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

  // httplib 0.11.4 gives a response without body Content-Length: 0; a 304 must not carry one
  // unless it is the length a 200 would have (RFC 9110 §8.6), and its end is the end of the head.
  http.set_post_routing_handler([](const httplib::Request&, httplib::Response& res) {
    if (res.status == 304) res.headers.erase("Content-Length");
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

  if (!cfg.cors_origin.empty()) {
    http.Options(R"(/api/v1/.*)", [](const httplib::Request&, httplib::Response& res) {
      res.set_header("Access-Control-Allow-Methods", "GET, POST, OPTIONS");
      res.set_header("Access-Control-Allow-Headers",
                     "Content-Type, Authorization, Idempotency-Key, Last-Event-ID");
      res.set_header("Access-Control-Max-Age", "600");
      res.status = 204;
    });
  }
}

ApiServer::Impl::Route& ApiServer::Impl::note_route(const std::string& pattern, bool get,
                                                    bool post) {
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
std::optional<std::pair<std::string, std::string>> ApiServer::Impl::unknown_param(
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
bool ApiServer::Impl::post_route(const std::string& path) const {
  return std::any_of(routes.begin(), routes.end(),
                     [&](const Route& r) { return r.post && std::regex_match(path, r.re); });
}

/// The Allow header value for `path`; "" when no route matches it.
std::string ApiServer::Impl::allowed_methods(const std::string& path) const {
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
bool ApiServer::Impl::needs_token(const httplib::Request& req) const {
  if (cfg.token.empty() || req.method == "OPTIONS") return false;
  const bool metrics = req.path == "/metrics" || req.path == "/api/v1/metrics";
  if (metrics) return !cfg.metrics_without_token;
  return req.path.rfind("/api/", 0) == 0 && req.path != "/api/v1/health";
}

/// The Host rule (no token: a loopback name or --allowed-host; DNS rebinding) and the Origin
/// rule (only the daemon's own origin or --cors-origin; cross-site requests); true after a 403.
bool ApiServer::Impl::refused_by_host_or_origin(const httplib::Request& req,
                                                httplib::Response& res) const {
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
bool ApiServer::Impl::json_body_or_none(const httplib::Request& req) {
  if (req.has_header("Content-Type"))
    return guard::is_json_content_type(req.get_header_value("Content-Type"));
  const std::string len = req.get_header_value("Content-Length");
  return !req.has_header("Transfer-Encoding") && len.find_first_not_of("0 \t") == std::string::npos;
}

/// A request that may carry a body but has neither Content-Length nor Transfer-Encoding, such
/// as `curl -X POST URL`. Its body is empty (RFC 9112 §6.3, rule 7); httplib 0.11.4 would read
/// it until the read timeout and answer 400.
bool ApiServer::Impl::has_no_body(const httplib::Request& req) {
  const std::string& m = req.method;
  return (m == "POST" || m == "PUT" || m == "PATCH" || m == "DELETE") &&
         !req.has_header("Content-Length") && !req.has_header("Transfer-Encoding");
}

/// Sends the response set in `res` as it is, then closes the connection: for answers given
/// before the request's body was read (pre-routing). The chunked provider writes the whole
/// body and then fails, which is how httplib 0.11.4 can be told to close.
void ApiServer::Impl::close_after(httplib::Response& res, bool write_body) {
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
void ApiServer::Impl::body_not_allowed(const httplib::Request& req, httplib::Response& res,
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
void ApiServer::Impl::serve_bodyless(const httplib::Request& req, httplib::Response& res) {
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
void ApiServer::Impl::serve_connection(std::unique_ptr<guard::Conn> c) {
  ConnStream strm(*c, cfg.io_timeout_s, cfg.io_timeout_s);
  ++c->requests;
  const bool last = serving_stopped || c->requests >= std::max(1, cfg.keep_alive_max_requests);
  bool closed = false;
  const bool ok = http.serve_request(strm, last, closed);
  if (ok && !closed && !last && !serving_stopped) gate->again(std::move(c));
}

}  // namespace colonsim::server
