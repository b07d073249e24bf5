// Verification cases of the calibration module (colonsim verify --module calibration).
#include <cmath>

#include "colonsim/calibration.hpp"
#include "colonsim/verify.hpp"

namespace colonsim {

std::vector<VerifyCase> verify_calibration() {
  namespace cal = calibration;
  std::vector<VerifyCase> out;
  const cal::Model he;  // he2019: C10 = 652.01 Pa, C01 = 42.8 kPa, C11 = 219.1 kPa
  const char* kSrc =
      "He, Bai & Zhou 2019 (§II.A, §III; docs/reproduction.md \"Tissue\"): analytic uniaxial "
      "tangent dP/dλ with he2019";
  out.push_back(make_case("he2019_uniaxial_tangent_10pct", "dP_dlambda_pa",
                          cal::uniaxial_tangent(he, 1.1), 0.352e6, kSrc, 5e-3));
  out.push_back(make_case("he2019_uniaxial_tangent_60pct", "dP_dlambda_pa",
                          cal::uniaxial_tangent(he, 1.6), 2.19e6, kSrc, 5e-3));
  // Small-strain modulus: dP/dλ at λ = 1 equals E = 6 (C10 + C01) (docs/reproduction.md,
  // "Tissue").
  out.push_back(make_case(
      "he2019_small_strain_modulus", "youngs_modulus_pa", cal::uniaxial_tangent(he, 1.0),
      6.0 * (he.c10_pa + he.c01_pa),
      "Treloar, The Physics of Rubber Elasticity: Mooney-Rivlin shear modulus 2 (C10 + C01), "
      "incompressible, so E = 6 (C10 + C01)",
      1e-9));
  // Closed form MR uniaxial P = 2(λ − λ⁻²)(W1 + W2/λ) (Treloar, Physics of Rubber Elasticity).
  {
    const double l = 1.4, i1 = l * l + 2 / l, i2 = 2 * l + 1 / (l * l);
    const double w1 = he.c10_pa + he.c11_pa * (i2 - 3), w2 = he.c01_pa + he.c11_pa * (i1 - 3);
    out.push_back(make_case(
        "he2019_uniaxial_stress_lambda_1.4", "nominal_stress_pa",
        cal::nominal_stress(he, l, cal::lateral_stretch(cal::Mode::uniaxial, l), false),
        2 * (l - 1 / (l * l)) * (w1 + w2 / l), "closed form P = 2(λ−λ⁻²)(W1 + W2/λ)", 1e-12));
  }
  // The FE strip of the FE-in-the-loop fit (fe_strip.cpp: our shell membrane on a 6 x 3 plate
  // mesh, Newton) with grips free to slide across, so homogeneous: its nominal stress must be
  // the benchmark's closed-form force / A0 to round-off (the CST is exact for a homogeneous
  // state). 1e-4: C10 carries 0.85 % of the stress at λ 1.2 (0.3 % at 1.6), so a C10 off by
  // 2 % fails at λ 1.2.
  {
    cal::StripSpecimen sp;  // 30 x 10 x 2 mm, 6 x 3 rectangles
    sp.clamped = false;
    const double a0 = sp.width_m * sp.thickness_m;
    const double lam[3] = {1.2, 1.4, 1.6}, force_n[3] = {1.546737, 5.694715, 12.95131};
    auto fe = cal::strip_nominal_stress(he, sp, {lam[0], lam[1], lam[2]});
    for (int k = 0; k < 3; ++k) {
      out.push_back(make_case(
          "fe_strip_free_grips_lambda_" + std::to_string(lam[k]).substr(0, 3), "nominal_stress_pa",
          fe ? fe.value()[k] : std::nan(""), force_n[k] / a0,
          "docs/solver.md, Reference problems, \"Uniaxial strip\": 30 x 10 x 2 mm MR3 he2019, "
          "closed-form incompressible force 1.546737 / 5.694715 / 12.95131 N at λ 1.2 / 1.4 / "
          "1.6, / A0 = 20 mm^2",
          1e-4));
    }
  }
  // QLV relaxation after a fast ramp and a hold of 50 τ_max: P → (1 − Σg) Pe (Fung 1981).
  {
    cal::Model m = he;
    m.effect = "viscoelastic";
    m.prony_g = {0.3, 0.2};
    m.prony_tau_s = {1.0, 10.0};
    cal::Protocol p;
    for (int i = 0; i <= 10; ++i) {
      p.t_s.push_back(0.01 * i);
      p.stretch.push_back(1.0 + 0.05 * i);
    }
    for (int i = 1; i <= 500; ++i) {
      p.t_s.push_back(0.1 + i * 1.0);
      p.stretch.push_back(1.5);
    }
    auto s = cal::predict(m, p);
    const double pe =
        cal::nominal_stress(he, 1.5, cal::lateral_stretch(cal::Mode::uniaxial, 1.5), false);
    out.push_back(make_case("qlv_long_term_relaxation", "nominal_stress_pa",
                            s ? s.value().back() : std::nan(""), 0.5 * pe,
                            "QLV G(∞) = 1 − Σ g_i (Fung 1981)", 1e-6));
  }
  // Recovery of he2019 from a noise-free uniaxial + equibiaxial curve (fit reaches the truth).
  {
    cal::TestData u, b;
    u.mode = cal::Mode::uniaxial;
    b.mode = cal::Mode::equibiaxial;
    for (int i = 0; i <= 30; ++i) {
      const double lu = 1.0 + 0.02 * i, lb = 1.0 + 0.01 * i;
      u.t_s.push_back(i);
      b.t_s.push_back(i);
      u.stretch.push_back(lu);
      b.stretch.push_back(lb);
      u.stress_pa.push_back(cal::nominal_stress(he, lu, cal::lateral_stretch(u.mode, lu), false));
      b.stress_pa.push_back(cal::nominal_stress(he, lb, cal::lateral_stretch(b.mode, lb), false));
    }
    cal::Options o;
    o.multistart = 2;
    auto f = cal::fit_model({u, b}, "none", o);
    auto param = [&](const std::string& n) -> double {
      if (!f) return std::nan("");
      for (const auto& p : f.value().params) {
        if (p.name == n) return p.value;
      }
      return NAN;
    };
    const char* src =
        "he2019 values (He, Bai & Zhou 2019; docs/reproduction.md \"Tissue\") that generated the "
        "data";
    out.push_back(
        make_case("fit_recovers_he2019_c01", "c01_pa", param("c01_pa"), he.c01_pa, src, 1e-4));
    out.push_back(
        make_case("fit_recovers_he2019_c11", "c11_pa", param("c11_pa"), he.c11_pa, src, 1e-4));
    out.push_back(make_case("fit_recovers_he2019_c10_plus_c01", "c10_plus_c01_pa",
                            param("c10_pa") + param("c01_pa"), he.c10_pa + he.c01_pa, src, 1e-4));
  }
  return out;
}

}  // namespace colonsim
