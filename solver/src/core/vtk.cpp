#include "colonsim/vtk.hpp"

#include <algorithm>
#include <cstdint>
#include <sstream>
#include <vector>

namespace colonsim {
namespace {

constexpr double kMm = 1e3;    // m -> mm
constexpr double kKpa = 1e-3;  // Pa -> kPa

/// A VTK XML file with its arrays in one raw appended block (VTK file formats, "Appended data
/// section": each array is a UInt32 byte count followed by its bytes, and `offset` counts from
/// the byte after the '_'). Float32 for coordinates and fields: 7 significant digits, 1e-5 mm
/// on a 100 mm colon; Int32 / UInt8 for the cells.
class AppendedVtu {
 public:
  template <class T>
  void array(std::ostringstream& xml, const char* type, const char* name, int components,
             const std::vector<T>& v) {
    xml << "<DataArray type=\"" << type << "\" Name=\"" << name << "\"";
    if (components > 1) xml << " NumberOfComponents=\"" << components << "\"";
    xml << " format=\"appended\" offset=\"" << data_.size() << "\"/>\n";
    const auto bytes = static_cast<std::uint32_t>(v.size() * sizeof(T));
    put(&bytes, sizeof bytes);
    put(v.data(), bytes);
  }
  /// The whole file: `xml` holds everything up to and including </UnstructuredGrid>.
  [[nodiscard]] std::string finish(const std::ostringstream& xml) const {
    std::string out = xml.str();
    out += "<AppendedData encoding=\"raw\">\n_";
    out += data_;
    out += "\n</AppendedData>\n</VTKFile>\n";
    return out;
  }

