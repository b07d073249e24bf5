// The calibrated material, one effect or a chain, for the colon shell
// (colonsim/calibration_shell.hpp).
#include "colonsim/calibration_shell.hpp"

#include <cmath>
#include <limits>

#include "calibration/internal.hpp"
#include "colonsim/calibration.hpp"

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

Result<BaseMaterial> base_material_of(const MaterialSpec& material) {
  if (material.model == "mooney-rivlin-3")
    return BaseMaterial{MooneyRivlin3{material.c10_pa, material.c01_pa, material.c11_pa}};
  if (!is_base_model(material.model))
    return Error{"invalid_model", "unknown material model '" + material.model + "'"};
  if (material.base_params.size() != base_parameters(material.model).size())
    return Error{"invalid_model", "material model " + material.model + " takes " +
                                      std::to_string(base_parameters(material.model).size()) +
                                      " constants"};
  Model m;
  m.base_model = material.model;
  m.base_params = material.base_params;
  return base_material(m);
}

Result<ShellMaterial> shell_material(const MaterialSpec& material) {
  auto b = base_material_of(material);
  if (!b) return b.error();
  return std::visit(
      [](const auto& m) -> ShellMaterial {
        using T = std::decay_t<decltype(m)>;
        if constexpr (std::is_same_v<T, HolzapfelGasserOgden>)
          return MooneyRivlin3{m.c10_pa, 0.0, 0.0};
        else
          return m;
      },
      b.value());
}

double small_strain_modulus_pa(const MaterialSpec& material) {
  auto b = base_material_of(material);
  return b ? base_small_strain_modulus_pa(b.value()) : std::numeric_limits<double>::quiet_NaN();
}

Result<ShellEffect> shell_effect(const MaterialSpec& material, const geometry::ColonMesh& colon) {
  ShellEffect out;
  const bool no_effect = material.effects.empty();
  if (material.model == "hgo") {
    if (!no_effect)
      return Error{"invalid_model", "material model hgo takes no effect in the shell"};
    auto b = base_material_of(material);
    if (!b) return b.error();
    const auto& h = std::get<HolzapfelGasserOgden>(b.value());
    EffectMaterial e;
    e.base = MooneyRivlin3{h.c10_pa, 0.0, 0.0};
    e.effects = {MaterialEffect::kAnisotropy};
    e.k1_pa = h.k1_pa;
    e.k2 = h.k2;
    e.fibre_axis = FibreAxis::kAxial;
    out.material = e;
    const auto ax = colon_fibre_directions(colon, FibreAxis::kAxial);
    const auto ci = colon_fibre_directions(colon, FibreAxis::kCircumferential);
    const double c = std::cos(h.fibre_angle_rad), s = std::sin(h.fibre_angle_rad);
    for (std::size_t t = 0; t < ax.size(); ++t)
      out.fibre_direction.push_back(c * ax[t] + s * ci[t]);
    return out;
  }
  if (no_effect) return out;
  if (material.model != "mooney-rivlin-3")
    return Error{"invalid_model",
                 "material effects run in the shell on a mooney-rivlin-3 base only (the effect "
                 "material adds its terms to the MR3 membrane), not on " +
                     material.model};
  auto m = effect_material_from_spec(material);
  if (!m) return m.error();
  if (m.value().effects.empty()) return out;  // MR3 only: the plain membrane
  out.material = m.value();
  if (m.value().has_fibre())
    out.fibre_direction = colon_fibre_directions(colon, m.value().fibre_axis);
  return out;
}

}  // namespace colonsim::calibration
