#include "colonsim/bench.hpp"

namespace colonsim::bench {

// Each module's benchmark, defined in its own bench/src/<module>.cpp. Add one line per module.
void run_shell_bench(const BenchOptions& opt, nlohmann::json& out);
void run_insertion_bench(const BenchOptions& opt, nlohmann::json& out);
void run_table1_bench(const BenchOptions& opt, nlohmann::json& out);
void run_convergence_bench(const BenchOptions& opt, nlohmann::json& out);
void print_convergence_bench(const nlohmann::json& out, std::ostream& os);

const std::vector<BenchModule>& bench_modules() {
  static const std::vector<BenchModule> kModules = {
      {"shell", run_shell_bench, {}},
      {"insertion", run_insertion_bench, {}},
      {"table1", run_table1_bench, {}},
      {"convergence", run_convergence_bench, print_convergence_bench},
  };
  return kModules;
}

}  // namespace colonsim::bench
