#pragma once
// Calibrations as queued jobs of kind "calibration": the job's spec is the request body
// (docs/api.md, "Calibrations"), its result is the report. A finished calibration's
// material is what a job names with `"material": "calibration:<id>"`.
#include <string>

#include <nlohmann/json.hpp>

#include "colonsim/jobs/spec.hpp"
#include "colonsim/jobs/store.hpp"

namespace colonsim::jobs {

/// Why a job may not use the material of a calibration with this report: "" when it may. Refused:
/// a report whose base fit ends on its bounds (the solver's "the base fit ends on its bounds…
/// check the units" warning, or, for a report without it, a base MR3 constant on a default upper
/// bound: `request`'s options.bounds are the user's own; pass null when the request is unknown).
/// Then no effect was accepted and the delivered constants are the bounds', typically a unit
/// mistake (a specimen in m, a stress column in MPa given as Pa).
std::string calibration_refusal(const nlohmann::json& report,
                                const nlohmann::json& request = nullptr);

/// What POST /jobs answers at /material for `"material": "calibration:<id>"` when `id` is a
/// succeeded calibration with this report and request: "" when a job may use it, else the 422's
/// message (several joined by "; "): a calibration_refusal, a report without a usable material,
/// or a material that fails the checks of a material object. GET /calibrations and
/// /calibrations/{id} show it as material_refusal.
std::string calibration_material_refusal(const nlohmann::json& report,
                                         const nlohmann::json& request, const std::string& id);

/// Resolves "calibration:<id>" to the material of a succeeded calibration job in `store`, or to
/// a refusal (calibration_refusal; a report without a usable material).
CalibrationResolver make_calibration_resolver(Store& store);

}  // namespace colonsim::jobs
