// FE-in-the-loop fit (issue 7, the paper's method; calibration::fit_model_fe): the MR3 constants
// are fitted with our shell strip inside the residual.
//  1. On a strip whose ends slide freely across (homogeneous), it recovers the analytic fit's
//     constants (reference: calibration::fit_model on the same data, the homogeneous model).
//  2. On a strip clamped in its grips (non-homogeneous), with data made by that strip from the
//     he2019 constants (docs/reproduction.md, "Tissue") plus noise, it recovers he2019, where the
//     analytic fit, which assumes homogeneous deformation, is biased.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "colonsim/calibration.hpp"
#include "unit/calibration/synthetic.hpp"

namespace cal = colonsim::calibration;

namespace {

double param(const cal::Fit& f, const std::string& name) {
  for (const auto& p : f.params)
    if (p.name == name) return p.value;
  return NAN;
}

/// RMSE (Pa) of a model's analytic uniaxial curve against the he2019 curve on λ in [1, 1.6].
double material_error(const cal::Model& m) {
  const cal::Model truth;
  double s = 0;
  for (int i = 0; i <= 30; ++i) {
    const double l = 1.0 + 0.02 * i, l2 = 1.0 / std::sqrt(l);
    const double d =
        cal::nominal_stress(m, l, l2, false) - cal::nominal_stress(truth, l, l2, false);
    s += d * d;
  }
  return std::sqrt(s / 31);
}

}  // namespace

TEST(FeInTheLoop, HomogeneousStripRecoversTheAnalyticFit) {
  cal::synthetic::Rng rng(11);
  cal::synthetic::Protocol p;
  p.ramp(1.6, 0.02, 1.0);  // 31 points
  const cal::TestData t = cal::synthetic::make_test("he2019", cal::Mode::uniaxial, "", p,
                                                    cal::synthetic::he2019(), 0.01, rng, false);
  cal::Options o;
  o.multistart = 2;
  auto an = cal::fit_model({t}, "none", o);
  cal::StripSpecimen strip;
  strip.clamped = false;
  strip.elements_along = 4;
  strip.elements_across = 2;
  auto fe = cal::fit_model_fe({t}, strip, o);
  ASSERT_TRUE(an.ok());
  ASSERT_TRUE(fe.ok()) << fe.error().message;
  for (const char* n : {"c10_pa", "c01_pa", "c11_pa"}) {
    const double a = param(an.value(), n), b = param(fe.value(), n);
    std::printf("homogeneous %s: analytic %.9g  FE %.9g Pa (diff %.2e Pa)\n", n, a, b, b - a);
    // Same objective (the free strip is homogeneous to round-off): same optimum, to the
    // optimiser's tolerance, relative to the modulus scale C10 + C01.
    EXPECT_NEAR(a, b, 1e-4 * (param(an.value(), "c10_pa") + param(an.value(), "c01_pa"))) << n;
  }
  EXPECT_NEAR(fe.value().stats.rmse_pa, an.value().stats.rmse_pa, 1e-6 * an.value().stats.rmse_pa);
}

TEST(FeInTheLoop, ClampedStripFitRecoversTheMaterialWhereTheAnalyticFitIsBiased) {
  cal::StripSpecimen strip;  // 20 x 10 x 2 mm, clamped grips
  strip.length_m = 0.02;
  strip.elements_along = 4;
  strip.elements_across = 2;
  cal::TestData t;
  t.name = "clamped strip";
  for (int i = 0; i <= 20; ++i) {
    t.stretch.push_back(1.0 + 0.03 * i);
    t.t_s.push_back(i);
  }
  const cal::Model truth;  // he2019
  auto clean = cal::strip_nominal_stress(truth, strip, t.stretch);
  ASSERT_TRUE(clean.ok()) << clean.error().message;
  cal::synthetic::Rng rng(5);
  const double pmax = clean.value().back();
  for (double v : clean.value()) t.stress_pa.push_back(v + 0.003 * pmax * rng.normal());
  // The clamp stiffens the strip: the grip stress exceeds the homogeneous one.
  const double l = 1.6, homog = cal::nominal_stress(truth, l, 1 / std::sqrt(l), false);
  std::printf("clamped/homogeneous stress at λ 1.6: %.4f\n", clean.value().back() / homog);
  EXPECT_GT(clean.value().back(), 1.03 * homog);

  cal::Options o;
  o.multistart = 2;
  auto an = cal::fit_model({t}, "none", o);
  auto fe = cal::fit_model_fe({t}, strip, o);
  ASSERT_TRUE(an.ok());
  ASSERT_TRUE(fe.ok()) << fe.error().message;
  const double e_an = material_error(an.value().model), e_fe = material_error(fe.value().model);
  std::printf(
      "material curve RMSE vs he2019: analytic fit %.4g Pa, FE-in-the-loop %.4g Pa "
      "(peak %.4g Pa)\n",
      e_an, e_fe, homog);
  for (const char* n : {"c10_pa", "c01_pa", "c11_pa"})
    std::printf("clamped %s: analytic %.6g  FE %.6g  true %.6g Pa\n", n, param(an.value(), n),
                param(fe.value(), n),
                std::string(n) == "c10_pa"   ? truth.c10_pa
                : std::string(n) == "c01_pa" ? truth.c01_pa
                                             : truth.c11_pa);
  EXPECT_LT(e_fe, 0.01 * homog);
  EXPECT_LT(e_fe, 0.3 * e_an);
}
