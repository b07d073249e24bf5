// The Slurm executor: one sbatch per job, one batched `squeue --json` per poll, a status file
// written by the batch script decides the outcome (no accounting database). See docs/deploy.md.
#include "colonsim/jobs/slurm_executor.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "colonsim/jobs/calibration_jobs.hpp"
#include "colonsim/jobs/run_files.hpp"
#include "colonsim/jobs/slurm_batch.hpp"
#include "colonsim/jobs/spec.hpp"

namespace colonsim::jobs {

namespace fs = std::filesystem;

namespace {

constexpr double kCommandTimeoutS = 30.0;  ///< s, bound on one sbatch/squeue/scancel call

double option_number(const ExecutorOptions& o, const std::string& key, double fallback) {
  const auto it = o.extra.find(key);
  if (it == o.extra.end()) return fallback;
  try {
    std::size_t used = 0;
    const double v = std::stod(it->second, &used);
    if (used != it->second.size()) throw std::invalid_argument(key);
    return v;
  } catch (const std::exception&) {
    throw std::runtime_error("--executor-opt " + key + "=" + it->second + ": not a number");
  }
}

std::string option_text(const ExecutorOptions& o, const std::string& key,
                        const std::string& fallback) {
  const auto it = o.extra.find(key);
  return it == o.extra.end() ? fallback : it->second;
}

std::vector<std::string> split_words(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> words;
  for (std::string w; in >> w;) words.push_back(w);
  return words;
}

bool write_text(const fs::path& p, const std::string& text) {
  const fs::path tmp = p.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    if (!out.flush()) return false;
  }
  std::error_code ec;
  fs::rename(tmp, p, ec);
  return !ec;
}

std::string hostname() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

std::string trim_line(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  const auto nl = s.rfind('\n');
  return nl == std::string::npos ? s : s.substr(nl + 1);
}

/// True when `help` (CLI11 output) lists the option `flag`.
bool lists_flag(const std::string& help, const std::string& flag) {
  for (std::size_t at = help.find(flag); at != std::string::npos; at = help.find(flag, at + 1)) {
    const std::size_t end = at + flag.size();
    if (end == help.size() || help[end] == ' ' || help[end] == ',' || help[end] == '\n') {
      return true;
    }
  }
  return false;
}

class SlurmExecutor final : public Executor {
 public:
  SlurmExecutor(Store& store, const ExecutorOptions& opts) : store_(store), opts_(opts) {
    if (opts_.work_dir.empty()) throw std::runtime_error("--executor slurm needs --work-dir");
    std::error_code ec;
    fs::create_directories(opts_.work_dir, ec);
    work_dir_ = fs::absolute(opts_.work_dir, ec);
    if (ec || !fs::is_directory(work_dir_)) {
      throw std::runtime_error("--work-dir " + opts_.work_dir + ": not a usable directory");
    }
    binary_ = opts_.binary;
    if (binary_.empty()) binary_ = fs::read_symlink("/proc/self/exe", ec).string();
    if (binary_.empty()) throw std::runtime_error("--binary: cannot find the colonsim binary");
    binary_ = fs::absolute(binary_, ec).string();
    for (const auto& [key, value] : opts_.extra) {
      static const std::set<std::string> known = {"max_jobs", "lost_grace_s", "squeue_interval_s",
                                                  "run_args", "sbatch_args",  "progress_flag"};
      if (known.count(key) == 0)
        throw std::runtime_error("--executor-opt " + key +
                                 ": unknown key (max_jobs, lost_grace_s, squeue_interval_s, "
                                 "run_args, sbatch_args, progress_flag)");
    }
    threads_ = std::max(1, opts_.threads_per_job);
    const double max_jobs = option_number(opts_, "max_jobs", 256);
    if (!(max_jobs >= 1.0 && max_jobs <= 1e6))
      throw std::runtime_error("--executor-opt max_jobs: must be between 1 and 1000000");
    capacity_ = static_cast<int>(max_jobs);
    lost_grace_s_ = option_number(opts_, "lost_grace_s", 15.0);
    if (!(lost_grace_s_ >= 0.0))
      throw std::runtime_error("--executor-opt lost_grace_s: must be at least 0");
    poll_s_ = std::max(0.2, option_number(opts_, "squeue_interval_s", 2.0));
    run_args_ = split_words(option_text(opts_, "run_args", ""));
    if (opts_.result_label.empty() &&
        std::find(run_args_.begin(), run_args_.end(), "--fake-runner") != run_args_.end()) {
      opts_.result_label = kFakeRunnerLabel;
      spdlog::warn(
          "slurm executor: --fake-runner: jobs produce SYNTHETIC numbers, for testing only");
    }
    sbatch_args_ = split_words(option_text(opts_, "sbatch_args", ""));
    // What this build's `colonsim run` accepts (server/src/cli_run.cpp).
    const auto help = slurm::run_command({binary_, "run", "--help"}, kCommandTimeoutS).out;
    std::string progress_flag;
    for (const char* f : {"--progress-file", "--progress"}) {
      if (progress_flag.empty() && lists_flag(help, f)) progress_flag = f;
    }
    progress_flag_ = option_text(opts_, "progress_flag", progress_flag);
    if (progress_flag_.empty()) {
      spdlog::warn(
          "slurm executor: `colonsim run` takes no progress file; a job's progress "
          "shows only when it ends");
    }
    if (lists_flag(help, "--threads")) {
      run_args_.insert(run_args_.begin(), {"--threads", std::to_string(threads_)});
    }
    worker_id_ = "slurm@" + hostname() + ":" + std::to_string(::getpid());
    // The daemon cannot work without the Slurm client tools: fail at start-up, not per job.
    const auto probe = slurm::run_command({"squeue", "--version"}, kCommandTimeoutS);
    if (probe.exit_code != 0) {
      throw std::runtime_error("--executor slurm: squeue does not run: " +
                               trim_line(probe.err.empty() ? probe.out : probe.err));
    }
  }

