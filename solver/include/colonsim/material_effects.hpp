#pragma once
// Shell membrane materials with calibration effects (docs/calibration.md §7). The same
// parameters mean the same thing as in the calibration engine (colonsim/calibration.hpp,
// solver/src/calibration/model.cpp): in a homogeneous uniaxial, equibiaxial or pure-shear
// history the membrane gives the engine's nominal stress, for one effect or a chain of them.
//
// Plane-stress incompressible membrane: C (2x2) in the element's reference tangent frame, Voigt
// (11, 22, 12), engineering shear strain 2 E12 = C12, lambda3^2 = 1/det C, I1 = tr C + 1/det C.
// Elastic energy W_e (J/m^3), on top of the MR3 base (colonsim/material.hpp):
//   strain_stiffening  + k1/(2 k2) [exp(k2 (I1-3)^2) - 1]              (Demiray-type)
//                      or, when jm > 0, - (k1 jm/2) ln(1 - (I1-3)/jm)  (Gent 1996)
//   anisotropy         + k1/(2 k2) [exp(k2 (I4-1)^2) - 1] while I4 > 1, I4 = a.C.a, a the unit
//                      fibre direction in the element frame (HGO 2000 fibre term, tension only)
// History effects on the elastic response S_e = 2 dW_e/dC (W_e with the stiffening or fibre
// term when the chain has one):
//   mullins       S = eta S_e, eta = 1 - erf((W_max - W_e)/m)/r, W_max the largest W_e so far
//                 (Ogden & Roxburgh 1999, beta = 0). Pseudo-energy, S = 2 dW~/dC at fixed W_max:
//                 W~ = eta W_e + (1 - eta) W_max - m/(r sqrt(pi)) (1 - exp(-z^2)),
//                 z = (W_max - W_e)/m.
//   viscoelastic  QLV (Fung 1981) on the Biot stress T = sym(U S), U = C^1/2, which is the nominal
//                 stress along the principal axes of the homogeneous tests:
//                 T = g_inf T_i + sum_i Q_i, g_inf = 1 - sum_i g_i, T_i the instantaneous Biot
//                 stress (elastic, or after mullins),
//                 Q_i <- exp(-dt/tau_i) Q_i + g_i (1 - exp(-dt/tau_i)) tau_i/dt (T_i - T_i,old)
//                 (exact for T_i linear in time over the step, the engine's recursion), then S
//                 from U S + S U = 2 T. Energy reported: the stress work int S : dE (trapezoidal),
//                 stored plus dissipated.
// A chain composes in the calibration engine's order (calibration::simulate), whatever the order
// of its list: elastic (MR3 + stiffening or fibre) -> mullins (on that elastic S_e, W_e) ->
// viscoelastic (on the mullins-softened stress).
#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "colonsim/job_spec.hpp"
#include "colonsim/material.hpp"
#include "colonsim/result.hpp"
#include "colonsim/state_io.hpp"

namespace colonsim {

enum class MaterialEffect { kNone, kStrainStiffening, kAnisotropy, kViscoelastic, kMullins };

/// Fibre axis of the anisotropy effect on the colon: the centre-line tangent, or the in-plane
/// direction normal to it.
enum class FibreAxis { kAxial, kCircumferential };

/// MR3 plus a chain of material effects (the vocabulary of docs/api.md), each at most once. SI.
struct EffectMaterial {
  MooneyRivlin3 base;
  std::vector<MaterialEffect> effects;  ///< the chain as given (empty: MR3 only)
  double k1_pa = 0.0;                   ///< Pa, stiffening or fibre modulus
  double k2 = 0.0;                      ///< 1, exponent (0: quadratic limit k1 x^2/2)
  double jm = 0.0;  ///< 1, Gent limit of I1-3 (strain_stiffening); 0 = exponential form
  FibreAxis fibre_axis = FibreAxis::kAxial;
  std::vector<double> prony_g;      ///< 1, relaxation fractions g_i, sum < 1
  std::vector<double> prony_tau_s;  ///< s, relaxation times tau_i > 0
  double mullins_r = 0.0;           ///< 1, r > 1
  double mullins_m_pa = 0.0;        ///< Pa, m > 0

