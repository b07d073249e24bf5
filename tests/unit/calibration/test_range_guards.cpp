// Guards of docs/calibration.md, "Guards": physical ranges, a unit the data's magnitude
// contradicts, bounds scaled to the data, derived bounds widened and refitted, the offset
// artefact, residual_unexplained needing an error above the noise, the pooled held-out check
// and predictions outside the calibrated range.
#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "calibration/internal.hpp"
#include "colonsim/calibration.hpp"
#include "colonsim/jobs/calibration_io.hpp"
#include "unit/calibration/synthetic.hpp"

namespace cal = colonsim::calibration;
namespace syn = colonsim::calibration::synthetic;
using cal::Mode;
using nlohmann::json;

namespace {

/// he2019 uniaxial ramp 1 -> 1.6 (n points, no time) with `noise` × peak.
cal::TestData ramp(int n, double noise, uint64_t seed, const cal::Model& m = syn::he2019()) {
  syn::Rng rng(seed);
  syn::Protocol p;
  for (int i = 1; i < n; ++i) {
    p.t_s.push_back(i);
    p.stretch.push_back(1.0 + 0.6 * i / (n - 1));
  }
  return syn::make_test("u", Mode::uniaxial, "", p, m, noise, rng, false);
}

bool has_warning(const cal::Report& r, const std::string& text) {
  for (const auto& w : r.warnings) {
    if (w.find(text) != std::string::npos) return true;
  }
  return false;
}

double peak(const cal::TestData& t) {
  double p = 0;
  for (double v : t.stress_pa) p = std::max(p, std::abs(v));
  return p;
}

}  // namespace

// Checks: stresses of 1e305 Pa and a stretch of 30 are refused as outside the physical range of
// soft solids (exit 2 from the CLI), instead of a "calibrated" initial guess.
TEST(RangeGuards, StressAndStretchOutsidePhysicalRangesAreRefused) {
  cal::TestData t = ramp(21, 0.01, 1);
  cal::TestData huge = t;
  for (double& v : huge.stress_pa) v *= 1e300;
  auto r = cal::calibrate({huge}, cal::Options{});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "invalid_model");
  EXPECT_NE(r.error().message.find("physical_range"), std::string::npos) << r.error().message;
  cal::TestData far = t;
  far.stretch.back() = 30.0;
  r = cal::calibrate({far}, cal::Options{});
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().message.find("physical_range"), std::string::npos) << r.error().message;
  EXPECT_TRUE(cal::calibrate({t}, cal::Options{}));
}

// Checks: kPa numbers declared as MPa (×1000) are fitted inside bounds scaled to the data's
// stress level (no ×10⁴ widening), and a unit_magnitude warning names the suspected unit; the
// he2019 data at their true scale give no such warning and keep the paper's bounds.
TEST(RangeGuards, AStressUnitTheMagnitudeContradictsWarns) {
  const cal::TestData t = ramp(25, 0.01, 3);
  cal::Options o;
  o.auto_effects = false;
  o.effects = {};
  auto ok = cal::calibrate({t}, o);
  ASSERT_TRUE(ok) << ok.error().message;
  EXPECT_FALSE(has_warning(ok.value(), "unit_magnitude"));
  EXPECT_DOUBLE_EQ(ok.value().mr3_bounds.at("c01_pa").upper, 0.06e6);
  cal::TestData mpa = t;
  for (double& v : mpa.stress_pa) v *= 1e3;
  auto r = cal::calibrate({mpa}, o);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(has_warning(r.value(), "unit_magnitude")) << r.value().warnings.size();
  EXPECT_TRUE(has_warning(r.value(), "declared as MPa"));
  EXPECT_FALSE(has_warning(r.value(), "ends on its bounds"));
  // The bounds grew with the data by a power of ten, not by the widening loop.
  EXPECT_GE(r.value().mr3_bounds.at("c01_pa").upper, 0.06e6 * 100);
  for (const auto& n : r.value().notes) EXPECT_EQ(n.find("widened"), std::string::npos) << n;
  // The fit scales with the data: C01 ×1000 within 1 %.
  EXPECT_NEAR(r.value().base.params[1].value / ok.value().base.params[1].value, 1e3, 10.0);
  // Pa numbers of a stiff rubber declared as... too soft: ×1e-5 gives a 2 Pa-level modulus.
  cal::TestData soft = t;
  for (double& v : soft.stress_pa) v *= 1e-5;
  auto s = cal::calibrate({soft}, o);
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_TRUE(has_warning(s.value(), "declared as Pa"));
}

