#include "colonsim/vtk.hpp"

#include <algorithm>
#include <sstream>

namespace colonsim {

std::string vtu_shell_frame(const ShellBody& body, const NodeArrays& nodes) {
  const int first = body.first_node();
  int last = first - 1;
  for (const auto& e : body.elements()) last = std::max({last, e.n[0], e.n[1], e.n[2]});
  const int np = last - first + 1;
  const auto fields = body.element_fields(nodes.x);
  std::ostringstream o;
  o.precision(9);
  o << "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" "
       "byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n<Piece NumberOfPoints=\""
    << np << "\" NumberOfCells=\"" << body.num_elements() << "\">\n";
  o << "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n";
  for (int i = first; i <= last; ++i)
    o << nodes.x[i].x() << ' ' << nodes.x[i].y() << ' ' << nodes.x[i].z() << '\n';
  o << "</DataArray>\n</Points>\n<Cells>\n"
       "<DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">\n";
  for (const auto& e : body.elements())
    o << e.n[0] - first << ' ' << e.n[1] - first << ' ' << e.n[2] - first << '\n';
  o << "</DataArray>\n<DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">\n";
  for (std::size_t e = 0; e < body.num_elements(); ++e) o << 3 * (e + 1) << '\n';
  o << "</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n";
  for (std::size_t e = 0; e < body.num_elements(); ++e) o << "5\n";  // VTK_TRIANGLE
  o << "</DataArray>\n</Cells>\n<PointData Vectors=\"displacement_m\">\n"
       "<DataArray type=\"Float64\" Name=\"displacement_m\" NumberOfComponents=\"3\" "
       "format=\"ascii\">\n";
  for (int i = first; i <= last; ++i) {
    const Vec3 u = nodes.x[i] - nodes.x0[i];
    o << u.x() << ' ' << u.y() << ' ' << u.z() << '\n';
  }
  o << "</DataArray>\n</PointData>\n<CellData Scalars=\"max_stretch\">\n";
  auto cell = [&](const char* name, auto get) {
    o << "<DataArray type=\"Float64\" Name=\"" << name << "\" format=\"ascii\">\n";
    for (const auto& f : fields) o << get(f) << '\n';
    o << "</DataArray>\n";
  };
  using F = ShellBody::ElementField;
  cell("max_stretch", [](const F& f) { return f.max_stretch; });
  cell("min_stretch", [](const F& f) { return f.min_stretch; });
  cell("cauchy_max_pa", [](const F& f) { return f.cauchy_max_pa; });
  cell("cauchy_min_pa", [](const F& f) { return f.cauchy_min_pa; });
  o << "</CellData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n";
  return o.str();
}

std::string vtu_line_frame(const std::vector<double>& x0_m, const std::vector<double>& x_m,
                           const std::vector<int>& segments) {
  const std::size_t np = x_m.size() / 3, nc = segments.size() / 2;
  std::ostringstream o;
  o.precision(9);
  o << "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" "
       "byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n<Piece NumberOfPoints=\""
    << np << "\" NumberOfCells=\"" << nc << "\">\n";
  o << "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n";
  for (std::size_t i = 0; i < np; ++i)
    o << x_m[3 * i] << ' ' << x_m[3 * i + 1] << ' ' << x_m[3 * i + 2] << '\n';
  o << "</DataArray>\n</Points>\n<Cells>\n"
       "<DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">\n";
  for (std::size_t c = 0; c < nc; ++c) o << segments[2 * c] << ' ' << segments[2 * c + 1] << '\n';
  o << "</DataArray>\n<DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">\n";
  for (std::size_t c = 0; c < nc; ++c) o << 2 * (c + 1) << '\n';
  o << "</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n";
  for (std::size_t c = 0; c < nc; ++c) o << "3\n";  // VTK_LINE
  o << "</DataArray>\n</Cells>\n<PointData Vectors=\"displacement_m\">\n"
       "<DataArray type=\"Float64\" Name=\"displacement_m\" NumberOfComponents=\"3\" "
       "format=\"ascii\">\n";
  for (std::size_t i = 0; i < np; ++i) {
    const double* a = &x_m[3 * i];
    const double* b = 3 * i + 2 < x0_m.size() ? &x0_m[3 * i] : a;
    o << a[0] - b[0] << ' ' << a[1] - b[1] << ' ' << a[2] - b[2] << '\n';
  }
  o << "</DataArray>\n</PointData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n";
  return o.str();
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
