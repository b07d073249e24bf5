// Base models of the calibration (docs/calibration.md, "Base models"): the homogeneous tests
// against closed forms, recovery of known constants from synthetic data, `fixed` parameters and
// per-test weights.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "calibration/internal.hpp"
#include "colonsim/calibration.hpp"
#include "unit/calibration/synthetic.hpp"

namespace cal = colonsim::calibration;
namespace syn = colonsim::calibration::synthetic;

namespace {

constexpr double kPi = 3.14159265358979323846;

cal::Model base(const std::string& name, std::vector<double> v) {
  cal::Model m;
  m.base_model = name;
  m.base_params = std::move(v);
  m.c10_pa = m.c01_pa = m.c11_pa = 0.0;
  return m;
}

cal::TestData ramp(const std::string& name, cal::Mode mode, const std::string& orientation,
                   double to, const cal::Model& m, double noise = 0.0, uint64_t seed = 1) {
  syn::Rng rng(seed);
  syn::Protocol p;
  p.ramp(to, 0.05, 0.25);
  return syn::make_test(name, mode, orientation, p, m, noise, rng, false);
}

std::vector<cal::TestData> three_modes(const cal::Model& m, double to = 1.5) {
  return {ramp("u", cal::Mode::uniaxial, "", to, m), ramp("e", cal::Mode::equibiaxial, "", to, m),
          ramp("s", cal::Mode::pure_shear, "", to, m)};
}

double param(const cal::Fit& f, const std::string& n) {
  for (const auto& p : f.params)
    if (p.name == n) return p.value;
  return NAN;
}
const cal::Param* find(const cal::Fit& f, const std::string& n) {
  for (const auto& p : f.params)
    if (p.name == n) return &p;
  return nullptr;
}

cal::Options opts(const std::string& base_model) {
  cal::Options o;
  o.base_model = base_model;
  o.held_out = false;
  return o;
}

// Closed forms (Yeoh 1993; Holzapfel, "Nonlinear Solid Mechanics" 2000, §7.2):
// P = 2 (l - l3^2/l) W1, W1 = C10 + 2 C20 (I1-3) + 3 C30 (I1-3)^2, with
// uniaxial I1 = l^2 + 2/l, l3^2/l = l^-2; equibiaxial 2 l^2 + l^-4, l^-5; pure shear
// l^2 + 1 + l^-2, l^-3.
double yeoh_closed(cal::Mode mode, double l, double c10, double c20, double c30) {
  double i1, k;
  if (mode == cal::Mode::uniaxial) {
    i1 = l * l + 2 / l;
    k = -2;
  } else if (mode == cal::Mode::equibiaxial) {
    i1 = 2 * l * l + std::pow(l, -4);
    k = -5;
  } else {
    i1 = l * l + 1 + 1 / (l * l);
    k = -3;
  }
  const double x = i1 - 3;
  return 2 * (l - std::pow(l, k)) * (c10 + 2 * c20 * x + 3 * c30 * x * x);
}

}  // namespace

TEST(BaseModels, NamesAndParameters) {
  EXPECT_EQ(cal::base_model_names().size(), 7u);
  EXPECT_TRUE(cal::is_base_model("ogden-3"));
  EXPECT_FALSE(cal::is_base_model("ogden-4"));
  EXPECT_EQ(cal::base_parameters("ogden-2").size(), 4u);
  EXPECT_EQ(cal::base_parameters("ogden-2")[2].first, "mu2_pa");
  EXPECT_EQ(cal::base_parameters("hgo").back().first, "fibre_angle_rad");
  EXPECT_TRUE(cal::base_parameters("neo").empty());
}

TEST(BaseModels, SimulateMatchesTheYeohClosedFormInEachMode) {
  const cal::Model m = base("yeoh-3", {12e3, -1.5e3, 0.8e3});
  for (const auto& t : three_modes(m, 1.6)) {
    for (size_t i = 0; i < t.stretch.size(); ++i) {
      const double want = yeoh_closed(t.mode, t.stretch[i], 12e3, -1.5e3, 0.8e3);
      EXPECT_NEAR(t.stress_pa[i], want, 1e-9 * (std::abs(want) + 1)) << cal::to_string(t.mode);
    }
  }
}

TEST(BaseModels, HgoUniaxialOffAxisSolvesTheLateralStretch) {
  // Fibre at 40 deg from the load: uniaxial is no longer l2 = l3; the lateral stress vanishes.
  const cal::Model m = base("hgo", {1.5e3, 2.3632e3, 0.8393, 40.0 * kPi / 180.0});
  const double l = 1.3;
  const double l2 = cal::detail::lateral_of(m, cal::Mode::uniaxial, l);
  EXPECT_GT(std::abs(l2 - 1 / std::sqrt(l)), 1e-3);
  const colonsim::HolzapfelGasserOgden swapped{1.5e3, 2.3632e3, 0.8393, 50.0 * kPi / 180.0};
  EXPECT_NEAR(colonsim::principal_nominal_stress(swapped, l2, l), 0.0, 1e-8);
  // A circumferential test sees the fibre at 90 - 40 = 50 deg from its load.
  const cal::Model c = cal::detail::oriented(m, "circumferential");
  EXPECT_NEAR(c.base_params[3], 50.0 * kPi / 180.0, 1e-15);
  EXPECT_NEAR(cal::detail::oriented(m, "axial").base_params[3], 40.0 * kPi / 180.0, 1e-15);
}

