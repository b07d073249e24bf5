// `colonsim run --spec JOB.json --out DIR`: one job without the daemon (docs/api.md, "Command
// line").
// Writes DIR/result.json, DIR/energies.csv, DIR/deformation.csv (+ DIR/tip.csv, VTK on request).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "cli.hpp"
#include "cli_run_common.hpp"
#include "colonsim/jobs/executor.hpp"
#include "colonsim/jobs/run_files.hpp"
#include "colonsim/jobs/spec.hpp"
#include "colonsim/jobs/vtk_export.hpp"
#include "colonsim/run.hpp"

namespace colonsim::cli {

namespace {

class CollectingObserver : public RunObserver {
 public:
  /// bar: a progress bar redrawn on stderr (a terminal); else, when every_s > 0, a progress line
  /// logged on stderr every every_s of wall time (a log file, a pipe, a batch job's output).
  CollectingObserver(bool bar, bool keep_frames, std::ofstream* progress, double every_s,
                     double end_time_s)
      : bar_(bar),
        keep_frames_(keep_frames),
        progress_(progress),
        every_s_(every_s),
        end_time_s_(end_time_s) {}
  void on_mesh(const MeshInfo& m) override { mesh = m; }
  void on_sample(const Sample& s) override { samples.push_back(s); }
  void on_frame(const Frame& f) override {
    if (keep_frames_) frames.push_back(f);
  }
  void on_progress(const Progress& p) override {
    if (progress_ != nullptr) {
      // JSON lines for the Slurm executor (run_files.hpp), at most one per 0.5 s plus the last.
      const auto now = std::chrono::steady_clock::now();
      if (p.fraction >= 1.0 || now - last_line_ >= std::chrono::milliseconds(500)) {
        *progress_ << jobs::progress_line(p) << "\n" << std::flush;
        last_line_ = now;
      }
    }
    if (!bar_) {
      if (every_s_ <= 0) return;
      const auto now = std::chrono::steady_clock::now();
      if (now - last_plain_ < std::chrono::duration<double>(every_s_) || p.fraction >= 1.0) return;
      last_plain_ = now;
      spdlog::info("run: {:.1f} %, simulated {:.3f} of {:.3f} s, step {}, ETA {:.0f} s",
                   100.0 * p.fraction, p.sim_time_s, end_time_s_, p.step, p.eta_s);
      return;
    }
    const int width = 40;
    const int fill = static_cast<int>(p.fraction * width);
    std::fprintf(stderr, "\r[%s%s] %5.1f%%  t=%.3f s  step %lld  ETA %.0f s ",
                 std::string(static_cast<size_t>(fill), '#').c_str(),
                 std::string(static_cast<size_t>(width - fill), '.').c_str(), 100.0 * p.fraction,
                 p.sim_time_s, p.step, p.eta_s);
    std::fflush(stderr);
    if (p.fraction >= 1.0) std::fprintf(stderr, "\n");
  }
  MeshInfo mesh;
  std::vector<Sample> samples;
  std::vector<Frame> frames;

