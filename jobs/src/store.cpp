#include "colonsim/jobs/store.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <mutex>
#include <optional>
#include <unordered_map>

#include "sqlite_db.hpp"

namespace colonsim::jobs {

using nlohmann::json;
using sql::Db;
using sql::Stmt;
using sql::Tx;

namespace {

constexpr double kMm = 1e3;  // mm per m

// Migration i brings user_version from i to i + 1.
const char* const kMigrations[] = {
    R"sql(
CREATE TABLE studies(
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  request TEXT NOT NULL,
  reference TEXT NOT NULL,
  created_at REAL NOT NULL);
CREATE TABLE jobs(
  id INTEGER PRIMARY KEY AUTOINCREMENT,
  kind TEXT NOT NULL CHECK (kind IN ('simulation', 'calibration')),
  state TEXT NOT NULL CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  priority INTEGER NOT NULL DEFAULT 0,
  attempt INTEGER NOT NULL DEFAULT 0,
  max_attempts INTEGER NOT NULL DEFAULT 3 CHECK (max_attempts >= 1),
  lease_until REAL,
  worker_id TEXT,
  executor TEXT,
  executor_ref TEXT,
  cancel_requested INTEGER NOT NULL DEFAULT 0,
  idempotency_key TEXT UNIQUE,
  request_hash TEXT,
  spec TEXT NOT NULL,
  study_id INTEGER REFERENCES studies(id),
  progress_fraction REAL NOT NULL DEFAULT 0,
  progress_sim_time_s REAL NOT NULL DEFAULT 0,
  progress_step INTEGER NOT NULL DEFAULT 0,
  progress_eta_s REAL NOT NULL DEFAULT 0,
  created_at REAL NOT NULL,
  started_at REAL,
  finished_at REAL,
  updated_at REAL NOT NULL,
  error_code TEXT,
  error_message TEXT,
  event_seq INTEGER NOT NULL DEFAULT 0);
CREATE INDEX jobs_claim ON jobs(state, priority DESC, id);
CREATE INDEX jobs_study ON jobs(study_id);
CREATE TABLE results(job_id INTEGER PRIMARY KEY REFERENCES jobs(id), summary TEXT NOT NULL);
CREATE TABLE series_chunks(
  job_id INTEGER NOT NULL REFERENCES jobs(id),
  seq INTEGER NOT NULL,
  columns TEXT NOT NULL,
  PRIMARY KEY (job_id, seq));
CREATE TABLE meshes(job_id INTEGER PRIMARY KEY REFERENCES jobs(id), mesh TEXT NOT NULL);
CREATE TABLE frames(
  job_id INTEGER NOT NULL REFERENCES jobs(id),
  idx INTEGER NOT NULL,
  t_s REAL NOT NULL,
  colon BLOB NOT NULL,
  scope BLOB NOT NULL,
  PRIMARY KEY (job_id, idx));
)sql",
    R"sql(
ALTER TABLE studies ADD COLUMN idempotency_key TEXT;
ALTER TABLE studies ADD COLUMN request_hash TEXT;
CREATE UNIQUE INDEX studies_idempotency ON studies(idempotency_key);
)sql",
    // Claim order: priority, then dispatch_key (NULL: the id). A study's jobs get a permutation
    // of their own ids, so studies stay first come, first served among themselves.
    R"sql(
ALTER TABLE jobs ADD COLUMN dispatch_key INTEGER;
CREATE INDEX jobs_dispatch ON jobs(state, priority DESC, dispatch_key);
)sql",
    // Calibrations get their own Idempotency-Key space (stored_key): their keys so far shared
    // the simulation jobs' column as given.
    R"sql(
UPDATE jobs SET idempotency_key = 'calibration ' || idempotency_key
  WHERE kind = 'calibration' AND idempotency_key IS NOT NULL;
)sql",
    // daemon_crashes: requeues of a job whose daemon died while it ran, counted apart from its
    // attempts (kMaxDaemonCrashes). jobs_state_id: GET /jobs?state= pages newest first.
    R"sql(
ALTER TABLE jobs ADD COLUMN daemon_crashes INTEGER NOT NULL DEFAULT 0;
CREATE INDEX jobs_state_id ON jobs(state, id);
)sql",
};

/// An Idempotency-Key as stored in jobs.idempotency_key: a simulation job's as given, another
/// kind's prefixed by the kind and a space, so that each kind has its own keys as studies have
/// theirs (their own table). The API takes keys of visible ASCII only (no space), so a
/// simulation job's key cannot spell a calibration's stored one.
std::string stored_key(const std::string& kind, const std::string& key) {
  return kind == "simulation" ? key : kind + " " + key;
}

constexpr const char* kJobColumns =
    "id, kind, state, priority, attempt, max_attempts, lease_until, worker_id, executor, "
    "executor_ref, cancel_requested, idempotency_key, spec, study_id, progress_fraction, "
    "progress_sim_time_s, progress_step, progress_eta_s, created_at, started_at, finished_at, "
    "updated_at, error_code, error_message, event_seq, daemon_crashes";

// Lease guard: parameters ?1 id, ?2 worker_id, ?3 attempt.
#define LEASE_GUARD " WHERE id = ?1 AND worker_id = ?2 AND attempt = ?3 AND state = 'running'"

JobRecord read_job(const Stmt& s) {
  JobRecord r;
  r.id = s.i64(0);
  r.kind = s.text(1);
  r.state = parse_state(s.text(2)).value_or(JobState::failed);
  r.priority = static_cast<int>(s.i64(3));
  r.attempt = static_cast<int>(s.i64(4));
  r.max_attempts = static_cast<int>(s.i64(5));
  r.lease_until = s.is_null(6) ? 0.0 : s.f64(6);
  r.worker_id = s.text(7);
  r.executor = s.text(8);
  r.executor_ref = s.text(9);
  r.cancel_requested = s.i64(10) != 0;
  r.idempotency_key = s.text(11);
  if (r.kind != "simulation" && r.idempotency_key.rfind(r.kind + " ", 0) == 0)
    r.idempotency_key.erase(0, r.kind.size() + 1);
  r.spec = json::parse(s.text(12), nullptr, false);
  if (!s.is_null(13)) r.study_id = s.i64(13);
  r.progress.fraction = s.f64(14);
  r.progress.sim_time_s = s.f64(15);
  r.progress.step = s.i64(16);
  r.progress.eta_s = s.f64(17);
  r.created_at = s.f64(18);
  r.started_at = s.is_null(19) ? 0.0 : s.f64(19);
  r.finished_at = s.is_null(20) ? 0.0 : s.f64(20);
  r.updated_at = s.f64(21);
  r.error_code = s.text(22);
  r.error_message = s.text(23);
  r.event_seq = s.i64(24);
  r.daemon_crashes = static_cast<int>(s.i64(25));
  return r;
}