  ~SlurmExecutor() override { stop(0.0); }

  [[nodiscard]] std::string name() const override { return "slurm"; }

  void start() override {
    std::lock_guard lock(m_);
    if (thread_.joinable()) return;
    thread_ = std::thread([this] { loop(); });
  }

  void wake() override {
    std::lock_guard lock(m_);
    woken_ = true;
    cv_.notify_all();
  }

  void cancel(JobId id) override {
    std::lock_guard lock(m_);
    cancels_.insert(id);
    woken_ = true;
    cv_.notify_all();
  }

  void stop(double grace_s) override {
    {
      std::lock_guard lock(m_);
      if (!stopping_) {
        stopping_ = true;
        drain_deadline_ = now() + std::max(0.0, grace_s);
      }
      cv_.notify_all();
    }
    if (thread_.joinable()) thread_.join();
  }

  [[nodiscard]] ExecutorStats stats() const override {
    return ExecutorStats{running_.load(), capacity_};
  }

 private:
  struct Active {
    Lease lease;
    slurm::AttemptPaths paths;
    std::string slurm_id;
    slurm::ProgressTail tail;
    double last_heartbeat = 0.0;  ///< s, steady clock
    double last_progress = 0.0;   ///< s, steady clock
    double missing_since = 0.0;   ///< s, steady clock; 0 while squeue shows it alive
  };

  static double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }

