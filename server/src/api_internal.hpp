#pragma once
// Internals of ApiServer (api.hpp), shared by its translation units, one per resource:
//   api.cpp               ApiServer, the route table, health, version, metrics, shared functions
//   api_middleware.cpp    connections (gate, pool) and the rules every request passes: body and
//                         Content-Length rules, Host and Origin, the token, query parameters,
//                         Content-Type, 404/405, errors, the access log and its metrics
//   api_jobs.cpp          /api/v1/jobs...
//   api_studies.cpp       /api/v1/studies...
//   api_calibrations.cpp  /api/v1/calibrations...
//   api_static.cpp        the dashboard's files at / and the OpenAPI document
//   api_events.cpp        the SSE loop of both event streams (jobs, studies)
// The pure rules (loopback, Host, Origin, Content-Type, token, Content-Length, log escaping, the
// connection gate) are in guard.hpp.
//
// This header includes httplib.h, whose <resolv.h> defines the macro `_res`, which breaks Eigen
// and Ceres headers included after it: no unit that includes it may include Eigen, directly or
// through a solver header (model.hpp, mesh.hpp, material.hpp, ...). The jobs/ headers used by the
// api units include none.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <future>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <regex>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "api.hpp"
#include "colonsim/jobs/executor.hpp"
#include "colonsim/jobs/spec.hpp"
#include "colonsim/jobs/store.hpp"
#include "colonsim/jobs/study.hpp"
#include "guard.hpp"

namespace colonsim::server {

namespace api_detail {

using jobs::JobId;
using jobs::JobState;
using nlohmann::json;
using Clock = std::chrono::steady_clock;
constexpr const char* kProblem = "application/problem+json";
constexpr const char* kJson = "application/json";

// ---- shared functions (api.cpp)
const char* status_title(int status);
void problem(httplib::Response& res, int status, const std::string& detail,
             const std::vector<jobs::FieldError>& errors = {}, const std::string& type = "",
             const json& extra = json::object());
void param_problem(httplib::Response& res, const std::string& name, const std::string& message);
void send_json(httplib::Response& res, const json& body, int status = 200);
json time_or_null(double t);
std::optional<JobId> parse_id(const std::string& s);
std::optional<double> parse_decimal(const std::string& s);
bool valid_idempotency_key(const std::string& k);
std::string request_digest(const json& body);
// (api_jobs.cpp)
json job_resource(const jobs::JobRecord& r);

/// What one poll of an event stream read (ApiServer::Impl::event_stream, api_events.cpp).
struct SseSnapshot {
  std::int64_t seq = 0;        ///< the event id; it grows with every change of the resource
  bool terminal = false;       ///< the resource has ended: its event is the stream's last
  std::function<json()> data;  ///< the event's data, made only when the event is sent
};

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

/// Serialised list items (GET /jobs, /calibrations) by job id, each valid while the version
/// (JobItemCache::version: every field of the record that can change) is the one it was made from;
/// the rest of a record (kind, spec) never changes. A page rebuilt after a write (a progress
/// update invalidates every cached page) then serialises only the jobs that changed.
class JobItemCache {
 public:
  using Body = std::shared_ptr<const std::string>;
  /// The record's mutable fields, as bytes: equal versions give equal items.
  static std::string version(const jobs::JobRecord& r);
  Body find(JobId id, const std::string& version) {
    std::lock_guard lock(mu_);
    const auto it = map_.find(id);
    if (it == map_.end() || it->second.version != version) return nullptr;
    return it->second.body;
  }
  void put(JobId id, std::string version, Body body) {
    std::lock_guard lock(mu_);
    if (map_.size() >= kMaxEntries && !map_.contains(id)) map_.clear();
    map_[id] = {std::move(version), std::move(body)};
  }

