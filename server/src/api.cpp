// ApiServer: the route table, the functions the resources share (problem bodies, parameter
// parsing, idempotent submission, paging), and the service endpoints /health, /version and
// /metrics. Each resource and the middleware have their own unit (api_internal.hpp).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <iterator>
#include <regex>
#include <thread>

#include <sqlite3.h>
#include <spdlog/spdlog.h>

#include "api_internal.hpp"
#include "colonsim/version.hpp"

namespace colonsim::server {

namespace api_detail {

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
             const std::vector<jobs::FieldError>& errors, const std::string& type,
             const json& extra) {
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
/// so clients read every 400 the same way (docs/api.md, "Errors"); errors[].parameter names it
/// too.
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

void send_json(httplib::Response& res, const json& body, int status) {
  res.status = status;
  res.set_content(body.dump(-1, ' ', false, json::error_handler_t::replace), kJson);
}

json time_or_null(double t) {
  return t > 0 ? json(jobs::format_time(t)) : json(nullptr);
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

bool valid_idempotency_key(const std::string& k) {
  if (k.empty() || k.size() > 200) return false;
  for (unsigned char c : k)
    if (c < 0x21 || c > 0x7e) return false;
  return true;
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

}  // namespace api_detail

ApiServer::Impl::Impl(ApiConfig c, jobs::Store& s, jobs::Executor& e)
    : cfg(std::move(c)), store(s), executor(e) {
  setup();
}

void ApiServer::Impl::setup() {
  install_middleware();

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
  get("/api/v1/openapi.json", [](Impl* s, const auto& q, auto& r) { s->openapi(q, r); });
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
  mount_static();  // last: it serves the GET paths no route above serves
}

std::optional<json> ApiServer::Impl::read_body(const httplib::Request& req,
                                               httplib::Response& res) {
  std::string err, pointer;
  auto body = jobs::parse_json_body(req.body, err, pointer);
  if (!body) problem(res, 400, err, {{pointer, err}}, "malformed-json");
  return body;
}

void ApiServer::Impl::accepted(httplib::Response& res, const std::string& location, bool created,
                               const json& body) {
  res.set_header("Location", location);
  if (!created) res.set_header("Idempotent-Replayed", "true");
  send_json(res, body, 202);
}

/// 503 while the daemon stops: a client retries against the restarted daemon.
void ApiServer::Impl::stopping(httplib::Response& res) {
  res.set_header("Retry-After", "5");
  problem(res, 503, "the daemon is shutting down");
}

/// Queues `sr` under an optional Idempotency-Key; the key is bound to the body's digest.
jobs::SubmitOutcome ApiServer::Impl::submit_idempotent(jobs::SubmitRequest& sr,
                                                       const std::string& key,
                                                       const nlohmann::json& body) {
  sr.max_attempts = cfg.max_attempts;
  sr.idempotency_key = key;
  sr.request_hash = request_digest(body);
  return store.submit(sr);
}

/// errors[].pointer "/Idempotency-Key": into the headers taken as one object (as for query
/// parameters, param_problem).
void ApiServer::Impl::bad_idempotency_key(httplib::Response& res) {
  problem(res, 400, "the Idempotency-Key header is invalid",
          {{"/Idempotency-Key", "must be 1 to 200 visible ASCII characters"}});
}

/// `what` and `path` name the resource the key was first used for ("job 12",
/// "/api/v1/jobs/12"); the problem's `existing` member is its path.
void ApiServer::Impl::idempotency_conflict(httplib::Response& res, const std::string& key,
                                           const std::string& what, const std::string& path) {
  problem(res, 422,
          "Idempotency-Key '" + key + "' was used for a different request body: " + what + " (" +
              path + "); send that body again to get it, or use another key",
          {}, "idempotency-key-reused", {{"existing", path}});
}

/// page_size (1..100) and page_token query parameters; false after a 400 problem.
bool ApiServer::Impl::page_params(const httplib::Request& req, httplib::Response& res,
                                  int& page_size, std::optional<JobId>& before) {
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

/// ?format=json|csv into `csv`; without it, CSV when the Accept header names text/csv (and
/// not application/json before it). False after a 400 problem (pointer /format).
bool ApiServer::Impl::wants_csv(const httplib::Request& req, httplib::Response& res, bool& csv) {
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

void ApiServer::Impl::health(const httplib::Request&, httplib::Response& res) {
  const auto st = executor.stats();
  send_json(res, {{"status", shutting_down ? "stopping" : "ok"},
                  {"queue_depth", store.queue_depth()},
                  {"executor",
                   {{"name", executor.name()}, {"running", st.running}, {"capacity", st.capacity}}},
                  {"uptime_s", std::chrono::duration<double>(Clock::now() - started).count()}});
}

void ApiServer::Impl::version(const httplib::Request&, httplib::Response& res) {
  send_json(res, {{"version", kVersion},
                  {"commit", kGitCommit},
                  {"api", "v1"},
                  {"sqlite", sqlite3_libversion()},
                  {"httplib", CPPHTTPLIB_VERSION},
                  {"compiler", __VERSION__},
                  {"executor", executor.name()}});
}

void ApiServer::Impl::metrics(const httplib::Request&, httplib::Response& res) {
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
    line("colonsim_http_request_duration_seconds_bucket{le=\"" + le + "\"} " + std::to_string(cum));
  }
  line(fmt::format("colonsim_http_request_duration_seconds_sum {}", latency_sum));
  line("colonsim_http_request_duration_seconds_count " + std::to_string(cum));
  line("# HELP colonsim_sse_streams Open SSE streams.");
  line("# TYPE colonsim_sse_streams gauge");
  line("colonsim_sse_streams " + std::to_string(sse_open.load()));
  res.set_content(out, "text/plain; version=0.0.4");
}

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