/// SQL: the spec's `field` matches parameter ?n, a preset's name (stored as a JSON string) or
/// "custom" (any object); true when ?n is NULL.
std::string preset_or_custom(const std::string& field, int n) {
  const std::string p = "?" + std::to_string(n);
  const std::string path = "'$." + field + "'";
  return "(" + p + " IS NULL OR CASE WHEN json_valid(spec) THEN CASE WHEN " + p +
         " = 'custom' THEN json_type(spec, " + path + ") = 'object' ELSE json_type(spec, " + path +
         ") = 'text' AND json_extract(spec, " + path + ") = " + p + " END ELSE 0 END)";
}

std::string jobs_select(const std::string& tail) {
  return std::string("SELECT ") + kJobColumns + " FROM jobs " + tail;
}

void bind_lease(Stmt& s, const Lease& l) {
  s.bind(1, l.id).bind(2, l.worker_id).bind(3, l.attempt);
}

class SqliteStore final : public Store {
 public:
  explicit SqliteStore(const std::string& path) : path_(path), writer_(path) { migrate(); }

  SubmitOutcome submit(const SubmitRequest& req) override {
    std::lock_guard lock(write_mu_);
    Tx tx(writer_);
    SubmitOutcome out = insert_job(req);
    tx.commit();
    return out;
  }

  std::optional<JobRecord> get(JobId id) override {
    auto r = reader();
    static const std::string q = jobs_select("WHERE id = ?1");
    auto s = r->prepare(q.c_str());
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return read_job(s);
  }

  JobPage list_jobs(const JobFilter& f, int page_size, std::optional<JobId> before) override {
    page_size = std::clamp(page_size, 1, 1000);
    auto r = reader();
    // The spec filters read the stored spec with SQLite's JSON functions, inside CASE so that a
    // spec that is not JSON (none is written so) never raises: it does not match. A preset is
    // stored by name (a JSON string), a custom scope, material or mesh as an object.
    static const std::string q = jobs_select(
        "WHERE (?1 IS NULL OR state = ?1) AND (?4 = '' OR kind = ?4) AND id < ?2 "
        "AND " +
        preset_or_custom("scope", 5) +
        " AND (?6 IS NULL OR CASE WHEN json_valid(spec) THEN "
        "json_type(spec, '$.beta_deg') IN ('integer', 'real') "
        "AND abs(json_extract(spec, '$.beta_deg') - ?6) <= ?10 ELSE 0 END) "
        "AND " +
        preset_or_custom("material", 7) + " AND " + preset_or_custom("mesh", 8) +
        " AND (?9 IS NULL OR study_id = ?9) "
        "ORDER BY id DESC LIMIT ?3");
    auto s = r->prepare(q.c_str());
    if (f.state) s.bind(1, to_string(*f.state));
    s.bind(2, before.value_or(INT64_MAX)).bind(3, page_size + 1).bind(4, f.kind);
    if (f.scope) s.bind(5, *f.scope);
    if (f.beta_deg) s.bind(6, *f.beta_deg);
    if (f.material) s.bind(7, *f.material);
    if (f.mesh) s.bind(8, *f.mesh);
    if (f.study_id) s.bind(9, *f.study_id);
    s.bind(10, kBetaFilterToleranceDeg);
    JobPage page;
    while (s.step()) page.jobs.push_back(read_job(s));
    if (static_cast<int>(page.jobs.size()) > page_size) {
      page.jobs.pop_back();
      page.next_before = page.jobs.back().id;
    }
    return page;
  }

  std::vector<JobRecord> jobs_in_state(JobState state, const std::string& executor) override {
    auto r = reader();
    static const std::string q =
        jobs_select("WHERE state = ?1 AND (?2 = '' OR executor = ?2) ORDER BY id");
    auto s = r->prepare(q.c_str());
    s.bind(1, to_string(state)).bind(2, executor);
    std::vector<JobRecord> out;
    while (s.step()) out.push_back(read_job(s));
    return out;
  }

  std::optional<Lease> claim(const std::string& executor, const std::string& worker_id,
                             const std::vector<std::string>& kinds, double lease_s) override {
    std::lock_guard lock(write_mu_);
    Tx tx(writer_);
    const double now = now_unix_s();
    auto s = writer_.prepare(
        "UPDATE jobs SET state = 'running', attempt = attempt + 1, lease_until = ?1, "
        "worker_id = ?2, executor = ?3, executor_ref = NULL, started_at = ?4, updated_at = ?4, "
        "progress_fraction = 0, progress_sim_time_s = 0, progress_step = 0, progress_eta_s = 0, "
        "error_code = NULL, error_message = NULL, event_seq = event_seq + 1 "
        "WHERE id IN (SELECT id FROM jobs WHERE state = 'queued' AND cancel_requested = 0 AND "
        "(kind = ?5 OR kind = ?6) ORDER BY priority DESC, COALESCE(dispatch_key, id), id LIMIT 1) "
        "RETURNING id, attempt");
    s.bind(1, now + lease_s).bind(2, worker_id).bind(3, executor).bind(4, now);
    s.bind(5, kinds.empty() ? std::string("simulation") : kinds[0]);
    s.bind(6, kinds.size() > 1 ? kinds[1] : (kinds.empty() ? std::string("simulation") : kinds[0]));
    if (!s.step()) return std::nullopt;
    Lease l{s.i64(0), worker_id, static_cast<int>(s.i64(1))};
    while (s.step()) {
    }
    delete_outputs(l.id);
    tx.commit();
    set_deadline(l, lease_s);
    return l;
  }

  bool heartbeat(const Lease& l, double lease_s) override {
    std::lock_guard lock(write_mu_);
    Tx tx(writer_);
    auto s = writer_.prepare("UPDATE jobs SET lease_until = ?4" LEASE_GUARD);
    bind_lease(s, l);
    s.bind(4, now_unix_s() + lease_s);
    const bool ok = s.exec() == 1;
    tx.commit();
    if (ok) set_deadline(l, lease_s);
    return ok;
  }

  bool set_executor_ref(const Lease& l, const std::string& ref) override {
    std::lock_guard lock(write_mu_);
    Tx tx(writer_);
    auto s = writer_.prepare("UPDATE jobs SET executor_ref = ?4" LEASE_GUARD);
    bind_lease(s, l);
    s.bind(4, ref);
    const bool ok = s.exec() == 1;
    tx.commit();
    return ok;
  }

