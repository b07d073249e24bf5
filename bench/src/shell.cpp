// Shell benchmark: element-update throughput, 2-thread speedup, memory per element, and the
// "tube under sudden internal pressure" problem of docs/solver.md, "Reference problems".
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <memory>
#include <string>

#include "colonsim/bench.hpp"
#include "colonsim/integrator.hpp"
#include "colonsim/shell.hpp"
#include "core/tube_problem.hpp"

namespace colonsim::bench {

namespace {

constexpr double kPi = 3.14159265358979323846;

/// FNV-1a (64 bit) over the bytes of every double added, in order.
struct Fnv1a {
  std::uint64_t h = 14695981039346656037ULL;
  void add(double d) {
    unsigned char b[sizeof d];
    std::memcpy(b, &d, sizeof d);
    for (unsigned char c : b) {
      h ^= c;
      h *= 1099511628211ULL;
    }
  }
  [[nodiscard]] std::string hex() const {
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
    return buf;
  }
};

struct TubeRun {
  int elements = 0;
  int threads_used = 0;
  /// Hash of every sampled series: after each step t, dt, the mid-ring radial displacement, the
  /// kinetic and internal energy; then the final position and velocity of every node.
  Fnv1a series;
  double dt_s = 0, wall_s = 0, cpu_s = 0, peak_radial_m = 0, peak_time_s = 0, mem_per_elem = 0;
  long long steps = 0;
  bool ok = true, fast = false;
  std::string isa;
  std::string error;
};

/// s, CPU time of this process (all threads): with 1 thread, a rate that other processes on a
/// shared machine disturb much less than the wall time.
double process_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

/// Inner diameter 50 mm, wall 2 mm (mid-surface radius 26 mm), length 200 mm, end rings fixed,
/// MR3 he2019, 500 Pa from t = 0, undamped, no mass scaling. n_circ nodes per ring.
/// fast: the vectorised shell kernels (false: the scalar reference kernels).
TubeRun run_tube(int n_circ, int threads, double t_end, double damping, bool fast = true) {
  const double R = 0.026, L = 0.2;
  const double ring = std::sqrt(3.0) / 2.0 * 2.0 * kPi * R / n_circ;
  int n_ax = static_cast<int>(std::lround(L / ring));
  n_ax += n_ax % 2;  // a ring at mid-length
  TubeRun out;
  auto tube = core::make_tube(
      R, L, n_circ, n_ax, ShellParams{}, [](double) { return 500.0; }, core::TubeEnds::kFixed);
  if (!tube) {
    out.ok = false;
    out.error = tube.error().message;
    return out;
  }
  Model& model = tube.value().model;
  const auto& sb = tube.value().shell;
  const auto& mid = tube.value().mid;
  sb->set_fast_kernels(fast);
  out.fast = sb->fast_kernels();
  out.isa = out.fast ? ShellBody::fast_kernels_isa() : "scalar reference";
  IntegratorSettings s;
  s.threads = threads;
  s.damping_per_s = damping;
  Integrator it(model, s);
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = process_cpu_s();
  auto r = it.initialize();
  out.dt_s = it.dt();
  while (r && it.time() < t_end) {
    r = it.step();
    const double u = core::mean_radial_displacement(model.nodes, mid, R);
    const auto e = it.energies();
    for (double d : {it.time(), it.dt(), u, e.kinetic_total(), e.internal_total()})
      out.series.add(d);
    if (u > out.peak_radial_m) {
      out.peak_radial_m = u;
      out.peak_time_s = it.time();
    }
  }
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.cpu_s = process_cpu_s() - c0;
  if (!r) {
    out.ok = false;
    out.error = r.error().code + ": " + r.error().message;
  }
  for (std::size_t i = 0; i < model.nodes.size(); ++i)
    for (int k = 0; k < 3; ++k) {
      out.series.add(model.nodes.x[i](k));
      out.series.add(model.nodes.v[i](k));
    }
  out.threads_used = it.threads_used();
  out.steps = it.steps();
  out.elements = static_cast<int>(sb->num_elements());
  out.mem_per_elem = sb->memory_bytes_per_element();
  if (damping > 0) out.peak_radial_m = core::mean_radial_displacement(model.nodes, mid, R);
  return out;
}

}  // namespace

void run_shell_bench(const BenchOptions& opt, nlohmann::json& out) {
  auto log = [&](const std::string& s) {
    if (opt.log) opt.log(s);
  };
  std::vector<int> circ = {28, 56, 106};  // ~2 200, ~8 800, ~31 600 triangles
  if (opt.quick) circ = {28};
  nlohmann::json tube = nlohmann::json::array();
  double best_rate = 0, speedup = 0, mem = 0;
  double fast_vs_ref = 0, cpu_rate_min = 0;
  bool fast_identical = true, fast_on = true;
  for (int nc : circ) {
    // The scalar reference path and the fast path in the same process, one after the other (on a
    // shared machine the ratio of their CPU times is what can be compared).
    const TubeRun ref = run_tube(nc, 1, 0.010, 0.0, false);
    const TubeRun a = run_tube(nc, 1, 0.010, 0.0);
    const TubeRun b = run_tube(nc, 2, 0.010, 0.0);
    const double rate1 = a.elements * static_cast<double>(a.steps) / a.wall_s;
    const double rate2 = b.elements * static_cast<double>(b.steps) / b.wall_s / 2.0;
    log("tube " + std::to_string(a.elements) + " elements: " + std::to_string(a.steps) +
        " steps, 1 thread " + std::to_string(a.wall_s) + " s, 2 threads " +
        std::to_string(b.wall_s) + " s");
    nlohmann::json j;
    j["elements"] = a.elements;
    j["ok"] = a.ok && b.ok;
    if (!a.ok) j["error"] = a.error;
    j["dt_s"] = a.dt_s;
    j["steps_to_10ms"] = a.steps;
    j["wall_s_1_thread"] = a.wall_s;
    j["wall_s_2_threads"] = b.wall_s;
    j["element_updates_per_s_per_thread_1"] = rate1;
    j["element_updates_per_s_per_thread_2"] = rate2;
    const double cpu_rate = a.elements * static_cast<double>(a.steps) / a.cpu_s;
    const double ref_rate = ref.elements * static_cast<double>(ref.steps) / ref.cpu_s;
    j["element_updates_per_cpu_s_1_thread"] = cpu_rate;
    j["kernels"] = a.isa;
    j["reference_cpu_s_1_thread"] = ref.cpu_s;
    j["reference_element_updates_per_cpu_s_1_thread"] = ref_rate;
    j["fast_vs_reference"] = cpu_rate / ref_rate;
    // Same steps and every sampled series bit for bit: the fast kernels change no value.
    j["fast_identical_to_reference"] = a.series.h == ref.series.h && a.steps == ref.steps;
    log("tube " + std::to_string(a.elements) + " elements: reference " + std::to_string(ref.cpu_s) +
        " CPU s, fast (" + a.isa + ") " + std::to_string(a.cpu_s) + " CPU s, ratio " +
        std::to_string(cpu_rate / ref_rate));
    fast_vs_ref =
        fast_vs_ref == 0 ? cpu_rate / ref_rate : std::min(fast_vs_ref, cpu_rate / ref_rate);
    cpu_rate_min = cpu_rate_min == 0 ? cpu_rate : std::min(cpu_rate_min, cpu_rate);
    fast_identical = fast_identical && j["fast_identical_to_reference"].get<bool>();
    fast_on = fast_on && a.fast;
    j["cpu_s_1_thread"] = a.cpu_s;
    j["cpu_s_2_threads"] = b.cpu_s;
    j["speedup_2_threads"] = a.wall_s / b.wall_s;
    j["peak_radial_displacement_mm"] = a.peak_radial_m * 1e3;
    j["peak_time_ms"] = a.peak_time_s * 1e3;
    j["period_estimate_ms"] = 2.0 * a.peak_time_s * 1e3;  // step load: peak at half a period
    // Every sampled series (see TubeRun::series), not only the peak and the step count; a
    // 2-thread run that got one OpenMP thread compares nothing and counts as not identical.
    j["series_hash_1_thread"] = a.series.hex();
    j["series_hash_2_threads"] = b.series.hex();
    j["threads_used_2_thread_run"] = b.threads_used;
    j["identical_1_vs_2_threads"] =
        a.series.h == b.series.h && a.steps == b.steps && b.threads_used == 2;
    j["memory_bytes_per_element"] = a.mem_per_elem;
    j["reference"] =
        "docs/solver.md, Reference problems: static 0.505 mm; solid-shell code peak 0.991 mm at "
        "4.5 ms, period ~9 ms";
    tube.push_back(j);
    best_rate = std::max(best_rate, rate1);
    speedup = a.wall_s / b.wall_s;  // largest mesh last
    mem = a.mem_per_elem;
  }
  // Static answer by dynamic relaxation on the coarse mesh (mass damping ~ critical, 9 ms period).
  const TubeRun st = run_tube(28, 1, 0.08, 2.0 * 2.0 * kPi / 9e-3);
  out["tube_sudden_pressure"] = tube;
  out["tube_static_radial_displacement_mm"] = st.peak_radial_m * 1e3;
  out["tube_static_reference_mm"] = 0.505;
  out["shell_element_updates_per_s_per_thread"] = best_rate;
  out["speedup_2_threads"] = speedup;
  out["shell_memory_bytes_per_element"] = mem;
  // Issue 25: fast (vectorised) vs scalar reference kernels, the smallest CPU-time ratio over the
  // meshes, and the smallest element-update rate per CPU second (1 thread) over the meshes.
  out["shell_fast_vs_reference"] = fast_vs_ref;
  out["shell_element_updates_per_cpu_s_per_thread"] = cpu_rate_min;
  out["shell_fast_kernels"] = fast_on ? ShellBody::fast_kernels_isa() : "off";
  out["shell_fast_identical_to_reference"] = fast_identical;
  const char* wait = std::getenv("OMP_WAIT_POLICY");
  out["omp_wait_policy"] = wait != nullptr ? wait : "(default)";
  bool runs_ok = st.ok, identical = true;
  for (const auto& j : tube) {
    runs_ok = runs_ok && j.at("ok").get<bool>();
    identical = identical && j.at("identical_1_vs_2_threads").get<bool>();
  }
  // The targets of issue 3, asserted here (never in tests): `colonsim bench` exits 1 if not ok.
  // Issue 25's targets: fast path >= 3x the reference, >= 25 M element updates per CPU second.
  const bool ratio_ok = fast_vs_ref >= 3.0, cpu_rate_ok = cpu_rate_min >= 25e6;
  out["shell_ok"] = runs_ok && identical && fast_identical && best_rate >= 5e6 && speedup >= 1.6 &&
                    ratio_ok && cpu_rate_ok;
  out["shell_targets"] = {{"element_updates_per_s_per_thread_min", 5e6},
                          {"element_updates_per_s_per_thread_passed", best_rate >= 5e6},
                          {"speedup_2_threads_min", 1.6},
                          {"speedup_2_threads_passed", speedup >= 1.6},
                          {"fast_vs_reference_min", 3.0},
                          {"fast_vs_reference_passed", ratio_ok},
                          {"element_updates_per_cpu_s_per_thread_min", 25e6},
                          {"element_updates_per_cpu_s_per_thread_passed", cpu_rate_ok},
                          {"note", "2 cores shared with other processes: timings may be polluted"}};
}

}  // namespace colonsim::bench
