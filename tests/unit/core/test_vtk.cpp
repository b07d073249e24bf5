// VTK output: the serializers produce well-formed VTK XML UnstructuredGrid / Collection files
// (raw appended binary arrays, decoded here as the VTK file-format document describes them: a
// UInt32 byte count, then the bytes, at `offset` from the byte after '_') whose arrays have the
// sizes the headers declare and the values of the state in mm and kPa, and `colonsim run`
// writes such a series (colon with per-element fields, scope) when asked.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <unistd.h>

#include "colonsim/material.hpp"
#include "colonsim/vtk.hpp"

namespace colonsim {
namespace {

int count(const std::string& s, const std::string& what) {
  int n = 0;
  for (auto p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

/// Minimal XML reader for the files we write: elements, attributes and text; fails the test on
/// unbalanced or mismatched tags.
struct Xml {
  std::string tag;
  std::map<std::string, std::string> attr;
  std::string text;
  std::vector<Xml> kids;
  std::vector<double> data;  ///< a DataArray's decoded appended values
  [[nodiscard]] const Xml* find(const std::string& t) const {
    if (tag == t) return this;
    for (const auto& k : kids)
      if (const Xml* f = k.find(t)) return f;
    return nullptr;
  }
  void all(const std::string& t, std::vector<const Xml*>& out) const {
    if (tag == t) out.push_back(this);
    for (const auto& k : kids) k.all(t, out);
  }
  [[nodiscard]] std::vector<double> numbers() const {
    if (attr.count("format") && attr.at("format") == "appended") return data;
    std::istringstream in(text);
    std::vector<double> v;
    double d;
    while (in >> d) v.push_back(d);
    return v;
  }
};

bool parse_tags(const std::string& s, Xml& root);

/// Decodes the appended arrays of every DataArray under `e` from `raw` (the bytes after '_').
bool decode_appended(Xml& e, const std::string& raw) {
  if (e.tag == "DataArray" && e.attr.count("format") && e.attr.at("format") == "appended") {
    const std::size_t off = std::stoul(e.attr.at("offset"));
    if (off + 4 > raw.size()) return false;
    std::uint32_t bytes = 0;
    std::memcpy(&bytes, raw.data() + off, 4);
    if (off + 4 + bytes > raw.size()) return false;
    const char* p = raw.data() + off + 4;
    const std::string& type = e.attr.at("type");
    auto take = [&](auto zero) {
      using T = decltype(zero);
      if (bytes % sizeof(T) != 0) return false;
      for (std::size_t i = 0; i < bytes / sizeof(T); ++i) {
        T v;
        std::memcpy(&v, p + i * sizeof(T), sizeof(T));
        e.data.push_back(static_cast<double>(v));
      }
      return true;
    };
    if (type == "Float32") return take(float{});
    if (type == "Int32") return take(std::int32_t{});
    if (type == "UInt8") return take(std::uint8_t{});
    return false;
  }
  for (auto& k : e.kids)
    if (!decode_appended(k, raw)) return false;
  return true;
}

/// The XML part (everything before <AppendedData>) parsed as tags, the appended block decoded.
bool parse_xml(const std::string& s, Xml& root) {
  const auto ad = s.find("<AppendedData encoding=\"raw\">");
  if (ad == std::string::npos) return parse_tags(s, root);
  const auto us = s.find('_', ad);
  const std::string tail = "\n</AppendedData>\n</VTKFile>\n";
  if (us == std::string::npos || s.size() < us + 1 + tail.size() ||
      s.compare(s.size() - tail.size(), tail.size(), tail) != 0)
    return false;
  if (!parse_tags(s.substr(0, ad) + "</VTKFile>\n", root)) return false;
  return decode_appended(root, s.substr(us + 1, s.size() - tail.size() - us - 1));
}

bool parse_tags(const std::string& s, Xml& root) {
  std::vector<Xml*> stack;
  root = Xml{};
  root.tag = "#document";
  stack.push_back(&root);
  std::size_t p = 0;
  while (p < s.size()) {
    const auto lt = s.find('<', p);
    if (lt == std::string::npos) {
      stack.back()->text += s.substr(p);
      break;
    }
    stack.back()->text += s.substr(p, lt - p);
    const auto gt = s.find('>', lt);
    if (gt == std::string::npos) return false;
    std::string body = s.substr(lt + 1, gt - lt - 1);
    p = gt + 1;
    if (body.empty()) return false;
    if (body[0] == '?') continue;  // declaration
    if (body[0] == '/') {
      if (stack.size() < 2 || stack.back()->tag != body.substr(1)) return false;
      stack.pop_back();
      continue;
    }
    const bool self = body.back() == '/';
    if (self) body.pop_back();
    Xml e;
    std::istringstream in(body);
    in >> e.tag;
    std::string rest;
    std::getline(in, rest);
    for (std::size_t q = 0; q < rest.size();) {
      const auto eq = rest.find('=', q);
      if (eq == std::string::npos) break;
      const auto q1 = rest.find('"', eq), q2 = rest.find('"', q1 + 1);
      if (q1 == std::string::npos || q2 == std::string::npos) return false;
      std::string key = rest.substr(q, eq - q);
      key.erase(0, key.find_first_not_of(' '));
      e.attr[key] = rest.substr(q1 + 1, q2 - q1 - 1);
      q = q2 + 1;
    }
    stack.back()->kids.push_back(e);
    if (!self) stack.push_back(&stack.back()->kids.back());
  }
  return stack.size() == 1 && root.kids.size() == 1 && root.kids[0].tag == "VTKFile";
}

/// Checks a .vtu: one Piece; Points, PointData and (when with_cell_data) CellData are present,
/// and every DataArray holds components x (points or cells) numbers.
void check_vtu(const Xml& doc, std::size_t points, std::size_t cells, bool with_cell_data = true) {
  const Xml* f = doc.find("VTKFile");
  ASSERT_NE(f, nullptr);
  EXPECT_EQ(f->attr.at("type"), "UnstructuredGrid");
  const Xml* piece = doc.find("Piece");
  ASSERT_NE(piece, nullptr);
  EXPECT_EQ(std::stoul(piece->attr.at("NumberOfPoints")), points);
  EXPECT_EQ(std::stoul(piece->attr.at("NumberOfCells")), cells);
  for (const char* sec : {"Points", "PointData", "CellData"}) {
    const Xml* s = doc.find(sec);
    if (!with_cell_data && std::string(sec) == "CellData") {
      EXPECT_EQ(s, nullptr);
      continue;
    }
    ASSERT_NE(s, nullptr) << sec;
    const std::size_t n = std::string(sec) == "CellData" ? cells : points;
    for (const auto& a : s->kids) {
      ASSERT_EQ(a.tag, "DataArray");
      const std::size_t nc =
          a.attr.count("NumberOfComponents") ? std::stoul(a.attr.at("NumberOfComponents")) : 1;
      EXPECT_EQ(a.numbers().size(), nc * n) << sec << " " << a.attr.count("Name");
    }
  }
  std::vector<const Xml*> arrays;
  doc.find("Cells")->all("DataArray", arrays);
  ASSERT_EQ(arrays.size(), 3u);
  std::map<std::string, std::vector<double>> c;
  for (const Xml* a : arrays) c[a->attr.at("Name")] = a->numbers();
  ASSERT_EQ(c["offsets"].size(), cells);
  ASSERT_EQ(c["types"].size(), cells);
  ASSERT_EQ(c["connectivity"].size(),
            cells == 0 ? 0u : static_cast<std::size_t>(c["offsets"].back()));
  for (double id : c["connectivity"]) EXPECT_LT(id, static_cast<double>(points));
}

std::map<std::string, std::vector<double>> named_arrays(const Xml& doc, const std::string& sec) {
  std::map<std::string, std::vector<double>> m;
  if (const Xml* s = doc.find(sec))
    for (const auto& a : s->kids) m[a.attr.at("Name")] = a.numbers();
  return m;
}

TEST(Vtk, ShellFrameHasEveryPointCellAndFieldAndPvdListsFrames) {
  Model model;
  model.add_body("other");
  model.add_nodes(0, {Vec3::Zero()}, {1.0});  // the shell does not start at node 0
  TriMesh mesh = make_plate_mesh(0.02, 0.01, 2, 1, PlatePattern::kStructured);
  auto sb = ShellBody::add_to(model, mesh, ShellParams{}).value();
  for (std::size_t i = 1; i < model.nodes.size(); ++i) model.nodes.x[i].x() *= 1.25;
  const std::string v = vtu_shell_frame(*sb, model.nodes);
  EXPECT_NE(v.find("NumberOfPoints=\"6\" NumberOfCells=\"4\""), std::string::npos);
  EXPECT_EQ(count(v, "Name=\""), 9);  // points, connectivity offsets types, 1 point + 4 cell arrays
  Xml doc;
  ASSERT_TRUE(parse_xml(v, doc));
  check_vtu(doc, 6, 4);
  std::vector<const Xml*> arrays;
  doc.find("Cells")->all("DataArray", arrays);
  const auto conn = arrays.at(0)->numbers();
  EXPECT_EQ(*std::min_element(conn.begin(), conn.end()),
            0.0);  // local ids: the shell's first node is 0
  EXPECT_EQ(*std::max_element(conn.begin(), conn.end()), 5.0);
  const auto cells = named_arrays(doc, "CellData");
  for (double s : cells.at("max_stretch")) EXPECT_NEAR(s, 1.25, 1e-6);
  // Points in mm: the stretched plate's far corner at x = 1.25 * 20 mm.
  const auto pts = doc.find("Points")->kids.at(0).numbers();
  EXPECT_NEAR(*std::max_element(pts.begin(), pts.end()), 25.0, 1e-5);
  const std::string p = pvd_collection({{0.0, "f0.vtu"}, {0.5, "f1.vtu"}});
  EXPECT_EQ(count(p, "<DataSet "), 2);
  EXPECT_NE(p.find("timestep=\"0.5\""), std::string::npos);
}

TEST(Vtk, SeriesFromFlatArraysIsWellFormedWithDisplacementStretchAndCauchyStress) {
  TriMesh mesh = make_plate_mesh(0.02, 0.01, 4, 2, PlatePattern::kColumns);
  std::vector<double> x0, x;
  for (const auto& p : mesh.x) {
    x0.insert(x0.end(), {p.x(), p.y(), p.z()});
    x.insert(x.end(), {1.25 * p.x(), p.y(), p.z()});  // lambda1 = 1.25, lambda2 = 1
  }
  std::vector<int> tri;
  for (const auto& t : mesh.tri) tri.insert(tri.end(), t.begin(), t.end());
  ShellParams sp;
  sp.material = mooney_rivlin_set("he2019").value();
  auto series = ShellVtkSeries::create(x0, tri, sp);
  ASSERT_TRUE(series.ok());
  Xml doc;
  ASSERT_TRUE(parse_xml(series.value().frame(x), doc));
  check_vtu(doc, mesh.x.size(), mesh.tri.size());
  const auto pd = named_arrays(doc, "PointData");
  ASSERT_EQ(pd.count("displacement_mm"), 1u);
  for (std::size_t i = 0; i < mesh.x.size(); ++i)  // mm, Float32
    EXPECT_NEAR(pd.at("displacement_mm")[3 * i], 0.25 * mesh.x[i].x() * 1e3, 1e-5);
  const auto cd = named_arrays(doc, "CellData");
  // Incompressible plane stress: sigma_1 at (1.25, 1) (mr3_membrane_cauchy_pa), sigma_3 = 0.
  // In kPa, Float32 (relative 1e-7).
  const double s1 =
      1e-3 * mr3_membrane_cauchy_pa(std::get<MooneyRivlin3>(sp.material), 1.25, 1.0)(0);
  for (std::size_t e = 0; e < mesh.tri.size(); ++e) {
    EXPECT_NEAR(cd.at("max_stretch")[e], 1.25, 1e-6);
    EXPECT_NEAR(cd.at("min_stretch")[e], 1.0, 1e-6);
    EXPECT_NEAR(cd.at("cauchy_max_kpa")[e], s1, 1e-6 * s1);
    EXPECT_NEAR(cd.at("cauchy_min_kpa")[e], 0.0, 1e-6 * s1);
  }
  const std::vector<double> l0 = {0, 0, 0, 1, 0, 0, 2, 0, 0}, l1 = {0, 0, 1, 1, 0, 1, 2, 0, 1};
  Xml line;
  ASSERT_TRUE(parse_xml(vtu_line_frame(l0, l1, {0, 1, 1, 2}), line));
  check_vtu(line, 3, 2, false);
  EXPECT_EQ(named_arrays(line, "PointData").at("displacement_mm")[5], 1000.0);
  Xml pvd;
  ASSERT_TRUE(parse_xml(pvd_collection({{0.0, "a.vtu"}, {0.1, "b.vtu"}}), pvd));
  std::vector<const Xml*> ds;
  pvd.all("DataSet", ds);
  ASSERT_EQ(ds.size(), 2u);
  EXPECT_EQ(ds[1]->attr.at("file"), "b.vtu");
}

TEST(Vtk, ColonsimRunWritesAParaViewSeriesWithFieldsPerElement) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("colonsim_vtk_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    std::ofstream spec(dir / "spec.json");
    spec << R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "mesh": "coarse",
      "end_time_s": 0.004, "release_time_s": 0.002,
      "output": {"sample_interval_s": 0.001, "frame_interval_s": 0.002, "vtk": true}})";
  }
  const std::string cmd = std::string(COLONSIM_BINARY) + " run --spec " +
                          (dir / "spec.json").string() + " --out " + (dir / "out").string() +
                          " > " + (dir / "log.txt").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const fs::path v = dir / "out" / "vtk";
  auto read = [](const fs::path& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  Xml pvd;
  ASSERT_TRUE(parse_xml(read(v / "colon.pvd"), pvd));
  std::vector<const Xml*> ds;
  pvd.all("DataSet", ds);
  ASSERT_GE(ds.size(), 2u);  // t = 0 and at least one later frame
  for (const Xml* d : ds) {
    Xml f;
    ASSERT_TRUE(parse_xml(read(v / d->attr.at("file")), f)) << d->attr.at("file");
    const Xml* piece = f.find("Piece");
    ASSERT_NE(piece, nullptr);
    const auto np = std::stoul(piece->attr.at("NumberOfPoints"));
    const auto nc = std::stoul(piece->attr.at("NumberOfCells"));
    EXPECT_GT(nc, 100u);
    check_vtu(f, np, nc);
    const auto cd = named_arrays(f, "CellData");
    for (const char* name : {"max_stretch", "min_stretch", "cauchy_max_kpa", "cauchy_min_kpa"})
      EXPECT_EQ(cd.count(name), 1u) << name;
    for (double s : cd.at("max_stretch")) EXPECT_GT(s, 0.5);
    EXPECT_EQ(named_arrays(f, "PointData").count("displacement_mm"), 1u);
  }
  Xml scope;
  ASSERT_TRUE(parse_xml(read(v / "scope.pvd"), scope));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace colonsim
