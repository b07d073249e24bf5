// /api/v1/calibrations: submit, list, one report, and predictions from it.
#include <string>

#include "colonsim/jobs/calibration_io.hpp"
#include "colonsim/jobs/calibration_jobs.hpp"

#include "api_internal.hpp"

namespace colonsim::server {

/// GET /calibrations: the newest first, each as its report's summary (no fit data).
void ApiServer::Impl::list_calibrations(const httplib::Request& req, httplib::Response& res) {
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
    return out.dump(-1, ' ', false, json::error_handler_t::replace);
  });
}

/// The calibration named by the path, or a 404 problem.
std::optional<jobs::JobRecord> ApiServer::Impl::path_calibration(const httplib::Request& req,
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
json ApiServer::Impl::calibration_resource(const jobs::JobRecord& rec) {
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

void ApiServer::Impl::submit_calibration(const httplib::Request& req, httplib::Response& res) {
  const auto sub =
      begin_submit(req, res, "calibration request", "invalid-calibration",
                   [](const json& body) { return jobs::parse_calibration_request(body); });
  if (!sub) return;
  jobs::SubmitRequest sr;
  sr.kind = "calibration";
  sr.spec = sub->body;
  const auto out = submit_idempotent(sr, sub->key, sub->body);
  const std::string path = "/api/v1/calibrations/" + std::to_string(out.id);
  if (out.conflict)
    return idempotency_conflict(res, sub->key, "calibration " + std::to_string(out.id), path);
  const auto rec = store.get(out.id);
  if (out.created) executor.wake();
  accepted(res, path, out.created, calibration_resource(*rec));
}

void ApiServer::Impl::get_calibration(const httplib::Request& req, httplib::Response& res) {
  if (auto rec = path_calibration(req, res)) send_json(res, calibration_resource(*rec));
}

void ApiServer::Impl::predict_calibration(const httplib::Request& req, httplib::Response& res) {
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
      return problem(res, 409, "the report has no usable material: " + p.errors.front().message, {},
                     "no-material");
    return problem(res, 422, "the protocol is invalid", p.errors, "invalid-protocol");
  }
  send_json(res, p.body);
}

}  // namespace colonsim::server
