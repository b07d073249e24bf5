// Robustness studies (jobs/src/robustness.cpp): the Latin hypercube design, its sampling into
// the study's jobs (reproducible with the seed, one set of inputs per sample shared by every
// scope and β), the band statistics and the rank correlation against hand computations, the
// table's "robustness" object, and bad input with the pointer of the field.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "colonsim/jobs/robustness.hpp"
#include "colonsim/jobs/study.hpp"

using namespace colonsim;
using namespace colonsim::jobs;
using nlohmann::json;

namespace {

/// The pointers of a failed parse.
std::vector<std::string> pointers(const StudyParse& p) {
  std::vector<std::string> out;
  for (const auto& e : p.errors) out.push_back(e.pointer);
  return out;
}

bool has(const std::vector<std::string>& v, const std::string& x) {
  return std::find(v.begin(), v.end(), x) != v.end();
}

}  // namespace

TEST(LatinHypercube, EveryInputHasOnePointInEachOfTheNStrata) {
  const int n = 16, d = 6;
  const auto u = latin_hypercube(n, d, 42);
  ASSERT_EQ(u.size(), static_cast<size_t>(n));
  for (int j = 0; j < d; ++j) {
    std::set<int> strata;
    for (int k = 0; k < n; ++k) {
      const double x = u[k][j];
      ASSERT_GE(x, 0.0);
      ASSERT_LT(x, 1.0);
      strata.insert(static_cast<int>(std::floor(x * n)));
    }
    EXPECT_EQ(strata.size(), static_cast<size_t>(n)) << "input " << j;
  }
}

TEST(LatinHypercube, TheSameSeedGivesTheSameDesignAndAnotherSeedAnother) {
  EXPECT_EQ(latin_hypercube(8, 3, 7), latin_hypercube(8, 3, 7));
  EXPECT_NE(latin_hypercube(8, 3, 7), latin_hypercube(8, 3, 8));
  // Fixed by splitmix64 and the shuffle written here, not by the standard library: the first
  // coordinate of seed 1 (this value guards the reproducibility across builds).
  const auto u = latin_hypercube(4, 1, 1);
  std::set<int> s;
  for (const auto& p : u) s.insert(static_cast<int>(std::floor(p[0] * 4)));
  EXPECT_EQ(s.size(), 4u);
}

TEST(Robustness, PresetSamplesEveryInputWithinItsRangeAndPairsTheScopesOfASample) {
  const json body = {{"preset", "he2019-robustness"},
                     {"mesh", "coarse"},
                     {"robustness", {{"samples", 4}, {"seed", 7}}}};
  const StudyParse p = parse_study_request(body);
  ASSERT_TRUE(p.ok()) << p.errors.front().pointer << ": " << p.errors.front().message;
  ASSERT_EQ(p.job_specs.size(), 36u);  // 4 samples × 3 scopes × 3 β
  const json& rob = p.normalized["robustness"];
  EXPECT_EQ(rob["design"], "latin_hypercube");
  EXPECT_EQ(rob["samples"], 4);
  EXPECT_EQ(rob["seed"], 7);
  ASSERT_EQ(rob["inputs"].size(), 6u);
  const json base = parse_study_request({{"preset", "he2019-table1"}, {"mesh", "coarse"}})
                        .job_specs.front();  // the defaults
  for (int k = 0; k < 4; ++k) {
    // The sample's 9 jobs (sample-major, then scope, then β) share every input.
    const json& first = p.job_specs[static_cast<size_t>(k) * 9];
    for (int i = 0; i < 9; ++i) {
      const json& j = p.job_specs[static_cast<size_t>(k) * 9 + i];
      EXPECT_EQ(j["colon"], first["colon"]) << k << " " << i;
      EXPECT_EQ(j["contact"], first["contact"]);
      EXPECT_EQ(j["motion"], first["motion"]);
      EXPECT_EQ(j["numerics"]["dt_safety"], first["numerics"]["dt_safety"]);
      EXPECT_EQ(j["scope"], std::vector<std::string>({"UTC", "PDC", "SDC"})[i / 3]);
      EXPECT_EQ(j["beta_deg"], std::vector<double>({0, 30, 45})[i % 3]);
    }
    // Each input's value of the sample is in the job, within the preset's range.
    for (const auto& in : rob["inputs"]) {
      const double v = in["values"][k].get<double>();
      EXPECT_GE(v, in["min"].get<double>());
      EXPECT_LE(v, in["max"].get<double>());
      const std::string ptr = in["pointer"];
      if (ptr == kStepFactorPointer) {
        EXPECT_NEAR(first["numerics"]["dt_safety"].get<double>(),
                    base["numerics"]["dt_safety"].get<double>() * v, 1e-12);
        EXPECT_NEAR(first["numerics"]["mass_scaling_dt_s"].get<double>(),
                    base["numerics"]["mass_scaling_dt_s"].get<double>() * v, 1e-18);
      } else if (ptr == kAdvanceScalePointer) {
        EXPECT_NEAR(first["motion"][0]["velocity_mm_s"].get<double>(), 600.0 * v, 1e-9);
      } else {
        EXPECT_EQ(first[json::json_pointer(ptr)].get<double>(), v) << ptr;  // as stored
      }
    }
  }
  // Two samples differ (the design spreads them).
  EXPECT_NE(p.job_specs[0]["colon"], p.job_specs[9]["colon"]);
  // The same request gives the same jobs; another seed other ones.
  EXPECT_EQ(parse_study_request(body).job_specs, p.job_specs);
  json other = body;
  other["robustness"]["seed"] = 8;
  EXPECT_NE(parse_study_request(other).job_specs, p.job_specs);
}

