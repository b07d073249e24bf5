// /api/v1/jobs: submit, list, one job, cancel, its result, series, mesh, frames, VTK and event
// stream.
#include <algorithm>
#include <functional>
#include <memory>
#include <string>

#include "colonsim/jobs/calibration_jobs.hpp"
#include "colonsim/jobs/run_files.hpp"
#include "colonsim/jobs/vtk_export.hpp"

#include "api_internal.hpp"

namespace colonsim::server {

namespace api_detail {

namespace {

/// What became of a cancel request: null when none was made; "pending" while the job still
/// runs; "cancelled"; "too_late" when the run ended (succeeded or failed) before its worker saw
/// the request, so a 202 cancel can be told from a cancel that took effect.
json cancel_outcome(const jobs::JobRecord& r) {
  if (r.state == JobState::cancelled) return "cancelled";
  if (!r.cancel_requested) return nullptr;
  if (r.state == JobState::succeeded || r.state == JobState::failed) return "too_late";
  return "pending";
}

}  // namespace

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

}  // namespace api_detail

/// The job resource; a simulation job also gets "warnings" (spec_warnings: plausible unit
/// slips, pointers into its spec) and "resolved" (resolved_spec_to_json: presets and
/// calibration:<id> replaced by their values), both from its stored spec parsed again as the
/// executor parses it; "resolved" is null when that parse fails (the job fails with
/// invalid_spec when it runs).
json ApiServer::Impl::job_body(const jobs::JobRecord& r) {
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
json ApiServer::Impl::final_event(const jobs::JobRecord& r) {
  json j = job_resource(r);
  if (r.kind != "simulation" || r.state != JobState::succeeded) return j;
  const auto res = store.result(r.id);
  j["result_warnings"] = res ? jobs::stored_result_warnings(*res) : json(nullptr);
  return j;
}

/// The job named by the path's first capture, or a 404 problem.
std::optional<jobs::JobRecord> ApiServer::Impl::path_job(const httplib::Request& req,
                                                         httplib::Response& res) {
  const auto id = parse_id(req.matches.size() > 1 ? req.matches[1].str() : "");
  std::optional<jobs::JobRecord> rec;
  if (id) rec = store.get(*id);
  if (!rec)
    problem(res, 404,
            "no job with id '" + (req.matches.size() > 1 ? req.matches[1].str() : "") + "'", {},
            "unknown-job");
  return rec;
}

void ApiServer::Impl::submit_job(const httplib::Request& req, httplib::Response& res) {
  auto sub = begin_submit(req, res, "job spec", "invalid-job-spec", [this](const json& body) {
    return jobs::parse_job_spec(body, jobs::make_calibration_resolver(store));
  });
  if (!sub) return;
  jobs::SubmitRequest sr;
  sr.spec = jobs::spec_to_json(sub->parsed.spec);
  const auto out = submit_idempotent(sr, sub->key, sub->body);
  const std::string path = "/api/v1/jobs/" + std::to_string(out.id);
  if (out.conflict)
    return idempotency_conflict(res, sub->key, "job " + std::to_string(out.id), path);
  if (out.created) executor.wake();
  const auto rec = store.get(out.id);
  accepted(res, path, out.created, job_body(*rec));
}

/// GET /jobs: ?kind=, ?state= and the spec filters (jobs::JobFilter), combined with AND.
void ApiServer::Impl::list_jobs(const httplib::Request& req, httplib::Response& res) {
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
      // As a spec names it: decimal digits, zeros in front dropped (calibration:042 -> 42).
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
  list_page(req, res, f, "jobs", [this](const jobs::JobRecord& r) { return *job_item(r); });
}

std::string JobItemCache::version(const jobs::JobRecord& r) {
  std::string v;
  auto put = [&v](const auto& x) { v.append(reinterpret_cast<const char*>(&x), sizeof x); };
  put(r.state);
  put(r.priority);
  put(r.attempt);
  put(r.max_attempts);
  put(r.cancel_requested);
  put(r.progress.fraction);
  put(r.progress.sim_time_s);
  put(r.progress.step);
  put(r.progress.eta_s);
  put(r.created_at);
  put(r.started_at);
  put(r.finished_at);
  put(r.updated_at);
  put(r.event_seq);
  put(r.study_id.value_or(-1));
  put(r.error_code.size());
  v += r.error_code;
  v += r.error_message;
  return v;
}

/// job_body(r) serialised, from job_items when the record is unchanged. Kept only once the
/// body is final for that version: not for a simulation whose spec did not parse (its
/// "resolved" is null until a calibration:<id> it names succeeds; job_body parses it again).
std::shared_ptr<const std::string> ApiServer::Impl::job_item(const jobs::JobRecord& r) {
  std::string version = JobItemCache::version(r);
  if (auto hit = job_items.find(r.id, version)) return hit;
  auto body = std::make_shared<const std::string>(
      job_body(r).dump(-1, ' ', false, json::error_handler_t::replace));
  bool final = r.kind != "simulation";
  if (!final) {
    std::lock_guard lock(derived_mu);
    final = derived.contains(r.id);
  }
  if (final) job_items.put(r.id, std::move(version), body);
  return body;
}

/// One page of the jobs matching `filter` and ?state=, under `key`.
void ApiServer::Impl::list_page(const httplib::Request& req, httplib::Response& res,
                                jobs::JobFilter filter, const char* key,
                                const std::function<std::string(const jobs::JobRecord&)>& item) {
  if (req.has_param("state")) {
    filter.state = jobs::parse_state(req.get_param_value("state"));
    if (!filter.state)
      return param_problem(res, "state", "must be queued, running, succeeded, failed or cancelled");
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
    // As json{{key, items}, {"next_page_token", ...}}.dump() writes it (keys in order, no
    // spaces), from the items' own serialisations.
    auto out = std::make_shared<std::string>("{\"" + std::string(key) + "\":[");
    for (std::size_t i = 0; i < page.jobs.size(); ++i) {
      if (i > 0) *out += ',';
      *out += item(page.jobs[i]);
    }
    *out += "],\"next_page_token\":";
    *out += page.next_before ? "\"" + std::to_string(*page.next_before) + "\"" : "null";
    *out += '}';
    return std::shared_ptr<const std::string>(std::move(out));
  });
  res.status = 200;
  res.set_content(*body, kJson);
}

void ApiServer::Impl::get_job(const httplib::Request& req, httplib::Response& res) {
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
void ApiServer::Impl::cancel_job(const httplib::Request& req, httplib::Response& res) {
  auto rec = path_job(req, res);
  if (!rec) return;
  const auto state = store.request_cancel(rec->id);
  if (!state)
    return problem(res, 404, "no job with id '" + std::to_string(rec->id) + "'", {}, "unknown-job");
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

void ApiServer::Impl::job_result(const httplib::Request& req, httplib::Response& res) {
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

/// ?format=json|csv; without it, CSV when the Accept header names text/csv (and not
/// application/json before it). JSON: column arrays with job_id, state, complete. CSV: a
/// header row and one row per sample, the columns of energies.csv / deformation.csv.
void ApiServer::Impl::job_series(const httplib::Request& req, httplib::Response& res,
                                 const char* group) {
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
bool ApiServer::Impl::no_simulation(const jobs::JobRecord& rec, httplib::Response& res,
                                    const char* what) {
  if (rec.kind != "calibration") return false;
  problem(res, 404,
          "job " + std::to_string(rec.id) + " is a calibration: calibration jobs have no " + what,
          {}, "not-a-simulation");
  return true;
}

void ApiServer::Impl::job_mesh(const httplib::Request& req, httplib::Response& res) {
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

void ApiServer::Impl::job_frames(const httplib::Request& req, httplib::Response& res) {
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
void ApiServer::Impl::job_vtk(const httplib::Request& req, httplib::Response& res) {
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

/// GET /jobs/{id}/events (event_stream): "progress" events with the job's state and progress
/// whenever its event_seq grows, then "state" with final_event once it has ended.
void ApiServer::Impl::events(const httplib::Request& req, httplib::Response& res) {
  auto rec = path_job(req, res);
  if (!rec) return;
  const JobId id = rec->id;
  event_stream(req, res, [this, id]() -> std::optional<SseSnapshot> {
    auto r = store.get(id);
    if (!r) return std::nullopt;
    const bool terminal = jobs::is_terminal(r->state);
    return SseSnapshot{r->event_seq, terminal, [this, r = *r, terminal]() -> json {
                         if (terminal) return final_event(r);
                         return {{"id", std::to_string(r.id)},
                                 {"state", jobs::to_string(r.state)},
                                 {"cancel_requested", r.cancel_requested},
                                 {"progress",
                                  {{"fraction", r.progress.fraction},
                                   {"sim_time_s", r.progress.sim_time_s},
                                   {"step", r.progress.step},
                                   {"eta_s", r.progress.eta_s}}}};
                       }};
  });
}

}  // namespace colonsim::server
