// `colonsim run --spec JOB.json --out DIR`: one job without the daemon (interfaces.md).
// Writes DIR/result.json, DIR/energies.csv, DIR/deformation.csv (+ DIR/tip.csv, VTK on request).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "cli.hpp"
#include "cli_run_common.hpp"
#include "colonsim/jobs/executor.hpp"
#include "colonsim/jobs/run_files.hpp"
#include "colonsim/jobs/spec.hpp"
#include "colonsim/run.hpp"

namespace colonsim::cli {

namespace {

class CollectingObserver : public RunObserver {
 public:
  CollectingObserver(bool bar, bool keep_frames, std::ofstream* progress)
      : bar_(bar), keep_frames_(keep_frames), progress_(progress) {}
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
    if (!bar_) return;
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
};

}  // namespace

namespace {

void write_vtk(const std::filesystem::path& dir, const MeshInfo& mesh,
               const std::vector<Frame>& frames) {
  // Legacy-free VTK XML: one .vtu per frame (colon triangles + scope lines) and a .pvd series.
  std::filesystem::create_directories(dir / "vtk");
  std::ofstream pvd(dir / "vtk" / "series.pvd");
  pvd << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n";
  const size_t nc = mesh.colon_nodes_m.size() / 3, ns = mesh.scope_nodes_m.size() / 3;
  const size_t nt = mesh.colon_triangles.size() / 3, nl = mesh.scope_segments.size() / 2;
  for (size_t f = 0; f < frames.size(); ++f) {
    const std::string name = "frame_" + std::to_string(f) + ".vtu";
    std::ofstream o(dir / "vtk" / name);
    o << "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\">\n"
      << "<UnstructuredGrid><Piece NumberOfPoints=\"" << nc + ns << "\" NumberOfCells=\"" << nt + nl
      << "\">\n<PointData Vectors=\"displacement\"><DataArray type=\"Float64\" "
         "Name=\"displacement\" NumberOfComponents=\"3\" format=\"ascii\">\n";
    for (size_t i = 0; i < 3 * nc; ++i)
      o << frames[f].colon_nodes_m[i] - mesh.colon_nodes_m[i] << ' ';
    for (size_t i = 0; i < 3 * ns; ++i)
      o << frames[f].scope_nodes_m[i] - mesh.scope_nodes_m[i] << ' ';
    o << "\n</DataArray></PointData>\n<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" "
         "format=\"ascii\">\n";
    for (double v : frames[f].colon_nodes_m) o << v << ' ';
    for (double v : frames[f].scope_nodes_m) o << v << ' ';
    o << "\n</DataArray></Points>\n<Cells><DataArray type=\"Int64\" Name=\"connectivity\" "
         "format=\"ascii\">\n";
    for (int v : mesh.colon_triangles) o << v << ' ';
    for (int v : mesh.scope_segments) o << v + static_cast<int>(nc) << ' ';
    o << "\n</DataArray><DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n";
    for (size_t c = 1; c <= nt; ++c) o << 3 * c << ' ';
    for (size_t c = 1; c <= nl; ++c) o << 3 * nt + 2 * c << ' ';
    o << "\n</DataArray><DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n";
    for (size_t c = 0; c < nt; ++c) o << "5 ";
    for (size_t c = 0; c < nl; ++c) o << "3 ";
    o << "\n</DataArray></Cells>\n</Piece></UnstructuredGrid>\n</VTKFile>\n";
    pvd << "<DataSet timestep=\"" << frames[f].t_s << "\" file=\"" << name << "\"/>\n";
  }
  pvd << "</Collection>\n</VTKFile>\n";
}

}  // namespace

bool write_run_outputs(const std::filesystem::path& dir, const nlohmann::json& spec_json,
                       const Result<RunSummary>& outcome, const std::vector<Sample>& samples) {
  // result.json, energies.csv, deformation.csv: the format the daemon imports (run_files.hpp).
  if (const auto err = jobs::write_run_outputs(dir, outcome, samples); !err.empty()) {
    spdlog::error("{}", err);
    return false;
  }
  std::ofstream sp(dir / "spec.json");
  sp << spec_json.dump(2) << "\n";
  // Series beyond the API's deformation columns (scenario §6).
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

void add_run(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("run", "Run one job without the daemon");
  auto spec_path = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto threads = std::make_shared<int>(1);
  auto progress_path = std::make_shared<std::string>();
  auto fake = std::make_shared<bool>(false);
  cmd->add_option("--spec", *spec_path, "Job spec JSON file")->required();
  cmd->add_option("--progress", *progress_path,
                  "Append progress as JSON lines {fraction, sim_time_s, step, eta_s} to this file");
  cmd->add_flag("--fake-runner", *fake,
                "TESTING AID: a synthetic, clearly-labelled run instead of the solver");
  cmd->add_option("--out", *out, "Output directory")->required();
  cmd->add_option("--threads", *threads, "OpenMP threads (results do not depend on it)")
      ->check(CLI::Range(1, 64));
  cmd->callback([&action, spec_path, out, threads, progress_path, fake] {
    action = [spec_path, out, threads, progress_path, fake]() {
      std::ifstream in(*spec_path);
      if (!in) {
        std::cerr << "cannot read " << *spec_path << "\n";
        return kExitBadInput;
      }
      nlohmann::json body;
      try {
        body = nlohmann::json::parse(in);
      } catch (const std::exception& e) {
        std::cerr << "invalid JSON in " << *spec_path << ": " << e.what() << "\n";
        return kExitBadInput;
      }
      auto parsed = jobs::parse_job_spec(body);
      if (!parsed.ok()) {
        const auto& e = parsed.errors.front();
        std::cerr << "invalid job spec: " << (e.pointer.empty() ? "/" : e.pointer) << ": "
                  << e.message << "\n";
        return kExitBadInput;
      }
      JobSpec spec = parsed.spec;
      spec.threads = *threads;
      std::ofstream progress_file;
      if (!progress_path->empty()) {
        progress_file.open(*progress_path, std::ios::app);
        if (!progress_file) {
          std::cerr << "cannot open progress file " << *progress_path << "\n";
          return kExitBadInput;
        }
      }
      CollectingObserver obs(stderr_is_tty(), spec.output.vtk,
                             progress_file.is_open() ? &progress_file : nullptr);
      auto res = *fake ? jobs::fake_run(spec, obs) : run(spec, obs);
      if (!write_run_outputs(*out, jobs::spec_to_json(spec), res, obs.samples)) {
        spdlog::error("cannot write outputs to {}", *out);
        return kExitFailure;
      }
      if (!res) {
        spdlog::error("run failed: {}: {}", res.error().code, res.error().message);
        return kExitFailure;
      }
      if (spec.output.vtk) write_vtk(*out, obs.mesh, obs.frames);
      const auto& s = res.value();
      spdlog::info(
          "run: final deformation {:.2f} mm, peak insertion force {:.3f} N, {} steps, {:.1f} s",
          s.final_deformation_m * 1e3, s.peak_insertion_force_n, s.steps, s.wall_time_s);
      return kExitOk;
    };
  });
}

}  // namespace colonsim::cli
