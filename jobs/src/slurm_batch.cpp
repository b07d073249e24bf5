#include "colonsim/jobs/slurm_batch.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "colonsim/jobs/run_files.hpp"

extern char** environ;

namespace colonsim::jobs::slurm {

namespace fs = std::filesystem;

namespace {

struct Pipe {
  int fd[2] = {-1, -1};
  ~Pipe() {
    for (int f : fd) {
      if (f >= 0) ::close(f);
    }
  }
  void close_end(int i) {
    if (fd[i] >= 0) ::close(fd[i]);
    fd[i] = -1;
  }
};

/// Single-quotes `s` for bash.
std::string sh_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) {
    if (c == '\'') {
      q += "'\\''";
    } else {
      q += c;
    }
  }
  return q + "'";
}

std::string read_file(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace

CommandResult run_command(const std::vector<std::string>& argv, double timeout_s) {
  CommandResult r;
  if (argv.empty()) {
    r.err = "empty command";
    return r;
  }
  Pipe out, err;
  if (::pipe2(out.fd, O_CLOEXEC) != 0 || ::pipe2(err.fd, O_CLOEXEC) != 0) {
    r.err = std::string("pipe: ") + std::strerror(errno);
    return r;
  }
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&fa, out.fd[1], 1);
  posix_spawn_file_actions_adddup2(&fa, err.fd[1], 2);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none, all;
  sigemptyset(&none);
  sigfillset(&all);
  posix_spawnattr_setsigmask(&attr, &none);
  posix_spawnattr_setsigdefault(&attr, &all);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETSIGDEF);

  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, args[0], &fa, &attr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  out.close_end(1);
  err.close_end(1);
  if (rc != 0) {
    r.err = argv[0] + ": " + std::strerror(rc);
    return r;
  }

  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<long long>(timeout_s * 1000.0));
  std::array<pollfd, 2> fds{pollfd{out.fd[0], POLLIN, 0}, pollfd{err.fd[0], POLLIN, 0}};
  std::array<std::string*, 2> sinks{&r.out, &r.err};
  int open_fds = 2;
  char buf[8192];
  while (open_fds > 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          deadline - std::chrono::steady_clock::now())
                          .count();
    if (left <= 0) {
      r.timed_out = true;
      ::kill(pid, SIGKILL);
      break;
    }
    const int n = ::poll(fds.data(), fds.size(), static_cast<int>(left));
    if (n < 0) {
      if (errno == EINTR) continue;
      break;
    }
    for (std::size_t i = 0; i < fds.size(); ++i) {
      if (fds[i].fd < 0 || fds[i].revents == 0) continue;
      const ssize_t got = ::read(fds[i].fd, buf, sizeof buf);
      if (got > 0) {
        sinks[i]->append(buf, static_cast<std::size_t>(got));
      } else if (got == 0 || (errno != EINTR && errno != EAGAIN)) {
        fds[i].fd = -1;
        --open_fds;
      }
    }
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status)) {
    r.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    r.exit_code = 128 + WTERMSIG(status);
  }
  return r;
}

std::optional<std::map<std::int64_t, QueueEntry>> parse_squeue_json(const std::string& text,
                                                                    std::string* error) {
  const auto doc = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded() || !doc.is_object() || !doc.contains("jobs") || !doc["jobs"].is_array()) {
    if (error) *error = "squeue --json: not a document with a \"jobs\" array";
    return std::nullopt;
  }
  std::map<std::int64_t, QueueEntry> jobs;
  for (const auto& j : doc["jobs"]) {
    if (!j.is_object() || !j.contains("job_id") || !j["job_id"].is_number_integer()) continue;
    QueueEntry e;
    e.slurm_id = j["job_id"].get<std::int64_t>();
    if (j.contains("name") && j["name"].is_string()) e.name = j["name"].get<std::string>();
    if (j.contains("job_state")) {
      const auto& s = j["job_state"];
      if (s.is_string()) {
        e.state = s.get<std::string>();
      } else if (s.is_array() && !s.empty() && s[0].is_string()) {
        e.state = s[0].get<std::string>();  // 23.02+: base state first, then flags
      }
    }
    if (j.contains("state_reason") && j["state_reason"].is_string()) {
      e.reason = j["state_reason"].get<std::string>();
    }
    jobs[e.slurm_id] = std::move(e);
  }
  return jobs;
}

std::vector<std::string> squeue_text_command() {
  return {"squeue", "--noheader", "--states=all", "--format=%i|%j|%T|%r"};
}

std::map<std::int64_t, QueueEntry> parse_squeue_text(const std::string& text) {
  std::map<std::int64_t, QueueEntry> jobs;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> f;
    std::size_t start = 0;
    for (std::size_t bar; (bar = line.find('|', start)) != std::string::npos; start = bar + 1) {
      f.push_back(line.substr(start, bar - start));
    }
    f.push_back(line.substr(start));
    if (f.size() != 4) continue;
    const auto first = f[0].find_first_not_of(' ');
    if (first == std::string::npos) continue;
    std::size_t used = 0;
    std::int64_t id = 0;
    try {
      id = std::stoll(f[0].substr(first), &used);
    } catch (const std::exception&) {
      continue;
    }
    if (used != f[0].size() - first) continue;  // array or het jobs ("12_3", "12+1"): not ours
    jobs[id] = QueueEntry{id, f[1], f[2], f[3]};
  }
  return jobs;
}

