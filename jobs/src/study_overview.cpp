// A study's overview: the β × scope grid and the study's ETA (study_overview.hpp).
#include "colonsim/jobs/study_overview.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <string>

namespace colonsim::jobs {

using nlohmann::json;

std::optional<double> study_eta_s(const std::vector<StudyJob>& jobs,
                                  const std::map<JobId, StudyJobTimes>& times, double now_s) {
  int running = 0, queued = 0;
  double eta_running = 0.0, longest_running = 0.0;
  double done_sum = 0.0, guess_sum = 0.0;
  int done_n = 0, guess_n = 0;
  for (const auto& j : jobs) {
    const auto it = times.find(j.id);
    const StudyJobTimes t = it == times.end() ? StudyJobTimes{} : it->second;
    if (j.state == JobState::queued) {
      ++queued;
    } else if (j.state == JobState::running) {
      ++running;
      const double eta = std::max(0.0, t.eta_s);
      eta_running += eta;
      longest_running = std::max(longest_running, eta);
      if (t.started_at > 0) {
        guess_sum += std::max(0.0, now_s - t.started_at) + eta;
        ++guess_n;
      }
    } else if (j.state == JobState::succeeded && t.started_at > 0 &&
               t.finished_at >= t.started_at) {
      done_sum += t.finished_at - t.started_at;
      ++done_n;
    }
  }
  if (running == 0 && queued == 0) return 0.0;
  const double mean = done_n ? done_sum / done_n : guess_n ? guess_sum / guess_n : -1.0;
  if (queued > 0 && mean < 0) return std::nullopt;
  const double work = eta_running + queued * std::max(0.0, mean);
  return std::max(longest_running, work / std::max(1, running));
}

json study_grid(const StudyRecord& study, const std::vector<StudyJob>& jobs,
                const std::map<JobId, StudyJobTimes>& times) {
  std::vector<std::string> scopes;
  std::vector<double> betas;
  if (study.request.contains("scopes"))
    for (const auto& s : study.request["scopes"]) scopes.push_back(study_scope_label(s));
  if (study.request.contains("betas_deg"))
    for (const auto& b : study.request["betas_deg"]) betas.push_back(b.get<double>());
  json cells = json::array();
  json running_ids = json::array();
  for (const auto& j : jobs)
    if (j.state == JobState::running) running_ids.push_back(std::to_string(j.id));
  for (double beta : betas)
    for (const auto& s : scopes) {
      std::vector<const StudyJob*> in;
      for (const auto& j : jobs)
        if (j.scope == s && std::fabs(j.beta_deg - beta) < 1e-9) in.push_back(&j);
      std::sort(in.begin(), in.end(),
                [](const StudyJob* a, const StudyJob* b) { return a->replica < b->replica; });
      json ids = json::array();
      std::set<std::string> codes;
      std::set<JobState> states;
      double frac = 0.0;
      std::optional<double> eta;
      json final_mm = nullptr;
      for (const StudyJob* j : in) {
        ids.push_back(std::to_string(j->id));
        states.insert(j->state);
        frac += is_terminal(j->state) ? 1.0 : j->fraction;
        for (const auto& c : j->warnings) codes.insert(c);
        if (j->state == JobState::running) {
          const auto it = times.find(j->id);
          const double e = it == times.end() ? 0.0 : std::max(0.0, it->second.eta_s);
          eta = std::max(eta.value_or(0.0), e);
        }
        if (j->replica == 0 && j->final_deformation_mm) final_mm = *j->final_deformation_mm;
      }
      std::string state = "queued";
      if (states.size() == 1) {
        state = to_string(*states.begin());
      } else if (states.count(JobState::running) || states.count(JobState::queued)) {
        state = "running";
      } else if (states.count(JobState::failed)) {
        state = "failed";
      } else if (states.count(JobState::cancelled)) {
        state = "cancelled";
      }
      const bool ended = !in.empty() && std::all_of(in.begin(), in.end(), [](const StudyJob* j) {
        return is_terminal(j->state);
      });
      json w = json::array();
      for (const auto& c : codes) w.push_back(c);
      cells.push_back({{"beta_deg", beta},
                       {"scope", s},
                       {"job_ids", ids},
                       {"state", state},
                       {"fraction", in.empty() ? 0.0 : frac / static_cast<double>(in.size())},
                       {"eta_s", ended ? json(0.0)
                                 : eta ? json(*eta)
                                       : json(nullptr)},
                       {"final_deformation_mm", final_mm},
                       {"warnings", w}});
    }
  return {
      {"betas_deg", betas}, {"scopes", scopes}, {"cells", cells}, {"running_job_ids", running_ids}};
}

}  // namespace colonsim::jobs