TEST(BaseModels, FitsRecoverKnownConstants) {
  struct Case {
    std::string model;
    std::vector<double> truth;
    double tol;  // relative
  };
  const std::vector<Case> cases = {{"yeoh-3", {12e3, -1.5e3, 0.8e3}, 1e-3},
                                   {"ogden-1", {20e3, 5.0}, 1e-3},
                                   {"gent", {20e3, 3.0}, 1e-3}};
  for (const auto& c : cases) {
    const auto tests = three_modes(base(c.model, c.truth));
    auto f = cal::fit_model(tests, "none", opts(c.model));
    ASSERT_TRUE(f.ok()) << c.model << ": " << f.error().message;
    const auto names = cal::base_parameters(c.model);
    ASSERT_EQ(f.value().params.size(), names.size());
    for (size_t i = 0; i < names.size(); ++i)
      EXPECT_NEAR(param(f.value(), names[i].first), c.truth[i], c.tol * std::abs(c.truth[i]) + 1)
          << c.model << " " << names[i].first;
    EXPECT_EQ(f.value().model.base_model, c.model);
    EXPECT_LT(f.value().stats.rmse_pa, 1e-4 * f.value().stats.rmse_pa + 1.0) << c.model;
  }
}

TEST(BaseModels, OgdenThreeTermsFitTreloarLikeData) {
  // Ogden (1972) Treloar set (mu alpha / 2 form, Pa): three modes to l = 1.5 are fitted to well
  // under 0.1 % of the peak stress (the three-term constants are not unique).
  const cal::Model m =
      base("ogden-3", {0.63e6 * 1.3 / 2, 1.3, 0.0012e6 * 5.0 / 2, 5.0, 0.01e6 * 2.0 / 2, -2.0});
  const auto tests = three_modes(m);
  auto f = cal::fit_model(tests, "none", opts("ogden-3"));
  ASSERT_TRUE(f.ok()) << f.error().message;
  double pmax = 0;
  for (const auto& t : tests)
    for (double p : t.stress_pa) pmax = std::max(pmax, std::abs(p));
  EXPECT_LT(f.value().stats.rmse_pa, 1e-3 * pmax);
  EXPECT_EQ(f.value().params.size(), 6u);
}

TEST(BaseModels, HgoWithTheFibreAngleFixedRecoversTheFibreConstants) {
  const double th = 29.0 * kPi / 180.0;
  const cal::Model m = base("hgo", {1.5e3, 2.3632e3, 0.8393, th});
  std::vector<cal::TestData> tests = {ramp("ax", cal::Mode::uniaxial, "axial", 1.5, m),
                                      ramp("ci", cal::Mode::uniaxial, "circumferential", 1.5, m),
                                      ramp("eb", cal::Mode::equibiaxial, "", 1.4, m)};
  cal::Options o = opts("hgo");
  o.fixed["fibre_angle_rad"] = th;
  auto f = cal::fit_model(tests, "none", o);
  ASSERT_TRUE(f.ok()) << f.error().message;
  EXPECT_NEAR(param(f.value(), "c10_pa"), 1.5e3, 2.0);
  EXPECT_NEAR(param(f.value(), "k1_fibre_pa"), 2.3632e3, 5.0);
  EXPECT_NEAR(param(f.value(), "k2_fibre"), 0.8393, 3e-3);
  const cal::Param* a = find(f.value(), "fibre_angle_rad");
  ASSERT_NE(a, nullptr);
  EXPECT_TRUE(a->fixed);
  EXPECT_DOUBLE_EQ(a->value, th);
  EXPECT_EQ(a->std_error, 0.0);
  EXPECT_EQ(f.value().stats.n_params, 3);
}