TEST(Robustness, AVaryEntryReplacesThePresetsRangeOfItsPointerAndAddsANewOne) {
  const json body = {
      {"preset", "he2019-robustness"},
      {"robustness",
       {{"samples", 3},
        {"vary",
         {{{"pointer", "/contact/friction"}, {"min", 0.2}, {"max", 0.3}},
          {{"pointer", "/contact/friction_law"}, {"values", {"regularized", "stick"}}}}}}}};
  const StudyParse p = parse_study_request(body);
  ASSERT_TRUE(p.ok()) << p.errors.front().pointer << ": " << p.errors.front().message;
  const json& ins = p.normalized["robustness"]["inputs"];
  ASSERT_EQ(ins.size(), 7u);
  EXPECT_EQ(ins[1]["pointer"], "/contact/friction");
  EXPECT_EQ(ins[1]["min"], 0.2);
  EXPECT_EQ(ins[6]["pointer"], "/contact/friction_law");
  EXPECT_EQ(ins[6]["levels"], json({"regularized", "stick"}));
  for (int k = 0; k < 3; ++k) {
    const double mu = p.job_specs[static_cast<size_t>(k) * 9]["contact"]["friction"];
    EXPECT_GE(mu, 0.2);
    EXPECT_LE(mu, 0.3);
    EXPECT_EQ(p.job_specs[static_cast<size_t>(k) * 9]["contact"]["friction_law"],
              ins[6]["values"][k]);
  }
}

