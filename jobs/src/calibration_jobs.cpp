#include "colonsim/jobs/calibration_jobs.hpp"

#include <string_view>

#include "colonsim/jobs/calibration_io.hpp"

namespace colonsim::jobs {

namespace {
/// The solver's warning when the base fit still ends on a default upper bound after every
/// widening (calibration::calibrate, docs/calibration.md §2 "Bounds").
constexpr std::string_view kPinnedWarning = "ends on its bounds";
}  // namespace

std::string calibration_refusal(const nlohmann::json& report, const nlohmann::json& request) {
  if (!report.is_object()) return "it has no report";
  // The shell's effect materials build on the MR3 membrane (colonsim/material_effects.hpp): a
  // material with an effect on another base model cannot run (docs/calibration.md §7).
  if (const auto m = report.find("material"); m != report.end() && m->is_object()) {
    const std::string model = m->value("model", std::string("mooney-rivlin-3"));
    const auto effects = m->find("effects");
    const bool has_effect =
        (effects != m->end() && effects->is_array() && !effects->empty()) ||
        (m->contains("effect") && m->at("effect").is_string() && m->at("effect") != "none");
    if (model != "mooney-rivlin-3" && has_effect) {
      return "its material has the effect " + m->value("effect", std::string("?")) +
             ": material effects run in the shell on a mooney-rivlin-3 base only (the effect "
             "material adds its terms to the MR3 membrane), not on " +
             model +
             "; calibrate with base_model mooney-rivlin-3 to use the effect, or with "
             "effects \"none\"";
    }
  }
  if (report.contains("warnings") && report["warnings"].is_array()) {
    for (const auto& w : report["warnings"]) {
      if (!w.is_string() || w.get<std::string>().find(kPinnedWarning) == std::string::npos)
        continue;
      return "its report warns \"" + w.get<std::string>() +
             "\": the bounds, not the data, set its material and no effect was accepted; check "
             "the units of the columns and of the specimen's dimensions, and calibrate again";
    }
  }
  // The same criterion on the numbers, for a report stored before the warning existed: a base
  // MR3 constant on the upper bound it was fitted within, unless the request set that bound.
  if (!request.is_object()) return "";
  const nlohmann::json& base = report.value("base", nlohmann::json::object());
  const nlohmann::json& bounds = report.value("mr3_bounds", nlohmann::json::object());
  const nlohmann::json& params =
      base.is_object() ? base.value("params", nlohmann::json::object()) : nlohmann::json::object();
  const nlohmann::json options = request.value("options", nlohmann::json::object());
  const nlohmann::json user_bounds = options.is_object()
                                         ? options.value("bounds", nlohmann::json::object())
                                         : nlohmann::json::object();
  std::string pinned;
  for (const char* name : {"c10_pa", "c01_pa", "c11_pa"}) {
    if (!params.is_object() || !bounds.is_object() || !params.contains(name) ||
        !params[name].is_number() || !bounds.contains(name) || !bounds[name].is_array() ||
        bounds[name].size() != 2 || !bounds[name][1].is_number() ||
        (user_bounds.is_object() && user_bounds.contains(name)))
      continue;
    const double value = params[name].get<double>();
    const double upper = bounds[name][1].get<double>();
    if (value >= upper * (1.0 - 1e-4))
      pinned += (pinned.empty() ? "" : ", ") + std::string(name) + " = " + params[name].dump();
  }
  if (pinned.empty()) return "";
  return "its base fit ends on its bounds (" + pinned +
         " Pa): the bounds, not the data, set its material; check the units of the columns and "
         "of the specimen's dimensions, and calibrate again";
}

namespace {
/// The material of a succeeded calibration `id` with this report and request, or its refusal.
CalibrationLookup lookup_report(const nlohmann::json& report, const nlohmann::json& request,
                                const std::string& id) {
  CalibrationLookup out;
  out.refusal = calibration_refusal(report, request);
  if (!out.refusal.empty()) return out;
  out.material = material_from_report(report, "calibration:" + id);
  if (!out.material) out.refusal = "its report has no usable material";
  return out;
}
}  // namespace

std::string calibration_material_refusal(const nlohmann::json& report,
                                         const nlohmann::json& request, const std::string& id) {
  CalibrationLookup lookup = lookup_report(report, request, id);
  // The smallest job with this material, through the job-spec parser: its errors are the 422's.
  const nlohmann::json job = {{"scope", "SDC"}, {"beta_deg", 0}, {"material", "calibration:" + id}};
  const SpecParse parsed =
      parse_job_spec(job, [&lookup](const std::string& /*id*/) { return lookup; });
  std::string out;
  for (const auto& e : parsed.errors) out += (out.empty() ? "" : "; ") + e.message;
  return out;
}

CalibrationResolver make_calibration_resolver(Store& store) {
  return [&store](const std::string& id) -> CalibrationLookup {
    if (id.empty() || id.size() > 18 || id.find_first_not_of("0123456789") != std::string::npos)
      return std::nullopt;
    const auto rec = store.get(std::stoll(id));
    if (!rec || rec->kind != "calibration" || rec->state != JobState::succeeded)
      return std::nullopt;
    const auto report = store.result(rec->id);
    if (!report) return std::nullopt;
    return lookup_report(*report, rec->spec, id);
  };
}

}  // namespace colonsim::jobs
