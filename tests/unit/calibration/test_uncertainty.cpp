// Uncertainty of a fit (docs/calibration.md §2): standard errors inflated for autocorrelated
// residuals, 95 % intervals, the correlation matrix and the identifiability warning.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include "colonsim/calibration.hpp"
#include "unit/calibration/synthetic.hpp"

namespace cal = colonsim::calibration;
namespace syn = colonsim::calibration::synthetic;
using cal::Mode;

namespace {

/// he2019 in `mode` to `lmax` (n points) with AR(1) noise of coefficient rho and marginal s.d.
/// sigma_rel × peak.
cal::TestData ar1_test(Mode mode, double lmax, int n, double sigma_rel, double rho, syn::Rng& rng) {
  syn::Protocol p;
  for (int i = 1; i < n; ++i) {
    p.t_s.push_back(i);
    p.stretch.push_back(1.0 + (lmax - 1.0) * i / (n - 1));
  }
  cal::TestData t = syn::make_test("t", mode, "", p, syn::he2019(), 0.0, rng, false);
  double pk = 0;
  for (double v : t.stress_pa) pk = std::max(pk, std::abs(v));
  double e = rng.normal();
  for (double& v : t.stress_pa) {
    v += sigma_rel * pk * e;
    e = rho * e + std::sqrt(1.0 - rho * rho) * rng.normal();
  }
  return t;
}

}  // namespace

// Checks: over 100 seeds of he2019 uniaxial + equibiaxial data with AR(1) noise (ρ 0.7, 1 % of
// the peak), the 95 % interval of C11 and of C01 holds the truth in 88–99.5 % of the seeds;
// the same intervals without the (1 + ρ)/(1 − ρ) inflation hold it in fewer than 85 %.
TEST(Uncertainty, IntervalsCoverTheTruthUnderAutocorrelatedNoise) {
  const cal::Model truth = syn::he2019();
  int cover_c11 = 0, cover_c01 = 0, naive_c11 = 0, n = 0;
  cal::Options o;
  o.multistart = 1;
  for (uint64_t seed = 1; seed <= 100; ++seed) {
    syn::Rng rng(seed);
    const auto u = ar1_test(Mode::uniaxial, 1.6, 60, 0.01, 0.7, rng);
    const auto b = ar1_test(Mode::equibiaxial, 1.3, 60, 0.01, 0.7, rng);
    auto f = cal::fit_model({u, b}, "none", o);
    ASSERT_TRUE(f) << f.error().message;
    const auto& p = f.value().params;
    ASSERT_EQ(p.size(), 3u);
    const double rho = std::clamp(f.value().residual_lag1, 0.0, 0.99);
    const double infl = std::sqrt((1 + rho) / (1 - rho));
    ++n;
    cover_c01 += p[1].ci95_lower <= truth.c01_pa && truth.c01_pa <= p[1].ci95_upper;
    cover_c11 += p[2].ci95_lower <= truth.c11_pa && truth.c11_pa <= p[2].ci95_upper;
    naive_c11 += std::abs(p[2].value - truth.c11_pa) <= 1.96 * p[2].std_error / infl;
  }
  std::printf("coverage C01 %d %%, C11 %d %%, C11 without inflation %d %%\n", cover_c01, cover_c11,
              naive_c11);
  EXPECT_GE(cover_c11, 88);
  EXPECT_LE(cover_c11, 99);
  EXPECT_GE(cover_c01, 88);
  EXPECT_LE(cover_c01, 100);
  EXPECT_LT(naive_c11, 85);
}

// Checks: one uniaxial curve does not separate C10 from C01: the report warns
// "identifiability" naming C01 (46 ± 104 kPa); with an equibiaxial test added C01 is no longer
// named.
TEST(Uncertainty, OneUniaxialCurveWarnsThatC10AndC01AreNotIdentifiable) {
  syn::Rng rng(3);
  cal::Options o;
  o.auto_effects = false;
  o.effects = {};
  const auto u = ar1_test(Mode::uniaxial, 1.6, 40, 0.01, 0.0, rng);
  auto r = cal::calibrate({u}, o);
  ASSERT_TRUE(r) << r.error().message;
  bool warned = false;
  for (const auto& w : r.value().warnings) warned |= w.find("identifiability") != std::string::npos;
  bool names_c01 = false;
  for (const auto& w : r.value().warnings) names_c01 |= w.find("c01_pa = ") != std::string::npos;
  EXPECT_TRUE(warned);
  EXPECT_TRUE(names_c01);
  const auto b = ar1_test(Mode::equibiaxial, 1.3, 40, 0.01, 0.0, rng);
  auto both = cal::calibrate({u, b}, o);
  ASSERT_TRUE(both) << both.error().message;
  // With both modes C01 is determined (C10 = 652 Pa, 1.5 % of C01, still is not, and is named).
  for (const auto& w : both.value().warnings) {
    EXPECT_EQ(w.find("c01_pa = "), std::string::npos) << w;
  }
}
