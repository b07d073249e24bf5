// The ParaView export of a run: the ZIP writer against the format (PKWARE APPNOTE 6.3.x §4.3;
// CRC-32 check value 0xCBF43926 of "123456789", from the CRC catalogue's CRC-32/ISO-HDLC entry),
// and the series' files and their collection.
#include <gtest/gtest.h>

#include <cstdint>
#include <string>

#include "colonsim/jobs/spec.hpp"
#include "colonsim/jobs/vtk_export.hpp"

namespace colonsim::jobs {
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

TEST(VtkExport, ZipStoresEachFileWithItsCrcAndACentralDirectory) {
  const NamedFiles files = {{"a/check.txt", "123456789"}, {"a/empty", ""}, {"b.bin", "\0\1\2"}};
  const std::string z = zip_store(files);
  // End of central directory: the last 22 bytes.
  ASSERT_GE(z.size(), 22u);
  const std::size_t eocd = z.size() - 22;
  ASSERT_EQ(u32(z, eocd), 0x06054b50U);
  EXPECT_EQ(u16(z, eocd + 10), 3);  // entries
  std::size_t cd = u32(z, eocd + 16);
  EXPECT_EQ(cd + u32(z, eocd + 12), eocd);  // the directory ends where the end record starts
  for (const auto& [name, data] : files) {
    ASSERT_EQ(u32(z, cd), 0x02014b50U);
    const std::uint32_t crc = u32(z, cd + 16);
    EXPECT_EQ(u32(z, cd + 20), data.size());
    EXPECT_EQ(u16(z, cd + 10), 0);  // stored
    const std::size_t nlen = u16(z, cd + 28);
    EXPECT_EQ(z.substr(cd + 46, nlen), name);
    const std::size_t local = u32(z, cd + 42);
    ASSERT_EQ(u32(z, local), 0x04034b50U);
    EXPECT_EQ(u32(z, local + 14), crc);
    const std::size_t body = local + 30 + u16(z, local + 26) + u16(z, local + 28);
    EXPECT_EQ(z.substr(body, data.size()), data);
    if (name == "a/check.txt") {
      EXPECT_EQ(crc, 0xCBF43926U);
    }
    if (data.empty()) {
      EXPECT_EQ(crc, 0U);
    }
    cd += 46 + nlen;
  }
}

TEST(VtkExport, SeriesHasAFilePerFrameAndBodyAndCollectionsListingThem) {
  auto parsed = parse_job_spec(
      nlohmann::json::parse(R"({"scope": "UTC", "beta_deg": 30, "material": "he2019"})"));
  ASSERT_TRUE(parsed.ok());
  MeshInfo mesh;
  mesh.colon_nodes_m = {0, 0, 0, 0.01, 0, 0, 0, 0.01, 0, 0.01, 0.01, 0};
  mesh.colon_triangles = {0, 1, 2, 1, 3, 2};
  mesh.scope_nodes_m = {0, 0, -0.01, 0, 0, -0.02};
  mesh.scope_segments = {0, 1};
  std::vector<Frame> frames(3);
  for (int f = 0; f < 3; ++f) {
    frames[f].t_s = 0.1 * f;
    frames[f].colon_nodes_m = mesh.colon_nodes_m;
    frames[f].scope_nodes_m = mesh.scope_nodes_m;
  }
  auto files = vtk_series(parsed.spec, mesh, frames);
  ASSERT_TRUE(files.ok()) << files.error().message;
  ASSERT_EQ(files.value().size(), 8u);  // 3 colon + 3 scope + 2 collections
  EXPECT_EQ(files.value()[0].first, "colon_0000.vtu");
  EXPECT_EQ(files.value()[5].first, "scope_0002.vtu");
  const std::string& pvd = files.value()[6].second;
  EXPECT_EQ(files.value()[6].first, "colon.pvd");
  EXPECT_NE(pvd.find("timestep=\"0.2\" group=\"\" part=\"0\" file=\"colon_0002.vtu\""),
            std::string::npos)
      << pvd;
  EXPECT_NE(files.value()[0].second.find("format=\"appended\""), std::string::npos);
  EXPECT_FALSE(vtk_series(parsed.spec, mesh, {}).ok());  // no frames
}

}  // namespace
}  // namespace colonsim::jobs
