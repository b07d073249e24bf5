#pragma once
// The job definition in SI units. Built once at the boundary (jobs/spec.cpp) from the API's
// JSON (engineering units); the solver never sees JSON. Defaults follow docs/reproduction.md
// ("The scenario"); every [ours] choice there is a field here.
#include <string>
#include <vector>

namespace colonsim {

/// Linear elastic colonoscope (docs/reproduction.md, The scenario, colonoscope).
struct ScopeSpec {
  std::string name = "SDC";         ///< preset name or "custom"
  double diameter_m = 13.3e-3;      ///< m; UTC 9.2e-3, PDC 11.1e-3, SDC 13.3e-3
  double length_m = 0.5;            ///< m
  double youngs_modulus_pa = 16e6;  ///< Pa
  double poisson_ratio = 0.3;       ///< 1
  double density_kg_m3 = 2944.0;    ///< kg/m^3
};

/// Colon wall material (docs/reproduction.md, The scenario, tissue). Three-parameter Mooney–Rivlin,
/// incompressible.
struct MaterialSpec {
  std::string name = "he2019";  ///< "he2019", "he2019-initial", "custom", "calibration:<id>"
  std::string model = "mooney-rivlin-3";
  double c10_pa = 652.01;         ///< Pa
  double c01_pa = 42.8e3;         ///< Pa
  double c11_pa = 219.1e3;        ///< Pa
  double density_kg_m3 = 1040.0;  ///< kg/m^3
  /// Constants of a base model other than MR3 ("yeoh-3", "ogden-1".."ogden-3", "gent", "hgo"),
  /// SI, in the order of calibration::base_parameters(model) (docs/api.md "material"); empty
  /// for "mooney-rivlin-3", whose constants are c10/c01/c11 (0 for the other models).
  std::vector<double> base_params;
  // Effects from a calibration (docs/calibration.md §7, colonsim/calibration.hpp): the chain in
  // the calibration's order (its report's `selected_effects`); empty = MR3 only. Each of
  // "viscoelastic", "strain_stiffening", "mullins", "anisotropy" at most once, strain_stiffening
  // and anisotropy never both (they share k1_pa, k2). The shell composes them as the calibration
  // does, whatever the list order: elastic (MR3 + stiffening or fibre), then mullins, then
  // viscoelastic (colonsim/material_effects.hpp). The API's single "effect" is a one-element list.
  std::vector<std::string> effects;
  std::vector<double> prony_g;       ///< 1, QLV relaxation fractions (viscoelastic)
  std::vector<double> prony_tau_s;   ///< s, QLV relaxation times (viscoelastic)
  double k1_pa = 0.0;                ///< Pa, k1/(2k2)[exp(k2 x^2)-1], x = I1-3 or I4-1
  double k2 = 0.0;                   ///< 1
  double jm = 0.0;                   ///< 1, Gent limit of I1-3 (strain_stiffening); 0 = exponential
  std::string fibre_axis = "axial";  ///< anisotropy fibre: "axial" or "circumferential"
  double mullins_r = 0.0;            ///< 1, Ogden-Roxburgh r
  double mullins_m_pa = 0.0;         ///< Pa, Ogden-Roxburgh m
};

/// The effects as one name: "none" when empty, else joined by '+' in list order
/// ("viscoelastic+strain_stiffening"), as a calibration report's material.effect.
inline std::string effect_chain_name(const std::vector<std::string>& effects) {
  std::string out;
  for (const auto& e : effects) out += (out.empty() ? "" : "+") + e;
  return out.empty() ? "none" : out;
}

/// Mesh resolution. Presets are documented in docs/solver.md.
struct MeshSpec {
  std::string preset = "default";  ///< "coarse", "default", "fine" or "custom"
  double element_size_m = 0.0;     ///< m; 0 means "take the preset's size"
};

/// Colon geometry (docs/reproduction.md, The scenario, colon).
struct ColonSpec {
  double inner_diameter_m = 0.05;    ///< m [ours]
  double wall_thickness_m = 0.002;   ///< m [ours]
  double apex_radius_m = 0.05;       ///< m, rounding of the V apex [ours]
  double ascending_length_m = 0.10;  ///< m (paper)
  double flexure_radius_m = 0.05;    ///< m (paper)
  double flexure_span_m = 0.20;      ///< m, hepatic to splenic straight distance (paper)
  /// "open" (the tube ends at s = 0) or "closed": a hemispherical cap of the mid-surface radius
  /// closes the ascending end, standing for the cecum, a blind pouch [ours]
  /// (geometry::build_colon_mesh, docs/ascending_end.md)
  std::string ascending_end = "open";
};

/// One point of the piecewise-linear proximal velocity profile.
struct MotionPoint {
  double t_s = 0.0;           ///< s
  double velocity_m_s = 0.0;  ///< m/s, along the insertion axis
};

struct ContactSpec {
  double friction = 0.0;  ///< Coulomb coefficient, 1 (paper: frictionless)
  /// "stick" (default since session 10: elastic tangential spring with slip at μ f_n;
  /// colonsim/contact.hpp) or "regularized" (f_t = −μ f_n v_t / sqrt(|v_t|² + ε²), ε = 1 mm/s:
  /// creeps below μ f_n; the law of sessions 3-9)
  std::string friction_law = "stick";
};

/// Numerical settings of the scenario ([ours], docs/reproduction.md "Numerical settings").
/// API: the "numerics" object of the job spec (lengths in mm there).
struct NumericsSpec {
  double rod_segment_m = 0.0;  ///< m; 0: clamp(0.75 h, 3 mm, 6 mm), h the element size
  double tip_inside_m = 0.01;  ///< m, initial tip-node depth past the splenic entry
  /// rad, imperfection: the sheath and drive axis tilted out of the colon's plane by this angle
  /// (0 = along the entry tangent)
  double entry_tilt_rad = 0.0;
  /// 1, Winkler-type penalty: per (segment, triangle) pair k = scale · E0 · l_seg · d / t
  /// (N/m), E0 = 6 (C10 + C01), l_seg the rod segment length, d the scope diameter, t the wall.
  double contact_stiffness_scale = 25.0;
  /// 1, hardening depth of the penalty as a fraction of the wall thickness: δ_h = f · t,
  /// force k (δ + δ³/δ_h²) (contact::Penalty); 0 = linear penalty
  double contact_hardening_fraction = 0.05;
  double contact_damping_ratio = 0.5;  ///< 1, fraction of critical per contact pair
  /// The contact dashpot's damped limit per active pair enters the stable step
  /// (contact::Params::dashpot_in_step; docs/solver.md, "Contact dashpot in the step"). On by
  /// default: without it half the contact steps of a Table I run were beyond the pair's limit.
  /// Off is kept for measuring what the limit changes; it is switched on regardless when
  /// dt_safety > contact_dashpot_safety_limit(contact_damping_ratio).
  bool contact_dashpot_in_step = true;
  double contact_margin_m = 3e-3;     ///< m, Verlet skin of the contact pair list
  double colon_damping_per_s = 20.0;  ///< 1/s, mass-proportional damping of the colon
  double scope_damping_per_s = 0.0;   ///< 1/s, mass-proportional damping of the scope
  /// 1/s, damping of the scope's motion relative to the prescribed sliding:
  /// f_i = −α m_i (v_i − v_d(t) τ_i) (cf. LS-DYNA *DAMPING_RELATIVE). Default: the colon's
  /// constant, which keeps the runs quasi-static (docs/reproduction.md, "Energy checks")
  double scope_relative_damping_per_s = 20.0;
  double bending_scale = 1.0;  ///< 1, shell bending stiffness factor (1 = plate D)
  double dt_safety = 0.8;      ///< 1, fraction of the stable step
  /// s; nodes whose stable step would fall below this get mass added (reported as
  /// added_mass_kg); 0 turns mass scaling off. The API's default is 2e-5 s × h / 8 mm
  /// (jobs/src/spec.cpp), equal to this value at the coarse mesh.
  double mass_scaling_dt_s = 2e-5;
  /// 1; a run whose mass scaling adds more than this fraction of a body's own mass (colon or
  /// scope) fails with Error{"mass_scaling_excessive"} (docs/solver.md, "Mass scaling").
  double max_added_mass_fraction = 1.0;
};

/// 1, the largest dt_safety at which the explicit contact dashpot of damping ratio ζ is stable
/// for a node against a rigid (or much heavier) side: there the Gershgorin stiffness bound 2k
/// per pair takes ω dt = sqrt(2) dt_safety, and the damped limit is ω dt ≤ 2 (sqrt(1 + ζ²) − ζ)
/// (Belytschko, Liu & Moran 2014, §6.2): sqrt(2) (sqrt(1 + ζ²) − ζ), 0.874 at ζ = 0.5, 0.586 at
/// ζ = 1. Beyond it the scenario takes the dashpot into the step (docs/solver.md).
double contact_dashpot_safety_limit(double damping_ratio);

struct OutputSpec {
  double sample_interval_s = 1e-3;  ///< s, time-series sampling
  double frame_interval_s = 0.02;   ///< s, node-position frames for the 3D view
  bool vtk = false;
};

struct JobSpec {
  ScopeSpec scope;
  double beta_rad = 0.0;  ///< rad, droop angle of the transverse colon, [0, 60°]
  MaterialSpec material;
  MeshSpec mesh;
  ColonSpec colon;
  std::vector<MotionPoint> motion;  ///< empty means the documented default profile
  double release_time_s = 0.6;      ///< s, end of the lateral "birth and death" constraint
  double end_time_s = 1.7;          ///< s; the default profile rests from 0.97 s to here
  ContactSpec contact;
  NumericsSpec numerics;
  OutputSpec output;
  int threads = 1;  ///< OpenMP threads for this run; results do not depend on it
};

}  // namespace colonsim