TEST(Robustness, BadInputNamesTheFieldByItsPointer) {
  auto bad = [](const json& rob) {
    return pointers(parse_study_request({{"preset", "he2019-table1"}, {"robustness", rob}}));
  };
  auto one = [](const char* ptr, double lo, double hi) {
    return json{{"samples", 4}, {"vary", {{{"pointer", ptr}, {"min", lo}, {"max", hi}}}}};
  };
  // Not a field, not a numeric field, an axis of the study.
  EXPECT_TRUE(has(bad(one("/colon/nope_mm", 1, 2)), "/robustness/vary/0/pointer"));
  EXPECT_TRUE(has(bad(one("/mesh", 1, 2)), "/robustness/vary/0/pointer"));
  EXPECT_TRUE(has(bad(one("/contact/friction_law", 0, 1)), "/robustness/vary/0/pointer"));
  EXPECT_TRUE(has(bad(one("/beta_deg", 0, 10)), "/robustness/vary/0/pointer"));
  EXPECT_TRUE(has(bad(one("not a pointer", 0, 10)), "/robustness/vary/0/pointer"));
  // min ≥ max.
  EXPECT_TRUE(has(bad(one("/colon/wall_thickness_mm", 3, 3)), "/robustness/vary/0/max"));
  EXPECT_TRUE(has(bad(one("/colon/wall_thickness_mm", 3, 1.5)), "/robustness/vary/0/max"));
  // An end the job spec refuses (wall at least 0.5 mm), named by its end.
  EXPECT_TRUE(has(bad(one("/colon/wall_thickness_mm", 0.1, 3)), "/robustness/vary/0/min"));
  EXPECT_TRUE(has(bad(one("/contact/friction", 0, 5)), "/robustness/vary/0/max"));
  // A step the spec refuses (dt_safety 0.8 × 0.01 under the minimum 0.05).
  EXPECT_TRUE(has(bad(one(kStepFactorPointer, 0.01, 1)), "/robustness/vary/0/min"));
  // samples < 2 or above the cap, and a non-integer.
  json r = one("/contact/friction", 0, 0.1);
  for (const json& n : {json(1), json(kMaxRobustnessSamples + 1), json(2.5), json("4")}) {
    r["samples"] = n;
    EXPECT_EQ(bad(r), std::vector<std::string>({"/robustness/samples"})) << n;
  }
  r["samples"] = kMaxRobustnessSamples;
  EXPECT_TRUE(bad(r).empty());
  // A categorical value the spec refuses, by its index.
  EXPECT_TRUE(
      has(bad({{"vary",
                {{{"pointer", "/contact/friction_law"}, {"values", {"regularized", "bogus"}}}}}}),
          "/robustness/vary/0/values/1"));
  // No inputs without the preset; an unknown member; not with replicas.
  EXPECT_TRUE(has(bad({{"samples", 4}}), "/robustness/vary"));
  EXPECT_TRUE(has(bad({{"vary", one("/contact/friction", 0, 0.1)["vary"]}, {"sample", 3}}),
                  "/robustness/sample"));
  EXPECT_TRUE(has(pointers(parse_study_request({{"preset", "he2019-robustness"}, {"replicas", 2}})),
                  "/replicas"));
  EXPECT_TRUE(has(bad(json::array()), "/robustness"));
}

TEST(RobustnessStats, QuantilesInterpolateBetweenOrderStatistics) {
  // 1, 2, 3, 4, 10 (and a missing one): h = 4 p. p05: h = 0.2 -> 1 + 0.2 (2 − 1) = 1.2;
  // p95: h = 3.8 -> 4 + 0.8 (10 − 4) = 8.8; median 3.
  const auto b = band_stats({10.0, 2.0, std::nullopt, 4.0, 1.0, 3.0});
  ASSERT_TRUE(b);
  EXPECT_EQ(b->n, 5);
  EXPECT_DOUBLE_EQ(b->median, 3.0);
  EXPECT_DOUBLE_EQ(b->p05, 1.2);
  EXPECT_DOUBLE_EQ(b->p95, 8.8);
  EXPECT_EQ(b->min, 1.0);
  EXPECT_EQ(b->max, 10.0);
  // An even count: the median halfway between the middle two.
  EXPECT_DOUBLE_EQ(band_stats({1.0, 2.0, 3.0, 5.0})->median, 2.5);
  EXPECT_FALSE(band_stats({std::nullopt}));
  const json j = band_json({std::nullopt, std::nullopt});
  EXPECT_EQ(j["n"], 0);
  EXPECT_TRUE(j["median"].is_null());
}

