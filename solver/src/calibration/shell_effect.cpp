// The calibrated material for the colon shell (colonsim/calibration_shell.hpp).
#include "colonsim/calibration_shell.hpp"

namespace colonsim::calibration {

std::vector<Eigen::Vector3d> colon_fibre_directions(const geometry::ColonMesh& colon,
                                                    FibreAxis axis) {
  const TriMesh& m = colon.mesh;
  std::vector<Eigen::Vector3d> out;
  out.reserve(m.tri.size());
  for (std::size_t t = 0; t < m.tri.size(); ++t) {
    const auto& tr = m.tri[t];
    const double s = (colon.node_s[tr[0]] + colon.node_s[tr[1]] + colon.node_s[tr[2]]) / 3.0;
    const Eigen::Vector3d n = geometry::triangle_normal(m, static_cast<int>(t));
    const Eigen::Vector3d tan = colon.centerline.tangent(s);
    const Eigen::Vector3d a = (tan - tan.dot(n) * n).normalized();
    out.push_back(axis == FibreAxis::kAxial ? a : Eigen::Vector3d(n.cross(a).normalized()));
  }
  return out;
}

Result<ShellEffect> shell_effect(const MaterialSpec& material, const geometry::ColonMesh& colon) {
  ShellEffect out;
  if (material.effect.empty() || material.effect == "none") return out;
  auto m = effect_material_from_spec(material);
  if (!m) return m.error();
  out.material = m.value();
  if (m.value().has_fibre())
    out.fibre_direction = colon_fibre_directions(colon, m.value().fibre_axis);
  return out;
}

}  // namespace colonsim::calibration
