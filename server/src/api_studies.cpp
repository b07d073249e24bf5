// /api/v1/studies: submit, list, one study (overview and table), its event stream, cancel.
#include <algorithm>
#include <chrono>
#include <map>
#include <utility>
#include <string>

#include "colonsim/jobs/calibration_jobs.hpp"
#include "colonsim/jobs/study_overview.hpp"

#include "api_internal.hpp"

namespace colonsim::server {

/// A study's submit-time warnings: those of its jobs (spec_warnings of each stored spec,
/// parsed again as the executor parses it), in job order, each once; the pointers are the
/// study request's too (/material/c10_pa, /motion). POST /studies, GET /studies/{id} and
/// POST /studies/{id}/cancel give the same.
json ApiServer::Impl::study_warnings(const jobs::StudyRecord& study) {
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

void ApiServer::Impl::submit_study(const httplib::Request& req, httplib::Response& res) {
  auto sub = begin_submit(req, res, "study request", "invalid-study", [this](const json& body) {
    return jobs::parse_study_request(body, jobs::make_calibration_resolver(store));
  });
  if (!sub) return;
  const auto& sp = sub->parsed;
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
  const auto made = store.create_study(sp.normalized, sp.reference, jobs_req, sub->key,
                                       request_digest(sub->body));
  const std::string path = "/api/v1/studies/" + std::to_string(made.id);
  if (made.conflict)
    return idempotency_conflict(res, sub->key, "study " + std::to_string(made.id), path);
  if (made.created) executor.wake();
  const auto study = store.study(made.id);
  json out = jobs::study_status(*study, jobs::load_study_jobs(store, *study));
  out["warnings"] = study_warnings(*study);
  accepted(res, path, made.created, out);
}

void ApiServer::Impl::list_studies(const httplib::Request& req, httplib::Response& res) {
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
void ApiServer::Impl::get_study(const httplib::Request& req, httplib::Response& res, bool table) {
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
json ApiServer::Impl::study_overview(const jobs::StudyRecord& study,
                                     const std::vector<jobs::StudyJob>& js, std::int64_t* seq) {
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

/// GET /studies/{id}/events (event_stream, as the job streams and sharing their cfg.sse_max):
/// the study's overview (study_overview) as an event "progress" whenever one of its jobs
/// changes, then "state" once every job has ended, and the stream ends. Event ids are
/// the sum of the jobs' event_seq (Last-Event-ID: no event until a job changes after it).
void ApiServer::Impl::study_events(const httplib::Request& req, httplib::Response& res) {
  const std::string raw = req.matches.size() > 1 ? req.matches[1].str() : "";
  const auto id = parse_id(raw);
  std::optional<jobs::StudyRecord> study;
  if (id) study = store.study(*id);
  if (!study) return problem(res, 404, "no study with id '" + raw + "'", {}, "unknown-study");
  const jobs::StudyRecord rec = *study;
  event_stream(req, res, [this, rec]() -> std::optional<SseSnapshot> {
    std::int64_t seq = 0;
    json data = study_overview(rec, jobs::load_study_jobs(store, rec), &seq);
    const std::string state = data.value("state", "");
    const bool terminal = state != "queued" && state != "running";
    return SseSnapshot{seq, terminal, [data = std::move(data)] { return data; }};
  });
}

void ApiServer::Impl::cancel_study(const httplib::Request& req, httplib::Response& res) {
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

}  // namespace colonsim::server
