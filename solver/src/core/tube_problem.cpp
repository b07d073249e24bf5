#include "core/tube_problem.hpp"

#include <utility>

namespace colonsim::core {

Result<TubeModel> make_tube(double radius_m, double length_m, int n_circ, int n_axial,
                            const ShellParams& params, std::function<double(double)> pressure_pa,
                            TubeEnds ends) {
  TubeModel t;
  t.mesh = make_cylinder_mesh(radius_m, length_m, n_circ, n_axial);
  auto sb = ShellBody::add_to(t.model, t.mesh, params);
  if (!sb) return sb.error();
  t.shell = sb.value();
  const int off = t.shell->first_node();
  if (pressure_pa) {
    std::vector<std::array<int, 3>> tri;
    tri.reserve(t.shell->num_elements());
    for (const auto& e : t.shell->elements()) tri.push_back(e.n);
    t.model.forces.push_back(
        std::make_shared<PressureLoad>(tri, t.model.nodes.size(), std::move(pressure_pa)));
  }
  for (const char* set : {"end0", "end1"}) {
    std::vector<int> ids;
    for (int i : t.mesh.node_sets.at(set)) ids.push_back(i + off);
    if (ends == TubeEnds::kFixed)
      t.model.fixed_nodes.insert(t.model.fixed_nodes.end(), ids.begin(), ids.end());
    else
      t.model.direction_constraints.push_back({set, ids, Vec3::UnitZ()});
  }
  for (int i : t.mesh.node_sets.at("mid")) t.mid.push_back(i + off);
  return t;
}

double mean_radial_displacement(const NodeArrays& nodes, const std::vector<int>& ids,
                                double radius_m) {
  double u = 0.0;
  for (int i : ids) u += nodes.x[i].head<2>().norm() - radius_m;
  return ids.empty() ? 0.0 : u / static_cast<double>(ids.size());
}

}  // namespace colonsim::core