  bool record_progress(const Lease& l, const Progress& p, const std::vector<Sample>& samples,
                       const std::vector<StoredFrame>& frames) override {
    std::lock_guard lock(write_mu_);
    Tx tx(writer_);
    {
      auto s = writer_.prepare(
          "UPDATE jobs SET progress_fraction = ?4, progress_sim_time_s = ?5, progress_step = ?6, "
          "progress_eta_s = ?7, updated_at = ?8, event_seq = event_seq + 1" LEASE_GUARD);
      bind_lease(s, l);
      s.bind(4, finite_or(p.fraction, 0.0)).bind(5, finite_or(p.sim_time_s, 0.0));
      s.bind(6, static_cast<std::int64_t>(p.step)).bind(7, finite_or(p.eta_s, 0.0));
      s.bind(8, now_unix_s());
      if (s.exec() != 1) return false;
    }
    if (!samples.empty()) insert_chunk(l.id, samples_to_columns(samples));
    for (const auto& f : frames) insert_frame(l.id, f);
    tx.commit();
    return true;
  }

  bool append_series(const Lease& l, const json& columns) override {
    std::lock_guard lock(write_mu_);
    Tx tx(writer_);
    if (!owns(l)) return false;
    insert_chunk(l.id, columns);
    tx.commit();
    return true;
  }

  bool put_mesh(const Lease& l, const json& mesh) override {
    std::lock_guard lock(write_mu_);
    Tx tx(writer_);
    if (!owns(l)) return false;
    auto s = writer_.prepare("INSERT OR REPLACE INTO meshes(job_id, mesh) VALUES (?1, ?2)");
    s.bind(1, l.id).bind(2, mesh.dump());
    s.exec();
    tx.commit();
    return true;
  }

  bool finish_succeeded(const Lease& l, const json& result) override {
    std::lock_guard lock(write_mu_);
    Tx tx(writer_);
    if (!end_job(l, "succeeded", "", "")) return false;
    auto s = writer_.prepare("INSERT OR REPLACE INTO results(job_id, summary) VALUES (?1, ?2)");
    s.bind(1, l.id).bind(2, result.dump());
    s.exec();
    tx.commit();
    return true;
  }

  bool finish_failed(const Lease& l, const std::string& code, const std::string& message) override {
    std::lock_guard lock(write_mu_);
    Tx tx(writer_);
    if (!end_job(l, "failed", code, message)) return false;
    tx.commit();
    return true;
  }

  bool finish_cancelled(const Lease& l) override {
    std::lock_guard lock(write_mu_);
    Tx tx(writer_);
    if (!end_job(l, "cancelled", "cancelled", "cancelled on request")) return false;
    tx.commit();
    return true;
  }

  bool release(const Lease& l) override {
    std::lock_guard lock(write_mu_);
    Tx tx(writer_);
    {
      // Its cancel was requested before the worker stopped: end it as asked. Back in the queue
      // with the flag set, claim() would never take it again.
      auto c = writer_.prepare(
          "UPDATE jobs SET state = 'cancelled', lease_until = NULL, finished_at = ?4, "
          "updated_at = ?4, error_code = 'cancelled', error_message = 'cancelled on request', "
          "event_seq = event_seq + 1" LEASE_GUARD " AND cancel_requested = 1");
      bind_lease(c, l);
      c.bind(4, now_unix_s());
      if (c.exec() == 1) {
        tx.commit();
        return true;
      }
    }
    auto s = writer_.prepare(
        "UPDATE jobs SET state = 'queued', attempt = attempt - 1, lease_until = NULL, "
        "worker_id = NULL, executor_ref = NULL, progress_fraction = 0, progress_sim_time_s = 0, "
        "progress_step = 0, progress_eta_s = 0, updated_at = ?4, event_seq = event_seq + "
        "1" LEASE_GUARD);
    bind_lease(s, l);
    s.bind(4, now_unix_s());
    if (s.exec() != 1) return false;
    delete_outputs(l.id);
    tx.commit();
    return true;
  }

  std::optional<JobState> request_cancel(JobId id) override {
    std::lock_guard lock(write_mu_);
    Tx tx(writer_);
    const double now = now_unix_s();
    {
      auto s = writer_.prepare(
          "UPDATE jobs SET state = 'cancelled', cancel_requested = 1, finished_at = ?2, "
          "updated_at = ?2, error_code = 'cancelled', error_message = 'cancelled on request', "
          "event_seq = event_seq + 1 WHERE id = ?1 AND state = 'queued'");
      s.bind(1, id).bind(2, now);
      s.exec();
    }
    {
      auto s = writer_.prepare(
          "UPDATE jobs SET cancel_requested = 1, updated_at = ?2, event_seq = event_seq + 1 "
          "WHERE id = ?1 AND state = 'running' AND cancel_requested = 0");
      s.bind(1, id).bind(2, now);
      s.exec();
    }
    auto s = writer_.prepare("SELECT state FROM jobs WHERE id = ?1");
    s.bind(1, id);
    std::optional<JobState> st;
    if (s.step()) st = parse_state(s.text(0));
    while (s.step()) {
    }
    tx.commit();
    return st;
  }

  std::vector<Lease> cancel_requests(const std::string& executor) override {
    auto r = reader();
    auto s = r->prepare(
        "SELECT id, worker_id, attempt FROM jobs WHERE state = 'running' AND cancel_requested = 1 "
        "AND executor = ?1");
    s.bind(1, executor);
    std::vector<Lease> out;
    while (s.step()) out.push_back({s.i64(0), s.text(1), static_cast<int>(s.i64(2))});
    return out;
  }

  int requeue_expired(const std::string& own_worker_prefix) override {
    std::lock_guard lock(write_mu_);
    Tx tx(writer_);
    const double now = now_unix_s();
    const auto steady_now = std::chrono::steady_clock::now();
    std::vector<JobId> expired;
    {
      auto s = writer_.prepare(
          "SELECT id, worker_id, attempt, lease_until FROM jobs WHERE state = 'running'");
      std::lock_guard dl(deadline_mu_);
      while (s.step()) {
        const JobId id = s.i64(0);
        const std::string worker = s.text(1);
        if (!own_worker_prefix.empty() && worker.rfind(own_worker_prefix, 0) == 0) continue;
        const auto it = deadlines_.find(id);
        const bool ours = it != deadlines_.end() && it->second.worker_id == worker &&
                          it->second.attempt == static_cast<int>(s.i64(2));
        if (ours ? it->second.deadline < steady_now : (!s.is_null(3) && s.f64(3) < now))
          expired.push_back(id);
      }
    }
    int n = 0;
    for (JobId id : expired) n += requeue_one(id, now);
    tx.commit();
    return n;
  }

