#pragma once
// A calibrated material for the colon shell: the effect material of colonsim/material_effects.hpp
// (one effect or a chain) and, for anisotropy, the reference fibre direction of every triangle of
// the colon tube, from its centre line.
#include <optional>
#include <vector>

#include <Eigen/Core>

#include "colonsim/geometry.hpp"
#include "colonsim/job_spec.hpp"
#include "colonsim/material_effects.hpp"
#include "colonsim/result.hpp"

namespace colonsim::calibration {

struct ShellEffect {
  std::optional<EffectMaterial> material;        ///< empty when the spec has no effect
  std::vector<Eigen::Vector3d> fibre_direction;  ///< (n_tri) unit, reference; anisotropy only
};

/// The job material's base model (MaterialSpec::model, base_params; MR3 from c10/c01/c11).
/// Errors: "invalid_model" (unknown model, wrong parameter count).
Result<BaseMaterial> base_material_of(const MaterialSpec& material);
/// The shell's elastic material of the job's material: MR3, Yeoh-3, Ogden-N, Gent; for HGO its
/// neo-Hookean matrix, the fibre being the effect material of shell_effect().
Result<ShellMaterial> shell_material(const MaterialSpec& material);
/// Small-strain Young's modulus of the job's material (Pa), 6 (C10 + C01) for MR3
/// (base_small_strain_modulus_pa); NaN when the material is invalid.
double small_strain_modulus_pa(const MaterialSpec& material);

/// From the job's material. Errors: "invalid_model" (effect_material_from_spec). An HGO material
/// is the anisotropy effect on the MR3 C10 matrix, its fibre at fibre_angle_rad from the colon's
/// axis towards the circumferential direction; the other non-MR3 models take no effect.
Result<ShellEffect> shell_effect(const MaterialSpec& material, const geometry::ColonMesh& colon);

/// Per triangle (n_tri), unit and in the triangle's plane: axial = the centre-line tangent at the
/// mean arc length of its nodes, projected on the plane; circumferential = n x axial.
std::vector<Eigen::Vector3d> colon_fibre_directions(const geometry::ColonMesh& colon,
                                                    FibreAxis axis);

}  // namespace colonsim::calibration