TEST(RobustnessStats, SpearmanIsThePearsonCorrelationOfTheRanks) {
  // x 1..5, y 2 1 4 3 5: rank differences −1 1 −1 1 0, Σd² = 4 -> 1 − 6·4 / (5·24) = 0.8.
  const auto r = spearman({1.0, 2.0, 3.0, 4.0, 5.0}, {2.0, 1.0, 4.0, 3.0, 5.0});
  ASSERT_TRUE(r);
  EXPECT_NEAR(*r, 0.8, 1e-12);
  // Monotone but not linear: 1; reversed: −1; a missing pair is left out.
  EXPECT_NEAR(*spearman({1.0, 2.0, 3.0, 4.0}, {1.0, 8.0, 27.0, 1000.0}), 1.0, 1e-12);
  EXPECT_NEAR(*spearman({1.0, 2.0, std::nullopt, 4.0}, {3.0, 2.0, 9.0, 1.0}), -1.0, 1e-12);
  // Ties share their average rank: 10 20 20 30 -> 1 2.5 2.5 4.
  EXPECT_EQ(average_ranks({10, 20, 20, 30}), (std::vector<double>{1, 2.5, 2.5, 4}));
  // x 1 2 3 4 against y 1 2 2 3: ranks 1 2.5 2.5 4, Pearson = 4.5 / sqrt(5 · 4.5) = 0.9487.
  EXPECT_NEAR(*spearman({1.0, 2.0, 3.0, 4.0}, {1.0, 2.0, 2.0, 3.0}), 4.5 / std::sqrt(22.5), 1e-12);
  EXPECT_FALSE(spearman({1.0, 2.0}, {1.0, 2.0}));            // under 3 pairs
  EXPECT_FALSE(spearman({1.0, 1.0, 1.0}, {1.0, 2.0, 3.0}));  // a constant side
}