bool is_terminal_state(const std::string& state) {
  static const std::set<std::string> kTerminal = {
      "COMPLETED", "FAILED",   "CANCELLED",    "TIMEOUT", "OUT_OF_MEMORY", "NODE_FAIL",
      "BOOT_FAIL", "DEADLINE", "SPECIAL_EXIT", "REVOKED", "PREEMPTED"};
  return kTerminal.count(state) > 0;
}

AttemptPaths attempt_paths(const fs::path& work_dir, std::int64_t job_id, int attempt) {
  AttemptPaths p;
  p.dir = work_dir / ("job-" + std::to_string(job_id)) / ("a" + std::to_string(attempt));
  p.spec = p.dir / "spec.json";
  p.script = p.dir / "job.sbatch";
  p.out = p.dir / "out";
  p.progress = p.dir / "progress.jsonl";
  p.status = p.dir / "status.json";
  p.log = p.dir / "slurm.out";
  p.slurm_id = p.dir / "slurm_job_id";
  return p;
}

std::string batch_script(const AttemptPaths& paths, const ScriptOptions& opt) {
  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "# Written by colonsim serve --executor slurm. The status file decides the outcome.\n"
    << "#SBATCH --output=" << paths.log.string() << "\n"
    << "#SBATCH --cpus-per-task=" << opt.threads << "\n"
    << "set -u\n"
    << "dir=" << sh_quote(paths.dir.string()) << "\n"
    << "export OMP_NUM_THREADS=" << opt.threads << " OMP_WAIT_POLICY=passive\n"
    << "rm -f \"$dir/status.json\"\n"
    << "mkdir -p \"$dir/out\"\n"
    << sh_quote(opt.colonsim_binary) << " run --spec \"$dir/spec.json\" --out \"$dir/out\"";
  if (!opt.progress_flag.empty()) s << " " << opt.progress_flag << " \"$dir/progress.jsonl\"";
  for (const auto& a : opt.run_args) s << " " << sh_quote(a);
  s << "\n"
    << "rc=$?\n"
    << "printf '{\"exit_code\": %d, \"slurm_job_id\": \"%s\", \"host\": \"%s\"}\\n' \"$rc\" "
       "\"${SLURM_JOB_ID:-}\" \"$(hostname)\" > \"$dir/status.json.tmp\"\n"
    << "mv -f \"$dir/status.json.tmp\" \"$dir/status.json\"\n"
    << "exit \"$rc\"\n";
  return s.str();
}

std::optional<FinalStatus> read_status(const fs::path& status_file) {
  std::error_code ec;
  if (!fs::exists(status_file, ec)) return std::nullopt;
  const auto doc = nlohmann::json::parse(read_file(status_file), nullptr, false);
  if (doc.is_discarded() || !doc.is_object() || !doc.contains("exit_code") ||
      !doc["exit_code"].is_number_integer()) {
    return std::nullopt;
  }
  FinalStatus st;
  st.exit_code = doc["exit_code"].get<int>();
  if (doc.contains("host") && doc["host"].is_string()) st.host = doc["host"].get<std::string>();
  return st;
}

std::optional<Progress> ProgressTail::poll() {
  std::ifstream in(file_, std::ios::binary);
  if (!in) return std::nullopt;
  in.seekg(0, std::ios::end);
  const auto size = static_cast<std::uintmax_t>(in.tellg());
  if (size < offset_) {  // truncated or replaced: start over
    offset_ = 0;
    partial_.clear();
  }
  if (size == offset_) return std::nullopt;
  in.seekg(static_cast<std::streamoff>(offset_));
  std::string chunk(size - offset_, '\0');
  in.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
  chunk.resize(static_cast<std::size_t>(in.gcount()));
  offset_ += chunk.size();
  partial_ += chunk;

  std::optional<Progress> latest;
  std::size_t start = 0;
  for (std::size_t nl; (nl = partial_.find('\n', start)) != std::string::npos; start = nl + 1) {
    if (auto p = parse_progress_line(partial_.substr(start, nl - start))) latest = p;
  }
  partial_.erase(0, start);
  return latest;
}

RunFailure read_failure(const AttemptPaths& paths, int exit_code) {
  RunFailure f{exit_code == 2 ? "invalid_spec" : "run_failed", ""};
  const auto result = nlohmann::json::parse(read_file(paths.out / "result.json"), nullptr, false);
  if (!result.is_discarded() && result.is_object() && result.contains("error") &&
      result["error"].is_object()) {
    const auto& e = result["error"];
    if (e.contains("code") && e["code"].is_string()) f.code = e["code"].get<std::string>();
    if (e.contains("message") && e["message"].is_string()) {
      f.message = e["message"].get<std::string>();
    }
  }
  // cli_run.cpp's failure file: DIR/error.json {"code", "message"}.
  const auto err = nlohmann::json::parse(read_file(paths.out / "error.json"), nullptr, false);
  if (f.message.empty() && !err.is_discarded() && err.is_object()) {
    if (err.contains("code") && err["code"].is_string()) f.code = err["code"].get<std::string>();
    if (err.contains("message") && err["message"].is_string()) {
      f.message = err["message"].get<std::string>();
    }
  }
  if (f.message.empty()) {
    std::istringstream log(read_file(paths.log));
    for (std::string line; std::getline(log, line);) {
      if (line.find_first_not_of(" \t\r") != std::string::npos) f.message = line;
    }
  }
  if (f.message.empty()) f.message = "colonsim run exited with status " + std::to_string(exit_code);
  if (f.message.size() > 500) f.message.resize(500);
  return f;
}

}  // namespace colonsim::jobs::slurm
