#pragma once
// Shared by cli_run.cpp and cli_study.cpp: a run's summary and output files.
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "colonsim/jobs/store.hpp"
#include "colonsim/run.hpp"

namespace colonsim::cli {

/// Exit status of `colonsim run --strict` and `colonsim study --strict` when every run succeeded
/// but a result warned (jobs::result_warnings): 3, apart from 0 ok, 1 failure and 2 bad input.
inline constexpr int kExitWarnings = 3;

/// Logs each warning of a result ({"code", "message"}, as in result.json) on stderr, one line
/// each: "PREFIX: warning CODE: MESSAGE". The number of warnings.
int log_result_warnings(const nlohmann::json& warnings, const std::string& prefix);

/// Writes result.json, energies.csv and deformation.csv (jobs/run_files.hpp formats, which the
/// daemon and the Slurm executor import), plus spec.json and series.csv (contact force, wall
/// stretch, penetration, balance error, tip path). A non-empty `result_label` is written into a
/// successful result as "runner". False on an I/O error.
bool write_run_outputs(const std::filesystem::path& dir, const nlohmann::json& spec_json,
                       const Result<RunSummary>& outcome, const std::vector<Sample>& samples,
                       const std::string& result_label = "");

/// Creates `dir` if needed and checks that a file can be written in it, so that a bad --out is
/// bad input before a run, not an error after it. "" when writable, else the reason.
std::string check_output_dir(const std::filesystem::path& dir);

}  // namespace colonsim::cli
