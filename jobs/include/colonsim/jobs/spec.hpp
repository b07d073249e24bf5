#pragma once
// Job-spec boundary: API JSON (engineering units, docs/api.md) <-> JobSpec (SI).
// Every violation is reported with a JSON pointer; nothing here throws on bad input.
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "colonsim/job_spec.hpp"

namespace colonsim::jobs {

/// 1, smallest numerics.dt_safety a job spec accepts.
inline constexpr double kMinDtSafety = 0.05;
/// Most node-position frames (end_time_s / output.frame_interval_s) and series samples one job
/// may store (the defaults, 0.02 s and 1e-3 s, stay within them up to the longest end_time_s).
inline constexpr double kMaxFrames = 5000;
inline constexpr double kMaxSamples = 1e6;

/// One validation failure (RFC 9457 "errors" member).
struct FieldError {
  std::string pointer;  ///< RFC 6901 JSON pointer into the request body, e.g. "/beta_deg"
  std::string message;
};

/// Smallest small-strain modulus 6 (c10_pa + c01_pa) of a material, Pa. Soft colon tissue is
/// ~10^5 Pa (he2019: 2.6e5); constants typed in MPa land near 0.3 Pa. Below this a material is
/// refused as "looks like MPa".
inline constexpr double kMinSmallStrainModulusPa = 100.0;

/// Pa: below this small-strain modulus 6 (c10_pa + c01_pa) (and at or above
/// kMinSmallStrainModulusPa, which is refused) a job is accepted with a warning: the he2019
/// constants typed in kPa as Pa give 260.7 Pa.
inline constexpr double kKpaWarningModulusPa = 1000.0;
/// m: a motion profile whose total advance ∫ v dt up to end_time_s is under this gets a
/// submit-time warning (velocity typed in m/s as mm/s: 0.6 mm/s over 1.7 s advances 1 mm).
inline constexpr double kMinAdvanceWarningM = 10e-3;

/// What a calibration id resolves to: its material, or why a job may not use it.
struct CalibrationLookup {
  std::optional<MaterialSpec> material;  ///< nullopt: unknown or unfinished (unless refused)
  std::string refusal;                   ///< non-empty: the calibration exists but is refused
  CalibrationLookup() = default;
  // Implicit, so that a resolver may return an optional<MaterialSpec> (or nullopt) as before.
  CalibrationLookup(std::optional<MaterialSpec> m)  // NOLINT(google-explicit-constructor)
      : material(std::move(m)) {}
  CalibrationLookup(std::nullopt_t /*none*/) {}  // NOLINT(google-explicit-constructor)
};

/// Looks up a finished calibration's material by id.
using CalibrationResolver = std::function<CalibrationLookup(const std::string& id)>;

struct SpecParse {
  JobSpec spec;
  std::vector<FieldError> errors;  ///< empty when the spec is valid
  [[nodiscard]] bool ok() const { return errors.empty(); }
};

/// Scope presets (docs/reproduction.md, The scenario, colonoscope): "UTC" 9.2 mm, "PDC" 11.1 mm,
/// "SDC" 13.3 mm.
std::optional<ScopeSpec> scope_preset(const std::string& name);
/// Material sets (docs/reproduction.md, The scenario, tissue): "he2019", "he2019-initial".
std::optional<MaterialSpec> material_preset(const std::string& name);
/// Mesh presets: element size in m for "coarse", "default", "fine".
std::optional<double> mesh_preset_size_m(const std::string& name);

/// The documented default motion profile (docs/reproduction.md, The scenario, loading).
std::vector<MotionPoint> default_motion();

/// Parses and validates a job body. `resolver` may be empty (then calibration:<id> is an error).
/// A resolved calibration's material gets the checks of an explicit material object (errors
/// at /material naming the calibration), as `colonsim run` applies them to the object the
/// Slurm executor writes out for it.
SpecParse parse_job_spec(const nlohmann::json& body, const CalibrationResolver& resolver = {});

/// The checks of an explicit material object applied to `material` (a calibration's): one
/// error at /material per failure, each naming `name` (e.g. "calibration:7") and the field.
std::vector<FieldError> check_resolved_material(const MaterialSpec& material,
                                                const std::string& name);

/// Parses a request body: "" when empty, malformed or nested deeper than `max_depth`
/// (then `error` says why, with the byte offset). Never throws.
std::optional<nlohmann::json> parse_json_body(std::string_view text, std::string& error,
                                              int max_depth = 32);
/// The same; `error_pointer` is the JSON pointer of the error where there is one (a key given
/// twice: "/colon/inner_diameter_mm"), else "".
std::optional<nlohmann::json> parse_json_body(std::string_view text, std::string& error,
                                              std::string& error_pointer, int max_depth = 32);

/// FNV-1a 64-bit digest of a value's canonical text (sorted keys), as 16 hex digits.
std::string json_digest(const nlohmann::json& value);

/// The spec with every default filled in, in API units (the job resource's "spec").
nlohmann::json spec_to_json(const JobSpec& spec);
/// spec_to_json with the scope and the material always as objects (presets and
/// calibration:<id> replaced by their values): a self-contained spec that `colonsim run --spec`
/// runs as the job ran (GET /jobs/{id} "resolved").
nlohmann::json resolved_spec_to_json(const JobSpec& spec);
/// Submit-time warnings of a valid spec (plausible unit slips that are not refused), each with
/// the pointer of the field in the job body: /material/c10_pa (or /material for a calibration)
/// when 6 (c10_pa + c01_pa) < kKpaWarningModulusPa, /motion when the advance over the run is
/// under kMinAdvanceWarningM.
std::vector<FieldError> spec_warnings(const JobSpec& spec);
/// A material as the explicit job-body object (constants and, if any, the calibrated effect's
/// fields); parse_job_spec reads it back to the same MaterialSpec.
nlohmann::json material_to_json(const MaterialSpec& material);

}  // namespace colonsim::jobs
