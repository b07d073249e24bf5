#include "colonsim/bench.hpp"

namespace colonsim::bench {

// Each module's benchmark, defined in its own bench/src/<module>.cpp. Add one line per module.

const std::vector<BenchModule>& bench_modules() {
  static const std::vector<BenchModule> kModules = {};
  return kModules;
}

}  // namespace colonsim::bench