  int recover_orphans(const std::string& executor) override {
    int n = 0;
    {
      // The daemon that ran them died: requeued without using up an attempt, failed once they
      // took down kMaxDaemonCrashes daemons (a job that crashes its daemon itself).
      std::lock_guard lock(write_mu_);
      Tx tx(writer_);
      const double now = now_unix_s();
      const std::string c = " WHERE state = 'running' AND executor = ?2";
      static const std::string q1 =
          "UPDATE jobs SET state = 'cancelled', lease_until = NULL, finished_at = ?1, "
          "updated_at = ?1, error_code = 'cancelled', error_message = 'cancelled on request', "
          "event_seq = event_seq + 1" +
          c + " AND cancel_requested = 1";
      static const std::string q2 =
          "UPDATE jobs SET state = 'failed', lease_until = NULL, finished_at = ?1, "
          "updated_at = ?1, daemon_crashes = daemon_crashes + 1, error_code = 'daemon_crashes', "
          "error_message = 'the daemon running this job died ' || (daemon_crashes + 1) || "
          "' times while it ran (limit ' || ?3 || '): it may be what crashes it', "
          "event_seq = event_seq + 1" +
          c + " AND daemon_crashes + 1 >= ?3";
      static const std::string q3 =
          "UPDATE jobs SET state = 'queued', attempt = max(0, attempt - 1), lease_until = NULL, "
          "worker_id = NULL, executor_ref = NULL, daemon_crashes = daemon_crashes + 1, "
          "progress_fraction = 0, progress_sim_time_s = 0, progress_step = 0, "
          "progress_eta_s = 0, updated_at = ?1, event_seq = event_seq + 1" +
          c;
      for (const auto* q : {&q1, &q2, &q3}) {
        auto s = writer_.prepare(q->c_str());
        s.bind(1, now).bind(2, executor);
        if (q == &q2) s.bind(3, kMaxDaemonCrashes);
        n += s.exec();
      }
      tx.commit();
    }
    // Queued with its cancel requested: left so by release() before it cancelled such jobs.
    // claim() skips them, so they would stay queued for ever.
    std::lock_guard lock(write_mu_);
    Tx tx(writer_);
    auto s = writer_.prepare(
        "UPDATE jobs SET state = 'cancelled', lease_until = NULL, finished_at = ?1, "
        "updated_at = ?1, error_code = 'cancelled', error_message = 'cancelled on request', "
        "event_seq = event_seq + 1 WHERE state = 'queued' AND cancel_requested = 1");
    s.bind(1, now_unix_s());
    n += s.exec();
    tx.commit();
    return n;
  }

  std::optional<json> result(JobId id) override {
    auto r = reader();
    auto s = r->prepare("SELECT summary FROM results WHERE job_id = ?1");
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return json::parse(s.text(0), nullptr, false);
  }

  json series(JobId id) override {
    auto r = reader();
    auto s = r->prepare("SELECT columns FROM series_chunks WHERE job_id = ?1 ORDER BY seq");
    s.bind(1, id);
    json out = {{"energies", json::object()}, {"deformation", json::object()}};
    while (s.step()) {
      const json chunk = json::parse(s.text(0), nullptr, false);
      if (!chunk.is_object()) continue;
      for (const char* group : {"energies", "deformation"}) {
        if (!chunk.contains(group) || !chunk[group].is_object()) continue;
        for (const auto& [name, col] : chunk[group].items()) {
          if (!col.is_array()) continue;
          json& dst = out[group][name];
          if (dst.is_null()) dst = json::array();
          for (const auto& v : col) dst.push_back(v);
        }
      }
    }
    return out;
  }

  std::optional<json> mesh(JobId id) override {
    auto r = reader();
    auto s = r->prepare("SELECT mesh FROM meshes WHERE job_id = ?1");
    s.bind(1, id);
    if (!s.step()) return std::nullopt;
    return json::parse(s.text(0), nullptr, false);
  }

  std::vector<double> frame_times(JobId id) override {
    auto r = reader();
    auto s = r->prepare("SELECT t_s FROM frames WHERE job_id = ?1 ORDER BY idx");
    s.bind(1, id);
    std::vector<double> out;
    while (s.step()) out.push_back(s.f64(0));
    return out;
  }

  std::optional<StoredFrame> frame_nearest(JobId id, double t_s) override {
    auto r = reader();
    auto s = r->prepare(
        "SELECT idx, t_s, colon, scope FROM frames WHERE job_id = ?1 ORDER BY abs(t_s - ?2), idx "
        "LIMIT 1");
    s.bind(1, id).bind(2, t_s);
    if (!s.step()) return std::nullopt;
    StoredFrame f;
    f.index = static_cast<int>(s.i64(0));
    f.t_s = s.f64(1);
    f.colon_nodes_mm = s.floats(2);
    f.scope_nodes_mm = s.floats(3);
    return f;
  }

  SubmitOutcome create_study(const json& request, const std::string& reference,
                             const std::vector<SubmitRequest>& jobs,
                             const std::string& idempotency_key,
                             const std::string& request_hash) override {
    std::lock_guard lock(write_mu_);
    Tx tx(writer_);
    SubmitOutcome out;
    if (!idempotency_key.empty()) {
      auto s = writer_.prepare("SELECT id, request_hash FROM studies WHERE idempotency_key = ?1");
      s.bind(1, idempotency_key);
      if (s.step()) {
        out.id = s.i64(0);
        out.conflict = s.text(1) != request_hash;
        return out;
      }
    }
    {
      auto s = writer_.prepare(
          "INSERT INTO studies(request, reference, created_at, idempotency_key, request_hash) "
          "VALUES (?1, ?2, ?3, ?4, ?5) RETURNING id");
      s.bind(1, request.dump()).bind(2, reference).bind(3, now_unix_s());
      if (idempotency_key.empty())
        s.bind_null(4);
      else
        s.bind(4, idempotency_key);
      s.bind(5, request_hash);
      if (!s.step()) writer_.fail("insert study");
      out.id = s.i64(0);
      while (s.step()) {
      }
    }
    std::vector<JobId> ids;  // ascending: inserted in one transaction
    for (auto j : jobs) {
      j.study_id = out.id;
      ids.push_back(insert_job(j).id);
    }
    for (size_t i = 0; i < jobs.size(); ++i) {
      const int rank = jobs[i].dispatch_rank;
      if (rank < 0 || static_cast<size_t>(rank) >= ids.size()) continue;
      auto u = writer_.prepare("UPDATE jobs SET dispatch_key = ?1 WHERE id = ?2");
      u.bind(1, ids[static_cast<size_t>(rank)]).bind(2, ids[i]);
      u.exec();
    }
    tx.commit();
    out.created = true;
    return out;
  }