 private:
  bool bar_, keep_frames_;
  std::ofstream* progress_;
  std::chrono::steady_clock::time_point last_line_{};
  double every_s_, end_time_s_;
  std::chrono::steady_clock::time_point last_plain_ = std::chrono::steady_clock::now();
};

}  // namespace

namespace {

/// DIR/vtk/colon.pvd, scope.pvd, colon_NNNN.vtu, scope_NNNN.vtu (jobs::vtk_series: binary, mm
/// and kPa; the same files as in the daemon's GET /jobs/{id}/vtk).
bool write_vtk(const std::filesystem::path& dir, const JobSpec& spec, const MeshInfo& mesh,
               const std::vector<Frame>& frames) {
  auto files = jobs::vtk_series(spec, mesh, frames);
  if (!files) {
    spdlog::error("vtk: {}", files.error().message);
    return false;
  }
  const auto vdir = dir / "vtk";
  std::filesystem::create_directories(vdir);
  bool ok = true;
  for (const auto& [name, data] : files.value()) {
    std::ofstream f(vdir / name, std::ios::binary);
    f << data;
    ok = ok && static_cast<bool>(f);
  }
  return ok;
}

}  // namespace

bool write_run_outputs(const std::filesystem::path& dir, const nlohmann::json& spec_json,
                       const Result<RunSummary>& outcome, const std::vector<Sample>& samples,
                       const std::string& result_label) {
  // result.json, energies.csv, deformation.csv: the format the daemon imports (run_files.hpp).
  if (const auto err = jobs::write_run_outputs(dir, outcome, samples, result_label); !err.empty()) {
    spdlog::error("{}", err);
    return false;
  }
  std::ofstream sp(dir / "spec.json");
  sp << spec_json.dump(2) << "\n";
  // Series beyond the API's deformation columns (docs/reproduction.md, The scenario, what a run
  // reports).
  std::ofstream x(dir / "series.csv");
  x << "t_s,contact_force_n,peak_wall_stretch,max_penetration_mm,energy_balance_error,tip_x_mm,"
       "tip_y_mm,tip_z_mm\n";
  char buf[512];
  for (const auto& v : samples) {
    std::snprintf(buf, sizeof buf, "%.9g,%.9g,%.9g,%.9g,%.6g,%.9g,%.9g,%.9g\n", v.t_s,
                  v.contact_force_n, v.peak_wall_stretch, v.max_penetration_m * 1e3,
                  v.energy_balance_error, v.tip_position_m[0] * 1e3, v.tip_position_m[1] * 1e3,
                  v.tip_position_m[2] * 1e3);
    x << buf;
  }
  return static_cast<bool>(sp) && static_cast<bool>(x);
}

int log_result_warnings(const nlohmann::json& warnings, const std::string& prefix) {
  if (!warnings.is_array()) return 0;
  int n = 0;
  for (const auto& w : warnings) {
    if (!w.is_object()) continue;
    spdlog::warn("{}: warning {}: {}", prefix, w.value("code", "?"), w.value("message", ""));
    ++n;
  }
  return n;
}

std::string check_output_dir(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return ec.message();
  if (!std::filesystem::is_directory(dir, ec)) return "not a directory";
  const auto probe = dir / ".colonsim-write-test";
  const bool ok = static_cast<bool>(std::ofstream(probe) << "");
  std::filesystem::remove(probe, ec);
  return ok ? "" : "cannot create a file in it";
}

void add_run(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("run", "Run one job without the daemon");
  auto spec_path = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto threads = std::make_shared<int>(1);
  auto progress_path = std::make_shared<std::string>();
  auto fake = std::make_shared<bool>(false);
  auto strict = std::make_shared<bool>(false);
  auto every = std::make_shared<double>(10.0);
  cmd->add_option("--spec", *spec_path,
                  "Job spec JSON file (without \"mesh\": the coarse mesh, as colonsim study)")
      ->required();
  cmd->add_option("--progress-every", *every,
                  "When stderr is not a terminal, log a progress line (fraction, simulated time, "
                  "ETA) every S seconds of wall time; 0: none")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 86400.0));
  cmd->add_option("--progress", *progress_path,
                  "Append progress as JSON lines {fraction, sim_time_s, step, eta_s} to this file");
  cmd->add_flag("--fake-runner", *fake,
                "TESTING AID: a synthetic, clearly-labelled run instead of the solver");
  cmd->add_option("--out", *out, "Output directory")->required();
  cmd->add_flag("--strict", *strict,
                "Exit 3 when the run succeeded but its result warns (no_contact, not_settled, "
                "...; each warning is logged on stderr either way)");
  cmd->add_option("--threads", *threads, "OpenMP threads (results do not depend on it)")
      ->check(CLI::Range(1, 64));
  cmd->callback([&action, spec_path, out, threads, progress_path, fake, strict, every] {
    action = [spec_path, out, threads, progress_path, fake, strict, every]() {
      std::ifstream in(*spec_path);
      if (!in) {
        std::cerr << "cannot read " << *spec_path << "\n";
        return kExitBadInput;
      }
      // Read as the API reads a body (parse_json_body): a key given twice or a NUL byte is bad
      // input here too.
      const std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
      std::string json_error;
      auto body = jobs::parse_json_body(text, json_error);
      if (!body) {
        std::cerr << "invalid JSON in " << *spec_path << ": " << json_error << "\n";
        return kExitBadInput;
      }
      // The mesh of colonsim study when the spec names none (the API's default is `default`;
      // a spec the daemon writes out, e.g. for the Slurm executor, always names its mesh).
      if (body->is_object() && !body->contains("mesh")) (*body)["mesh"] = "coarse";
      auto parsed = jobs::parse_job_spec(*body);
      if (!parsed.ok()) {
        std::cerr << "invalid job spec:";
        const char* sep = " ";
        for (const auto& e : parsed.errors) {
          std::cerr << sep << (e.pointer.empty() ? "\"\"" : e.pointer) << ": " << e.message;
          sep = "; ";
        }
        std::cerr << "\n";
        return kExitBadInput;
      }
      JobSpec spec = parsed.spec;
      spec.threads = *threads;
      if (const auto why = check_output_dir(*out); !why.empty()) {
        std::cerr << "--out " << *out << ": " << why << "\n";
        return kExitBadInput;
      }
      std::ofstream progress_file;
      if (!progress_path->empty()) {
        progress_file.open(*progress_path, std::ios::app);
        if (!progress_file) {
          std::cerr << "cannot open progress file " << *progress_path << "\n";
          return kExitBadInput;
        }
      }
      CollectingObserver obs(stderr_is_tty(), spec.output.vtk,
                             progress_file.is_open() ? &progress_file : nullptr, *every,
                             spec.end_time_s);
      auto res = *fake ? jobs::fake_run(spec, obs) : run(spec, obs);
      if (!write_run_outputs(*out, jobs::spec_to_json(spec), res, obs.samples,
                             *fake ? jobs::kFakeRunnerLabel : "")) {
        spdlog::error("cannot write outputs to {}", *out);
        return kExitFailure;
      }
      if (!res) {
        spdlog::error("run failed: {}: {}", res.error().code, res.error().message);
        return kExitFailure;
      }
      if (spec.output.vtk && !write_vtk(*out, spec, obs.mesh, obs.frames)) {
        spdlog::error("cannot write VTK output to {}/vtk", *out);
        return kExitFailure;
      }
      const auto& s = res.value();
      spdlog::info(
          "run: final deformation {:.2f} mm, peak insertion force {:.3f} N, {} steps, {:.1f} s",
          s.final_deformation_m * 1e3, s.peak_insertion_force_n, s.steps, s.wall_time_s);
      // The result's warnings (result.json "warnings") where the user looks: a 0 mm deformation
      // of a run that never touched the wall must not read as a gentle insertion.
      const int warned = log_result_warnings(jobs::result_warnings(s), "run");
      if (warned > 0)
        spdlog::warn("run: {} warning{} (result.json \"warnings\"){}", warned,
                     warned == 1 ? "" : "s", *strict ? "; --strict: exit 3" : "");
      return warned > 0 && *strict ? kExitWarnings : kExitOk;
    };
  });
}

}  // namespace colonsim::cli
