// Table I benchmark: the wall time of the `coarse` he2019 study (3 scopes × β = 0, 30, 45°, two
// runs at a time), the figure issue 4 bounds at 10 minutes on the 2-core machine. The specs are
// the study's: JobSpec defaults are the coarse mesh's numerics (job_spec.hpp).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "colonsim/bench.hpp"
#include "colonsim/run.hpp"
#include "colonsim/scenario.hpp"

namespace colonsim::bench {

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kTargetWallS = 600.0;  ///< s, issue 4: the coarse study in under 10 minutes

struct Cell {
  std::string scope;
  double diameter_m = 0.0;  ///< m
  double beta_deg = 0.0;    ///< deg
  Result<RunSummary> result = Error{"not_run", ""};
};

}  // namespace

void run_table1_bench(const BenchOptions& opt, nlohmann::json& out) {
  const std::pair<const char*, double> scopes[] = {
      {"UTC", 9.2e-3}, {"PDC", 11.1e-3}, {"SDC", 13.3e-3}};
  std::vector<Cell> cells;
  for (double b : {0.0, 30.0, 45.0})
    for (const auto& [name, d] : scopes) cells.push_back({name, d, b, Error{"not_run", ""}});
  // The study's dispatch order (cli_study.cpp): bent colons first, then the thicker scope, then the
  // larger β.
  std::stable_sort(cells.begin(), cells.end(), [](const Cell& a, const Cell& b) {
    if ((a.beta_deg > 0.0) != (b.beta_deg > 0.0)) return a.beta_deg > 0.0;
    return a.diameter_m != b.diameter_m ? a.diameter_m > b.diameter_m : a.beta_deg > b.beta_deg;
  });
  const double end_time_s = opt.quick ? 0.05 : JobSpec{}.end_time_s;  // s
  std::atomic<std::size_t> next{0};
  auto worker = [&]() {
    for (std::size_t i = next++; i < cells.size(); i = next++) {
      JobSpec js;
      js.scope.name = cells[i].scope;
      js.scope.diameter_m = cells[i].diameter_m;
      js.beta_rad = cells[i].beta_deg * std::numbers::pi / 180.0;
      js.mesh.preset = "coarse";
      js.mesh.element_size_m = 8e-3;
      js.motion = scenario::default_motion();
      js.end_time_s = end_time_s;
      RunObserver none;
      cells[i].result = run(js, none);
      if (opt.log)
        opt.log("table1: " + cells[i].scope + " beta " +
                std::to_string(static_cast<int>(cells[i].beta_deg)) + " done");
    }
  };
  const auto t0 = Clock::now();
  std::vector<std::thread> pool;
  pool.reserve(2);
  for (int w = 0; w < 2; ++w) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();

  nlohmann::json& o = out["table1_coarse"];
  o["end_time_s"] = end_time_s;
  o["workers"] = 2;
  bool all_ran = true;
  for (const auto& c : cells) {
    nlohmann::json r = {{"scope", c.scope}, {"beta_deg", c.beta_deg}};
    if (c.result) {
      r["wall_s"] = c.result.value().wall_time_s;
      r["steps"] = c.result.value().steps;
      r["final_deformation_mm"] = c.result.value().final_deformation_m * 1e3;
    } else {
      all_ran = false;
      r["error"] = c.result.error().code + ": " + c.result.error().message;
    }
    o["runs"].push_back(r);
  }
  out["table1_coarse_wall_s"] = wall;
  o["target_wall_s"] = kTargetWallS;
  // The target is asserted on the full study only; --quick is a smoke run.
  if (!opt.quick)
    out["table1_ok"] = all_ran && wall < kTargetWallS;
  else if (!all_ran)
    out["table1_ok"] = false;
}

}  // namespace colonsim::bench