  std::optional<StudyRecord> study(JobId id) override {
    auto r = reader();
    StudyRecord out;
    {
      auto s = r->prepare("SELECT id, request, reference, created_at FROM studies WHERE id = ?1");
      s.bind(1, id);
      if (!s.step()) return std::nullopt;
      out = read_study(s);
    }
    add_study_jobs(r.db(), out);
    return out;
  }

  StudyPage list_studies(int page_size, std::optional<JobId> before) override {
    page_size = std::clamp(page_size, 1, 1000);
    auto r = reader();
    StudyPage page;
    {
      auto s = r->prepare(
          "SELECT id, request, reference, created_at FROM studies WHERE id < ?1 ORDER BY id DESC "
          "LIMIT ?2");
      s.bind(1, before.value_or(INT64_MAX)).bind(2, page_size + 1);
      while (s.step()) page.studies.push_back(read_study(s));
    }
    if (static_cast<int>(page.studies.size()) > page_size) {
      page.studies.pop_back();
      page.next_before = page.studies.back().id;
    }
    for (auto& st : page.studies) add_study_jobs(r.db(), st);
    return page;
  }

  StoreStats stats() override {
    auto r = reader();
    StoreStats st;
    for (const char* name : {"queued", "running", "succeeded", "failed", "cancelled"})
      st.jobs_by_state.emplace_back(name, 0);
    {
      auto s = r->prepare("SELECT state, COUNT(*) FROM jobs GROUP BY state");
      while (s.step()) {
        const auto name = s.text(0);
        for (auto& [n, c] : st.jobs_by_state)
          if (n == name) c = s.i64(1);
      }
    }
    static const double bounds[] = {1, 5, 15, 60, 300, 1800, 7200, INFINITY};
    for (double b : bounds) st.duration_buckets.emplace_back(b, 0);
    auto s = r->prepare(
        "SELECT finished_at - started_at FROM jobs WHERE finished_at IS NOT NULL AND "
        "started_at IS NOT NULL");
    while (s.step()) {
      const double d = std::max(0.0, s.f64(0));
      st.duration_sum_s += d;
      ++st.duration_count;
      for (auto& [b, c] : st.duration_buckets)
        if (d <= b) ++c;
    }
    return st;
  }

  long long queue_depth() override {
    auto r = reader();
    auto s = r->prepare("SELECT COUNT(*) FROM jobs WHERE state = 'queued'");
    return s.step() ? s.i64(0) : 0;
  }

  [[nodiscard]] std::uint64_t generation() const override { return writer_.generation(); }

  std::string integrity_check() override {
    auto r = reader();
    auto s = r->prepare("PRAGMA integrity_check");
    return s.step() ? s.text(0) : std::string("no answer");
  }

 private:
  /// Idle read connections kept. Above the number of threads that read at once (HTTP pool,
  /// workers, housekeeping), so that a burst never opens and closes connections per request.
  static constexpr std::size_t kReadPoolMax = 256;

  /// A pooled read connection, returned to the pool on destruction.
  class ReadHandle {
   public:
    ReadHandle(SqliteStore& st, std::unique_ptr<Db> db) : st_(st), db_(std::move(db)) {}
    ReadHandle(const ReadHandle&) = delete;
    ReadHandle& operator=(const ReadHandle&) = delete;
    ~ReadHandle() {
      std::lock_guard lock(st_.pool_mu_);
      if (st_.pool_.size() < kReadPoolMax) st_.pool_.push_back(std::move(db_));
    }
    Db* operator->() { return db_.get(); }
    Db& db() { return *db_; }

   private:
    SqliteStore& st_;
    std::unique_ptr<Db> db_;
  };

  ReadHandle reader() {
    {
      std::lock_guard lock(pool_mu_);
      if (!pool_.empty()) {
        auto db = std::move(pool_.back());
        pool_.pop_back();
        return ReadHandle(*this, std::move(db));
      }
    }
    auto db = std::make_unique<Db>(path_);
    db->exec_script("PRAGMA query_only=ON;");
    return ReadHandle(*this, std::move(db));
  }

  static StudyRecord read_study(const Stmt& s) {
    StudyRecord out;
    out.id = s.i64(0);
    out.request = json::parse(s.text(1), nullptr, false);
    out.reference = s.text(2);
    out.created_at = s.f64(3);
    return out;
  }

  static void add_study_jobs(Db& db, StudyRecord& st) {
    auto s = db.prepare("SELECT id FROM jobs WHERE study_id = ?1 ORDER BY id");
    s.bind(1, st.id);
    while (s.step()) st.job_ids.push_back(s.i64(0));
  }

  static double finite_or(double v, double fallback) { return std::isfinite(v) ? v : fallback; }

  void migrate() {
    std::lock_guard lock(write_mu_);
    int version = 0;
    {
      auto s = writer_.prepare("PRAGMA user_version");
      if (s.step()) version = static_cast<int>(s.i64(0));
    }
    const int target = static_cast<int>(std::size(kMigrations));
    if (version > target)
      throw StoreError("database schema version " + std::to_string(version) +
                       " is newer than this build (" + std::to_string(target) + ")");
    for (int v = version; v < target; ++v) {
      writer_.exec_script("BEGIN IMMEDIATE");
      try {
        writer_.exec_script(kMigrations[v]);
        writer_.exec_script(("PRAGMA user_version = " + std::to_string(v + 1)).c_str());
        writer_.exec_script("COMMIT");
      } catch (...) {
        writer_.exec_script("ROLLBACK");
        throw;
      }
    }
  }

