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
#include "colonsim/jobs/spec.hpp"
#include "colonsim/run.hpp"

namespace colonsim::cli {

namespace {

class CollectingObserver : public RunObserver {
 public:
  explicit CollectingObserver(bool bar, bool keep_frames) : bar_(bar), keep_frames_(keep_frames) {}
  void on_mesh(const MeshInfo& m) override { mesh = m; }
  void on_sample(const Sample& s) override { samples.push_back(s); }
  void on_frame(const Frame& f) override {
    if (keep_frames_) frames.push_back(f);
  }
  void on_progress(const Progress& p) override {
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
};

}  // namespace

nlohmann::json summary_json(const RunSummary& s) {
  return {{"final_deformation_mm", s.final_deformation_m * 1e3},
          {"final_lateral_deformation_mm", s.final_lateral_deformation_m * 1e3},
          {"max_deformation_mm", s.max_deformation_m * 1e3},
          {"peak_insertion_force_n", s.peak_insertion_force_n},
          {"peak_contact_force_n", s.peak_contact_force_n},
          {"peak_wall_stretch", s.peak_wall_stretch},
          {"max_kinetic_internal_ratio", s.max_kinetic_internal_ratio},
          {"fraction_time_ratio_below_10pct", s.fraction_time_ratio_below_10pct},
          {"energy_balance_error", s.energy_balance_error},
          {"max_penetration_mm", s.max_penetration_m * 1e3},
          {"added_mass_kg", s.added_mass_kg},
          {"steps", s.steps},
          {"dt_s", s.dt_s},
          {"wall_time_s", s.wall_time_s},
          {"colon_nodes", s.colon_nodes},
          {"colon_triangles", s.colon_triangles},
          {"scope_nodes", s.scope_nodes}};
}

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
                       const RunSummary& s, const std::vector<Sample>& samples) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return false;
  std::ofstream r(dir / "result.json");
  r << nlohmann::json{{"spec", spec_json}, {"result", summary_json(s)}}.dump(2) << "\n";
  std::ofstream e(dir / "energies.csv");
  e << "t_s,colon_kinetic_j,colon_internal_j,scope_kinetic_j,scope_internal_j,contact_j,damping_j,"
       "external_work_j,energy_balance_error\n";
  char buf[512];
  for (const auto& x : samples) {
    std::snprintf(buf, sizeof buf, "%.6g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.6g\n", x.t_s,
                  x.colon_kinetic_j, x.colon_internal_j, x.scope_kinetic_j, x.scope_internal_j,
                  x.contact_j, x.damping_j, x.external_work_j, x.energy_balance_error);
    e << buf;
  }
  std::ofstream d(dir / "deformation.csv");
  d << "t_s,transverse_deformation_mm,lateral_deformation_mm,insertion_force_n,contact_force_n,"
       "peak_wall_stretch,max_penetration_mm,tip_x_mm,tip_y_mm,tip_z_mm\n";
  for (const auto& x : samples) {
    std::snprintf(buf, sizeof buf, "%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n", x.t_s,
                  x.transverse_deformation_m * 1e3, x.lateral_deformation_m * 1e3,
                  x.insertion_force_n, x.contact_force_n, x.peak_wall_stretch,
                  x.max_penetration_m * 1e3, x.tip_position_m[0] * 1e3, x.tip_position_m[1] * 1e3,
                  x.tip_position_m[2] * 1e3);
    d << buf;
  }
  return static_cast<bool>(r) && static_cast<bool>(e) && static_cast<bool>(d);
}

void add_run(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("run", "Run one job without the daemon");
  auto spec_path = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto threads = std::make_shared<int>(1);
  cmd->add_option("--spec", *spec_path, "Job spec JSON file")->required();
  cmd->add_option("--out", *out, "Output directory")->required();
  cmd->add_option("--threads", *threads, "OpenMP threads (results do not depend on it)")
      ->check(CLI::Range(1, 64));
  cmd->callback([&action, spec_path, out, threads] {
    action = [spec_path, out, threads]() {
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
      CollectingObserver obs(stderr_is_tty(), spec.output.vtk);
      auto res = run(spec, obs);
      if (!res) {
        spdlog::error("run failed: {}: {}", res.error().code, res.error().message);
        std::ofstream f(std::filesystem::path(*out) / "error.json");
        if (f)
          f << nlohmann::json{{"code", res.error().code}, {"message", res.error().message}}.dump()
            << "\n";
        return kExitFailure;
      }
      if (!write_run_outputs(*out, jobs::spec_to_json(spec), res.value(), obs.samples)) {
        spdlog::error("cannot write outputs to {}", *out);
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
