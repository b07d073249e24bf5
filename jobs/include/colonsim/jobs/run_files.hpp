#pragma once
// The files of one run outside the daemon (`colonsim run --spec JOB.json --out DIR`), and their
// import into the store. Formats:
//   DIR/result.json      success: the summary in API units (summary_to_json);
//                        failure: {"error": {"code": "...", "message": "..."}}
//   DIR/energies.csv     header t_s,colon_kinetic_j,colon_internal_j,scope_kinetic_j,
//                        scope_internal_j,contact_j,damping_j,external_work_j; one row per sample
//   DIR/deformation.csv  header t_s,transverse_deformation_mm,lateral_deformation_mm,
//                        insertion_force_n
//   progress file        JSON lines {"fraction", "sim_time_s", "step", "eta_s"}
// Extra CSV columns are kept; missing files are errors.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "colonsim/jobs/store.hpp"
#include "colonsim/run.hpp"

namespace colonsim::jobs {

/// Writes result.json (from `summary` or `error`), energies.csv and deformation.csv into `dir`.
/// A non-empty `result_label` goes into a successful result as "runner" (the fake runner's
/// label). Returns "" on success, else a reason.
std::string write_run_outputs(const std::filesystem::path& dir, const Result<RunSummary>& outcome,
                              const std::vector<Sample>& samples,
                              const std::string& result_label = "");

/// One progress line, as written to the progress file (no newline).
std::string progress_line(const Progress& p);
/// Parses one progress line; nullopt when it is not one.
std::optional<Progress> parse_progress_line(const std::string& line);

/// Column arrays {"name": [numbers or null]} as CSV text: a header row, then one row per sample;
/// the columns of `order` that `cols` has, in that order, then any others by name; a null cell
/// (not finite) is "nan", as read_csv_columns reads it back. Members that are not arrays are
/// left out.
std::string columns_to_csv(const nlohmann::json& cols, const std::vector<std::string>& order);

/// Reads a CSV with a header row into column arrays {"name": [numbers]}. nullopt + reason.
std::optional<nlohmann::json> read_csv_columns(const std::filesystem::path& file,
                                               std::string& error);

struct ImportOutcome {
  bool ok = false;     ///< the files were read (the run itself may still have failed)
  std::string reason;  ///< when !ok
  bool run_succeeded = false;
  nlohmann::json result;                  ///< summary in API units when run_succeeded
  std::string error_code, error_message;  ///< when the run failed
};

/// Reads DIR's outputs, appends the series to the job under `lease`, and records the outcome
/// (finish_succeeded or finish_failed; unreadable outputs fail the job with "import_failed").
ImportOutcome import_run_outputs(Store& store, const Lease& lease, const std::filesystem::path& dir,
                                 const std::string& result_label = "");

}  // namespace colonsim::jobs
