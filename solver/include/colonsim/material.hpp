#pragma once
// Shell wall materials as functions of the deformation only (docs/solver.md, "Materials").
// The membrane sees the 3x2 surface deformation gradient F (reference tangent plane -> space)
// and its right Cauchy-Green tensor C = F^T F (2x2). Voigt order: (11, 22, 12); strains in
// Voigt form use the engineering shear 2 E12. Energies are per unit reference volume (J/m^3).
#include <array>
#include <string>
#include <variant>

#include <Eigen/Core>

#include "colonsim/result.hpp"

namespace colonsim {

using Mat32 = Eigen::Matrix<double, 3, 2>;

/// Incompressible three-parameter Mooney-Rivlin, plane stress with lambda3 = 1/(lambda1 lambda2)
/// (C33 = 1/det C):  W = C10 (I1-3) + C01 (I2-3) + C11 (I1-3)(I2-3).
/// With d = det C (2x2): I1 = tr C + 1/d, I2 = tr C / d + d. Scenario §2.
struct MooneyRivlin3 {
  double c10_pa = 652.01;   ///< Pa
  double c01_pa = 42.8e3;   ///< Pa
  double c11_pa = 219.1e3;  ///< Pa
};

/// Compressible Saint-Venant-Kirchhoff in plane stress: S = D E,
/// D = E/(1-nu^2) [[1, nu, 0], [nu, 1, 0], [0, 0, (1-nu)/2]], W = E:D:E / 2.
struct SaintVenantKirchhoff {
  double youngs_pa = 1.0;  ///< Pa
  double poisson = 0.0;    ///< 1
};

/// Incompressible Yeoh (1993): W = C10 (I1-3) + C20 (I1-3)^2 + C30 (I1-3)^3, plane stress as MR3.
struct Yeoh3 {
  double c10_pa = 0.0;  ///< Pa
  double c20_pa = 0.0;  ///< Pa
  double c30_pa = 0.0;  ///< Pa
};

/// Incompressible Ogden (1972), n = 1..3 terms, in the form whose initial shear modulus is
/// sum mu_p:  W = sum_p 2 mu_p / alpha_p^2 (l1^a_p + l2^a_p + l3^a_p - 3), l3 = 1/(l1 l2).
/// Stable (Ogden's condition mu_p alpha_p > 0 of the mu/alpha form) for mu_p > 0; |alpha_p| >=
/// 0.01 (the form is singular at alpha = 0).
struct Ogden {
  int n = 1;
  std::array<double, 3> mu_pa = {0.0, 0.0, 0.0};  ///< Pa
  std::array<double, 3> alpha = {2.0, 2.0, 2.0};  ///< 1
};

/// Incompressible Gent (1996): W = -(mu Jm / 2) ln(1 - (I1-3)/Jm), initial shear modulus mu;
/// infinite at I1 - 3 >= Jm (membrane_response returns false there).
struct Gent {
  double mu_pa = 0.0;  ///< Pa
  double jm = 1.0;     ///< 1, limit of I1 - 3
};

/// Holzapfel, Gasser & Ogden (2000) with one fibre family (no dispersion), incompressible:
/// W = C10 (I1-3) + k1/(2 k2) [exp(k2 (I4-1)^2) - 1] while I4 > 1 (fibres carry no compression),
/// I4 = a.C.a, a = (cos theta, sin theta) in the plane of C (the material's plane, axis 1 at
/// theta = 0). In the shell the fibre direction varies over the colon, so the shell takes HGO as
/// the effect material (colonsim/material_effects.hpp: MR3 C10 + the anisotropy fibre term);
/// this type serves homogeneous states, the calibration and the tests.
struct HolzapfelGasserOgden {
  double c10_pa = 0.0;           ///< Pa (= mu/2 of the neo-Hookean matrix)
  double k1_pa = 0.0;            ///< Pa
  double k2 = 0.0;               ///< 1 (0: the quadratic limit k1 (I4-1)^2 / 2)
  double fibre_angle_rad = 0.0;  ///< rad, fibre angle from axis 1 in the material's plane
};

using ShellMaterial = std::variant<MooneyRivlin3, SaintVenantKirchhoff, Yeoh3, Ogden, Gent>;

/// The hyperelastic base models of the calibration (docs/calibration.md, "Base models"), all
/// incompressible and functions of F only.
using BaseMaterial = std::variant<MooneyRivlin3, Yeoh3, Ogden, Gent, HolzapfelGasserOgden>;

/// Material sets of docs/reproduction.md, The scenario, tissue: "he2019" and "he2019-initial".
Result<MooneyRivlin3> mooney_rivlin_set(const std::string& name);

/// Small-strain Young's modulus (Pa) and Poisson ratio. MR3: E = 6 (C10 + C01), nu = 0.5.
double small_strain_modulus_pa(const ShellMaterial& m);
double small_strain_poisson(const ShellMaterial& m);

/// Membrane response at C = (c11, c22, c12): energy W (J/m^3), second Piola-Kirchhoff stress
/// S (Voigt, Pa) and, when `tangent` is non-null, D = dS/dE (3x3 Voigt, row-major, Pa).
/// Returns false if det C <= 0 (inverted or degenerate).
bool membrane_response(const MooneyRivlin3& m, double c11, double c22, double c12, double& w,
                       double s[3], double* tangent);
bool membrane_response(const SaintVenantKirchhoff& m, double c11, double c22, double c12, double& w,
                       double s[3], double* tangent);

bool membrane_response(const Yeoh3& m, double c11, double c22, double c12, double& w, double s[3],
                       double* tangent);
bool membrane_response(const Ogden& m, double c11, double c22, double c12, double& w, double s[3],
                       double* tangent);
bool membrane_response(const Gent& m, double c11, double c22, double c12, double& w, double s[3],
                       double* tangent);
bool membrane_response(const HolzapfelGasserOgden& m, double c11, double c22, double c12, double& w,
                       double s[3], double* tangent);

/// Base models in principal stretches (l1, l2 in the material's axes, l3 = 1/(l1 l2), sigma33 =
/// 0): the energy W^(l1, l2) (J/m^3) and the nominal stress P11 = dW^/dl1 (Pa), closed forms.
/// For HGO, axis 1 is the material's axis 1 (the fibre at theta from it). NaN beyond Gent's limit.
double principal_energy(const BaseMaterial& m, double l1, double l2);
double principal_nominal_stress(const BaseMaterial& m, double l1, double l2);
/// Small-strain Young's modulus of a base model (Pa): 6 C10 (Yeoh, HGO's matrix), 6 (C10 + C01)
/// (MR3), 3 sum mu_p (Ogden), 3 mu (Gent).
double base_small_strain_modulus_pa(const BaseMaterial& m);

/// Bending stiffness ratio D(C)/D(I) of the MR3 plane-stress membrane (docs/solver.md, "Shell
/// element"): s = (t/t0)^3 cbar(C)/cbar(I), t/t0 = lambda3 = det C^-1/2, cbar the mean of the
/// principal diagonal entries c_1111, c_2222 of the spatial plane-stress tangent
/// c_aaaa = 4 lambda_a^4 d2W/dC_aa^2. At C = (c11, c22, c12): s, g = ds/dE (Voigt, like S) and,
/// when `hessian` is non-null, d2s/dE2 (3x3 Voigt, row-major, like D). false if det C <= 0.
bool mr3_bending_ratio(const MooneyRivlin3& m, double c11, double c22, double c12, double& s,
                       double g[3], double* hessian);
/// Closed form of the spatial plane-stress tangent of MR3 along principal direction 1 (Pa):
/// c_1111 = 4 lambda1^4 d2W/dC11^2 = lambda1^2 d2W^/dl1^2 - lambda1 dW^/dl1,
/// W^(l1, l2) = W(l1, l2, 1/(l1 l2)) (the bending modulus of a sheet pre-stretched to (l1, l2)
/// and bent along 1 with 2 held).
double mr3_spatial_tangent_pa(const MooneyRivlin3& m, double l1, double l2);

/// W(F), J/m^3.
double energy(const ShellMaterial& m, const Mat32& F);
/// Second Piola-Kirchhoff stress S = 2 dW/dC (2x2), Pa.
Eigen::Matrix2d second_pk_stress(const ShellMaterial& m, const Mat32& F);
/// First Piola-Kirchhoff stress P = dW/dF = F S (3x2), Pa.
Mat32 first_pk_stress(const ShellMaterial& m, const Mat32& F);
/// Tangent dS/dE (3x3 Voigt), Pa.
Eigen::Matrix3d tangent_voigt(const ShellMaterial& m, const Mat32& F);

/// Closed-form incompressible MR3 nominal stress (Pa) in uniaxial tension, lambda2 = lambda3 =
/// lambda^-1/2:  P = 2 (l - l^-2) (W1 + W2 / l), I1 = l^2 + 2/l, I2 = 2 l + 1/l^2.
double mr3_uniaxial_nominal_stress_pa(const MooneyRivlin3& m, double stretch);
/// Equibiaxial, lambda3 = lambda^-2:  P = 2 (l - l^-5) (W1 + l^2 W2), I1 = 2 l^2 + l^-4,
/// I2 = l^4 + 2 l^-2.
double mr3_equibiaxial_nominal_stress_pa(const MooneyRivlin3& m, double stretch);
/// Cauchy stresses (Pa) of the plane-stress membrane with principal stretches (l1, l2):
/// sigma_i = l_i dW^/dl_i, W^(l1, l2) = W(l1, l2, 1/(l1 l2)).
Eigen::Vector2d mr3_membrane_cauchy_pa(const MooneyRivlin3& m, double l1, double l2);

}  // namespace colonsim