  void loop() {
    double next_squeue = 0.0;
    double next_requeue = 0.0;
    for (;;) {
      bool stopping = false;
      double drain_deadline = 0.0;
      std::set<JobId> cancels;
      {
        std::unique_lock lock(m_);
        cv_.wait_for(lock, std::chrono::duration<double>(std::min(opts_.poll_interval_s, 1.0)),
                     [this] { return woken_ || stopping_ || !cancels_.empty(); });
        woken_ = false;
        stopping = stopping_;
        drain_deadline = drain_deadline_;
        cancels.swap(cancels_);
      }
      try {
        for (const auto& l : store_.cancel_requests(name())) cancels.insert(l.id);
        for (JobId id : cancels) cancel_job(id);
        if (!stopping) claim_jobs();
        const bool poll_queue = now() >= next_squeue || stopping;
        if (poll_queue) next_squeue = now() + poll_s_;
        check_jobs(poll_queue);
        if (now() >= next_requeue) {
          next_requeue = now() + std::max(1.0, opts_.poll_interval_s * 4);
          if (const int n = store_.requeue_expired(); n > 0) {
            spdlog::warn("slurm executor: {} jobs with expired leases requeued or failed", n);
          }
        }
        if (stopping) {
          if (active_.empty()) break;
          if (now() >= drain_deadline) {
            release_all();
            break;
          }
        }
      } catch (const std::exception& e) {
        spdlog::error("slurm executor: {}", e.what());
        if (stopping) {
          try {
            release_all();
          } catch (const std::exception& e2) {
            spdlog::error("slurm executor: release on stop: {}", e2.what());
          }
          break;
        }
      }
      running_ = static_cast<int>(active_.size());
    }
    running_ = 0;
  }

  void claim_jobs() {
    while (static_cast<int>(active_.size()) < capacity_) {
      const auto lease = store_.claim(name(), worker_id_, {"simulation"}, opts_.lease_s);
      if (!lease) return;
      submit(*lease);
    }
  }

  void submit(const Lease& lease) {
    const auto rec = store_.get(lease.id);
    if (!rec) return;
    // A job claimed again (after a daemon restart or a lost lease) may still have the Slurm job
    // of an earlier attempt alive: the ids are in WORK/job-<id>/a*/slurm_job_id.
    cancel_earlier_attempts(lease.id);

    const auto parsed = parse_job_spec(rec->spec, make_calibration_resolver(store_));
    if (!parsed.ok()) {
      const auto& e = parsed.errors.front();
      store_.finish_failed(lease, "invalid_spec", e.pointer + ": " + e.message);
      return;
    }
    // `colonsim run` has no database: a calibration:<id> material goes to it as parameters.
    nlohmann::json spec_file = rec->spec;
    if (spec_file.contains("material") && spec_file["material"].is_string() &&
        spec_file["material"].get<std::string>().rfind("calibration:", 0) == 0) {
      const auto& m = parsed.spec.material;
      spec_file["material"] = material_to_json(m);  // constants and the calibrated effect
    }
    Active a{lease, slurm::attempt_paths(work_dir_, lease.id, lease.attempt),
             "",    slurm::ProgressTail({}),
             now(), 0.0,
             0.0};
    a.tail = slurm::ProgressTail(a.paths.progress);
    std::error_code ec;
    fs::remove_all(a.paths.dir, ec);
    fs::create_directories(a.paths.out, ec);
    const slurm::ScriptOptions so{binary_, threads_, progress_flag_, run_args_};
    if (ec || !write_text(a.paths.spec, spec_file.dump(2) + "\n") ||
        !write_text(a.paths.script, slurm::batch_script(a.paths, so))) {
      store_.finish_failed(lease, "slurm_submit_failed",
                           "cannot write to the work directory " + a.paths.dir.string());
      return;
    }
    std::vector<std::string> argv = {"sbatch",
                                     "--parsable",
                                     "--no-requeue",
                                     "--job-name",
                                     "colonsim-" + std::to_string(lease.id),
                                     "--chdir",
                                     a.paths.dir.string()};
    if (!opts_.partition.empty()) argv.push_back("--partition=" + opts_.partition);
    argv.insert(argv.end(), sbatch_args_.begin(), sbatch_args_.end());
    argv.push_back(a.paths.script.string());
    const auto r = slurm::run_command(argv, kCommandTimeoutS);
    const std::string out = trim_line(r.out);
    const std::string id = out.substr(0, out.find(';'));  // "<id>[;<cluster>]"
    const bool numeric = !id.empty() && std::all_of(id.begin(), id.end(), ::isdigit);
    if (r.exit_code != 0 || !numeric) {
      const std::string why = r.timed_out ? "sbatch timed out" : trim_line(r.err + r.out);
      spdlog::warn("slurm executor: job {}: sbatch failed: {}", lease.id, why);
      if (r.timed_out) {
        store_.release(lease);  // the controller is unreachable: try again later
      } else {
        store_.finish_failed(lease, "slurm_submit_failed", "sbatch: " + why);
      }
      return;
    }
    a.slurm_id = id;
    write_text(a.paths.slurm_id, id + "\n");
    store_.set_executor_ref(lease, id);
    spdlog::info("slurm executor: job {} attempt {} is Slurm job {}", lease.id, lease.attempt, id);
    active_.emplace(lease.id, std::move(a));
  }

