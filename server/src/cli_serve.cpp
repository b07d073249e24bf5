// `colonsim serve`: the daemon (REST API, SQLite queue, workers, dashboard).
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <cstdio>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <pthread.h>
#include <sys/file.h>
#include <thread>
#include <unistd.h>

#include <spdlog/async.h>
#include <spdlog/spdlog.h>

#include "api.hpp"
#include "guard.hpp"
#include "cli.hpp"
#include "colonsim/jobs/executor.hpp"
#include "colonsim/jobs/store.hpp"

#if __has_include("colonsim/jobs/slurm_executor.hpp")
#include "colonsim/jobs/slurm_executor.hpp"
#define COLONSIM_HAVE_SLURM_EXECUTOR 1
#endif

namespace colonsim::cli {

namespace {

constexpr const char* kInstalledStaticDir = "/usr/local/share/colonsim/web_static";

struct ServeOptions {
  server::ApiConfig api;
  bool static_dir_is_default = true;  ///< no --static-dir given
  jobs::ExecutorOptions exec;
  std::string db = "colonsim.db";
  std::string token_file;
  std::string port_file;
  double grace_s = 5.0;
  bool fake_runner = false;
  std::vector<std::string> executor_opts;
};

std::string read_token(const std::string& file, std::string& error) {
  std::ifstream in(file);
  if (!in) {
    error = "cannot read --token-file " + file;
    return "";
  }
  std::string tok;
  std::getline(in, tok);
  while (!tok.empty() && (tok.back() == '\r' || tok.back() == ' ' || tok.back() == '\t'))
    tok.pop_back();
  if (tok.size() < 16) error = "the token in " + file + " must have at least 16 characters";
  return tok;
}

/// Replaces the default logger by an asynchronous one on the same sinks (same pattern and level)
/// for the daemon's lifetime: request threads only queue the access-log line, one thread writes
/// it, so no request waits on another's write to stderr. Warnings and errors are flushed at once.
class AsyncLogging {
 public:
  AsyncLogging()
      : sync_(spdlog::default_logger()),
        pool_(std::make_shared<spdlog::details::thread_pool>(kQueueItems, 1)) {
    async_ = std::make_shared<spdlog::async_logger>(sync_->name(), sync_->sinks().begin(),
                                                    sync_->sinks().end(), pool_,
                                                    spdlog::async_overflow_policy::block);
    async_->set_level(sync_->level());
    async_->flush_on(spdlog::level::warn);
    spdlog::set_default_logger(async_);
  }
  AsyncLogging(const AsyncLogging&) = delete;
  AsyncLogging& operator=(const AsyncLogging&) = delete;
  /// Call when no other thread logs any more.
  ~AsyncLogging() {
    spdlog::set_default_logger(sync_);
    async_.reset();
    pool_.reset();  // writes what is queued, then joins the writer thread
  }

 private:
  static constexpr std::size_t kQueueItems = 8192;
  std::shared_ptr<spdlog::logger> sync_;
  std::shared_ptr<spdlog::details::thread_pool> pool_;
  std::shared_ptr<spdlog::async_logger> async_;
};

int serve(ServeOptions o) {
  if (!o.token_file.empty()) {
    std::string err;
    o.api.token = read_token(o.token_file, err);
    if (!err.empty()) {
      spdlog::error("serve: {}", err);
      return kExitBadInput;
    }
  }
  if (!server::guard::is_loopback_host(o.api.host) && o.api.token.empty()) {
    spdlog::error("serve: binding {} (not loopback) needs --token-file", o.api.host);
    return kExitBadInput;
  }
  if (o.exec.name == "local" && !o.executor_opts.empty()) {
    spdlog::error("serve: --executor-opt is for --executor slurm; the local executor takes none");
    return kExitBadInput;
  }
  for (const auto& kv : o.executor_opts) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos) {
      spdlog::error("serve: --executor-opt wants KEY=VALUE, got '{}'", kv);
      return kExitBadInput;
    }
    o.exec.extra[kv.substr(0, eq)] = kv.substr(eq + 1);
  }
  if (o.exec.binary.empty()) {
    std::error_code ec;
    o.exec.binary = std::filesystem::read_symlink("/proc/self/exe", ec).string();
  }