TEST(BaseModels, FixedParameterIsHeldAndLeavesTheUncertainty) {
  syn::Rng rng(3);
  const cal::Model m = base("yeoh-3", {12e3, -1.5e3, 0.8e3});
  std::vector<cal::TestData> tests;
  for (const auto& t : three_modes(m)) {
    cal::TestData n = t;
    for (double& v : n.stress_pa) v += 20.0 * rng.normal();
    tests.push_back(n);
  }
  cal::Options o = opts("yeoh-3");
  o.fixed["c30_pa"] = 0.5e3;
  auto held = cal::fit_model(tests, "none", o);
  auto free = cal::fit_model(tests, "none", opts("yeoh-3"));
  ASSERT_TRUE(held.ok() && free.ok());
  const cal::Param* c30 = find(held.value(), "c30_pa");
  ASSERT_NE(c30, nullptr);
  EXPECT_EQ(c30->value, 0.5e3);
  EXPECT_TRUE(c30->fixed);
  EXPECT_EQ(c30->std_error, 0.0);
  EXPECT_FALSE(c30->at_bound);
  EXPECT_EQ(held.value().stats.n_params, 2);
  EXPECT_EQ(free.value().stats.n_params, 3);
  EXPECT_NEAR(param(free.value(), "c30_pa"), 0.8e3, 0.2e3);
  EXPECT_FALSE(find(free.value(), "c30_pa")->fixed);
  EXPECT_GT(find(free.value(), "c30_pa")->std_error, 0.0);
  // The free parameters keep a finite, positive error; the held one has no correlation.
  EXPECT_GT(find(held.value(), "c10_pa")->std_error, 0.0);
  EXPECT_TRUE(std::isnan(held.value().correlation[0][2]));
}

TEST(BaseModels, UnknownBaseModelOrFixedNameIsRefused) {
  const auto tests = three_modes(base("gent", {20e3, 3.0}));
  auto a = cal::fit_model(tests, "none", opts("neo-hooke"));
  ASSERT_FALSE(a.ok());
  EXPECT_NE(a.error().message.find("unknown base model"), std::string::npos);
  cal::Options o = opts("gent");
  o.fixed["c20_pa"] = 1.0;  // Yeoh's, not Gent's
  auto b = cal::fit_model(tests, "none", o);
  ASSERT_FALSE(b.ok());
  EXPECT_NE(b.error().message.find("c20_pa"), std::string::npos);
}

TEST(BaseModels, WeightTwoIsTheTestCountedTwice) {
  // Weighted least squares: Σ_tests w Σ_points r². A weight of 2 on test A gives the same
  // optimum as A listed twice.
  const cal::TestData a = ramp("a", cal::Mode::uniaxial, "", 1.5, base("gent", {20e3, 3.0}));
  const cal::TestData b = ramp("b", cal::Mode::uniaxial, "", 1.5, base("gent", {30e3, 1.5}));
  cal::TestData a2 = a;
  a2.weight = 2.0;
  cal::TestData a_copy = a;
  a_copy.name = "a-copy";
  auto w = cal::fit_model({a2, b}, "none", opts("gent"));
  auto d = cal::fit_model({a, a_copy, b}, "none", opts("gent"));
  auto u = cal::fit_model({a, b}, "none", opts("gent"));
  ASSERT_TRUE(w.ok() && d.ok() && u.ok());
  for (const char* n : {"mu_pa", "jm_gent"}) {
    EXPECT_NEAR(param(w.value(), n), param(d.value(), n), 1e-5 * std::abs(param(d.value(), n)))
        << n;
  }
  EXPECT_GT(std::abs(param(w.value(), "mu_pa") - param(u.value(), "mu_pa")),
            1e-3 * param(u.value(), "mu_pa"));
  // A heavy weight pulls the fit onto its test.
  cal::TestData a100 = a;
  a100.weight = 1e4;
  auto h = cal::fit_model({a100, b}, "none", opts("gent"));
  ASSERT_TRUE(h.ok());
  EXPECT_LT(h.value().test_rmse_pa[0], 0.05 * u.value().test_rmse_pa[0]);
}

TEST(BaseModels, NonPositiveWeightIsRefused) {
  cal::TestData a = ramp("a", cal::Mode::uniaxial, "", 1.5, base("gent", {20e3, 3.0}));
  a.weight = 0.0;
  EXPECT_FALSE(cal::fit_model({a}, "none", opts("gent")).ok());
}

TEST(BaseModels, CalibrateDeliversTheBaseModelAsTheMaterial) {
  const cal::Model m = base("yeoh-3", {12e3, -1.5e3, 0.8e3});
  auto tests = three_modes(m);
  syn::Rng rng(7);
  for (auto& t : tests)
    for (double& v : t.stress_pa) v += 10.0 * rng.normal();
  cal::Options o;
  o.base_model = "yeoh-3";
  o.multistart = 2;
  auto r = cal::calibrate(tests, o);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(r.value().material.base_model, "yeoh-3");
  ASSERT_EQ(r.value().material.base_params.size(), 3u);
  EXPECT_NEAR(r.value().material.base_params[0], 12e3, 0.05 * 12e3);
  const colonsim::MaterialSpec s = cal::to_material_spec(r.value().material, "x");
  EXPECT_EQ(s.model, "yeoh-3");
  EXPECT_EQ(s.base_params, r.value().material.base_params);
  EXPECT_EQ(s.c10_pa, 0.0);
}
