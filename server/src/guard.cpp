#include "guard.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <map>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

namespace colonsim::server::guard {

namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool iequal(std::string_view a, std::string_view b) {
  return a.size() == b.size() && lower(a) == lower(b);
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

}  // namespace

bool is_loopback_host(std::string_view host) {
  std::string h(host);
  if (h.size() >= 2 && h.front() == '[' && h.back() == ']') h = h.substr(1, h.size() - 2);
  if (iequal(h, "localhost")) return true;
  in_addr v4{};
  if (inet_pton(AF_INET, h.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  if (inet_pton(AF_INET6, h.c_str(), &v6) == 1) {
    if (IN6_IS_ADDR_LOOPBACK(&v6)) return true;
    return IN6_IS_ADDR_V4MAPPED(&v6) && v6.s6_addr[12] == 127;
  }
  return false;
}

std::string host_of(std::string_view header) {
  header = trim(header);
  if (header.empty()) return "";
  if (header.front() == '[') {
    const auto close = header.find(']');
    if (close == std::string_view::npos) return "";
    const auto rest = header.substr(close + 1);
    if (!rest.empty() && rest.front() != ':') return "";
    return lower(header.substr(1, close - 1));
  }
  const auto colon = header.find(':');
  if (colon != std::string_view::npos && header.find(':', colon + 1) != std::string_view::npos)
    return "";  // an IPv6 literal without brackets is not a Host (RFC 9110 §7.2)
  return lower(header.substr(0, colon));
}

bool host_allowed(std::string_view host_header, const std::vector<std::string>& allowed) {
  if (host_header.empty()) return true;
  const std::string h = host_of(host_header);
  if (h.empty()) return false;
  if (is_loopback_host(h)) return true;
  return std::any_of(allowed.begin(), allowed.end(),
                     [&](const std::string& a) { return !a.empty() && iequal(a, h); });
}

bool origin_allowed(std::string_view origin, std::string_view host_header,
                    std::string_view cors_origin) {
  origin = trim(origin);
  if (!cors_origin.empty() && origin == cors_origin) return true;
  const std::string_view host = trim(host_header);
  if (host.empty() || origin == "null") return false;
  return iequal(origin, "http://" + std::string(host));
}

bool is_json_content_type(std::string_view ct) {
  const auto semi = ct.find(';');
  return iequal(trim(ct.substr(0, semi)), "application/json");
}

bool valid_content_length(std::string v) {
  const auto b = v.find_first_not_of(" \t");
  const auto e = v.find_last_not_of(" \t");
  v = b == std::string::npos ? std::string() : v.substr(b, e - b + 1);
  return !v.empty() && v.size() <= 18 && v.find_first_not_of("0123456789") == std::string::npos;
}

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

std::string escape_log(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  char hex[8];
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    switch (c) {
      case '"':
        out += "\\\"";
        continue;
      case '\\':
        out += "\\\\";
        continue;
      case '\n':
        out += "\\n";
        continue;
      case '\r':
        out += "\\r";
        continue;
      case '\t':
        out += "\\t";
        continue;
      default:
        break;
    }
    if (c < 0x20 || c == 0x7f) {
      std::snprintf(hex, sizeof hex, "\\u%04x", c);
      out += hex;
      continue;
    }
    if (c < 0x80) {
      out += static_cast<char>(c);
      continue;
    }
    // A well-formed UTF-8 sequence is copied; any other byte is escaped.
    const std::size_t n = c >= 0xc2 && c <= 0xdf   ? 2
                          : c >= 0xe0 && c <= 0xef ? 3
                          : c >= 0xf0 && c <= 0xf4 ? 4
                                                   : 0;
    bool ok = n > 0 && i + n <= s.size();
    for (std::size_t k = 1; ok && k < n; ++k)
      ok = (static_cast<unsigned char>(s[i + k]) & 0xc0) == 0x80;
    if (ok) {
      out.append(s.substr(i, n));
      i += n - 1;
    } else {
      std::snprintf(hex, sizeof hex, "\\u%04x", c);
      out += hex;
    }
  }
  return out;
}

// ---- the connection gate

Conn::~Conn() {
  if (fd >= 0) ::close(fd);
}

ConnectionGate::ConnectionGate(GateOptions o, Ready ready) : o_(o), ready_(std::move(ready)) {
  if (::pipe2(wake_fd_, O_CLOEXEC | O_NONBLOCK) != 0) wake_fd_[0] = wake_fd_[1] = -1;
  thread_ = std::thread([this] { loop(); });
}

ConnectionGate::~ConnectionGate() {
  stop();
  for (int fd : wake_fd_)
    if (fd >= 0) ::close(fd);
}

void ConnectionGate::wake() {
  const char b = 1;
  if (wake_fd_[1] >= 0) (void)!::write(wake_fd_[1], &b, 1);
}

void ConnectionGate::add(int fd) {
  auto c = std::make_unique<Conn>();
  c->fd = fd;
  sockaddr_storage ss{};
  socklen_t len = sizeof ss;
  char buf[INET6_ADDRSTRLEN] = "";
  if (::getpeername(fd, reinterpret_cast<sockaddr*>(&ss), &len) == 0) {
    if (ss.ss_family == AF_INET)
      inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in*>(&ss)->sin_addr, buf, sizeof buf);
    else if (ss.ss_family == AF_INET6)
      inet_ntop(AF_INET6, &reinterpret_cast<sockaddr_in6*>(&ss)->sin6_addr, buf, sizeof buf);
  }
  c->addr = buf;
  {
    std::lock_guard lock(mu_);
    if (stopped_) return;  // closes c
    incoming_.push_back(std::move(c));
  }
  wake();
}

void ConnectionGate::again(std::unique_ptr<Conn> c) {
  {
    std::lock_guard lock(mu_);
    if (stopped_) return;
    c->compact();
    incoming_.push_back(std::move(c));
  }
  wake();
}

void ConnectionGate::stop() {
  {
    std::lock_guard lock(mu_);
    if (stopped_ && !thread_.joinable()) return;
    stopped_ = true;
  }
  wake();
  if (thread_.joinable()) thread_.join();
  std::lock_guard lock(mu_);
  incoming_.clear();
}

GateStats ConnectionGate::stats() const {
  std::lock_guard lock(mu_);
  return {evicted_, timed_out_, waiting_count_.load() + static_cast<int>(incoming_.size())};
}

bool ConnectionGate::head_complete(const Conn& c) const {
  const std::string_view b(c.buf);
  return b.find("\r\n\r\n", c.pos) != std::string_view::npos ||
         b.find("\n\n", c.pos) != std::string_view::npos || b.size() - c.pos >= o_.head_max_bytes;
}

void ConnectionGate::admit(std::unique_ptr<Conn> c, bool fresh) {
  const auto now = std::chrono::steady_clock::now();
  if (c->pos < c->buf.size() && head_complete(*c)) {  // a pipelined request
    ready_(std::move(c));
    return;
  }
  Waiting w;
  w.idle = !fresh && c->pos >= c->buf.size();
  w.phase_start = now;
  w.deadline =
      now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                std::chrono::duration<double>(w.idle ? o_.keep_alive_s : o_.head_timeout_s));
  w.conn = std::move(c);
  waiting_.push_back(std::move(w));
}