  if (std::error_code ec; std::filesystem::is_directory(o.db, ec)) {
    spdlog::error("serve: --db {} is a directory; give the database file, e.g. {}/colonsim.db",
                  o.db, o.db);
    return kExitBadInput;
  }
  // One daemon per database: the lock dies with the process, so kill -9 never leaves it held.
  // It sits beside the database's real path (symlinks resolved, as SQLite places its -wal and
  // -shm files), so every name of one database file takes the same lock.
  std::error_code canon_ec;
  const auto real_db = std::filesystem::weakly_canonical(o.db, canon_ec);
  const std::string lock_path =
      (canon_ec ? std::filesystem::absolute(o.db) : real_db).string() + ".lock";
  const int lock_fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock_fd < 0) {
    spdlog::error("serve: --db {}: cannot create {}: {}", o.db, lock_path, std::strerror(errno));
    return kExitBadInput;
  }
  if (flock(lock_fd, LOCK_EX | LOCK_NB) != 0) {
    spdlog::error("serve: {} is in use by another colonsim daemon (lock {})", o.db, lock_path);
    return kExitFailure;
  }
  // Checkpoints of running jobs live beside the database's real path, one file per job
  // (docs/deploy.md, "Checkpoints").
  if (o.exec.checkpoint_interval_s > 0.0)
    o.exec.checkpoint_dir =
        (canon_ec ? std::filesystem::absolute(o.db) : real_db).string() + ".checkpoints";
  // The default is the source tree's web_static; an installed binary run by hand (no
  // --static-dir) falls back to deploy/install-systemd.sh's copy.
  const auto has_index = [](const std::string& d) {
    return std::filesystem::exists(std::filesystem::path(d) / "index.html");
  };
  if (o.static_dir_is_default && !has_index(o.api.static_dir) && has_index(kInstalledStaticDir))
    o.api.static_dir = kInstalledStaticDir;
  if (!has_index(o.api.static_dir))
    spdlog::warn("serve: --static-dir {} has no index.html: the dashboard at / answers 404",
                 o.api.static_dir);

  // Signals are taken by one thread with sigwait; block them before any thread starts.
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGINT);
  sigaddset(&sigs, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &sigs, nullptr);
  const AsyncLogging async_logging;  // after the mask: its writer thread never takes a signal

  std::unique_ptr<jobs::Store> store;
  try {
    store = jobs::Store::open(o.db);
    if (const int n = store->recover_orphans("local"); n > 0)
      spdlog::warn("serve: {} jobs left running by a previous daemon were requeued or failed", n);
    store->requeue_expired();
  } catch (const std::exception& e) {
    spdlog::error("serve: {}", e.what());
    return kExitFailure;
  }

  std::unique_ptr<jobs::Executor> executor;
  try {
    if (o.exec.name == "local") {
      jobs::Runner runner;
      if (o.fake_runner) {
        runner = jobs::fake_run;
        o.exec.result_label = jobs::kFakeRunnerLabel;
        spdlog::warn("serve: --fake-runner: jobs produce SYNTHETIC numbers, for testing only");
      }
      executor = jobs::make_local_executor(*store, o.exec, runner);
#ifdef COLONSIM_HAVE_SLURM_EXECUTOR
    } else if (o.exec.name == "slurm") {
      if (o.fake_runner) {  // the batch steps run `colonsim run --fake-runner`
        auto& args = o.exec.extra["run_args"];
        if (args.find("--fake-runner") == std::string::npos) args += " --fake-runner";
      }
      executor = jobs::make_slurm_executor(*store, o.exec);
#endif
    } else {
      spdlog::error("serve: unknown executor '{}'", o.exec.name);
      return kExitBadInput;
    }
  } catch (const std::exception& e) {
    spdlog::error("serve: executor {}: {}", o.exec.name, e.what());
    return kExitBadInput;
  }

  o.api.executor_name = o.exec.name;
  server::ApiServer api(o.api, *store, *executor);
  const int port = api.bind();
  if (port < 0) {
    spdlog::error(
        "serve: cannot bind {}:{}: the port is in use, or the address is not one of "
        "this machine's (choose another with --port)",
        o.api.host, o.api.port);
    return kExitFailure;
  }
  if (!o.port_file.empty()) {
    const std::string tmp = o.port_file + ".tmp";
    {
      std::ofstream pf(tmp);
      pf << port << "\n";
    }
    std::filesystem::rename(tmp, o.port_file);
  }
  executor->start();
  spdlog::info("serve: listening on http://{}:{}/ (db {}, executor {})", o.api.host, port, o.db,
               o.exec.name);

  // On a signal the API keeps answering through the executor's grace period (503 "stopping" to
  // submissions, /health "stopping", reads as usual), then stops listening.
  std::atomic<bool> http_ended{false};
  std::thread signal_thread([&api, &executor, &http_ended, &o, sigs] {
    int sig = 0;
    sigwait(&sigs, &sig);
    if (http_ended) return;  // woken by the main thread below
    spdlog::info("serve: signal {}: stopping; executor grace {} s", sig, o.grace_s);
    api.begin_shutdown();
    executor->stop(o.grace_s);
    api.stop();
  });

  const bool ok = api.run();
  http_ended = true;
  api.stop();
  // Wake the signal thread if the server ended on its own; a signal's stop has then run.
  pthread_kill(signal_thread.native_handle(), SIGTERM);
  signal_thread.join();
  spdlog::info("serve: HTTP stopped; stopping executor (grace {} s)", o.grace_s);
  executor->stop(o.grace_s);
  executor.reset();
  store.reset();
  close(lock_fd);
  spdlog::info("serve: stopped");
  return ok ? kExitOk : kExitFailure;
}

}  // namespace

