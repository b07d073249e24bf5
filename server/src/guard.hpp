#pragma once
// The daemon's request-hardening rules, each in one place: the loopback rule of --host, the Host,
// Origin, Content-Type, Content-Length and bearer-token rules of every request, escaping of
// logged fields, and the connection gate (a deadline for each request head and a cap of connections
// per client address) that keeps slow clients off the HTTP thread pool. No httplib here:
// cli_serve.cpp and tests include it.
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

namespace colonsim::server::guard {

/// True when `host` is a loopback address: an IPv4 literal in 127.0.0.0/8 (dotted quad, as
/// inet_pton reads it), the IPv6 literal ::1 or ::ffff:127.x.y.z (brackets allowed), or the name
/// "localhost" (RFC 6761 reserves it for loopback). Any other name is not, even one that starts
/// with "127.".
bool is_loopback_host(std::string_view host);

/// The host part of a Host header value ("example.org:8080" -> "example.org",
/// "[::1]:8080" -> "::1"), lower case; "" when malformed.
std::string host_of(std::string_view host_header);

/// The Host rule when the daemon has no token: the Host header names a loopback address or one of
/// `allowed` (--allowed-host, compared without case and without port). A request without a Host
/// header passes (no browser sends one without it, so DNS rebinding is not possible).
bool host_allowed(std::string_view host_header, const std::vector<std::string>& allowed);

/// The Origin rule: a request without Origin passes; one with Origin passes when it is the
/// daemon's own origin (http:// + the request's Host, no case) or `cors_origin` (--cors-origin,
/// exact). "null" and any other origin are refused.
bool origin_allowed(std::string_view origin, std::string_view host_header,
                    std::string_view cors_origin);

/// The media type of a Content-Type header value is application/json (parameters such as
/// charset allowed, no case).
bool is_json_content_type(std::string_view content_type);

/// The value of a Content-Length header without its surrounding white space is one decimal
/// number of at most 18 digits.
bool valid_content_length(std::string v);

/// The credentials of an Authorization header `Bearer <token>`; the scheme is case-insensitive
/// (RFC 9110 §11.1), one or more spaces follow it. nullopt for another scheme.
std::optional<std::string> bearer_token(const std::string& auth);

/// `a` equals the token `b` (never an empty one), in a time that does not depend on where they
/// differ.
bool constant_time_equal(const std::string& a, const std::string& b);

/// `s` with every character that could end or forge a log record written as a JSON string escape
/// (\" \\ \n \r \t, \u00XX for other control characters and DEL), so that a logged request field
/// stays one field of one line in both log formats (plain and --log-json). Invalid UTF-8 bytes
/// become \u00XX too.
std::string escape_log(std::string_view s);

// ---- the connection gate

struct GateOptions {
  double head_timeout_s = 10.0;  ///< s, whole request head (line + headers), from its first wait
  double keep_alive_s = 1.0;     ///< s, idle wait for the next request on a kept connection
  int per_address_max = 16;      ///< connections in the head phase per client address
  int pending_max = 1000;        ///< connections in the head phase in all
  std::size_t head_max_bytes = 16384;  ///< a head this long is handed on unfinished (httplib 4xx)
};

/// A client connection: its socket, its numeric address and the bytes read but not yet used.
struct Conn {
  int fd = -1;
  std::string addr;
  std::string buf;      ///< bytes read from the socket
  std::size_t pos = 0;  ///< buf[pos..] not yet consumed
  int requests = 0;     ///< requests served on it
  /// Drops the consumed bytes.
  void compact() {
    buf.erase(0, pos);
    pos = 0;
  }
  ~Conn();
};

struct GateStats {
  long long evicted = 0;    ///< closed for the per-address or total cap
  long long timed_out = 0;  ///< closed at the head deadline (408)
  int pending = 0;          ///< in the head phase or idle now
};

/// One thread waits (poll) for the request heads of every connection, fresh or kept alive, and
/// hands a connection on (`ready`) only once its head is complete (a blank line read), its peer
/// closed its side, or it reached head_max_bytes. A head not complete by head_timeout_s gets 408
/// and is closed; an idle kept connection is closed after keep_alive_s. When a client address has
/// more than per_address_max connections whose heads have been arriving for over 1 s (bytes of
/// an unfinished head, or nothing yet on a fresh connection), its oldest ones are closed, so one
/// address cannot hold many; the same for pending_max in all. Idle kept connections (no byte of a
/// next request) do not count towards the caps.
class ConnectionGate {
 public:
  using Ready = std::function<void(std::unique_ptr<Conn>)>;
  ConnectionGate(GateOptions o, Ready ready);
  ~ConnectionGate();
  ConnectionGate(const ConnectionGate&) = delete;
  ConnectionGate& operator=(const ConnectionGate&) = delete;
  /// A freshly accepted socket (the gate owns it from now on).
  void add(int fd);
  /// A kept connection after its request: waits for the next one (unconsumed bytes first).
  void again(std::unique_ptr<Conn> c);
  /// Closes every waiting connection and stops the thread; later add/again close at once.
  void stop();
  [[nodiscard]] GateStats stats() const;

 private:
  using TimePoint = std::chrono::steady_clock::time_point;
  struct Waiting {
    std::unique_ptr<Conn> conn;
    TimePoint phase_start;  ///< accept, or the first byte of a kept connection's next request
    TimePoint deadline;
    bool idle = false;  ///< a kept connection with no byte of its next request yet
  };
  void loop();
  void admit(std::unique_ptr<Conn> c, bool fresh);
  void enforce_caps();
  static constexpr std::chrono::milliseconds kCapGrace{1000};
  bool head_complete(const Conn& c) const;
  void wake();

  GateOptions o_;
  Ready ready_;
  mutable std::mutex mu_;
  std::list<Waiting> waiting_;  ///< the gate thread's only
  std::atomic<int> waiting_count_{0};
  std::vector<std::unique_ptr<Conn>> incoming_;  ///< handed in by again(), admitted by loop()
  bool stopped_ = false;
  long long evicted_ = 0, timed_out_ = 0;
  int wake_fd_[2] = {-1, -1};
  std::thread thread_;
};

}  // namespace colonsim::server::guard