void ConnectionGate::enforce_caps() {
  // Only heads that have been arriving for kCapGrace count: a burst of clients that connect at
  // once (a load test, a browser's six connections) sends its heads within milliseconds.
  const auto old = std::chrono::steady_clock::now() - kCapGrace;
  std::map<std::string, std::vector<std::list<Waiting>::iterator>> by_addr;
  std::vector<std::list<Waiting>::iterator> all;
  for (auto it = waiting_.begin(); it != waiting_.end(); ++it)
    if (!it->idle && it->phase_start <= old) {
      by_addr[it->conn->addr].push_back(it);
      all.push_back(it);
    }
  auto by_start = [](const auto& a, const auto& b) { return a->phase_start < b->phase_start; };
  std::vector<std::list<Waiting>::iterator> evict;
  for (auto& [addr, v] : by_addr) {
    const auto max = static_cast<std::size_t>(std::max(1, o_.per_address_max));
    if (v.size() <= max) continue;
    std::sort(v.begin(), v.end(), by_start);
    evict.insert(evict.end(), v.begin(), v.end() - static_cast<std::ptrdiff_t>(max));
  }
  for (auto it : evict) {
    it->conn.reset();  // closes the socket; erased below
  }
  const auto total_max = static_cast<std::size_t>(std::max(1, o_.pending_max));
  std::size_t live = all.size() - evict.size();
  if (live > total_max) {
    std::sort(all.begin(), all.end(), by_start);
    for (auto it : all) {
      if (live <= total_max) break;
      if (!it->conn) continue;
      it->conn.reset();
      evict.push_back(it);
      --live;
    }
  }
  for (auto it : evict) waiting_.erase(it);
  if (!evict.empty()) {
    std::lock_guard lock(mu_);
    evicted_ += static_cast<long long>(evict.size());
  }
}

