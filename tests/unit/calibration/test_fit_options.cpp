// Fit options: robust loss against an outlier, cancellation, progress, bound overrides and
// widening.
#include <cmath>

#include <gtest/gtest.h>

#include "colonsim/calibration.hpp"
#include "unit/calibration/synthetic.hpp"

namespace cal = colonsim::calibration;
namespace syn = colonsim::calibration::synthetic;

namespace {

cal::TestData curve(double noise, uint64_t seed) {
  syn::Rng rng(seed);
  syn::Protocol p;
  p.ramp(1.6, 0.05, 0.4);
  return syn::make_test("u", cal::Mode::uniaxial, "", p, syn::he2019(), noise, rng, false);
}

double param(const cal::Fit& f, const std::string& n) {
  for (const auto& p : f.params) {
    if (p.name == n) return p.value;
  }
  return NAN;
}

}  // namespace

TEST(FitOptions, HuberLossResistsAnOutlier) {
  cal::TestData t = curve(0.002, 5);
  t.stress_pa[20] *= 3.0;  // one wild point
  cal::Options plain, huber;
  huber.loss = "huber";
  huber.loss_scale = 0.01;
  auto a = cal::fit_model({t}, "none", plain);
  auto b = cal::fit_model({t}, "none", huber);
  ASSERT_TRUE(a.ok() && b.ok());
  const double truth = 219.1e3;
  EXPECT_LT(std::abs(param(b.value(), "c11_pa") - truth),
            0.5 * std::abs(param(a.value(), "c11_pa") - truth));
}

TEST(FitOptions, CancelStopsWithCancelledAndProgressReachesOne) {
  const cal::TestData t = curve(0.01, 6);
  auto r = cal::calibrate({t}, cal::Options{}, {}, [] { return true; });
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "cancelled");
  double last = -1;
  bool monotone = true;
  auto ok = cal::calibrate({t}, cal::Options{}, [&](double f, const std::string&) {
    monotone = monotone && f >= last;
    last = f;
  });
  ASSERT_TRUE(ok.ok());
  EXPECT_TRUE(monotone);
  EXPECT_DOUBLE_EQ(last, 1.0);
}

TEST(FitOptions, UserBoundsAreKeptAndDefaultBoundsWidenOnlyWhenHit) {
  // Stiff data (C10 ≈ 0.3 MPa) against the paper's 0.06 MPa bound: widened, and noted.
  cal::Model stiff;
  stiff.c10_pa = 0.3e6;
  stiff.c01_pa = 0.0;
  stiff.c11_pa = 0.0;
  syn::Rng rng(7);
  syn::Protocol p;
  p.ramp(2.0, 0.1, 0.2);
  const cal::TestData t = syn::make_test("u", cal::Mode::uniaxial, "", p, stiff, 0.0, rng, false);
  auto r = cal::calibrate({t}, cal::Options{});
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(param(r.value().base, "c10_pa"), 0.3e6, 1e-3 * 0.3e6);
  EXPECT_FALSE(r.value().notes.empty());
  EXPECT_GT(r.value().mr3_bounds.at("c10_pa").upper, 0.06e6);
  cal::Options fixed;
  fixed.bounds["c10_pa"] = {0.0, 0.06e6};
  auto f = cal::calibrate({t}, fixed);
  ASSERT_TRUE(f.ok());
  EXPECT_LE(param(f.value().base, "c10_pa"), 0.06e6 * (1 + 1e-9));
  EXPECT_DOUBLE_EQ(f.value().mr3_bounds.at("c10_pa").upper, 0.06e6);
}

TEST(FitOptions, UncertaintyShrinksWithNoise) {
  auto a = cal::fit_model({curve(0.01, 8)}, "none", cal::Options{});
  auto b = cal::fit_model({curve(0.04, 8)}, "none", cal::Options{});
  ASSERT_TRUE(a.ok() && b.ok());
  double sa = NAN, sb = NAN;
  for (const auto& p : a.value().params) {
    if (p.name == "c11_pa") sa = p.std_error;
  }
  for (const auto& p : b.value().params) {
    if (p.name == "c11_pa") sb = p.std_error;
  }
  ASSERT_TRUE(std::isfinite(sa) && std::isfinite(sb));
  EXPECT_NEAR(sb / sa, 4.0, 1.2);  // s.e. ∝ noise
}

