#pragma once
// Benchmarks (`colonsim bench --json`). Keys are documented in docs/api.md, "Command line".
#include <cmath>
#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace colonsim::bench {

struct BenchOptions {
  bool quick = false;  ///< smaller problems, for a smoke run
  /// s, end time of the convergence module's runs (`--end-time`, for a short check); NaN: the
  /// study's (1.7 s), or 0.05 s with quick
  double end_time_s = std::nan("");
  std::function<void(const std::string&)> log;  ///< progress lines (stderr)
};

/// Machine description recorded beside every figure: CPU model, cores, memory.
nlohmann::json machine_info();

/// Peak resident set size of this process, bytes (from /proc/self/status VmHWM).
long long peak_rss_bytes();

/// One benchmark module: fills its keys into `out`.
struct BenchModule {
  std::string name;
  std::function<void(const BenchOptions&, nlohmann::json& out)> run;
  /// Optional: a readable table of its keys in `out`, printed after the "key: value" lines of
  /// the text output (not with --json)
  std::function<void(const nlohmann::json& out, std::ostream& os)> print;
};

/// Every registered module, in a fixed order (bench/src/registry.cpp).
const std::vector<BenchModule>& bench_modules();

}  // namespace colonsim::bench
