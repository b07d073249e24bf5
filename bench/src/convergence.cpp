// Step-convergence benchmark: the coarse-mesh SDC at β = 30° and 45° (the cells of Table I that
// the bent colon makes hardest), each at the time step × 1, 0.75 and 0.5, built and scaled as a
// `colonsim study he2019 --step-convergence` builds its cells (jobs::parse_job_spec,
// jobs::apply_step_factor with jobs::kStepConvergenceFactors). Per cell the spread of the final
// deformation between the step × 1 and × 0.5 is held against jobs::step_convergence_verdict's
// tolerance, max(2 % of |value at × 0.5|, 0.5 mm); convergence_ok is false when a cell misses
// it or a run fails. Six runs of 1 thread each, two at a time (about 40 CPU-s each on the
// coarse mesh at the study's 1.7 s).
#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <ostream>
#include <string>
#include <thread>
#include <vector>

#include "colonsim/bench.hpp"
#include "colonsim/jobs/spec.hpp"
#include "colonsim/jobs/study.hpp"
#include "colonsim/run.hpp"

namespace colonsim::bench {

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kBetasDeg[] = {30.0, 45.0};  ///< deg
constexpr int kWorkers = 2;                   ///< runs at a time

/// s, CPU time of the calling thread. A run of 1 thread computes on the thread that calls
/// run() (OpenMP's team of one is its caller), so this is the run's CPU time even with two
/// runs in parallel.
double thread_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Run {
  double beta_deg = 0.0;     ///< deg
  double step_factor = 1.0;  ///< 1
  JobSpec spec;
  std::string error;  ///< the spec or the step scaling refused
  Result<RunSummary> result = Error{"not_run", ""};
  double cpu_s = 0.0;  ///< s
};

}  // namespace

void run_convergence_bench(const BenchOptions& opt, nlohmann::json& out) {
  const double end_time_s = !std::isnan(opt.end_time_s) ? opt.end_time_s
                            : opt.quick                 ? 0.05
                                                        : JobSpec{}.end_time_s;  // s
  std::vector<Run> runs;
  for (double b : kBetasDeg)
    for (double f : jobs::kStepConvergenceFactors) {
      Run r;
      r.beta_deg = b;
      r.step_factor = f;
      // The study's job body of the cell (colonsim study he2019 --mesh coarse).
      const nlohmann::json body = {{"scope", "SDC"},
                                   {"beta_deg", b},
                                   {"material", "he2019"},
                                   {"mesh", "coarse"},
                                   {"end_time_s", end_time_s}};
      auto parsed = jobs::parse_job_spec(body);
      if (!parsed.ok()) {
        r.error = parsed.errors.front().pointer + ": " + parsed.errors.front().message;
      } else {
        r.spec = parsed.spec;
        r.spec.threads = 1;
        char what[32];
        std::snprintf(what, sizeof what, "step × %g", f);
        if (auto err = jobs::apply_step_factor(r.spec.numerics, f, what)) r.error = *err;
      }
      runs.push_back(std::move(r));
    }
  // Smallest step first: the longest runs do not start last.
  std::vector<std::size_t> order(runs.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return runs[a].step_factor < runs[b].step_factor;
  });
  std::atomic<std::size_t> next{0};
  auto worker = [&]() {
    for (std::size_t k = next++; k < order.size(); k = next++) {
      Run& r = runs[order[k]];
      if (!r.error.empty()) continue;
      RunObserver none;
      const double c0 = thread_cpu_s();
      r.result = run(r.spec, none);
      r.cpu_s = thread_cpu_s() - c0;
      if (opt.log) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "convergence: SDC beta %g step x %g done (%.1f CPU-s)",
                      r.beta_deg, r.step_factor, r.cpu_s);
        opt.log(buf);
      }
    }
  };
  const auto t0 = Clock::now();
  std::vector<std::thread> pool;
  pool.reserve(kWorkers);
  for (int w = 0; w < kWorkers; ++w) pool.emplace_back(worker);
  for (auto& t : pool) t.join();
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();

  nlohmann::json& o = out["convergence_coarse_sdc"];
  o["end_time_s"] = end_time_s;
  o["workers"] = kWorkers;
  o["threads_per_run"] = 1;
  o["step_factor"] = jobs::kStepConvergenceFactors;
  o["relative_tolerance"] = jobs::kStepConvergenceRelTol;
  o["absolute_tolerance_mm"] = jobs::kStepConvergenceAbsTolMm;
  o["cells"] = nlohmann::json::array();
  bool ok = true;
  double cpu_total = 0.0;
  for (double b : kBetasDeg) {
    nlohmann::json cell = {{"scope", "SDC"}, {"beta_deg", b}, {"runs", nlohmann::json::array()}};
    std::vector<std::optional<double>> fin, mx;
    for (const Run& r : runs) {
      if (r.beta_deg != b) continue;
      nlohmann::json j = {{"step_factor", r.step_factor},
                          {"dt_safety", r.spec.numerics.dt_safety},
                          {"mass_scaling_dt_s", r.spec.numerics.mass_scaling_dt_s}};
      if (!r.error.empty()) {
        j["error"] = r.error;
        fin.emplace_back();
        mx.emplace_back();
      } else if (!r.result) {
        j["error"] = r.result.error().code + ": " + r.result.error().message;
        j["cpu_s"] = r.cpu_s;
        fin.emplace_back();
        mx.emplace_back();
      } else {
        const RunSummary& v = r.result.value();
        j["final_deformation_mm"] = v.final_deformation_m * 1e3;
        j["max_deformation_mm"] = v.max_deformation_m * 1e3;
        j["steps"] = v.steps;
        j["cpu_s"] = r.cpu_s;
        j["wall_s"] = v.wall_time_s;
        j["dt_s"] = v.dt_s;
        j["added_mass_kg"] = v.added_mass_kg;
        j["threads_used"] = v.threads_used;
        fin.emplace_back(v.final_deformation_m * 1e3);
        mx.emplace_back(v.max_deformation_m * 1e3);
      }
      cpu_total += r.cpu_s;
      cell["runs"].push_back(j);
    }
    // The verdict is the final deformation's; the run maximum's spread is shown beside it.
    cell["final_deformation_mm"] = jobs::step_convergence_cell(fin);
    cell["max_deformation_mm"] = jobs::step_convergence_cell(mx);
    ok = ok && cell["final_deformation_mm"]["converged"] == true;
    o["cells"].push_back(cell);
  }
  out["convergence_wall_s"] = wall;
  out["convergence_cpu_s"] = cpu_total;
  out["convergence_ok"] = ok;
}