// Checks: a held-out error is the prediction of the calibration of the other tests. Leaving
// test C out of {A, B, C}, the base and the candidate predict C exactly as calibrate({A, B})
// does: each fold repeats the full procedure on its training tests (the candidate started from
// the fold's own base optimum, in the fold's own widened bounds), nothing comes from the
// full-data fit. With C10 = 50 kPa, {A, B} need C10 widened to 0.6 MPa, the full data do not.
// (Old code: folds started from the full-data optimum; until cal-fixes4 they took the full
// fit's bounds, C10 ≤ 0.06 MPa, so that fold's base ended on it.)
TEST(FitOptions, HeldOutErrorIsThePredictionOfTheOtherTestsCalibration) {
  for (const double c10_pa : {652.01, 50e3}) {
    cal::Model m = syn::he2019();
    m.c10_pa = c10_pa;
    m.effect = "strain_stiffening";
    m.k1_pa = 10e3;
    m.k2 = 4.0;
    syn::Rng rng(9);
    syn::Protocol a, b, c;
    a.ramp(1.6, 0.05, 0.25);
    b.ramp(1.5, 0.05, 0.25);
    c.ramp(1.35, 0.05, 0.25);
    const std::vector<cal::TestData> tests = {
        syn::make_test("u", cal::Mode::uniaxial, "", a, m, 0.02, rng, false),
        syn::make_test("ps", cal::Mode::pure_shear, "", b, m, 0.02, rng, false),
        syn::make_test("eb", cal::Mode::equibiaxial, "", c, m, 0.02, rng, false)};
    cal::Options o;
    o.auto_effects = false;
    o.effects = {"strain_stiffening"};
    auto all = cal::calibrate(tests, o);
    ASSERT_TRUE(all) << all.error().message;
    cal::Options o2 = o;
    o2.held_out = false;
    auto two = cal::calibrate({tests[0], tests[1]}, o2);
    ASSERT_TRUE(two) << two.error().message;
    const double full_c10 = all.value().mr3_bounds.at("c10_pa").upper;
    const double fold_c10 = two.value().mr3_bounds.at("c10_pa").upper;
    EXPECT_DOUBLE_EQ(full_c10, 0.06e6);
    EXPECT_DOUBLE_EQ(fold_c10, c10_pa > 1e4 ? 0.6e6 : 0.06e6);  // the fold widens on its own
    const auto rmse_on_c = [&](const cal::Model& model) {
      auto sim = cal::simulate(model, tests[2]);
      EXPECT_TRUE(sim);
      double s = 0;
      for (size_t i = 0; i < tests[2].stretch.size(); ++i) {
        s += std::pow(sim.value()[i] - tests[2].stress_pa[i], 2);
      }
      return std::sqrt(s / tests[2].stretch.size());
    };
    const double base_ho = all.value().base.held_out_test_rmse_pa.at(2);
    EXPECT_NEAR(base_ho, rmse_on_c(two.value().base.model), 1e-9 * base_ho) << c10_pa;
    ASSERT_EQ(all.value().candidates.size(), 1u);
    ASSERT_EQ(two.value().candidates.size(), 1u);
    const auto& c3 = all.value().candidates[0];
    const auto& c2 = two.value().candidates[0];
    // The same variant (form) was kept on both, so the fold is the two-test candidate fit.
    ASSERT_EQ(c3.fit.model.jm > 0, c2.fit.model.jm > 0);
    const double cand_ho = c3.fit.held_out_test_rmse_pa.at(2);
    EXPECT_NEAR(cand_ho, rmse_on_c(c2.fit.model), 1e-9 * cand_ho) << c10_pa;
  }
}