void add_serve(CLI::App& app, Action& action) {
  auto* cmd =
      app.add_subcommand("serve", "Run the daemon: REST API, job queue, workers, dashboard");
  auto o = std::make_shared<ServeOptions>();
  o->api.static_dir = std::string(COLONSIM_SOURCE_DIR) + "/web_static";
  // --host, --port and --db may repeat and the last one counts, so that a wrapper's defaults
  // (deploy/run.sh) can be overridden by the arguments passed after them.
  cmd->add_option("--host", o->api.host, "Address to bind (non-loopback needs --token-file)")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast)
      ->capture_default_str();
  cmd->add_option("--port", o->api.port, "TCP port; 0 picks a free one (see --port-file)")
      ->check(CLI::Range(0, 65535))
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast)
      ->capture_default_str();
  cmd->add_option("--db", o->db, "SQLite database file")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast)
      ->capture_default_str();
  cmd->add_option("--workers", o->exec.workers, "Jobs run at once")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  cmd->add_option("--threads-per-job", o->exec.threads_per_job,
                  "OpenMP threads per job; 0: cores / workers")
      ->check(CLI::Range(0, 64))  // colonsim run --threads takes 1-64 (Slurm batch steps)
      ->capture_default_str();
  cmd->add_option("--token-file", o->token_file, "File whose first line is the bearer token");
  cmd->add_flag("--metrics-without-token", o->api.metrics_without_token,
                "Serve /metrics and /api/v1/metrics without the --token-file token (scrapers)");
  cmd->add_option("--port-file", o->port_file, "Write the bound port to this file");
  auto* static_opt = cmd->add_option("--static-dir", o->api.static_dir,
                                     "Dashboard files served at / (default: the source tree's, "
                                     "else /usr/local/share/colonsim/web_static)")
                         ->capture_default_str();
  cmd->add_option("--cors-origin", o->api.cors_origin,
                  "Allow this origin (CORS is off without it)");
  cmd->add_option("--allowed-host", o->api.allowed_hosts,
                  "Without --token-file, a Host name besides loopback that requests may name "
                  "(repeatable)");
  cmd->add_option("--head-timeout-s", o->api.head_timeout_s,
                  "A request head (line and headers) must arrive within this, else 408")
      ->check(CLI::Range(0.1, 600.0))
      ->capture_default_str();
  cmd->add_option("--per-address-max", o->api.per_address_max,
                  "Connections per client address whose request head is still arriving")
      ->check(CLI::Range(1, 10000))
      ->capture_default_str();
  cmd->add_option("--http-threads", o->api.http_threads, "HTTP thread pool size")
      ->check(CLI::Range(2, 1024))
      ->capture_default_str();
  cmd->add_option("--keep-alive-max-requests", o->api.keep_alive_max_requests,
                  "Requests per keep-alive connection before the server closes it")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  cmd->add_option("--sse-max", o->api.sse_max, "Open SSE streams at most")
      ->check(CLI::Range(1, 1024))
      ->capture_default_str();
  cmd->add_option("--max-attempts", o->api.max_attempts, "Attempts per job before it fails")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  cmd->add_option("--lease-s", o->exec.lease_s, "Job lease, s (heartbeat every lease/4)")
      ->check(CLI::Range(0.2, 3600.0))
      ->capture_default_str();
  cmd->add_option("--store-retry-s", o->exec.store_retry_s,
                  "A failing progress write is retried this long, then the job fails "
                  "(store_unavailable)")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  cmd->add_option("--progress-interval-s", o->exec.progress_interval_s,
                  "Progress write interval, s")
      ->check(CLI::Range(0.01, 60.0))
      ->capture_default_str();
  cmd->add_option(
         "--checkpoint-interval-s", o->exec.checkpoint_interval_s,
         "Wall time between checkpoints of a running job, s (DB.checkpoints/); a job "
         "requeued after a crash, shutdown or lost lease resumes from its last one; 0 = off")
      ->check(CLI::Range(0.0, 86400.0))
      ->capture_default_str();
  cmd->add_option("--shutdown-grace-s", o->grace_s,
                  "On SIGINT/SIGTERM, time running jobs get to finish before they are requeued")
      ->check(CLI::Range(0.0, 3600.0))
      ->capture_default_str();
  std::vector<std::string> executors = {"local"};
#ifdef COLONSIM_HAVE_SLURM_EXECUTOR
  executors.push_back("slurm");
#endif
  cmd->add_option("--executor", o->exec.name, "Where jobs run")
      ->check(CLI::IsMember(executors))
      ->capture_default_str();
  cmd->add_option("--partition", o->exec.partition, "Slurm partition (executor slurm)");
  cmd->add_option("--work-dir", o->exec.work_dir,
                  "Shared directory for job files (executor slurm)");
  cmd->add_option("--binary", o->exec.binary, "colonsim binary run by out-of-process executors");
  cmd->add_option("--executor-opt", o->executor_opts, "KEY=VALUE passed to the executor");
  cmd->add_flag("--fake-runner", o->fake_runner,
                "TESTING AID: run a synthetic, clearly-labelled job instead of the solver")
      ->group("Testing");
  cmd->callback([&action, o, static_opt] {
    o->static_dir_is_default = static_opt->count() == 0;
    action = [o] { return serve(*o); };
  });
}

}  // namespace colonsim::cli