 private:
  void put(const void* p, std::size_t n) { data_.append(static_cast<const char*>(p), n); }
  std::string data_;
};

void header(std::ostringstream& o, std::size_t points, std::size_t cells) {
  o << "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" "
       "byte_order=\"LittleEndian\" header_type=\"UInt32\">\n<UnstructuredGrid>\n<Piece "
       "NumberOfPoints=\""
    << points << "\" NumberOfCells=\"" << cells << "\">\n";
}

/// Cells of `nodes_per_cell` nodes (connectivity ids local to the piece), all of `vtk_type`.
void cells(std::ostringstream& o, AppendedVtu& a, const std::vector<std::int32_t>& conn,
           int nodes_per_cell, std::uint8_t vtk_type) {
  const std::size_t nc = conn.size() / static_cast<std::size_t>(nodes_per_cell);
  std::vector<std::int32_t> offsets(nc);
  for (std::size_t c = 0; c < nc; ++c)
    offsets[c] = static_cast<std::int32_t>((c + 1) * static_cast<std::size_t>(nodes_per_cell));
  o << "<Cells>\n";
  a.array(o, "Int32", "connectivity", 1, conn);
  a.array(o, "Int32", "offsets", 1, offsets);
  a.array(o, "UInt8", "types", 1, std::vector<std::uint8_t>(nc, vtk_type));
  o << "</Cells>\n";
}

}  // namespace

std::string vtu_shell_frame(const ShellBody& body, const NodeArrays& nodes) {
  const int first = body.first_node();
  int last = first - 1;
  for (const auto& e : body.elements()) last = std::max({last, e.n[0], e.n[1], e.n[2]});
  const int np = last - first + 1;
  const auto fields = body.element_fields(nodes.x);
  std::ostringstream o;
  AppendedVtu a;
  header(o, static_cast<std::size_t>(np), body.num_elements());
  std::vector<float> x, u;
  for (int i = first; i <= last; ++i)
    for (int k = 0; k < 3; ++k) {
      x.push_back(static_cast<float>(nodes.x[i](k) * kMm));
      u.push_back(static_cast<float>((nodes.x[i](k) - nodes.x0[i](k)) * kMm));
    }
  o << "<Points>\n";
  a.array(o, "Float32", "points_mm", 3, x);
  o << "</Points>\n";
  std::vector<std::int32_t> conn;
  for (const auto& e : body.elements())
    for (int k = 0; k < 3; ++k) conn.push_back(e.n[k] - first);
  cells(o, a, conn, 3, 5);  // VTK_TRIANGLE
  o << "<PointData Vectors=\"displacement_mm\">\n";
  a.array(o, "Float32", "displacement_mm", 3, u);
  o << "</PointData>\n<CellData Scalars=\"max_stretch\">\n";
  auto cell = [&](const char* name, auto get) {
    std::vector<float> v;
    v.reserve(fields.size());
    for (const auto& f : fields) v.push_back(static_cast<float>(get(f)));
    a.array(o, "Float32", name, 1, v);
  };
  using F = ShellBody::ElementField;
  cell("max_stretch", [](const F& f) { return f.max_stretch; });
  cell("min_stretch", [](const F& f) { return f.min_stretch; });
  cell("cauchy_max_kpa", [](const F& f) { return f.cauchy_max_pa * kKpa; });
  cell("cauchy_min_kpa", [](const F& f) { return f.cauchy_min_pa * kKpa; });
  o << "</CellData>\n</Piece>\n</UnstructuredGrid>\n";
  return a.finish(o);
}

std::string vtu_line_frame(const std::vector<double>& x0_m, const std::vector<double>& x_m,
                           const std::vector<int>& segments) {
  const std::size_t np = x_m.size() / 3, nc = segments.size() / 2;
  std::ostringstream o;
  AppendedVtu a;
  header(o, np, nc);
  std::vector<float> x, u;
  for (std::size_t i = 0; i < 3 * np; ++i) {
    x.push_back(static_cast<float>(x_m[i] * kMm));
    u.push_back(static_cast<float>((x_m[i] - (i < x0_m.size() ? x0_m[i] : x_m[i])) * kMm));
  }
  o << "<Points>\n";
  a.array(o, "Float32", "points_mm", 3, x);
  o << "</Points>\n";
  cells(o, a, std::vector<std::int32_t>(segments.begin(), segments.begin() + 2 * nc), 2,
        3);  // VTK_LINE
  o << "<PointData Vectors=\"displacement_mm\">\n";
  a.array(o, "Float32", "displacement_mm", 3, u);
  o << "</PointData>\n</Piece>\n</UnstructuredGrid>\n";
  return a.finish(o);
}

Result<ShellVtkSeries> ShellVtkSeries::create(const std::vector<double>& x0_m,
                                              const std::vector<int>& triangles,
                                              ShellParams params) {
  if (x0_m.size() % 3 != 0 || triangles.size() % 3 != 0)
    return Error{"invalid_model", "VTK series: node or triangle array is not a multiple of 3"};
  TriMesh mesh;
  for (std::size_t i = 0; i < x0_m.size(); i += 3)
    mesh.x.emplace_back(x0_m[i], x0_m[i + 1], x0_m[i + 2]);
  for (std::size_t t = 0; t < triangles.size(); t += 3)
    mesh.tri.push_back({triangles[t], triangles[t + 1], triangles[t + 2]});
  params.bending_scale = 0.0;  // fields are membrane quantities
  Model model;
  auto sb = ShellBody::add_to(model, mesh, params);
  if (!sb) return sb.error();
  ShellVtkSeries s;
  s.nodes_ = std::move(model.nodes);
  s.body_ = sb.value();
  return s;
}

std::string ShellVtkSeries::frame(const std::vector<double>& x_m) const {
  NodeArrays n = nodes_;
  for (std::size_t i = 0; i < n.x.size() && 3 * i + 2 < x_m.size(); ++i)
    n.x[i] = Vec3(x_m[3 * i], x_m[3 * i + 1], x_m[3 * i + 2]);
  return vtu_shell_frame(*body_, n);
}

std::string pvd_collection(const std::vector<std::pair<double, std::string>>& frames) {
  std::ostringstream o;
  o.precision(12);
  o << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" "
       "byte_order=\"LittleEndian\">\n<Collection>\n";
  for (const auto& [t, file] : frames)
    o << "<DataSet timestep=\"" << t << "\" group=\"\" part=\"0\" file=\"" << file << "\"/>\n";
  o << "</Collection>\n</VTKFile>\n";
  return o.str();
}

}  // namespace colonsim