  // Caller holds write_mu_ inside a transaction.
  SubmitOutcome insert_job(const SubmitRequest& req) {
    SubmitOutcome out;
    const std::string key =
        req.idempotency_key.empty() ? "" : stored_key(req.kind, req.idempotency_key);
    if (!key.empty()) {
      auto s = writer_.prepare("SELECT id, request_hash FROM jobs WHERE idempotency_key = ?1");
      s.bind(1, key);
      if (s.step()) {
        out.id = s.i64(0);
        out.conflict = s.text(1) != req.request_hash;
        return out;
      }
    }
    const double now = now_unix_s();
    auto s = writer_.prepare(
        "INSERT INTO jobs(kind, state, priority, max_attempts, idempotency_key, request_hash, "
        "spec, study_id, created_at, updated_at) VALUES (?1, 'queued', ?2, ?3, ?4, ?5, ?6, ?7, "
        "?8, ?8) RETURNING id");
    s.bind(1, req.kind).bind(2, req.priority).bind(3, std::max(1, req.max_attempts));
    if (key.empty())
      s.bind_null(4);
    else
      s.bind(4, key);
    s.bind(5, req.request_hash).bind(6, req.spec.dump());
    if (req.study_id)
      s.bind(7, *req.study_id);
    else
      s.bind_null(7);
    s.bind(8, now);
    if (!s.step()) writer_.fail("insert job");
    out.id = s.i64(0);
    out.created = true;
    while (s.step()) {
    }
    return out;
  }

  bool owns(const Lease& l) {
    auto s = writer_.prepare("SELECT 1 FROM jobs" LEASE_GUARD);
    bind_lease(s, l);
    return s.step();
  }

  bool end_job(const Lease& l, const char* state, const std::string& code,
               const std::string& message) {
    auto s = writer_.prepare(
        "UPDATE jobs SET state = ?4, error_code = ?5, error_message = ?6, finished_at = ?7, "
        "updated_at = ?7, lease_until = NULL, event_seq = event_seq + 1, "
        "progress_fraction = CASE WHEN ?4 = 'succeeded' THEN 1 ELSE progress_fraction "
        "END" LEASE_GUARD);
    bind_lease(s, l);
    s.bind(4, state);
    if (code.empty())
      s.bind_null(5).bind_null(6);
    else
      s.bind(5, code).bind(6, message);
    s.bind(7, now_unix_s());
    return s.exec() == 1;
  }

  void delete_outputs(JobId id) {
    for (const char* q :
         {"DELETE FROM series_chunks WHERE job_id = ?1", "DELETE FROM frames WHERE job_id = ?1",
          "DELETE FROM meshes WHERE job_id = ?1", "DELETE FROM results WHERE job_id = ?1"}) {
      auto s = writer_.prepare(q);
      s.bind(1, id);
      s.exec();
    }
  }

  void insert_chunk(JobId id, const json& columns) {
    std::int64_t seq = 0;
    {
      auto s =
          writer_.prepare("SELECT COALESCE(MAX(seq) + 1, 0) FROM series_chunks WHERE job_id = ?1");
      s.bind(1, id);
      if (s.step()) seq = s.i64(0);
    }
    auto s = writer_.prepare("INSERT INTO series_chunks(job_id, seq, columns) VALUES (?1, ?2, ?3)");
    s.bind(1, id).bind(2, seq).bind(3, columns.dump());
    s.exec();
  }

  void insert_frame(JobId id, const StoredFrame& f) {
    auto s = writer_.prepare(
        "INSERT OR REPLACE INTO frames(job_id, idx, t_s, colon, scope) VALUES (?1, ?2, ?3, ?4, "
        "?5)");
    s.bind(1, id).bind(2, f.index).bind(3, f.t_s);
    s.bind_blob(4, f.colon_nodes_mm.data(), f.colon_nodes_mm.size() * sizeof(float));
    s.bind_blob(5, f.scope_nodes_mm.data(), f.scope_nodes_mm.size() * sizeof(float));
    s.exec();
  }

  // A running job whose lease expired: cancelled when asked, failed after max_attempts,
  // otherwise queued again. Caller holds write_mu_ inside a transaction.
  int requeue_one(JobId id, double now) {
    static const std::string c = " WHERE state = 'running' AND id = ?2";
    static const std::string q1 =
        "UPDATE jobs SET state = 'cancelled', lease_until = NULL, finished_at = ?1, "
        "updated_at = ?1, error_code = 'cancelled', error_message = 'cancelled on request', "
        "event_seq = event_seq + 1" +
        c + " AND cancel_requested = 1";
    static const std::string q2 =
        "UPDATE jobs SET state = 'failed', lease_until = NULL, finished_at = ?1, updated_at = ?1, "
        "error_code = 'attempts_exhausted', error_message = 'the worker was lost on each of ' || "
        "attempt || ' attempts (lease expired)', event_seq = event_seq + 1" +
        c + " AND attempt >= max_attempts";
    static const std::string q3 =
        "UPDATE jobs SET state = 'queued', lease_until = NULL, worker_id = NULL, "
        "executor_ref = NULL, progress_fraction = 0, progress_sim_time_s = 0, progress_step = 0, "
        "progress_eta_s = 0, updated_at = ?1, event_seq = event_seq + 1" +
        c;
    int n = 0;
    for (const auto* q : {&q1, &q2, &q3}) {
      auto s = writer_.prepare(q->c_str());
      s.bind(1, now).bind(2, id);
      n += s.exec();
    }
    std::lock_guard dl(deadline_mu_);
    deadlines_.erase(id);
    return n;
  }

  /// The lease's end on the steady clock: requeue_expired judges the leases this store granted
  /// by it, so a step of the wall clock does not expire them.
  void set_deadline(const Lease& l, double lease_s) {
    std::lock_guard dl(deadline_mu_);
    if (deadlines_.size() > 100000) deadlines_.clear();  // leases of ended jobs, never many
    deadlines_[l.id] = {l.worker_id, l.attempt,
                        std::chrono::steady_clock::now() +
                            std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                std::chrono::duration<double>(lease_s))};
  }

  struct SteadyLease {
    std::string worker_id;
    int attempt = 0;
    std::chrono::steady_clock::time_point deadline;
  };

  std::string path_;
  std::mutex write_mu_;
  Db writer_;
  std::mutex pool_mu_;
  std::vector<std::unique_ptr<Db>> pool_;
  std::mutex deadline_mu_;
  std::unordered_map<JobId, SteadyLease> deadlines_;
};

}  // namespace

const char* to_string(JobState s) {
  switch (s) {
    case JobState::queued:
      return "queued";
    case JobState::running:
      return "running";
    case JobState::succeeded:
      return "succeeded";
    case JobState::failed:
      return "failed";
    case JobState::cancelled:
      return "cancelled";
  }
  return "failed";
}

std::optional<JobState> parse_state(const std::string& s) {
  if (s == "queued") return JobState::queued;
  if (s == "running") return JobState::running;
  if (s == "succeeded") return JobState::succeeded;
  if (s == "failed") return JobState::failed;
  if (s == "cancelled") return JobState::cancelled;
  return std::nullopt;
}