 private:
  static constexpr std::size_t kMaxEntries = 4096;
  struct Entry {
    std::string version;
    Body body;
  };
  std::mutex mu_;
  std::unordered_map<JobId, Entry> map_;
};

/// The dashboard's files (ApiConfig::static_dir) as they are served (api_static.cpp): each file's
/// bytes, and its brotli and gzip encodings, each made by the first request that needs it and kept
/// in memory; concurrent requests for an encoding not yet made wait for the one making it.
///
/// Made on demand and checked against the file's mtime and size on every request, rather than
/// made once at startup: an edited file is served at once (as httplib's mount point did), and a
/// daemon that never serves the dashboard (most integration tests) never pays for the encodings
/// (brotli and gzip of all of web_static/, about 0.1 CPU-s). Memory is bounded: at most
/// `budget_bytes` of bytes and encodings, the least recently used files dropped first; a file
/// larger than `budget_bytes / 4` is sent from disk as it is, uncompressed and not kept.
class StaticFiles {
 public:
  using Body = std::shared_ptr<const std::string>;
  enum class Encoding { identity, br, gzip };
  /// What to send for one request.
  struct Reply {
    Body body;                   ///< the bytes, encoded as `encoding`; null when `path` is set
    std::string encoding;        ///< "", "br" or "gzip": the Content-Encoding
    std::string etag;            ///< strong, one per file content and encoding
    std::string content_type;    ///< by file extension, as httplib's mount point gave it
    bool compressible = false;   ///< the type is compressed for a client that accepts it
    std::filesystem::path path;  ///< a file too large to keep: send it from here
    std::uintmax_t size = 0;     ///< its size
  };
  explicit StaticFiles(std::string root, std::size_t budget_bytes = std::size_t{64} << 20)
      : root_(std::move(root)), budget_bytes_(budget_bytes), max_file_bytes_(budget_bytes / 4) {}
  /// The file at `url_path` (percent-decoded, "/" first; "/" ends in index.html) encoded as
  /// `enc` when its type is compressible, else as it is; nullopt when no such file is under the
  /// root (a segment ".." is refused).
  std::optional<Reply> get(const std::string& url_path, Encoding enc);
  /// br, else gzip, else identity, by the Accept-Encoding header (q=0 refuses a coding).
  static Encoding choose_encoding(const std::string& accept_encoding);
  /// `etag` is one of the If-None-Match header's entity tags (weak comparison), or it is "*".
  static bool etag_matches(const std::string& if_none_match, const std::string& etag);

 private:
  struct Entry {
    std::filesystem::file_time_type mtime;
    std::uintmax_t size = 0;
    std::string digest;                   ///< of the bytes, for the ETag
    Body raw;                             ///< the file's bytes
    std::shared_future<Body> encoded[2];  ///< br, gzip; invalid until asked for
    std::size_t bytes = 0;                ///< raw and encodings made, for the budget
    std::uint64_t last_use = 0;
  };
  [[nodiscard]] std::optional<std::filesystem::path> resolve(const std::string& url_path) const;
  void evict_locked(const std::string& keep);
  std::string root_;
  std::size_t budget_bytes_, max_file_bytes_;
  std::mutex mu_;
  std::unordered_map<std::string, std::shared_ptr<Entry>> map_;
  std::size_t bytes_ = 0;
  std::uint64_t tick_ = 0;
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

}  // namespace api_detail

// The api units share these names (they were one file's).
using namespace api_detail;  // NOLINT(google-build-using-namespace)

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
  JobItemCache job_items;                ///< items of GET /jobs pages
  std::unique_ptr<StaticFiles> statics;  ///< null without a static directory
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

  // Metrics: requests by status, latency histogram.
  std::mutex metrics_mu;
  std::map<int, long long> requests_by_status;
  static constexpr double kLatencyBounds[] = {0.001, 0.0025, 0.005, 0.01, 0.025,
                                              0.05,  0.1,    0.5,   1,    5};
  long long latency_counts[std::size(kLatencyBounds) + 1] = {};
  double latency_sum = 0.0;

  Impl(ApiConfig c, jobs::Store& s, jobs::Executor& e);
  /// The route table (api.cpp): the middleware first, the static files last.
  void setup();

  // ---- api_middleware.cpp
  /// Connections, the thread pool and the handlers every request passes (pre-routing, errors,
  /// exceptions, the access log), and CORS preflights.
  void install_middleware();
  Route& note_route(const std::string& pattern, bool get, bool post);
  std::optional<std::pair<std::string, std::string>> unknown_param(
      const httplib::Request& req) const;
  bool post_route(const std::string& path) const;
  std::string allowed_methods(const std::string& path) const;
  bool needs_token(const httplib::Request& req) const;
  bool refused_by_host_or_origin(const httplib::Request& req, httplib::Response& res) const;
  static bool json_body_or_none(const httplib::Request& req);
  static bool has_no_body(const httplib::Request& req);
  static void close_after(httplib::Response& res, bool write_body = true);
  static void body_not_allowed(const httplib::Request& req, httplib::Response& res,
                               const std::string& header);
  void serve_bodyless(const httplib::Request& req, httplib::Response& res);
  void serve_connection(std::unique_ptr<guard::Conn> c);

  // ---- api_static.cpp
  /// The dashboard's files at / (cfg.static_dir), from `statics`; set up after the API routes.
  void mount_static();
  void static_file(const httplib::Request& req, httplib::Response& res);
  void openapi(const httplib::Request& req, httplib::Response& res);

