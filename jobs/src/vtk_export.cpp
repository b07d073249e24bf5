#include "colonsim/jobs/vtk_export.hpp"

#include <array>
#include <cstdint>
#include <cstdio>

#include "colonsim/jobs/calibration_jobs.hpp"
#include "colonsim/jobs/spec.hpp"
#include "colonsim/jobs/store.hpp"
#include "colonsim/calibration_shell.hpp"
#include "colonsim/material.hpp"
#include "colonsim/vtk.hpp"

namespace colonsim::jobs {

Result<NamedFiles> vtk_series(const JobSpec& spec, const MeshInfo& mesh,
                              const std::vector<Frame>& frames) {
  if (frames.empty()) return Error{"no_frames", "the run stored no frames"};
  ShellParams sp;
  if (auto base = calibration::shell_material(spec.material)) sp.material = base.value();
  sp.density_kg_m3 = spec.material.density_kg_m3;
  sp.thickness_m = spec.colon.wall_thickness_m;
  sp.body_name = "colon";
  auto colon = ShellVtkSeries::create(mesh.colon_nodes_m, mesh.colon_triangles, sp);
  if (!colon) return colon.error();
  NamedFiles out;
  std::vector<std::pair<double, std::string>> cs, ss;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    std::array<char, 24> num{};
    std::snprintf(num.data(), num.size(), "%04zu", f);
    const std::string cname = std::string("colon_") + num.data() + ".vtu";
    out.emplace_back(cname, colon.value().frame(frames[f].colon_nodes_m));
    cs.emplace_back(frames[f].t_s, cname);
    if (!mesh.scope_segments.empty()) {
      const std::string sname = std::string("scope_") + num.data() + ".vtu";
      out.emplace_back(
          sname, vtu_line_frame(mesh.scope_nodes_m, frames[f].scope_nodes_m, mesh.scope_segments));
      ss.emplace_back(frames[f].t_s, sname);
    }
  }
  out.emplace_back("colon.pvd", pvd_collection(cs));
  if (!ss.empty()) out.emplace_back("scope.pvd", pvd_collection(ss));
  return out;
}

namespace {

/// CRC-32 (ISO-HDLC, reflected polynomial 0xEDB88320), as ZIP uses it.
std::uint32_t crc32(const std::string& s) {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1U) != 0 ? 0xEDB88320U ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xFFFFFFFFU;
  for (unsigned char b : s) c = table[(c ^ b) & 0xFFU] ^ (c >> 8);
  return c ^ 0xFFFFFFFFU;
}

void le(std::string& o, std::uint64_t v, int bytes) {
  for (int i = 0; i < bytes; ++i) o.push_back(static_cast<char>((v >> (8 * i)) & 0xFFU));
}

}  // namespace

std::string zip_store(const NamedFiles& files) {
  std::string out, central;
  constexpr std::uint16_t kVersion = 20;    // 2.0: stored entries, directories
  constexpr std::uint16_t kDosDate = 0x21;  // 1980-01-01: fixed, so an archive is reproducible
  for (const auto& [name, data] : files) {
    const std::uint32_t crc = crc32(data);
    const auto offset = out.size();
    // Local file header (§4.3.7).
    le(out, 0x04034b50U, 4);
    le(out, kVersion, 2);
    le(out, 0x0800, 2);  // flags: UTF-8 names
    le(out, 0, 2);       // method: stored
    le(out, 0, 2);       // time
    le(out, kDosDate, 2);
    le(out, crc, 4);
    le(out, data.size(), 4);
    le(out, data.size(), 4);
    le(out, name.size(), 2);
    le(out, 0, 2);
    out += name;
    out += data;
    // Central directory header (§4.3.12).
    le(central, 0x02014b50U, 4);
    le(central, kVersion, 2);
    le(central, kVersion, 2);
    le(central, 0x0800, 2);
    le(central, 0, 2);
    le(central, 0, 2);
    le(central, kDosDate, 2);
    le(central, crc, 4);
    le(central, data.size(), 4);
    le(central, data.size(), 4);
    le(central, name.size(), 2);
    le(central, 0, 2);  // extra
    le(central, 0, 2);  // comment
    le(central, 0, 2);  // disk
    le(central, 0, 2);  // internal attributes
    le(central, 0, 4);  // external attributes
    le(central, offset, 4);
    central += name;
  }
  const auto cd_offset = out.size();
  out += central;
  // End of central directory (§4.3.16).
  le(out, 0x06054b50U, 4);
  le(out, 0, 2);
  le(out, 0, 2);
  le(out, files.size(), 2);
  le(out, files.size(), 2);
  le(out, central.size(), 4);
  le(out, cd_offset, 4);
  le(out, 0, 2);
  return out;
}

Result<std::string> job_vtk_zip(Store& store, std::int64_t id) {
  const auto rec = store.get(id);
  if (!rec) return Error{"not_found", "no such job"};
  const auto parsed = parse_job_spec(rec->spec, make_calibration_resolver(store));
  if (!parsed.ok()) return Error{"invalid_spec", "the stored spec no longer parses"};
  const auto mj = store.mesh(id);
  if (!mj) return Error{"no_mesh", "no mesh stored yet"};
  constexpr double kM = 1e-3;  // mm -> m
  MeshInfo mesh;
  auto metres = [](const nlohmann::json& a) {
    std::vector<double> v;
    v.reserve(a.size());
    for (const auto& x : a) v.push_back(x.get<double>() * kM);
    return v;
  };
  mesh.colon_nodes_m = metres(mj->at("colon").at("nodes_mm"));
  mesh.colon_triangles = mj->at("colon").at("triangles").get<std::vector<int>>();
  mesh.scope_nodes_m = metres(mj->at("scope").at("nodes_mm"));
  mesh.scope_segments = mj->at("scope").at("segments").get<std::vector<int>>();
  std::vector<Frame> frames;
  for (double t : store.frame_times(id)) {
    const auto f = store.frame_nearest(id, t);
    if (!f) continue;
    Frame fr;
    fr.t_s = f->t_s;
    for (float x : f->colon_nodes_mm) fr.colon_nodes_m.push_back(static_cast<double>(x) * kM);
    for (float x : f->scope_nodes_mm) fr.scope_nodes_m.push_back(static_cast<double>(x) * kM);
    frames.push_back(std::move(fr));
  }
  auto files = vtk_series(parsed.spec, mesh, frames);
  if (!files) return files.error();
  // In a folder of its own, so that unzipping does not scatter files.
  const std::string dir = "job-" + std::to_string(id) + "-vtk/";
  for (auto& f : files.value()) f.first.insert(0, dir);
  return zip_store(files.value());
}

}  // namespace colonsim::jobs