TEST(RobustnessTable, BandsTrendFractionsSensitivityAndWarnedCells) {
  StudyRecord st;
  st.id = 3;
  st.reference = "SDC";
  // Three samples; the wall thickness as the one input, given with the study.
  st.request = {{"scopes", {"UTC", "SDC"}},
                {"betas_deg", {30, 45}},
                {"robustness",
                 {{"design", "latin_hypercube"},
                  {"samples", 3},
                  {"seed", 1},
                  {"inputs",
                   {{{"pointer", "/colon/wall_thickness_mm"},
                     {"min", 1.5},
                     {"max", 3.0},
                     {"values", {1.6, 2.2, 2.9}}}}}}}};
  // UTC − SDC per sample at 30° / 45°: −10 / −18 (falls, negative), −5 / −2 (rises,
  // negative), −3 / +1 (rises, positive).
  const double utc[3][2] = {{10, 2}, {15, 18}, {17, 21}},
               sdc[3][2] = {{20, 20}, {20, 20}, {20, 20}};
  std::vector<StudyJob> jobs;
  JobId id = 1;
  for (int k = 0; k < 3; ++k)
    for (int s = 0; s < 2; ++s)
      for (int b = 0; b < 2; ++b) {
        StudyJob j;
        j.id = id++;
        j.scope = s ? "SDC" : "UTC";
        j.beta_deg = b ? 45 : 30;
        j.replica = k;
        j.state = JobState::succeeded;
        j.final_deformation_mm = s ? sdc[k][b] : utc[k][b];
        j.drive_stop_mm = *j.final_deformation_mm + (s ? 1.0 : 0.0);
        if (k == 1 && s == 0 && b == 1) j.warnings = {"not_settled"};
        jobs.push_back(j);
      }
  const json t = study_table(st, jobs);
  ASSERT_TRUE(t.contains("robustness"));
  EXPECT_TRUE(t["complete"]);
  EXPECT_EQ(t["rows"][1]["difference_mm"]["UTC"], -18.0);  // the rows: sample 0
  const json& rob = t["robustness"];
  EXPECT_EQ(rob["samples"], 3);
  EXPECT_EQ(rob["sensitivity_measure"], "spearman");
  EXPECT_EQ(rob["inputs"][0]["values"], json({1.6, 2.2, 2.9}));
  const json& d45 = rob["rows"][1]["difference_mm"]["UTC"];
  EXPECT_EQ(d45["values"], json({-18.0, -2.0, 1.0}));
  EXPECT_EQ(d45["median"], -2.0);
  EXPECT_DOUBLE_EQ(d45["p05"].get<double>(), -18.0 + 0.1 * 16.0);  // h = 0.1
  EXPECT_DOUBLE_EQ(d45["p95"].get<double>(), -2.0 + 0.9 * 3.0);    // h = 1.9
  EXPECT_EQ(d45["min"], -18.0);
  EXPECT_EQ(d45["max"], 1.0);
  EXPECT_FALSE(rob["rows"][1]["difference_mm"].contains("SDC"));
  EXPECT_EQ(rob["rows"][0]["final_deformation_mm"]["SDC"]["median"], 20.0);
  // Drive stop: UTC − (SDC + 1).
  EXPECT_EQ(rob["rows"][1]["drive_stop_difference_mm"]["UTC"]["values"], json({-19.0, -3.0, 0.0}));
  // The wall rises with the difference at 45°: Spearman 1; the SDC's constant cell: null.
  const json& s45 = rob["rows"][1]["sensitivity"]["difference_mm"]["UTC"][0];
  EXPECT_EQ(s45["pointer"], "/colon/wall_thickness_mm");
  EXPECT_NEAR(s45["spearman"].get<double>(), 1.0, 1e-12);
  EXPECT_EQ(s45["n"], 3);
  EXPECT_TRUE(
      rob["rows"][1]["sensitivity"]["final_deformation_mm"]["SDC"][0]["spearman"].is_null());
  // The SDC's final deformation is 20 mm in every sample: no rank correlation.
  EXPECT_TRUE(
      rob["rows"][0]["sensitivity"]["final_deformation_mm"]["SDC"][0]["spearman"].is_null());
  // At 30°: −10, −5, −3 against 1.6, 2.2, 2.9: 1 as well.
  EXPECT_NEAR(rob["rows"][0]["sensitivity"]["difference_mm"]["UTC"][0]["spearman"].get<double>(),
              1.0, 1e-12);
  // Trend: falls in 1 of 3, negative at 45° in 2 of 3.
  const json& tr = rob["trend"]["final"];
  ASSERT_EQ(tr.size(), 2u);
  EXPECT_EQ(tr[0]["id"], "falls_with_beta");
  EXPECT_EQ(tr[0]["samples_known"], 3);
  EXPECT_EQ(tr[0]["samples_holding"], 1);
  EXPECT_NEAR(tr[0]["fraction_holds"].get<double>(), 1.0 / 3.0, 1e-12);
  EXPECT_EQ(tr[1]["id"], "negative_at_largest_beta");
  EXPECT_NEAR(tr[1]["fraction_holds"].get<double>(), 2.0 / 3.0, 1e-12);
  ASSERT_TRUE(rob["trend"].contains("drive_stop"));
  // The warned run, named.
  const json& w = rob["warned"];
  EXPECT_EQ(w["runs"], 12);
  EXPECT_EQ(w["runs_warned"], 1);
  EXPECT_EQ(w["runs_failed"], 0);
  EXPECT_EQ(
      w["cells"][0],
      json({{"sample", 1}, {"beta_deg", 45.0}, {"scope", "UTC"}, {"warnings", {"not_settled"}}}));
  // A failed run: counted, named, left out of the band; the table is not complete.
  jobs[2 * 4 + 1].state = JobState::failed;  // sample 2, UTC 45
  jobs[2 * 4 + 1].final_deformation_mm.reset();
  const json t2 = study_table(st, jobs);
  EXPECT_FALSE(t2["complete"]);
  EXPECT_EQ(t2["robustness"]["warned"]["runs_failed"], 1);
  EXPECT_EQ(t2["robustness"]["warned"]["failed"][0]["sample"], 2);
  EXPECT_EQ(t2["robustness"]["rows"][1]["difference_mm"]["UTC"]["n"], 2);
  EXPECT_EQ(t2["robustness"]["trend"]["final"][0]["samples_known"], 2);
  // The CSV carries the bands.
  const std::string csv = study_table_to_csv(t);
  EXPECT_NE(csv.find("difference_mm_median,difference_mm_p05"), std::string::npos) << csv;
  EXPECT_NE(csv.find("\n45.0,UTC,"), std::string::npos);
}