// Checks: a load-cell zero offset (P_meas = P + P0, P0 = 5 % of the peak) is corrected as the
// `offset` measurement effect and stripped from the material, which then matches the true
// material at λ 1.1 within 10 %; it is never passed on as strain_stiffening. (Old code:
// strain_stiffening with a material 1.95× too stiff at λ 1.1.)
TEST(RangeGuards, ALoadCellOffsetIsAnArtefactNotAMaterialEffect) {
  for (uint64_t seed : {1u, 2u}) {
    cal::TestData t = ramp(41, 0.005, seed);
    const double p0 = 0.05 * peak(t);
    for (double& v : t.stress_pa) v += p0;
    auto r = cal::calibrate({t}, cal::Options{});
    ASSERT_TRUE(r) << r.error().message;
    const auto& rep = r.value();
    EXPECT_TRUE(rep.selected_effect == "offset" ||
                (rep.selected_effect == "none" && rep.residual_unexplained))
        << "seed " << seed << ": " << rep.selected_effect;
    EXPECT_EQ(rep.material.effect, "none") << "seed " << seed;
    if (rep.selected_effect == "offset") EXPECT_NEAR(rep.model.offset_pa / p0, 1.0, 0.1);
    const double truth =
        cal::nominal_stress(syn::he2019(), 1.1, cal::lateral_stretch(Mode::uniaxial, 1.1), false);
    const double got =
        cal::nominal_stress(rep.material, 1.1, cal::lateral_stretch(Mode::uniaxial, 1.1), false);
    EXPECT_NEAR(got / truth, 1.0, 0.1) << "seed " << seed;
  }
}

// Checks: the noise estimate of the data recovers the generating noise within 20 %, and is far
// below it on noise-free data; residual_unexplained is false on clean noisy and on noise-free
// data (structure without an error above 1.5× the noise), true on a softening no effect
// describes. (Old code: raised on clean and on noise-free data.)
TEST(RangeGuards, ResidualUnexplainedNeedsAnErrorAboveTheNoise) {
  for (uint64_t seed : {4u, 5u}) {
    const cal::TestData t = ramp(81, 0.01, seed);
    const double sigma = 0.01 * peak(t) / 1.0;
    EXPECT_NEAR(cal::noise_estimate({t}) / sigma, 1.0, 0.2) << "seed " << seed;
    auto r = cal::calibrate({t}, cal::Options{});
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_FALSE(r.value().residual_unexplained) << "seed " << seed;
  }
  const cal::TestData exact = ramp(81, 0.0, 1);
  EXPECT_LT(cal::noise_estimate({exact}), 1e-3 * peak(exact));
  auto r = cal::calibrate({exact}, cal::Options{});
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_FALSE(r.value().residual_unexplained);
  EXPECT_FALSE(has_warning(r.value(), "residual_unexplained"));
  // A softening of up to 35 % above λ 1.45 that no effect describes, 1 % noise.
  cal::TestData soft = ramp(61, 0.0, 1);
  syn::Rng rng(3);
  const double pk = peak(soft);
  for (size_t i = 0; i < soft.stretch.size(); ++i) {
    soft.stress_pa[i] *= 1.0 - 0.35 * (1.0 + std::tanh((soft.stretch[i] - 1.45) / 0.05)) / 2.0;
    soft.stress_pa[i] += 0.01 * pk * rng.normal();
  }
  auto s = cal::calibrate({soft}, cal::Options{});
  ASSERT_TRUE(s) << s.error().message;
  EXPECT_TRUE(s.value().residual_unexplained) << s.value().selected_effect;
  EXPECT_TRUE(has_warning(s.value(), "residual_unexplained"));
}

// Checks: with two tests the held-out verdict also compares the pooled error: per-test RMSE
// (candidate/base) 0.5 on a small test and 1.3 on a large one pass the geometric-mean ratio
// (0.81 ≤ 0.97) but pool to a worse error (the 17.2 vs 14.2 kPa), and are rejected;
// both better passes; with a third test the geometric mean alone decides.
TEST(RangeGuards, HeldOutWithTwoTestsComparesThePooledError) {
  const std::vector<int> n = {50, 50};
  const std::vector<bool> use = {true, true};
  cal::detail::HeldOutVerdict v = cal::detail::held_out_verdict({2.0, 19.5}, {4.0, 15.0}, n, use);
  EXPECT_LT(v.ratio, 0.97);
  EXPECT_GT(v.pooled_candidate_pa, v.pooled_base_pa);
  EXPECT_NE(v.failure.find("pooled held-out RMSE"), std::string::npos) << v.failure;
  // With three tests the geometric mean alone decides (a pooled error would let one
  // extrapolated test decide alone): the same two plus a neutral third pass.
  v = cal::detail::held_out_verdict({2.0, 19.5, 5.0}, {4.0, 15.0, 5.0}, {50, 50, 50},
                                    {true, true, true});
  EXPECT_TRUE(v.failure.empty()) << v.failure;
  v = cal::detail::held_out_verdict({2.0, 12.0}, {4.0, 15.0}, n, use);
  EXPECT_TRUE(v.failure.empty()) << v.failure;
  v = cal::detail::held_out_verdict({3.9, 14.9}, {4.0, 15.0}, n, use);
  EXPECT_NE(v.failure.find("ratio"), std::string::npos) << v.failure;
  v = cal::detail::held_out_verdict({NAN, 1.0}, {4.0, 15.0}, n, use);
  EXPECT_TRUE(std::isinf(v.ratio));
  EXPECT_NE(v.failure.find("could not be predicted"), std::string::npos) << v.failure;
}