  // ---- api.cpp: functions the resources share, and the service endpoints
  std::optional<json> read_body(const httplib::Request& req, httplib::Response& res);
  /// A POST that queues work, as read by begin_submit.
  template <class Parsed>
  struct Submission {
    std::string key;  ///< its Idempotency-Key; "" without one
    json body;
    Parsed parsed;  ///< `parse(body)`, valid
  };
  /// The start that POST /jobs, /studies and /calibrations share, in this order: 503 while the
  /// daemon stops, 400 for an invalid Idempotency-Key, 400 for a body that is not JSON, then
  /// `parse(body)` (a result with `errors`, as jobs::SpecParse), and 422 "the <what> is invalid"
  /// of problem type `type` with its errors when it has any. nullopt once one of these answered.
  /// (Content-Length, Content-Type and the token are checked before, by the middleware.)
  template <class Parse>
  auto begin_submit(const httplib::Request& req, httplib::Response& res, const char* what,
                    const char* type, Parse parse)
      -> std::optional<Submission<decltype(parse(std::declval<const json&>()))>> {
    if (shutting_down) {
      stopping(res);
      return std::nullopt;
    }
    std::string key = req.get_header_value("Idempotency-Key");
    if (req.has_header("Idempotency-Key") && !valid_idempotency_key(key)) {
      bad_idempotency_key(res);
      return std::nullopt;
    }
    auto body = read_body(req, res);
    if (!body) return std::nullopt;
    auto parsed = parse(std::as_const(*body));
    if (!parsed.errors.empty()) {
      problem(res, 422, std::string("the ") + what + " is invalid", parsed.errors, type);
      return std::nullopt;
    }
    return Submission<decltype(parsed)>{std::move(key), std::move(*body), std::move(parsed)};
  }
  /// The 202 of a submission the store took: `Location: location`, `Idempotent-Replayed: true`
  /// when `created` is false (an Idempotency-Key sent again with its body), and `body`.
  static void accepted(httplib::Response& res, const std::string& location, bool created,
                       const json& body);
  static void stopping(httplib::Response& res);
  jobs::SubmitOutcome submit_idempotent(jobs::SubmitRequest& sr, const std::string& key,
                                        const nlohmann::json& body);
  static void bad_idempotency_key(httplib::Response& res);
  static void idempotency_conflict(httplib::Response& res, const std::string& key,
                                   const std::string& what, const std::string& path);
  static bool page_params(const httplib::Request& req, httplib::Response& res, int& page_size,
                          std::optional<JobId>& before);
  static bool wants_csv(const httplib::Request& req, httplib::Response& res, bool& csv);
  void health(const httplib::Request&, httplib::Response& res);
  void version(const httplib::Request&, httplib::Response& res);
  void metrics(const httplib::Request&, httplib::Response& res);

  // ---- api_events.cpp
  void event_stream(const httplib::Request& req, httplib::Response& res,
                    std::function<std::optional<SseSnapshot>()> poll);

  // ---- api_jobs.cpp
  json job_body(const jobs::JobRecord& r);
  json final_event(const jobs::JobRecord& r);
  std::optional<jobs::JobRecord> path_job(const httplib::Request& req, httplib::Response& res);
  void submit_job(const httplib::Request& req, httplib::Response& res);
  void list_jobs(const httplib::Request& req, httplib::Response& res);
  void list_page(const httplib::Request& req, httplib::Response& res, jobs::JobFilter filter,
                 const char* key, const std::function<std::string(const jobs::JobRecord&)>& item);
  std::shared_ptr<const std::string> job_item(const jobs::JobRecord& r);
  void get_job(const httplib::Request& req, httplib::Response& res);
  void cancel_job(const httplib::Request& req, httplib::Response& res);
  void job_result(const httplib::Request& req, httplib::Response& res);
  void job_series(const httplib::Request& req, httplib::Response& res, const char* group);
  static bool no_simulation(const jobs::JobRecord& rec, httplib::Response& res, const char* what);
  void job_mesh(const httplib::Request& req, httplib::Response& res);
  void job_frames(const httplib::Request& req, httplib::Response& res);
  void job_vtk(const httplib::Request& req, httplib::Response& res);
  void events(const httplib::Request& req, httplib::Response& res);

  // ---- api_calibrations.cpp
  void list_calibrations(const httplib::Request& req, httplib::Response& res);
  std::optional<jobs::JobRecord> path_calibration(const httplib::Request& req,
                                                  httplib::Response& res);
  json calibration_resource(const jobs::JobRecord& rec);
  void submit_calibration(const httplib::Request& req, httplib::Response& res);
  void get_calibration(const httplib::Request& req, httplib::Response& res);
  void predict_calibration(const httplib::Request& req, httplib::Response& res);

  // ---- api_studies.cpp
  json study_warnings(const jobs::StudyRecord& study);
  void submit_study(const httplib::Request& req, httplib::Response& res);
  void list_studies(const httplib::Request& req, httplib::Response& res);
  void get_study(const httplib::Request& req, httplib::Response& res, bool table);
  json study_overview(const jobs::StudyRecord& study, const std::vector<jobs::StudyJob>& js,
                      std::int64_t* seq = nullptr);
  void study_events(const httplib::Request& req, httplib::Response& res);
  void cancel_study(const httplib::Request& req, httplib::Response& res);
};

}  // namespace colonsim::server