double now_unix_s() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

std::string format_time(double t) {
  if (t <= 0) return "";
  const auto secs = static_cast<std::time_t>(std::floor(t));
  const int ms = std::min(999, static_cast<int>(std::lround((t - std::floor(t)) * 1000.0)));
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, ms);
  return buf;
}

json result_warnings(const RunSummary& s) {
  json w = json::array();
  auto add = [&](const char* code, const std::string& message) {
    w.push_back({{"code", code}, {"message", message}});
  };
  char msg[512];
  if (!s.penetration_within_tolerance) {
    std::snprintf(msg, sizeof msg,
                  "the scope penetrated the wall by up to %.3g mm, %.3g %% of the wall thickness "
                  "(tolerance %.3g %%): the contact did not hold the scope out of the wall, so "
                  "deformations and forces are not trustworthy; a material far too soft (check "
                  "the units: c10_pa, c01_pa, c11_pa are in Pa) is the usual cause",
                  s.max_penetration_m * kMm, 100.0 * s.max_penetration_wall_fraction,
                  100.0 * kPenetrationTolerance);
    add("penetration_beyond_tolerance", msg);
  }
  const bool out_stop = s.drive_stop_tip_region == "outside";
  const bool out_end = s.final_tip_region == "outside";
  if (out_stop || out_end) {
    std::snprintf(msg, sizeof msg,
                  "the scope tip was outside the colon (past its open end) %s: the run left the "
                  "modelled segment, so the transverse deformation does not describe the "
                  "insertion",
                  out_stop && out_end ? "at the drive stop and at the end"
                  : out_stop          ? "at the drive stop"
                                      : "at the end");
    add("tip_outside", msg);
  }
  if (s.ratio_samples == 0 || s.peak_contact_force_n == 0.0) {
    std::snprintf(msg, sizeof msg,
                  "the scope never touched the colon wall (peak contact force %.3g N, %lld "
                  "samples in contact): a 0 mm deformation here means no insertion, not a gentle "
                  "one; check motion velocity_mm_s (mm/s) and end_time_s",
                  s.peak_contact_force_n, s.ratio_samples);
    add("no_contact", msg);
  }
  if (s.final_deformation_range_m * kMm > kSettledRangeMm) {
    std::snprintf(msg, sizeof msg,
                  "the deformation still moved by %.3g mm over the last %.3g s of the run "
                  "(settled: at most %.3g mm): the final value is not settled; rest longer "
                  "(a later end_time_s)",
                  s.final_deformation_range_m * kMm, kFinalWindowS, kSettledRangeMm);
    add("not_settled", msg);
  }
  if (s.fraction_time_ratio_below_10pct < kQuasiStaticMinFraction) {
    std::snprintf(msg, sizeof msg,
                  "the kinetic / internal energy ratio was under 10 %% for only %.3g %% of the "
                  "run from the first contact (quasi-static: at least %.3g %%, scenario section "
                  "4): inertia, not the wall's stiffness, shaped the result",
                  100.0 * s.fraction_time_ratio_below_10pct, 100.0 * kQuasiStaticMinFraction);
    add("not_quasi_static", msg);
  }
  if (!s.energy_plausible) {
    std::snprintf(msg, sizeof msg,
                  "at the end the external work (%.3g J) or the dissipated energy (%.3g J) is "
                  "more than %.3g times the internal energy the colon and scope store (%.3g J): "
                  "the run dissipated far more than it keeps (a snap-through that released "
                  "stored energy into the dampers, sliding friction, contact chatter or heavy "
                  "damping); check energies.csv before trusting it",
                  s.final_external_work_j, s.final_damping_j, kEnergyPlausibleFactor,
                  s.final_internal_energy_j);
    add("energy_implausible", msg);
  }
  return w;
}

json stored_result_warnings(const json& result) {
  if (!result.is_object()) return nullptr;
  if (result.contains("warnings")) return result["warnings"];
  // Stored before the warnings existed: the summary fields result_warnings reads, in API units.
  auto number = [&](const char* k) -> std::optional<double> {
    const auto it = result.find(k);
    if (it == result.end() || !it->is_number()) return std::nullopt;
    return it->get<double>();
  };
  auto text = [&](const char* k) -> std::optional<std::string> {
    const auto it = result.find(k);
    if (it == result.end() || !it->is_string()) return std::nullopt;
    return it->get<std::string>();
  };
  const auto within = result.find("penetration_within_tolerance");
  const auto samples = result.find("ratio_samples");
  const auto pen_mm = number("max_penetration_mm");
  const auto pen_fraction = number("max_penetration_wall_fraction");
  const auto stop_region = text("drive_stop_tip_region");
  const auto final_region = text("final_tip_region");
  const auto contact_n = number("peak_contact_force_n");
  const auto range_mm = number("final_deformation_range_mm");
  const auto quasi = number("fraction_time_ratio_below_10pct");
  if (within == result.end() || !within->is_boolean() || samples == result.end() ||
      !samples->is_number_integer() || !pen_mm || !pen_fraction || !stop_region || !final_region ||
      !contact_n || !range_mm || !quasi)
    return nullptr;
  RunSummary s;
  s.penetration_within_tolerance = within->get<bool>();
  s.max_penetration_m = *pen_mm / kMm;
  s.max_penetration_wall_fraction = *pen_fraction;
  s.drive_stop_tip_region = *stop_region;
  s.final_tip_region = *final_region;
  s.ratio_samples = samples->get<long long>();
  s.peak_contact_force_n = *contact_n;
  s.final_deformation_range_m = *range_mm / kMm;
  s.fraction_time_ratio_below_10pct = *quasi;
  return result_warnings(s);
}

const std::vector<std::string>& energies_columns() {
  static const std::vector<std::string> c = {"t_s",
                                             "colon_kinetic_j",
                                             "colon_internal_j",
                                             "scope_kinetic_j",
                                             "scope_kinetic_relative_j",
                                             "scope_internal_j",
                                             "contact_j",
                                             "damping_j",
                                             "external_work_j",
                                             "energy_balance_error"};
  return c;
}

const std::vector<std::string>& deformation_columns() {
  static const std::vector<std::string> c = {"t_s",
                                             "transverse_deformation_mm",
                                             "lateral_deformation_mm",
                                             "insertion_force_n",
                                             "contact_force_n",
                                             "peak_wall_stretch",
                                             "max_penetration_mm",
                                             "tip_x_mm",
                                             "tip_y_mm",
                                             "tip_z_mm"};
  return c;
}

