#pragma once
// Shell wall materials as functions of the deformation only (docs/solver.md, "Materials").
// The membrane sees the 3x2 surface deformation gradient F (reference tangent plane -> space)
// and its right Cauchy-Green tensor C = F^T F (2x2). Voigt order: (11, 22, 12); strains in
// Voigt form use the engineering shear 2 E12. Energies are per unit reference volume (J/m^3).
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

using ShellMaterial = std::variant<MooneyRivlin3, SaintVenantKirchhoff>;

/// Material sets of scenario §2: "he2019" and "he2019-initial".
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
