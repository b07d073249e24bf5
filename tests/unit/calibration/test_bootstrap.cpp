// The AR(1)-sieve residual bootstrap of the selected fit (docs/calibration.md §2, "Bootstrap"):
// interval coverage under autocorrelated noise, the 95 % prediction band against fresh noisy
// points, reproducibility with a seed, and the band in the report's curves and in --predict.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"

#include "colonsim/calibration.hpp"
#include "colonsim/jobs/calibration_io.hpp"
#include "unit/calibration/synthetic.hpp"

namespace cal = colonsim::calibration;
namespace syn = colonsim::calibration::synthetic;
using cal::Mode;
using nlohmann::json;

namespace {

/// he2019 in `mode` to `lmax` (n points from λ slightly above 1) with AR(1) noise of coefficient
/// rho and marginal s.d. sigma_rel × peak.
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

/// The base MR3 alone, no held-out folds: the cheap model of these tests.
cal::Options base_only() {
  cal::Options o;
  o.auto_effects = false;
  o.effects = {};
  o.held_out = false;
  o.multistart = 1;
  return o;
}

std::string write(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

}  // namespace

// Checks: over 100 seeds of he2019 uniaxial + equibiaxial data (60 points each) with AR(1) noise
// of ρ 0.7 and 1 % of the peak, the bootstrap 95 % interval (200 refits) of C01 and of C11
// holds the truth in 88–100 of the seeds (95 % ± 3 binomial s.d. of 100 seeds, 2.2 each), and
// its mean width is that of ±1.96 × the spread of the estimates over the seeds within 25 %
// (too narrow or too wide both fail). The 95 % band of each seed holds 93–97 % of a fresh noisy
// repetition of the same tests, pooled over the seeds (12 000 points; AR(1) correlation leaves
// about 12 000/5.7 independent ones, s.d. 0.5 %, and each seed's own fit error moves all its
// points together).
TEST(Bootstrap, IntervalsAndBandCoverUnderAutocorrelatedNoise) {
  const cal::Model truth = syn::he2019();
  const int kSeeds = 100;
  int cover_c01 = 0, cover_c11 = 0, band_in = 0, band_n = 0;
  double w01 = 0, w11 = 0, s01 = 0, s11 = 0, ss01 = 0, ss11 = 0;
  const cal::Options o = base_only();
  for (uint64_t seed = 1; seed <= kSeeds; ++seed) {
    syn::Rng rng(seed);
    const auto u = ar1_test(Mode::uniaxial, 1.6, 61, 0.01, 0.7, rng);
    const auto b = ar1_test(Mode::equibiaxial, 1.3, 61, 0.01, 0.7, rng);
    auto r = cal::calibrate({u, b}, o);
    ASSERT_TRUE(r) << r.error().message;
    const cal::Report& rep = r.value();
    ASSERT_EQ(rep.bootstrap.resamples, 200);
    ASSERT_GE(rep.bootstrap.refits, 195);
    const auto& p = rep.base.params;
    ASSERT_EQ(p.size(), 3u);
    cover_c01 += p[1].boot_ci95_lower <= truth.c01_pa && truth.c01_pa <= p[1].boot_ci95_upper;
    cover_c11 += p[2].boot_ci95_lower <= truth.c11_pa && truth.c11_pa <= p[2].boot_ci95_upper;
    w01 += p[1].boot_ci95_upper - p[1].boot_ci95_lower;
    w11 += p[2].boot_ci95_upper - p[2].boot_ci95_lower;
    s01 += p[1].value;
    ss01 += p[1].value * p[1].value;
    s11 += p[2].value;
    ss11 += p[2].value * p[2].value;
    // A fresh repetition of both tests (new noise, same protocol) against the band.
    syn::Rng fresh(1000 + seed);
    const auto u2 = ar1_test(Mode::uniaxial, 1.6, 61, 0.01, 0.7, fresh);
    const auto b2 = ar1_test(Mode::equibiaxial, 1.3, 61, 0.01, 0.7, fresh);
    const cal::TestData* again[] = {&u2, &b2};
    for (int t = 0; t < 2; ++t) {
      for (size_t i = 0; i < again[t]->stress_pa.size(); ++i) {
        const double y = again[t]->stress_pa[i];
        band_in += rep.bootstrap.band_lower_pa[t][i] <= y && y <= rep.bootstrap.band_upper_pa[t][i];
        ++band_n;
      }
    }
  }
  const double sd01 = std::sqrt((ss01 - s01 * s01 / kSeeds) / (kSeeds - 1));
  const double sd11 = std::sqrt((ss11 - s11 * s11 / kSeeds) / (kSeeds - 1));
  const double width01 = w01 / kSeeds / (2 * 1.96 * sd01);
  const double width11 = w11 / kSeeds / (2 * 1.96 * sd11);
  const double band = static_cast<double>(band_in) / band_n;
  std::printf(
      "bootstrap coverage C01 %d %%, C11 %d %%; mean width / (2 x 1.96 s.d. of the estimates) "
      "C01 %.3f, C11 %.3f; band holds %.2f %% of %d fresh points\n",
      cover_c01, cover_c11, width01, width11, 100 * band, band_n);
  EXPECT_GE(cover_c01, 88);
  EXPECT_GE(cover_c11, 88);
  EXPECT_NEAR(width01, 1.0, 0.25);
  EXPECT_NEAR(width11, 1.0, 0.25);
  EXPECT_GE(band, 0.93);
  EXPECT_LE(band, 0.97);
}

// Checks: the same bootstrap_seed gives the same intervals and band to the last bit; another
// seed gives other draws (intervals differ) of the same size (within 25 %).
TEST(Bootstrap, ReproducibleWithItsSeed) {
  syn::Rng rng(7);
  const auto u = ar1_test(Mode::uniaxial, 1.6, 61, 0.01, 0.7, rng);
  const auto b = ar1_test(Mode::equibiaxial, 1.3, 61, 0.01, 0.7, rng);
  cal::Options o = base_only();
  o.bootstrap_resamples = 100;
  auto r1 = cal::calibrate({u, b}, o);
  auto r2 = cal::calibrate({u, b}, o);
  o.bootstrap_seed = 2;
  auto r3 = cal::calibrate({u, b}, o);
  ASSERT_TRUE(r1 && r2 && r3);
  const auto &p1 = r1.value().base.params, &p2 = r2.value().base.params,
             &p3 = r3.value().base.params;
  for (size_t i = 0; i < p1.size(); ++i) {
    EXPECT_EQ(p1[i].boot_ci95_lower, p2[i].boot_ci95_lower) << p1[i].name;
    EXPECT_EQ(p1[i].boot_ci95_upper, p2[i].boot_ci95_upper) << p1[i].name;
    // (a lower end on the bound 0, e.g. C10, is the same for both seeds)
    EXPECT_TRUE(p1[i].boot_ci95_lower != p3[i].boot_ci95_lower ||
                p1[i].boot_ci95_upper != p3[i].boot_ci95_upper)
        << p1[i].name;
    const double w1 = p1[i].boot_ci95_upper - p1[i].boot_ci95_lower;
    const double w3 = p3[i].boot_ci95_upper - p3[i].boot_ci95_lower;
    EXPECT_NEAR(w3 / w1, 1.0, 0.25) << p1[i].name;
  }
  EXPECT_EQ(r1.value().bootstrap.band_lower_pa, r2.value().bootstrap.band_lower_pa);
  EXPECT_EQ(r1.value().bootstrap.band_upper_pa, r2.value().bootstrap.band_upper_pa);
  EXPECT_EQ(r1.value().bootstrap.seed, 1u);
  EXPECT_EQ(r3.value().bootstrap.seed, 2u);
  // bootstrap_resamples 0 turns it off: no intervals, no band.
  o.bootstrap_resamples = 0;
  auto r0 = cal::calibrate({u, b}, o);
  ASSERT_TRUE(r0);
  EXPECT_EQ(r0.value().bootstrap.resamples, 0);
  EXPECT_TRUE(std::isnan(r0.value().base.params[0].boot_ci95_lower));
}

// Checks: the report's curves carry band95_lower_pa ≤ selected_pa ≤ band95_upper_pa at every
// point, the selected fit has bootstrap_ci95 beside ci95, and `colonsim calibrate --predict`
// prints the band (JSON: band95_lower_pa, band95_upper_pa, as long as nominal_stress_pa, around
// it; the terminal table on stderr), wider than the noise alone (±1.96 noise_sd_pa).
TEST(Bootstrap, BandInCurvesAndInPredict) {
  syn::Rng rng(11);
  const auto u = ar1_test(Mode::uniaxial, 1.6, 41, 0.01, 0.5, rng);
  const auto e = ar1_test(Mode::equibiaxial, 1.3, 41, 0.01, 0.5, rng);
  std::string csv_u = "stretch,stress_Pa\n", csv_e = csv_u;
  for (size_t i = 0; i < u.stretch.size(); ++i) {
    csv_u += std::to_string(u.stretch[i]) + "," + std::to_string(u.stress_pa[i]) + "\n";
    csv_e += std::to_string(e.stretch[i]) + "," + std::to_string(e.stress_pa[i]) + "\n";
  }
  const json cols = {{"stretch", "stretch"}, {"stress", "stress_Pa"}};
  const json req = {{"tests",
                     {{{"name", "u"}, {"mode", "uniaxial"}, {"csv", csv_u}, {"columns", cols}},
                      {{"name", "e"}, {"mode", "equibiaxial"}, {"csv", csv_e}, {"columns", cols}}}},
                    {"effects", json::array()},
                    {"options", {{"bootstrap_resamples", 120}, {"bootstrap_seed", 5}}}};
  const std::string req_path = write("boot_req.json", req.dump());
  const auto ok = colonsim::test_support::run_cli("calibrate --request " + req_path + " --json");
  ASSERT_EQ(ok.status, 0);
  const json rep = json::parse(ok.stdout_text);
  ASSERT_TRUE(rep.contains("bootstrap"));
  EXPECT_EQ(rep["bootstrap"]["method"], "ar1_sieve_residual");
  EXPECT_EQ(rep["bootstrap"]["resamples"], 120);
  EXPECT_EQ(rep["bootstrap"]["seed"], 5);
  EXPECT_EQ(rep["bootstrap"]["materials"].size(), rep["bootstrap"]["refits"].get<size_t>());
  ASSERT_TRUE(rep["base"].contains("bootstrap_ci95"));
  for (auto it = rep["base"]["params"].begin(); it != rep["base"]["params"].end(); ++it) {
    const auto& bc = rep["base"]["bootstrap_ci95"][it.key()];
    EXPECT_LE(bc[0].get<double>(), bc[1].get<double>()) << it.key();
  }
  for (const auto& c : rep["curves"]) {
    ASSERT_TRUE(c.contains("band95_lower_pa") && c.contains("band95_upper_pa"));
    ASSERT_EQ(c["band95_lower_pa"].size(), c["selected_pa"].size());
    for (size_t i = 0; i < c["selected_pa"].size(); ++i) {
      EXPECT_LT(c["band95_lower_pa"][i].get<double>(), c["selected_pa"][i].get<double>());
      EXPECT_GT(c["band95_upper_pa"][i].get<double>(), c["selected_pa"][i].get<double>());
    }
  }
  const std::string rep_path = write("boot_report.json", rep.dump());
  const std::string prot =
      write("boot_prot.json", R"({"mode": "uniaxial", "stretch": [1.1, 1.5]})");
  const auto p = colonsim::test_support::run_cli("calibrate --predict " + rep_path +
                                                 " --protocol " + prot + " --json");
  ASSERT_EQ(p.status, 0);
  const json pj = json::parse(p.stdout_text);
  ASSERT_TRUE(pj.contains("band95_lower_pa") && pj.contains("band95_upper_pa"));
  ASSERT_EQ(pj["band95_lower_pa"].size(), 2u);
  const double noise = rep["bootstrap"]["noise_sd_pa"].get<double>();
  for (size_t i = 0; i < 2; ++i) {
    const double y = pj["nominal_stress_pa"][i].get<double>();
    const double lo = pj["band95_lower_pa"][i].get<double>(),
                 hi = pj["band95_upper_pa"][i].get<double>();
    EXPECT_LT(lo, y);
    EXPECT_GT(hi, y);
    EXPECT_GT(hi - lo, 2 * 1.96 * noise);  // the fit's own spread adds to the noise
    EXPECT_LT(hi - lo, 2 * 1.96 * noise * 3);
  }
  // The terminal form: a table with the band on stderr.
  const std::string err = ::testing::TempDir() + "boot_predict.err";
  const std::string cmd = std::string(COLONSIM_BINARY) + " calibrate --predict " + rep_path +
                          " --protocol " + prot + " > /dev/null 2> " + err;
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream in(err);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("lower_pa"), std::string::npos) << text;
  EXPECT_NE(text.find("95 % band"), std::string::npos) << text;
  // A report without a bootstrap (stored before it existed) predicts without a band.
  json old = rep;
  old.erase("bootstrap");
  const std::string old_path = write("boot_report_old.json", old.dump());
  const auto q = colonsim::test_support::run_cli("calibrate --predict " + old_path +
                                                 " --protocol " + prot + " --json");
  ASSERT_EQ(q.status, 0);
  EXPECT_FALSE(json::parse(q.stdout_text).contains("band95_lower_pa"));
}