  [[nodiscard]] bool has(MaterialEffect e) const;
  /// Doubles of per-element history, the blocks of the history effects in the chain one after
  /// the other, mullins first: mullins 1 (W_max, J/m^3); viscoelastic 10 + 3 n_prony (T_i,old 3,
  /// Q_i 3 each, E_old 3, S_old 3, stress work 1). Elastic effects 0. mullins + viscoelastic
  /// with two Prony terms: 1 + 16 = 17.
  [[nodiscard]] int num_state() const;
  /// Offset of the viscoelastic block in the history (1 with mullins, else 0).
  [[nodiscard]] int viscoelastic_offset() const { return has(MaterialEffect::kMullins) ? 1 : 0; }
  [[nodiscard]] bool has_fibre() const { return has(MaterialEffect::kAnisotropy); }
};

/// The effect's name in the vocabulary ("strain_stiffening", ...; "none" for kNone).
const char* effect_name(MaterialEffect e);

/// From the job's material (MaterialSpec.effects and their fields). Errors: "invalid_model" for an
/// unknown or repeated effect, strain_stiffening with anisotropy (they share k1, k2), or
/// parameters out of range (k1 < 0, sum g >= 1, tau <= 0, r < 1, m <= 0, ...).
Result<EffectMaterial> effect_material_from_spec(const MaterialSpec& spec);

/// Small-strain Young's modulus (Pa) of the instantaneous response: 6 (C10 + C01), plus 3 k1
/// for the Gent form (f'(0) = k1/2 adds to C10). The other effects vanish at small strain.
double small_strain_modulus_pa(const EffectMaterial& m);

/// Unit fibre direction (2) in an element's reference tangent frame (t1, t2): the projection
/// of the reference direction d (3D) on the element plane, normalised; (1, 0) if d is normal.
std::array<double, 2> fibre_in_element_frame(const Eigen::Vector3d& d, const Eigen::Vector3d& t1,
                                             const Eigen::Vector3d& t2);

/// Elastic response at C = (c11, c22, c12): W_e (J/m^3), S_e (Voigt, Pa), D_e = dS_e/dE (3x3
/// Voigt row-major, Pa, when tangent is non-null). MR3 + stiffening or fibre as m.effects say;
/// the history effects of the chain are not applied. `fibre`: (2) unit direction in the element
/// frame, read for anisotropy only. false: det C <= 0 or beyond the Gent limit.
bool elastic_membrane_response(const EffectMaterial& m, double c11, double c22, double c12,
                               const double fibre[2], double& w, double s[3], double* tangent);

/// Full response after a step of dt_s (s, >= 0) from the history `state_old` (num_state()
/// doubles; all zero = the undeformed virgin material). Writes the new history to `state_new`
/// when non-null. w: J/m^3 (elastic energy; Mullins pseudo-energy; with viscoelastic the stress
/// work). tangent: exact for the elastic effects and Mullins; with viscoelastic the tangent of the
/// instantaneous response before relaxation (elastic, or Mullins), an upper bound of the
/// instantaneous stiffness used for the stable step.
bool effect_membrane_response(const EffectMaterial& m, double c11, double c22, double c12,
                              const double fibre[2], const double* state_old, double dt_s,
                              double* state_new, double& w, double s[3], double* tangent);

/// One element's view for the shell's membrane kernel (a material type the kernel is
/// templated on): state_new may be null (query at the committed state).
struct EffectPoint {
  const EffectMaterial* material = nullptr;
  const double* fibre = nullptr;      ///< (2) unit, element frame
  const double* state_old = nullptr;  ///< (num_state)
  double* state_new = nullptr;        ///< (num_state) or null
  double dt_s = 0.0;                  ///< s
};
inline bool membrane_response(const EffectPoint& p, double c11, double c22, double c12, double& w,
                              double s[3], double* tangent) {
  return effect_membrane_response(*p.material, c11, c22, c12, p.fibre, p.state_old, p.dt_s,
                                  p.state_new, w, s, tangent);
}

namespace kernels {
/// The shell's membrane kernel calls kernels::response (solver/src/core/material_kernels.hpp);
/// this is its overload for an effect point.
inline bool response(const EffectPoint& p, double c11, double c22, double c12, double& w,
                     double s[3], double* tangent) {
  return membrane_response(p, c11, c22, c12, w, s, tangent);
}
}  // namespace kernels

/// Per-element effect data of a shell body: the material, the fibre directions in the element
/// frames and the history, committed when the evaluation time moves on (so repeated evaluations
/// at one time are idempotent and the history never depends on the thread count).
class EffectField {
 public:
  /// fibre: (n_elem) unit directions in the element frames (ignored unless has_fibre()).
  void init(const EffectMaterial& m, std::vector<std::array<double, 2>> fibre, std::size_t n_elem);
  [[nodiscard]] bool active() const { return active_; }
  [[nodiscard]] const EffectMaterial& material() const { return mat_; }
  /// Serial, before the element loop of an evaluation at t_s: commits the last trial history
  /// when t_s is later than the trial's time.
  void begin_evaluation(double t_s);
  /// The trial point of element e for the current evaluation (writes its trial history).
  [[nodiscard]] EffectPoint trial(std::size_t e);
  /// Element e at the committed history, dt = 0, nothing written.
  [[nodiscard]] EffectPoint committed(std::size_t e) const;
  /// (num_state) committed history of element e.
  [[nodiscard]] const double* state(std::size_t e) const { return &state_[e * ns_]; }
  [[nodiscard]] std::size_t memory_bytes() const;
  /// Checkpoints: the committed and trial histories and their times, as raw bytes.
  void save_state(StateWriter& out) const {
    out.boolean(active_);
    out.u64(ns_);
    out.vec(state_);
    out.vec(trial_);
    out.f64(t_state_);
    out.f64(t_trial_);
    out.boolean(has_trial_);
  }
  /// Reads save_state's bytes into a field initialised for the same material and mesh.
  bool restore_state(StateReader& in) {
    bool active = false;
    std::size_t ns = 0;
    if (!in.boolean(active) || !in.u64(ns)) return false;
    if (active != active_ || ns != ns_) return in.fail("material history of another material");
    return in.vec_n(state_, state_.size()) && in.vec_n(trial_, trial_.size()) && in.f64(t_state_) &&
           in.f64(t_trial_) && in.boolean(has_trial_);
  }

 private:
  bool active_ = false;
  EffectMaterial mat_;
  std::size_t ns_ = 0;
  std::vector<double> fibre_;             ///< (n_elem x 2)
  std::vector<double> state_;             ///< (n_elem x ns) committed
  std::vector<double> trial_;             ///< (n_elem x ns) of the last evaluation
  double t_state_ = 0.0, t_trial_ = 0.0;  ///< s
  bool has_trial_ = false;
  std::vector<double> zero_;  ///< ns zeros (state_old when ns = 0)
};

}  // namespace colonsim
