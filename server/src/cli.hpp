#pragma once
// The colonsim command line (docs/api.md, "Command line"). Each subcommand lives in its own
// cli_<name>.cpp and registers itself from main.cpp. Exit codes: 0 ok, 2 bad input, 1 failure
// (3: a result warned under --strict, cli_run_common.hpp).
#include <functional>
#include <memory>

#include <CLI/CLI.hpp>

namespace colonsim::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitBadInput = 2;

/// A subcommand's action, run after parsing; returns the process exit code.
using Action = std::function<int()>;

/// Registers `colonsim verify`. The returned action is set on the subcommand's callback.
void add_verify(CLI::App& app, Action& action);
void add_bench(CLI::App& app, Action& action);
void add_run(CLI::App& app, Action& action);    // cli_run.cpp
void add_study(CLI::App& app, Action& action);  // cli_study.cpp
void add_calibrate(CLI::App& app, Action& action);
void add_serve(CLI::App& app, Action& action);
void add_compare(CLI::App& app, Action& action);  // cli_compare.cpp

/// True when stderr is a terminal (progress bars go there).
bool stderr_is_tty();

}  // namespace colonsim::cli
