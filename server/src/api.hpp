#pragma once
// The REST API of docs/api.md under /api/v1, the dashboard's static files at /,
// SSE progress streams, metrics. httplib stays inside the api*.cpp units
// (api_internal.hpp; resolv.h's `_res` trap).
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "colonsim/jobs/executor.hpp"
#include "colonsim/jobs/store.hpp"

namespace colonsim::server {

struct ApiConfig {
  std::string host = "127.0.0.1";
  int port = 8080;                           ///< 0: any free port (see ApiServer::bind)
  int http_threads = 64;                     ///< request thread pool; an SSE stream holds one
  int sse_max = 16;                          ///< open SSE streams; above: 503 + Retry-After
  std::size_t payload_max_bytes = 8u << 20;  ///< larger bodies get 413
  int io_timeout_s = 5;                      ///< s, read and write timeouts
  int keep_alive_s = 1;                      ///< s, idle keep-alive
  /// Requests per keep-alive connection before the server closes it. A pool thread serves one
  /// connection for its lifetime, so this bounds how long a busy client holds a thread when
  /// connections outnumber threads; each close costs the client a reconnect.
  int keep_alive_max_requests = 100;
  /// s: a request head (request line and headers) must arrive whole within this, else 408 and
  /// the connection is closed; heads are awaited off the thread pool (guard::ConnectionGate).
  double head_timeout_s = 10.0;
  /// Connections whose request head is still arriving, per client address; above it the oldest
  /// is closed.
  int per_address_max = 16;
  std::string token;  ///< bearer token; "" disables the check
  /// Without a token, the Host header must name a loopback address or one of these names.
  std::vector<std::string> allowed_hosts;
  /// /metrics and /api/v1/metrics answer without the token (for scrapers that cannot send one).
  bool metrics_without_token = false;
  std::string static_dir;   ///< dashboard files served at /; "" for none
  std::string cors_origin;  ///< Access-Control-Allow-Origin; "" means CORS off
  int max_attempts = 3;     ///< per job
  double sse_poll_s = 0.2;  ///< s, how often a stream looks for changes
  std::string executor_name = "local";
};

class ApiServer {
 public:
  ApiServer(ApiConfig cfg, jobs::Store& store, jobs::Executor& executor);
  ~ApiServer();
  ApiServer(const ApiServer&) = delete;
  ApiServer& operator=(const ApiServer&) = delete;
  /// Binds the socket; returns the port, or -1 on failure.
  int bind();
  /// Serves until stop(). Returns false when the server could not run.
  bool run();
  /// From now on: /health says "stopping", submissions and new SSE streams get 503 +
  /// Retry-After, open streams end; everything else is still served. Safe from any thread.
  void begin_shutdown();
  /// begin_shutdown(), waits (bounded) for open streams to end, stops accepting; safe from any
  /// thread.
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace colonsim::server
