// colonsim: one binary, one subcommand per task (docs/api.md, "Command line").
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <iostream>
#include <string>

#include <unistd.h>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/pattern_formatter.h>
#include <spdlog/spdlog.h>

#include "cli.hpp"
#include "colonsim/version.hpp"
#include "guard.hpp"

namespace {

/// %j: the message as the contents of a JSON string (guard::escape_log), so that no message,
/// whatever a client put in it, can end the "msg" field or the record.
class JsonMessageFlag final : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg& msg, const std::tm&,
              spdlog::memory_buf_t& dest) override {
    const std::string e = colonsim::server::guard::escape_log(
        std::string_view(msg.payload.data(), msg.payload.size()));
    dest.append(e.data(), e.data() + e.size());
  }
  [[nodiscard]] std::unique_ptr<custom_flag_formatter> clone() const override {
    return spdlog::details::make_unique<JsonMessageFlag>();
  }
};

void setup_logging(const std::string& level, bool json) {
  auto logger = spdlog::stderr_color_mt("colonsim");
  if (json) {
    auto f = std::make_unique<spdlog::pattern_formatter>();
    f->add_flag<JsonMessageFlag>('j').set_pattern(
        R"({"ts":"%Y-%m-%dT%H:%M:%S.%e%z","level":"%l","thread":%t,"msg":"%j"})");
    logger->set_formatter(std::move(f));
  } else {
    logger->set_pattern("%Y-%m-%d %H:%M:%S.%e %^%l%$ %v");
  }
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(level));
}

// The subcommand: the first argument that is not a global option (--log-level L, --log-json).
std::string subcommand(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--log-level") {
      ++i;
    } else if (a.rfind("--log-", 0) != 0) {
      return a;
    }
  }
  return {};
}

// OpenMP threads sleep at barriers unless the caller set OMP_WAIT_POLICY: with libgomp's default
// spinning, a 2-thread job on a machine shared with other busy processes ran 17x slower than on
// 1 thread (docs/solver.md, "Integrator"). libgomp reads the variable once, when it is loaded,
// so it is set and the binary re-executed. `bench` keeps the default, which it reports.
void default_to_passive_wait(int argc, char** argv) {
  if (std::getenv("OMP_WAIT_POLICY") != nullptr || subcommand(argc, argv) == "bench") return;
  if (setenv("OMP_WAIT_POLICY", "passive", 1) != 0) return;
  execv("/proc/self/exe", argv);
  // exec failed (no /proc): carry on with libgomp's default.
}

}  // namespace

int main(int argc, char** argv) {
  default_to_passive_wait(argc, argv);
  CLI::App app{"colonsim: colonoscope insertion simulation and tissue calibration"};
  app.set_version_flag("--version", std::string("colonsim ") + colonsim::kVersion + " (" +
                                        colonsim::kGitCommit + ")");
  std::string log_level = "info";
  bool log_json = false;
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, critical, off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "critical", "off"}));
  app.add_flag("--log-json", log_json, "Log JSON lines to stderr");
  app.require_subcommand(0, 1);

  colonsim::cli::Action action;
  colonsim::cli::add_verify(app, action);
  colonsim::cli::add_bench(app, action);
  colonsim::cli::add_run(app, action);
  colonsim::cli::add_study(app, action);
  colonsim::cli::add_calibrate(app, action);
  colonsim::cli::add_serve(app, action);
  colonsim::cli::add_compare(app, action);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? colonsim::cli::kExitOk : colonsim::cli::kExitBadInput;
  }
  setup_logging(log_level, log_json);
  if (!action) {
    // No subcommand is bad input (status 2 with a one-line reason, docs/api.md); a script that
    // forgot it must not read an empty stdout as success.
    std::cerr << "colonsim: a subcommand is required (run, study, calibrate, verify, bench or "
                 "serve)\n\n"
              << app.help();
    return colonsim::cli::kExitBadInput;
  }
  try {
    return action();
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return colonsim::cli::kExitFailure;
  }
}
