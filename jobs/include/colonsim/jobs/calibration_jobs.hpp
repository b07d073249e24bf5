#pragma once
// Calibrations as queued jobs of kind "calibration": the job's spec is the request body
// (interfaces.md, "Calibration request"), its result is the report. A finished calibration's
// material is what a job names with `"material": "calibration:<id>"`.
#include <string>

#include "colonsim/jobs/spec.hpp"
#include "colonsim/jobs/store.hpp"

namespace colonsim::jobs {

/// Resolves "calibration:<id>" to the material of a succeeded calibration job in `store`.
CalibrationResolver make_calibration_resolver(Store& store);

}  // namespace colonsim::jobs
