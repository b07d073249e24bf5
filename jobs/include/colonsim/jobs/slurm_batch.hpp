#pragma once
// Slurm plumbing for the Slurm executor (slurm_executor.hpp, docs/deploy.md): running sbatch,
// squeue and scancel, parsing `squeue --json`, writing the batch script, reading the status and
// progress files a batch job leaves in the shared work directory. No SQL, no HTTP.
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "colonsim/run.hpp"

namespace colonsim::jobs::slurm {

/// What a child process left behind.
struct CommandResult {
  int exit_code = -1;      ///< the child's exit status; 128 + signal when killed; -1 if not run
  bool timed_out = false;  ///< killed after the timeout
  std::string out;         ///< stdout
  std::string err;         ///< stderr, or why the command could not start
};

/// Runs argv[0] (looked up in PATH) with no shell, stdin from /dev/null, and a bound on wall
/// time (s): on timeout the child gets SIGKILL. Safe to call from several threads.
CommandResult run_command(const std::vector<std::string>& argv, double timeout_s);

/// One job as `squeue --json` shows it.
struct QueueEntry {
  std::int64_t slurm_id = 0;
  std::string name;    ///< --job-name
  std::string state;   ///< base state, e.g. PENDING, RUNNING, COMPLETED, NODE_FAIL
  std::string reason;  ///< state_reason
};

/// Parses `squeue --json` (openapi v0.0.38 in Slurm 22.05, where job_state is a string, and
/// later versions, where it is an array of strings). nullopt with `error` set when the text is
/// not such a document. Slurm 22.05 ignores squeue's filters with --json, so this returns every
/// job in the cluster; the caller picks its own by id.
std::optional<std::map<std::int64_t, QueueEntry>> parse_squeue_json(const std::string& text,
                                                                    std::string* error);

/// The arguments of the fallback poll for Slurm builds without `squeue --json` (no
/// serializer/json plugin): one call, `squeue --noheader --states=all --format=%i|%j|%T|%r`.
std::vector<std::string> squeue_text_command();
/// Parses that output. Lines that are not "<id>|<name>|<STATE>|<reason>" are skipped.
std::map<std::int64_t, QueueEntry> parse_squeue_text(const std::string& text);

/// True for Slurm states after which the job never runs again (COMPLETED, FAILED, NODE_FAIL…).
bool is_terminal_state(const std::string& state);

/// Files of one attempt of one job under the work directory: WORK/job-<id>/a<attempt>/.
struct AttemptPaths {
  std::filesystem::path dir;
  std::filesystem::path spec;      ///< spec.json, the job body `colonsim run --spec` reads
  std::filesystem::path script;    ///< job.sbatch
  std::filesystem::path out;       ///< out/, `colonsim run --out`
  std::filesystem::path progress;  ///< progress.jsonl, one JSON object per line
  std::filesystem::path status;    ///< status.json, written last by the batch script
  std::filesystem::path log;       ///< slurm.out, the batch script's stdout and stderr
  std::filesystem::path slurm_id;  ///< slurm_job_id, the id sbatch answered
};
AttemptPaths attempt_paths(const std::filesystem::path& work_dir, std::int64_t job_id, int attempt);

/// How the batch script runs a job.
struct ScriptOptions {
  std::string colonsim_binary;        ///< absolute path of colonsim on the compute nodes
  int threads = 1;                    ///< OpenMP threads of the run (and --cpus-per-task)
  std::string progress_flag;          ///< `colonsim run` flag taking the progress file; "": none
  std::vector<std::string> run_args;  ///< extra arguments for `colonsim run`
};

/// The bash batch script: runs `colonsim run --spec … --out …`, then writes status.json
/// ({"exit_code", "slurm_job_id", "host"}) atomically (write + rename) whatever the run did.
std::string batch_script(const AttemptPaths& paths, const ScriptOptions& opt);

/// The contents of status.json.
struct FinalStatus {
  int exit_code = -1;  ///< `colonsim run`'s exit status: 0 ok, 1 run failed, 2 bad input
  std::string host;
};
/// nullopt while the file is absent or incomplete.
std::optional<FinalStatus> read_status(const std::filesystem::path& status_file);

/// Reads progress.jsonl incrementally: each call returns the newest complete line's progress,
/// if a new one was written since the last call. Lines as run_files.hpp's progress_line();
/// malformed lines are skipped.
class ProgressTail {
 public:
  explicit ProgressTail(std::filesystem::path file) : file_(std::move(file)) {}
  std::optional<Progress> poll();

 private:
  std::filesystem::path file_;
  std::uintmax_t offset_ = 0;
  std::string partial_;
};

/// The error of a failed run: result.json's "error" {code, message}, else error.json's
/// {code, message}, else the last non-empty line of the batch log. Code defaults to
/// "run_failed" ("invalid_spec" for exit status 2).
struct RunFailure {
  std::string code;
  std::string message;
};
RunFailure read_failure(const AttemptPaths& paths, int exit_code);

}  // namespace colonsim::jobs::slurm
