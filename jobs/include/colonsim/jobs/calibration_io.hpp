#pragma once
// Calibration boundary (docs/api.md, "Calibrations"; docs/calibration.md §6):
// request JSON + CSV text (engineering units) -> calibration::TestData (SI); report -> JSON;
// predict. Every violation comes back with a JSON pointer; nothing here throws on bad input.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "colonsim/calibration.hpp"
#include "colonsim/jobs/spec.hpp"
#include "colonsim/result.hpp"

namespace colonsim::jobs {

/// A parsed calibration request.
struct CalibrationRequest {
  std::vector<calibration::TestData> tests;
  calibration::Options options;
  std::vector<std::string> warnings;  ///< import warnings (e.g. duplicate rows collapsed)
};

struct CalibrationParse {
  CalibrationRequest request;
  std::vector<FieldError> errors;  ///< empty when valid; CSV errors name the row and column
  [[nodiscard]] bool ok() const { return errors.empty(); }
};

/// Parses and validates a calibration request body, including each test's CSV text.
CalibrationParse parse_calibration_request(const nlohmann::json& body);

/// A CSV file read as text. Separator (',', ';', tab) and decimal comma are detected; lines
/// starting with '#' and lines before the header are skipped.
struct CsvTable {
  std::vector<std::string> header;            ///< column names as written
  std::vector<std::vector<double>> columns;   ///< (n_columns)(n_rows); NaN for empty/bad cells
  std::vector<int> line_of_row;               ///< (n_rows) 1-based line number in the file
  std::vector<std::vector<std::string>> raw;  ///< (n_rows)(n_columns) cell text
};

/// Reads `text`; on failure returns a message naming the line.
Result<CsvTable> read_csv(const std::string& text);

/// Progress: fraction in [0, 1] and a short stage label.
using CalibrationProgress = std::function<void(double fraction, const std::string& stage)>;

/// Runs the calibration of a parsed request. Never throws; "cancelled" when `cancel` says so.
Result<nlohmann::json> run_calibration(const CalibrationRequest& request,
                                       const CalibrationProgress& progress = {},
                                       const std::function<bool()>& cancel = {});

/// The report JSON of docs/api.md ("Calibrations") (base, candidates, selected_effect,
/// error_before_pa, error_after_pa, improvement_factor, material) plus diagnostics and per-test
/// figures.
nlohmann::json report_to_json(const calibration::Report& report,
                              const std::vector<calibration::TestData>& tests);

/// The report's "material" object -> the material a job uses (`material: "calibration:<id>"`).
/// nullopt when the report has no valid material.
std::optional<MaterialSpec> material_from_report(const nlohmann::json& report,
                                                 const std::string& name);

/// The report's "material" object -> the calibrated model (errors with pointers into `report`).
Result<calibration::Model> model_from_report(const nlohmann::json& report);

struct PredictParse {
  nlohmann::json body;             ///< {"nominal_stress_pa": [...]} when ok
  std::vector<FieldError> errors;  ///< pointers into the protocol ("/stretch/3", "" = whole)
  bool no_material = false;        ///< the report has no usable material (not the client's fault)
  [[nodiscard]] bool ok() const { return errors.empty(); }
};

/// POST /calibrations/{id}/predict: protocol {"mode", "t_s", "stretch", "orientation"?}.
/// A report without a usable material sets `no_material`, with one error of pointer "" (the
/// caller decides the status).
PredictParse predict(const nlohmann::json& report, const nlohmann::json& protocol);

}  // namespace colonsim::jobs
