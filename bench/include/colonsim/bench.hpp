#pragma once
// Benchmarks (`colonsim bench --json`). Keys are fixed by ../shared/docs/interfaces.md.
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace colonsim::bench {

struct BenchOptions {
  bool quick = false;                           ///< smaller problems, for a smoke run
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
};

/// Every registered module, in a fixed order (bench/src/registry.cpp).
const std::vector<BenchModule>& bench_modules();

}  // namespace colonsim::bench
