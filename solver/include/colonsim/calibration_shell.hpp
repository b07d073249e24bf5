#pragma once
// A calibrated material for the colon shell (issue 7): the effect material of
// colonsim/material_effects.hpp and, for anisotropy, the reference fibre direction of every
// triangle of the colon tube, from its centre line.
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "colonsim/geometry.hpp"
#include "colonsim/job_spec.hpp"
#include "colonsim/material_effects.hpp"
#include "colonsim/result.hpp"

namespace colonsim::calibration {

struct ShellEffect {
  std::optional<EffectMaterial> material;        ///< empty when the spec's effect is "none"
  std::vector<Eigen::Vector3d> fibre_direction;  ///< (n_tri) unit, reference; anisotropy only
};

/// From the job's material. Errors: "invalid_model" (effect_material_from_spec).
Result<ShellEffect> shell_effect(const MaterialSpec& material, const geometry::ColonMesh& colon);

/// Per triangle (n_tri), unit and in the triangle's plane: axial = the centre-line tangent at the
/// mean arc length of its nodes, projected on the plane; circumferential = n x axial.
std::vector<Eigen::Vector3d> colon_fibre_directions(const geometry::ColonMesh& colon,
                                                    FibreAxis axis);

}  // namespace colonsim::calibration