// Checks: a candidate that ends on a bound the code derived (C01's 60 kPa: the base, C01 =
// 41 kPa, did not need more) has that bound widened and is refitted when the room lowers its AIC
// by more than 2, and is judged on the refit: accepted with C01 ≈ 130 kPa. Data: C01 = 150 kPa
// with Demiray stiffening (k1 45 kPa, k2 3), uniaxial to λ 1.6 only, 14 points, 0.5 % noise.
// (Old code: rejected because C01 ended on 60 kPa, report "none".)
TEST(RangeGuards, ADerivedBoundACandidateEndsOnIsWidenedAndRefitted) {
  cal::Model m;
  m.c10_pa = 0.0;
  m.c01_pa = 150e3;
  m.c11_pa = 0.0;
  m.effect = "strain_stiffening";
  m.k1_pa = 45e3;
  m.k2 = 3.0;
  syn::Rng rng(11);
  syn::Protocol p;
  for (int i = 1; i < 14; ++i) {
    p.t_s.push_back(i);
    p.stretch.push_back(1.0 + 0.6 * i / 13.0);
  }
  const cal::TestData t = syn::make_test("rubber", Mode::uniaxial, "", p, m, 0.005, rng, false);
  cal::Options o;
  o.auto_effects = false;
  o.effects = {"strain_stiffening"};
  auto r = cal::calibrate({t}, o);
  ASSERT_TRUE(r) << r.error().message;
  const auto& rep = r.value();
  EXPECT_LT(rep.base.params[1].value, 0.06e6);  // the base did not reach the bound
  ASSERT_EQ(rep.candidates.size(), 1u);
  const auto& c = rep.candidates[0];
  bool widened = false;
  for (const auto& n : rep.notes) {
    widened |= n.find("upper bound of c01_pa widened from 6e+04") != std::string::npos;
  }
  EXPECT_TRUE(widened);
  EXPECT_GT(c.fit.params[1].value, 0.06e6);
  EXPECT_GT(c.fit.params[1].upper, 0.06e6);
  EXPECT_TRUE(c.accepted) << c.reason;
  EXPECT_EQ(rep.selected_effect, "strain_stiffening");
}

// Checks: --predict beyond the calibrated stretch (λ 50 for data to 1.6) or at a rate outside
// the calibrated ones warns "outside_range"; inside, no warning.
TEST(RangeGuards, PredictOutsideTheCalibratedRangeWarns) {
  cal::TestData t = ramp(21, 0.01, 2);
  t.has_time = true;
  for (size_t i = 0; i < t.t_s.size(); ++i) t.t_s[i] = 0.5 * static_cast<double>(i);
  cal::Options o;
  o.auto_effects = false;
  o.effects = {};
  auto r = cal::calibrate({t}, o);
  ASSERT_TRUE(r) << r.error().message;
  const cal::CalibratedRange& g = r.value().range;
  EXPECT_DOUBLE_EQ(g.stretch_max, t.stretch.back());
  EXPECT_NEAR(g.rate_max_per_s, 0.06, 1e-9);  // 0.03 per row, 0.5 s per row
  const json rep = colonsim::jobs::report_to_json(r.value(), {t});
  auto inside = colonsim::jobs::predict(rep, {{"mode", "uniaxial"}, {"stretch", {1.0, 1.3, 1.6}}});
  ASSERT_TRUE(inside.ok());
  EXPECT_TRUE(inside.body["warnings"].empty()) << inside.body["warnings"].dump();
  auto far = colonsim::jobs::predict(rep, {{"mode", "uniaxial"}, {"stretch", {1.0, 10.0, 50.0}}});
  ASSERT_TRUE(far.ok());
  ASSERT_EQ(far.body["warnings"].size(), 1u) << far.body["warnings"].dump();
  EXPECT_NE(far.body["warnings"][0].get<std::string>().find("outside_range"), std::string::npos);
  auto fast = colonsim::jobs::predict(
      rep, {{"mode", "uniaxial"}, {"t_s", {0.0, 0.01, 0.02}}, {"stretch", {1.0, 1.3, 1.6}}});
  ASSERT_TRUE(fast.ok());
  ASSERT_EQ(fast.body["warnings"].size(), 1u) << fast.body["warnings"].dump();
  EXPECT_NE(fast.body["warnings"][0].get<std::string>().find("rate"), std::string::npos);
  auto eb = colonsim::jobs::predict(rep, {{"mode", "equibiaxial"}, {"stretch", {1.0, 1.3}}});
  ASSERT_TRUE(eb.ok());
  EXPECT_EQ(eb.body["warnings"].size(), 1u) << eb.body["warnings"].dump();
}