void ConnectionGate::loop() {
  std::vector<pollfd> fds;
  std::vector<std::list<Waiting>::iterator> which;
  char buf[4096];
  while (true) {
    std::vector<std::unique_ptr<Conn>> in;
    {
      std::lock_guard lock(mu_);
      if (stopped_) break;
      in.swap(incoming_);
    }
    for (auto& c : in) {
      const bool fresh = c->requests == 0 && c->buf.empty();
      admit(std::move(c), fresh);
    }
    enforce_caps();
    // Deadlines.
    const auto now = std::chrono::steady_clock::now();
    auto next = now + std::chrono::seconds(1);
    for (auto it = waiting_.begin(); it != waiting_.end();) {
      if (it->deadline <= now) {
        if (!it->idle) {
          static const std::string body =
              R"({"type":"about:blank","title":"Request Timeout","status":408,)"
              R"("detail":"the request head did not arrive in time"})";
          static const std::string k408 =
              "HTTP/1.1 408 Request Timeout\r\nContent-Type: application/problem+json\r\n"
              "Connection: close\r\nContent-Length: " +
              std::to_string(body.size()) + "\r\n\r\n" + body;
          (void)!::send(it->conn->fd, k408.data(), k408.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
          std::lock_guard lock(mu_);
          ++timed_out_;
        }
        it = waiting_.erase(it);
        continue;
      }
      next = std::min(next, it->deadline);
      ++it;
    }
    waiting_count_ = static_cast<int>(waiting_.size());
    fds.clear();
    which.clear();
    fds.push_back({wake_fd_[0], POLLIN, 0});
    for (auto it = waiting_.begin(); it != waiting_.end(); ++it) {
      fds.push_back({it->conn->fd, POLLIN, 0});
      which.push_back(it);
    }
    const auto wait_ms = std::chrono::duration_cast<std::chrono::milliseconds>(next - now).count();
    const int rc =
        ::poll(fds.data(), fds.size(), static_cast<int>(std::max<long long>(1, wait_ms + 1)));
    if (rc < 0) {
      if (errno == EINTR) continue;
      break;
    }
    if (fds[0].revents & POLLIN)
      while (::read(wake_fd_[0], buf, sizeof buf) > 0) {
      }
    for (std::size_t i = 1; i < fds.size(); ++i) {
      if (fds[i].revents == 0) continue;
      auto it = which[i - 1];
      Conn& c = *it->conn;
      const ssize_t n = ::recv(c.fd, buf, sizeof buf, MSG_DONTWAIT);
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) continue;
      if (n <= 0) {
        // The peer closed its side: what it sent is all there is; httplib answers a partial head.
        if (n == 0 && c.pos < c.buf.size()) {
          auto conn = std::move(it->conn);
          waiting_.erase(it);
          ready_(std::move(conn));
        } else {
          waiting_.erase(it);
        }
        continue;
      }
      c.buf.append(buf, static_cast<std::size_t>(n));
      if (it->idle) {  // the first byte of a kept connection's next request: the head's clock
        it->idle = false;
        it->phase_start = std::chrono::steady_clock::now();
        it->deadline =
            it->phase_start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                  std::chrono::duration<double>(o_.head_timeout_s));
      }
      if (head_complete(c)) {
        auto conn = std::move(it->conn);
        waiting_.erase(it);
        ready_(std::move(conn));
      }
    }
  }
  waiting_.clear();
}

}  // namespace colonsim::server::guard
