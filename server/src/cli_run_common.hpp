#pragma once
// Shared by cli_run.cpp and cli_study.cpp: a run's summary and output files.
#include <filesystem>
#include <vector>

#include <nlohmann/json.hpp>

#include "colonsim/run.hpp"

namespace colonsim::cli {

/// The summary in API units (GET /jobs/{id}/result keys plus extras).
nlohmann::json summary_json(const RunSummary& s);
/// Writes result.json, energies.csv and deformation.csv into dir. False on an I/O error.
bool write_run_outputs(const std::filesystem::path& dir, const nlohmann::json& spec_json,
                       const RunSummary& s, const std::vector<Sample>& samples);

}  // namespace colonsim::cli