  void cancel_earlier_attempts(JobId id) {
    std::error_code ec;
    const fs::path job_dir = work_dir_ / ("job-" + std::to_string(id));
    for (fs::directory_iterator it(job_dir, ec), end; !ec && it != end; it.increment(ec)) {
      std::ifstream in(it->path() / "slurm_job_id");
      std::string sid;
      if (in >> sid && !sid.empty() && std::all_of(sid.begin(), sid.end(), ::isdigit)) {
        slurm::run_command({"scancel", "--quiet", sid}, kCommandTimeoutS);
      }
    }
  }

  void scancel(const std::string& slurm_id) {
    const auto r = slurm::run_command({"scancel", slurm_id}, kCommandTimeoutS);
    if (r.exit_code != 0) {
      spdlog::warn("slurm executor: scancel {}: {}", slurm_id, trim_line(r.err + r.out));
    }
  }

  void cancel_job(JobId id) {
    const auto it = active_.find(id);
    if (it == active_.end()) return;
    scancel(it->second.slurm_id);
    store_.finish_cancelled(it->second.lease);
    spdlog::info("slurm executor: job {} cancelled (Slurm job {})", id, it->second.slurm_id);
    active_.erase(it);
  }

  void release_all() {
    for (auto& [id, a] : active_) {
      scancel(a.slurm_id);
      store_.release(a.lease);
      spdlog::info("slurm executor: job {} released to the queue (Slurm job {} cancelled)", id,
                   a.slurm_id);
    }
    active_.clear();
  }

  /// Finishes jobs whose status file appeared, records progress, heartbeats, and (when
  /// `poll_queue`) asks squeue once about all jobs to find the lost ones.
  void check_jobs(bool poll_queue) {
    if (active_.empty()) return;
    std::optional<std::map<std::int64_t, slurm::QueueEntry>> queue;
    if (poll_queue) queue = poll_squeue();
    const double t = now();
    for (auto it = active_.begin(); it != active_.end();) {
      Active& a = it->second;
      if (const auto st = slurm::read_status(a.paths.status)) {
        finish(a, *st);
        it = active_.erase(it);
        continue;
      }
      if (t - a.last_heartbeat >= opts_.lease_s / 4.0) {
        a.last_heartbeat = t;
        if (!store_.heartbeat(a.lease, opts_.lease_s)) {
          spdlog::warn("slurm executor: job {} lost its lease; cancelling Slurm job {}", it->first,
                       a.slurm_id);
          scancel(a.slurm_id);
          it = active_.erase(it);
          continue;
        }
      }
      if (t - a.last_progress >= opts_.progress_interval_s) {
        if (const auto p = a.tail.poll()) {
          a.last_progress = t;
          store_.record_progress(a.lease, *p, {}, {});
        }
      }
      if (queue) {
        const auto q = queue->find(std::stoll(a.slurm_id));
        const bool alive = q != queue->end() && !slurm::is_terminal_state(q->second.state);
        if (alive) {
          a.missing_since = 0.0;
        } else if (a.missing_since == 0.0) {
          a.missing_since = t;  // gone or ended without a status file (yet: NFS may lag)
        } else if (t - a.missing_since >= lost_grace_s_) {
          const std::string state = q == queue->end() ? "not in squeue" : q->second.state;
          spdlog::warn(
              "slurm executor: job {} (Slurm job {}) ended without a status file ({}); its lease "
              "will expire and the queue retries it up to max_attempts",
              it->first, a.slurm_id, state);
          it = active_.erase(it);
          continue;
        }
      }
      ++it;
    }
  }

