#pragma once
// The body of `colonsim run --spec JOB.json --out DIR [--progress FILE]`, as a Slurm batch step
// runs it (slurm_executor.hpp): reads and validates the spec, runs it, writes DIR's files
// (run_files.hpp) and progress lines to FILE. Offered to server/src/cli_run.cpp so that the
// command line and the Slurm executor agree on the files.
#include <filesystem>
#include <string>

#include "colonsim/jobs/executor.hpp"

namespace colonsim::jobs {

struct RunStepOptions {
  std::filesystem::path spec;        ///< JOB.json, a job body in API units
  std::filesystem::path out;         ///< DIR
  std::filesystem::path progress;    ///< JSON lines (progress_line()); empty for none
  double progress_interval_s = 0.5;  ///< s, between progress lines
  int threads = 0;                   ///< JobSpec::threads; 0 keeps the spec's default
  Runner runner;                     ///< colonsim::run when empty; fake_run for --fake-runner
};

/// Exit status as in docs/api.md: 0 the run succeeded, 2 bad input (`error` says why, and
/// DIR/result.json holds {"error": {"code": "invalid_spec", ...}}), 1 the run failed (its
/// Error is in DIR/result.json) or the files could not be written.
int run_step(const RunStepOptions& opt, std::string& error);

}  // namespace colonsim::jobs
