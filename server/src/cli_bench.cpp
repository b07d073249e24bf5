// `colonsim bench [--json]`: performance benchmarks (bench/), with machine and commit.
#include <cmath>
#include <cstdio>
#include <iostream>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "cli.hpp"
#include "colonsim/bench.hpp"
#include "colonsim/version.hpp"

namespace colonsim::cli {

void add_bench(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("bench", "Run the performance benchmarks");
  auto json = std::make_shared<bool>(false);
  auto quick = std::make_shared<bool>(false);
  auto only = std::make_shared<std::string>();
  auto end_time = std::make_shared<double>(std::nan(""));  // NaN: not given
  cmd->add_flag("--json", *json, "Print JSON on stdout");
  cmd->add_flag("--quick", *quick, "Smaller problems (a smoke run, not for reporting)");
  std::string names;
  for (const auto& m : bench::bench_modules()) names += (names.empty() ? "" : ", ") + m.name;
  cmd->add_option("--module", *only, "Run one module only: " + names);
  cmd->add_option("--end-time", *end_time,
                  "End time (s) of the convergence module's runs, for a short check (default: "
                  "the study's 1.7 s; 0.05 s with --quick)")
      ->check(CLI::Range(1e-3, 100.0));
  cmd->callback([&action, json, quick, only, end_time] {
    action = [json, quick, only, end_time]() {
      bool known = only->empty();
      for (const auto& m : bench::bench_modules()) known = known || m.name == *only;
      if (!known) {
        std::string names;
        for (const auto& m : bench::bench_modules()) names += (names.empty() ? "" : ", ") + m.name;
        std::fprintf(stderr, "--module %s: unknown module; use one of %s\n", only->c_str(),
                     names.c_str());
        return kExitBadInput;
      }
      nlohmann::json out;
      out["machine"] = bench::machine_info();
      out["commit"] = kGitCommit;
      out["version"] = kVersion;
      bench::BenchOptions opt;
      opt.quick = *quick;
      opt.end_time_s = *end_time;
      opt.log = [](const std::string& s) { spdlog::info("bench: {}", s); };
      for (const auto& m : bench::bench_modules()) {
        if (!only->empty() && m.name != *only) continue;
        spdlog::info("bench: {}", m.name);
        m.run(opt, out);
      }
      out["peak_rss_bytes"] = bench::peak_rss_bytes();
      // A module asserts its targets in "<module>_ok"; any false one fails the run.
      bool ok = true;
      for (const auto& [key, value] : out.items())
        if (key.size() > 3 && key.ends_with("_ok") && value.is_boolean())
          ok = ok && value.get<bool>();
      out["ok"] = ok;
      if (*json) {
        std::cout << out.dump(2) << "\n";
      } else {
        // Text: one "key: value" line per top-level figure; nested objects as compact JSON.
        for (const auto& [key, value] : out.items())
          std::cout << key << ": " << (value.is_string() ? value.get<std::string>() : value.dump())
                    << "\n";
        // Then the modules' own tables.
        for (const auto& m : bench::bench_modules())
          if (m.print && (only->empty() || m.name == *only)) m.print(out, std::cout);
      }
      if (!ok) spdlog::warn("bench: a target was not met (see the *_ok keys)");
      return ok ? kExitOk : kExitFailure;
    };
  });
}

}  // namespace colonsim::cli