json summary_to_json(const RunSummary& s) {
  return {{"warnings", result_warnings(s)},
          {"final_deformation_mm", s.final_deformation_m * kMm},
          {"final_lateral_deformation_mm", s.final_lateral_deformation_m * kMm},
          {"max_deformation_mm", s.max_deformation_m * kMm},
          {"final_deformation_range_mm", s.final_deformation_range_m * kMm},
          {"drive_stop_time_s", s.drive_stop_time_s},
          {"drive_stop_deformation_mm", s.drive_stop_deformation_m * kMm},
          {"drive_stop_tip_arc_length_mm", s.drive_stop_tip_s_m * kMm},
          {"drive_stop_tip_region", s.drive_stop_tip_region},
          {"final_tip_arc_length_mm", s.final_tip_s_m * kMm},
          {"final_tip_region", s.final_tip_region},
          {"peak_insertion_force_n", s.peak_insertion_force_n},
          {"peak_contact_force_n", s.peak_contact_force_n},
          {"peak_wall_stretch", s.peak_wall_stretch},
          {"max_kinetic_internal_ratio", s.max_kinetic_internal_ratio},
          {"fraction_time_ratio_below_10pct", s.fraction_time_ratio_below_10pct},
          {"max_deformational_ratio", s.max_deformational_ratio},
          {"fraction_time_deformational_ratio_below_10pct",
           s.fraction_time_deformational_ratio_below_10pct},
          {"fraction_time_colon_ratio_below_10pct", s.fraction_time_colon_ratio_below_10pct},
          {"ratio_samples", s.ratio_samples},
          {"energy_balance_error", s.energy_balance_error},
          {"max_penetration_mm", s.max_penetration_m * kMm},
          {"max_penetration_wall_fraction", s.max_penetration_wall_fraction},
          {"penetration_within_tolerance", s.penetration_within_tolerance},
          {"added_mass_kg", s.added_mass_kg},
          {"added_mass_colon_kg", s.added_mass_colon_kg},
          {"added_mass_scope_kg", s.added_mass_scope_kg},
          {"added_mass_fraction", s.added_mass_fraction},
          {"mass_scaling_energy_j", s.mass_scaling_energy_j},
          {"final_internal_energy_j", s.final_internal_energy_j},
          {"final_external_work_j", s.final_external_work_j},
          {"final_damping_j", s.final_damping_j},
          {"energy_plausible", s.energy_plausible},
          {"steps", s.steps},
          {"dt_s", s.dt_s},
          {"wall_time_s", s.wall_time_s},
          {"colon_nodes", s.colon_nodes},
          {"colon_triangles", s.colon_triangles},
          {"scope_nodes", s.scope_nodes},
          {"threads_used", s.threads_used}};
}

json samples_to_columns(const std::vector<Sample>& samples) {
  json e = json::object(), d = json::object();
  auto col = [&](json& g, const char* name, auto get) {
    json a = json::array();
    for (const auto& s : samples) {
      const double v = get(s);
      a.push_back(std::isfinite(v) ? json(v) : json(nullptr));
    }
    g[name] = std::move(a);
  };
  col(e, "t_s", [](const Sample& s) { return s.t_s; });
  col(e, "colon_kinetic_j", [](const Sample& s) { return s.colon_kinetic_j; });
  col(e, "colon_internal_j", [](const Sample& s) { return s.colon_internal_j; });
  col(e, "scope_kinetic_j", [](const Sample& s) { return s.scope_kinetic_j; });
  col(e, "scope_kinetic_relative_j", [](const Sample& s) { return s.scope_kinetic_relative_j; });
  col(e, "scope_internal_j", [](const Sample& s) { return s.scope_internal_j; });
  col(e, "contact_j", [](const Sample& s) { return s.contact_j; });
  col(e, "damping_j", [](const Sample& s) { return s.damping_j; });
  col(e, "external_work_j", [](const Sample& s) { return s.external_work_j; });
  col(e, "energy_balance_error", [](const Sample& s) { return s.energy_balance_error; });
  col(d, "t_s", [](const Sample& s) { return s.t_s; });
  col(d, "transverse_deformation_mm",
      [](const Sample& s) { return s.transverse_deformation_m * kMm; });
  col(d, "lateral_deformation_mm", [](const Sample& s) { return s.lateral_deformation_m * kMm; });
  col(d, "insertion_force_n", [](const Sample& s) { return s.insertion_force_n; });
  col(d, "contact_force_n", [](const Sample& s) { return s.contact_force_n; });
  col(d, "peak_wall_stretch", [](const Sample& s) { return s.peak_wall_stretch; });
  col(d, "max_penetration_mm", [](const Sample& s) { return s.max_penetration_m * kMm; });
  col(d, "tip_x_mm", [](const Sample& s) { return s.tip_position_m[0] * kMm; });
  col(d, "tip_y_mm", [](const Sample& s) { return s.tip_position_m[1] * kMm; });
  col(d, "tip_z_mm", [](const Sample& s) { return s.tip_position_m[2] * kMm; });
  return {{"energies", e}, {"deformation", d}};
}

json mesh_to_json(const MeshInfo& m) {
  auto mm = [](const std::vector<double>& v) {
    json a = json::array();
    for (double x : v) a.push_back(x * kMm);
    return a;
  };
  json sets = json::object();
  for (const auto& [name, ids] : m.node_sets) sets[name] = ids;
  return {{"colon",
           {{"node_count", m.colon_nodes_m.size() / 3},
            {"nodes_mm", mm(m.colon_nodes_m)},
            {"triangles", m.colon_triangles}}},
          {"scope",
           {{"node_count", m.scope_nodes_m.size() / 3},
            {"nodes_mm", mm(m.scope_nodes_m)},
            {"segments", m.scope_segments}}},
          {"node_sets", sets}};
}

StoredFrame frame_to_stored(int index, const Frame& f) {
  StoredFrame s;
  s.index = index;
  s.t_s = f.t_s;
  s.colon_nodes_mm.reserve(f.colon_nodes_m.size());
  for (double x : f.colon_nodes_m) s.colon_nodes_mm.push_back(static_cast<float>(x * kMm));
  s.scope_nodes_mm.reserve(f.scope_nodes_m.size());
  for (double x : f.scope_nodes_m) s.scope_nodes_mm.push_back(static_cast<float>(x * kMm));
  return s;
}

std::unique_ptr<Store> Store::open(const std::string& path) {
  return std::make_unique<SqliteStore>(path);
}

}  // namespace colonsim::jobs
