// colonsim: one binary, subcommands per ../shared/docs/interfaces.md.
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "cli.hpp"
#include "colonsim/version.hpp"

namespace {

void setup_logging(const std::string& level, bool json) {
  auto logger = spdlog::stderr_color_mt("colonsim");
  if (json) {
    logger->set_pattern(R"({"ts":"%Y-%m-%dT%H:%M:%S.%e%z","level":"%l","thread":%t,"msg":"%v"})");
  } else {
    logger->set_pattern("%Y-%m-%d %H:%M:%S.%e %^%l%$ %v");
  }
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(level));
}

}  // namespace

int main(int argc, char** argv) {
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

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? colonsim::cli::kExitOk : colonsim::cli::kExitBadInput;
  }
  setup_logging(log_level, log_json);
  if (!action) {
    // No subcommand is bad input (interfaces.md: status 2 with a one-line reason); a script that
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