  /// Every job in the cluster from one squeue call; nullopt when squeue does not answer.
  std::optional<std::map<std::int64_t, slurm::QueueEntry>> poll_squeue() {
    std::string why;
    if (!squeue_text_) {
      const auto r = slurm::run_command({"squeue", "--json"}, kCommandTimeoutS);
      if (r.exit_code == 0) {
        if (auto q = slurm::parse_squeue_json(r.out, &why)) return q;
      } else {
        why = r.timed_out ? "timed out" : trim_line(r.err + r.out);
      }
    }
    const auto t = slurm::run_command(slurm::squeue_text_command(), kCommandTimeoutS);
    if (t.exit_code != 0) {
      spdlog::warn("slurm executor: squeue failed: {}",
                   t.timed_out ? "timed out" : trim_line(t.err));
      return std::nullopt;
    }
    if (!squeue_text_) {
      spdlog::warn("slurm executor: squeue --json unusable ({}); polling with --format instead",
                   why);
      squeue_text_ = true;
    }
    return slurm::parse_squeue_text(t.out);
  }

  void finish(Active& a, const slurm::FinalStatus& st) {
    if (const auto p = a.tail.poll()) store_.record_progress(a.lease, *p, {}, {});
    std::error_code ec;
    if (fs::exists(a.paths.out / "result.json", ec)) {
      normalize_result(a.paths.out / "result.json");
      const auto o = import_run_outputs(store_, a.lease, a.paths.out, opts_.result_label);
      spdlog::info("slurm executor: job {} finished on {} (exit {}): {}", a.lease.id, st.host,
                   st.exit_code,
                   !o.ok ? "import failed: " + o.reason
                         : (o.run_succeeded ? "succeeded" : "failed: " + o.error_code));
      return;
    }
    const auto f = slurm::read_failure(a.paths, st.exit_code);
    store_.finish_failed(a.lease, f.code, f.message);
    spdlog::info("slurm executor: job {} failed on {} (exit {}, no result.json): {}", a.lease.id,
                 st.host, st.exit_code, f.message);
  }

  /// `colonsim run` (server/src/cli_run.cpp) writes {"spec": …, "result": {summary}}, while
  /// import_run_outputs (run_files.hpp) reads the bare summary: unwrap it, keeping the original.
  static void normalize_result(const fs::path& file) {
    std::ifstream in(file);
    std::stringstream text;
    text << in.rdbuf();
    const auto doc = nlohmann::json::parse(text.str(), nullptr, false);
    if (doc.is_discarded() || !doc.is_object() || doc.contains("final_deformation_mm") ||
        doc.contains("error") || !doc.contains("result") || !doc["result"].is_object()) {
      return;
    }
    std::error_code ec;
    fs::copy_file(file, file.parent_path() / "result.cli.json",
                  fs::copy_options::overwrite_existing, ec);
    write_text(file, doc["result"].dump(2) + "\n");
  }

  Store& store_;
  ExecutorOptions opts_;
  fs::path work_dir_;
  std::string binary_;
  int threads_ = 1;
  int capacity_ = 256;
  double lost_grace_s_ = 15.0;
  double poll_s_ = 2.0;
  std::vector<std::string> run_args_;
  std::vector<std::string> sbatch_args_;
  std::string progress_flag_;
  std::string worker_id_;
  bool squeue_text_ = false;  ///< squeue --json failed once: use the --format fallback

  std::map<JobId, Active> active_;  ///< touched by the loop thread only
  std::atomic<int> running_{0};

  std::mutex m_;
  std::condition_variable cv_;
  std::thread thread_;
  bool woken_ = false;
  bool stopping_ = false;
  double drain_deadline_ = 0.0;
  std::set<JobId> cancels_;
};

}  // namespace

std::unique_ptr<Executor> make_slurm_executor(Store& store, const ExecutorOptions& opts) {
  return std::make_unique<SlurmExecutor>(store, opts);
}

}  // namespace colonsim::jobs
