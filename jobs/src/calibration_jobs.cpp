#include "colonsim/jobs/calibration_jobs.hpp"

#include "colonsim/jobs/calibration_io.hpp"

namespace colonsim::jobs {

CalibrationResolver make_calibration_resolver(Store& store) {
  return [&store](const std::string& id) -> std::optional<MaterialSpec> {
    if (id.empty() || id.size() > 18 || id.find_first_not_of("0123456789") != std::string::npos)
      return std::nullopt;
    const auto rec = store.get(std::stoll(id));
    if (!rec || rec->kind != "calibration" || rec->state != JobState::succeeded)
      return std::nullopt;
    const auto report = store.result(rec->id);
    if (!report) return std::nullopt;
    return material_from_report(*report, "calibration:" + id);
  };
}

}  // namespace colonsim::jobs