void print_convergence_bench(const nlohmann::json& out, std::ostream& os) {
  if (!out.contains("convergence_coarse_sdc")) return;
  const nlohmann::json& o = out["convergence_coarse_sdc"];
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "Step convergence, coarse SDC, end time %g s, 1 thread per run, %d at a time; "
                "tolerance max(%g %% of |x0.5|, %g mm)\n",
                o["end_time_s"].get<double>(), o["workers"].get<int>(),
                100 * o["relative_tolerance"].get<double>(),
                o["absolute_tolerance_mm"].get<double>());
  os << buf;
  std::snprintf(buf, sizeof buf, "%-5s %-6s | %10s %10s %8s %8s\n", "beta", "step", "final mm",
                "max mm", "steps", "CPU s");
  os << buf;
  auto num = [](const nlohmann::json& v, const char* fmt) {
    char b[32];
    if (v.is_number())
      std::snprintf(b, sizeof b, fmt, v.get<double>());
    else
      std::snprintf(b, sizeof b, "%s", "n/a");
    return std::string(b);
  };
  for (const auto& c : o["cells"]) {
    for (const auto& r : c["runs"]) {
      std::snprintf(buf, sizeof buf, "%3.0f°  x%-5g | %10s %10s %8s %8s%s%s\n",
                    c["beta_deg"].get<double>(), r["step_factor"].get<double>(),
                    num(r.value("final_deformation_mm", nlohmann::json()), "%.3f").c_str(),
                    num(r.value("max_deformation_mm", nlohmann::json()), "%.3f").c_str(),
                    num(r.value("steps", nlohmann::json()), "%.0f").c_str(),
                    num(r.value("cpu_s", nlohmann::json()), "%.1f").c_str(),
                    r.contains("error") ? "  " : "",
                    r.contains("error") ? r["error"].get<std::string>().c_str() : "");
      os << buf;
    }
    for (const char* field : {"final_deformation_mm", "max_deformation_mm"}) {
      const nlohmann::json& v = c[field];
      const std::string verdict = v["converged"].is_null() ? "n/a"
                                  : v["converged"] == true ? "converged"
                                                           : "NOT converged";
      std::snprintf(
          buf, sizeof buf, "      %-20s spread |x1 - x0.5| %s mm, tolerance %s mm: %s%s\n", field,
          num(v["spread_mm"], "%.3f").c_str(), num(v["tolerance_mm"], "%.3f").c_str(),
          verdict.c_str(), std::string(field) == "final_deformation_mm" ? "" : " (not asserted)");
      os << buf;
    }
  }
}

}  // namespace colonsim::bench
