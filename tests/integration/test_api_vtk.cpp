// GET /jobs/{id}/vtk against a real daemon (--fake-runner): a ZIP of the ParaView series of the
// job's stored frames (one colon and one scope .vtu per frame, colon.pvd and scope.pvd) in a
// folder job-<id>-vtk/; 404 for an unknown job, 409 for a queued one (no mesh, no frames).
#include <cstdint>
#include <set>

#include "integration/daemon.hpp"

using namespace colonsim::testing;

namespace {

std::uint32_t u32(const std::string& s, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(s.at(at + i));
  return v;
}
std::uint16_t u16(const std::string& s, std::size_t at) {
  return static_cast<std::uint16_t>(static_cast<unsigned char>(s.at(at)) |
                                    (static_cast<unsigned char>(s.at(at + 1)) << 8));
}

/// Entry names and bodies of a stored ZIP, read through its central directory.
std::map<std::string, std::string> unzip(const std::string& z) {
  std::map<std::string, std::string> out;
  const std::size_t eocd = z.size() - 22;
  if (z.size() < 22 || u32(z, eocd) != 0x06054b50U) return out;
  std::size_t cd = u32(z, eocd + 16);
  for (int e = 0; e < u16(z, eocd + 10); ++e) {
    const std::size_t nlen = u16(z, cd + 28), size = u32(z, cd + 20), local = u32(z, cd + 42);
    const std::size_t body = local + 30 + u16(z, local + 26) + u16(z, local + 28);
    out[z.substr(cd + 46, nlen)] = z.substr(body, size);
    cd += 46 + nlen + u16(z, cd + 30) + u16(z, cd + 32);
  }
  return out;
}

TEST(ApiVtk, AFinishedJobDownloadsItsSeriesAsAZip) {
  const fs::path dir = make_temp_dir("vtk");
  Daemon d(dir, {"--fake-runner", "--workers", "1", "--progress-interval-s", "0.05"});
  ASSERT_TRUE(d.start()) << d.log();
  auto [st, j] =
      d.post("/api/v1/jobs",
             R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "end_time_s": 0.3})");
  ASSERT_EQ(st, 202) << j.dump();
  const std::string id = j.value("id", "");
  ASSERT_EQ(d.wait_terminal(id).value("state", ""), "succeeded");
  auto [fs_, frames] = d.get("/api/v1/jobs/" + id + "/frames");
  ASSERT_EQ(fs_, 200);
  const std::size_t n = frames["frame_times_s"].size();
  ASSERT_GT(n, 2u);

  auto r = d.client().Get(("/api/v1/jobs/" + id + "/vtk").c_str());
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/zip");
  EXPECT_NE(r->get_header_value("Content-Disposition").find("job-" + id + "-vtk.zip"),
            std::string::npos);
  const auto files = unzip(r->body);
  const std::string root = "job-" + id + "-vtk/";
  ASSERT_EQ(files.size(), 2 * n + 2);
  ASSERT_TRUE(files.count(root + "colon.pvd"));
  ASSERT_TRUE(files.count(root + "scope.pvd"));
  std::size_t listed = 0;
  for (const auto& [name, body] : files) {
    ASSERT_EQ(name.rfind(root, 0), 0u) << name;
    if (name.find("colon_") != std::string::npos) {
      // The synthetic colon: 4 nodes, 2 triangles, binary appended.
      EXPECT_NE(body.find("NumberOfPoints=\"4\" NumberOfCells=\"2\""), std::string::npos);
      EXPECT_NE(body.find("<AppendedData encoding=\"raw\">"), std::string::npos);
      EXPECT_NE(files.at(root + "colon.pvd").find(name.substr(root.size())), std::string::npos);
      ++listed;
    }
  }
  EXPECT_EQ(listed, n);

  EXPECT_EQ(d.client().Get("/api/v1/jobs/999/vtk")->status, 404);
  // With one worker busy on a long job, a second job waits queued: no mesh, no frames, 409.
  const std::string long_job =
      R"({"scope": "SDC", "beta_deg": 0, "material": "he2019", "end_time_s": 60})";
  const std::string busy = d.post("/api/v1/jobs", long_job).second.value("id", "");
  const std::string queued = d.post("/api/v1/jobs", long_job).second.value("id", "");
  ASSERT_EQ(d.get("/api/v1/jobs/" + queued).second.value("state", ""), "queued");
  auto q = d.client().Get(("/api/v1/jobs/" + queued + "/vtk").c_str());
  EXPECT_EQ(q->status, 409) << q->body;
  for (const auto& c : {queued, busy}) d.post("/api/v1/jobs/" + c + "/cancel", "");
  EXPECT_EQ(d.stop(SIGINT), 0) << d.log();
  fs::remove_all(dir);
}

}  // namespace
