// Studies (request validation, Table I) and the run files of `colonsim run` with their import.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

#include "colonsim/jobs/run_files.hpp"
#include "colonsim/jobs/study.hpp"

namespace fs = std::filesystem;
using namespace colonsim;
using namespace colonsim::jobs;
using nlohmann::json;

TEST(Study, PaperPresetExpandsToNineJobsWithReferenceSdc) {
  auto s = parse_study_request(json::parse(R"({"preset": "he2019-table1", "mesh": "coarse"})"));
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s.reference, "SDC");
  ASSERT_EQ(s.job_specs.size(), 9u);
  EXPECT_EQ(s.job_specs[0]["scope"], "UTC");
  EXPECT_EQ(s.job_specs[0]["beta_deg"], 0.0);
  EXPECT_EQ(s.job_specs[4]["scope"], "PDC");
  EXPECT_EQ(s.job_specs[4]["beta_deg"], 30.0);
  EXPECT_EQ(s.job_specs[8]["beta_deg"], 45.0);
  for (const auto& j : s.job_specs) {
    EXPECT_EQ(j["mesh"], "coarse");
    EXPECT_EQ(j["material"], "he2019");
  }
}

// The daemon starts a study's longest runs first (a 6 mm study on AMD EPYC, 2 cores: β = 0 runs
// 75-88 s, bent ones 156-229 s, the SDC the longest), so no long run starts last.
TEST(Study, DispatchOrderStartsTheLongestRunsFirst) {
  auto s = parse_study_request(json::parse(R"({"preset": "he2019-table1"})"));
  ASSERT_TRUE(s.ok());
  ASSERT_EQ(s.dispatch_order.size(), 9u);
  std::vector<std::string> got;
  for (size_t i : s.dispatch_order) {
    const json& j = s.job_specs.at(i);
    got.push_back(j["scope"].get<std::string>() + std::to_string(j["beta_deg"].get<int>()));
  }
  const std::vector<std::string> want = {"SDC45", "SDC30", "PDC45", "PDC30", "UTC45",
                                         "UTC30", "SDC0",  "PDC0",  "UTC0"};
  EXPECT_EQ(got, want);
  // A custom scope ranks by its diameter; ties keep their order.
  const auto o = longest_first_order({{9.2e-3, 0}, {20e-3, 30}, {9.2e-3, 30}, {9.2e-3, 30}});
  EXPECT_EQ(o, (std::vector<size_t>{1, 2, 3, 0}));
}

// A study's request (GET /studies/{id} "request") names a calibration as its jobs do: the id
// without leading zeros. Before, the request kept "calibration:007" beside jobs of
// "calibration:7".
TEST(Study, ACalibrationMaterialIsNamedAsItsJobsNameIt) {
  const CalibrationResolver resolver = [](const std::string& id) -> std::optional<MaterialSpec> {
    auto m = material_preset("he2019");
    m->name = "calibration:" + id;
    return m;
  };
  auto s = parse_study_request(json::parse(R"({"scopes": ["UTC"], "betas_deg": [0, 30],
      "material": "calibration:007"})"),
                               resolver);
  ASSERT_TRUE(s.ok()) << s.errors.front().message;
  EXPECT_EQ(s.normalized["material"], "calibration:7");
  for (const auto& j : s.job_specs) EXPECT_EQ(j["material"], "calibration:7");
  auto bad = parse_study_request(json::parse(R"({"scopes": ["UTC"], "betas_deg": [0, 30],
      "material": "calibration:+7"})"),
                                 resolver);
  ASSERT_EQ(bad.errors.size(), 1u);  // once, not once per job
  EXPECT_EQ(bad.errors.front().pointer, "/material");
}

TEST(Study, ReplicasRepeatEveryCellWithAScaledTimeStep) {
  auto s = parse_study_request(
      json::parse(R"({"scopes": ["UTC", "SDC"], "betas_deg": [0, 30], "replicas": 3})"));
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s.replicas, 3);
  EXPECT_EQ(s.normalized["replicas"], 3);
  ASSERT_EQ(s.job_specs.size(), 12u);  // replica-major: 3 × (2 scopes × 2 angles)
  // dt_safety default 0.8 × (1 − 0.05 k).
  EXPECT_DOUBLE_EQ(s.job_specs[0]["numerics"]["dt_safety"].get<double>(), 0.8);
  EXPECT_DOUBLE_EQ(s.job_specs[4]["numerics"]["dt_safety"].get<double>(), 0.8 * 0.95);
  EXPECT_DOUBLE_EQ(s.job_specs[11]["numerics"]["dt_safety"].get<double>(), 0.8 * 0.90);
  EXPECT_DOUBLE_EQ(s.job_specs[11]["numerics"]["mass_scaling_dt_s"].get<double>(),
                   0.90 * s.job_specs[0]["numerics"]["mass_scaling_dt_s"].get<double>());
  EXPECT_EQ(s.job_specs[4]["scope"], "UTC");
  EXPECT_EQ(s.job_specs[4]["beta_deg"], 0.0);
  // Without replicas the request is unchanged.
  auto one = parse_study_request(json::parse(R"({"preset": "he2019-table1"})"));
  EXPECT_EQ(one.replicas, 1);
  EXPECT_FALSE(one.normalized.contains("replicas"));
  for (const char* bad : {R"(0)", R"(9)", R"(1.5)", R"("2")"}) {
    auto b = parse_study_request(
        json::parse(std::string(R"({"preset": "he2019-table1", "replicas": )") + bad + "}"));
    ASSERT_FALSE(b.ok()) << bad;
    EXPECT_EQ(b.errors.front().pointer, "/replicas") << bad;
  }
}

TEST(Study, ApplyReplicaScalesTheStepAndTheMassScalingFloor) {
  NumericsSpec n;
  n.dt_safety = 0.8;
  n.mass_scaling_dt_s = 2e-5;
  EXPECT_FALSE(apply_replica(n, 2).has_value());
  EXPECT_DOUBLE_EQ(n.dt_safety, 0.8 * 0.9);
  EXPECT_DOUBLE_EQ(n.mass_scaling_dt_s, 2e-5 * 0.9);
  NumericsSpec off;
  off.mass_scaling_dt_s = 0.0;  // mass scaling off stays off
  EXPECT_FALSE(apply_replica(off, 1).has_value());
  EXPECT_EQ(off.mass_scaling_dt_s, 0.0);
  NumericsSpec low;
  low.dt_safety = kMinDtSafety;
  EXPECT_FALSE(apply_replica(low, 0).has_value());  // factor 1
  EXPECT_TRUE(apply_replica(low, 1).has_value());
  EXPECT_EQ(low.dt_safety, kMinDtSafety);  // unchanged on error
  auto bad = parse_study_request(json::parse(
      R"({"preset": "he2019-table1", "numerics": {"dt_safety": 0.05}, "replicas": 2})"));
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.errors.front().pointer, "/replicas");
}

TEST(Study, TableOfReplicasGivesMeanMinMaxPerCell) {
  StudyRecord st;
  st.id = 8;
  st.reference = "SDC";
  st.request = {{"scopes", {"UTC", "SDC"}}, {"betas_deg", {45}}, {"replicas", 2}};
  // Replica 0: UTC 10, SDC 30 (max 20 / 50); replica 1: UTC 14, SDC 26 (max 21 / 40).
  std::vector<StudyJob> jobs;
  const double fin[2][2] = {{10, 30}, {14, 26}}, mx[2][2] = {{20, 50}, {21, 40}};
  JobId id = 1;
  for (int k = 0; k < 2; ++k)
    for (int s = 0; s < 2; ++s) {
      StudyJob j;
      j.id = id++;
      j.scope = s ? "SDC" : "UTC";
      j.beta_deg = 45;
      j.replica = k;
      j.state = JobState::succeeded;
      j.final_deformation_mm = fin[k][s];
      j.max_deformation_mm = mx[k][s];
      j.drive_stop_mm = mx[k][s] - (s ? 9.0 : 5.0);  // SDC - 9, UTC - 5
      jobs.push_back(j);
    }
  const json t = study_table(st, jobs);
  EXPECT_TRUE(t["complete"]);
  const json& row = t["rows"][0];
  EXPECT_EQ(row["difference_mm"]["UTC"], -20.0);  // the main cells are replica 0's
  const json& r = row["replicas"];
  EXPECT_EQ(r["n"], 2);
  EXPECT_EQ(r["step_factor"][1], 0.95);
  // UTC − SDC: −20 and −12 -> mean −16; run maximum −30 and −19 -> mean −24.5.
  EXPECT_EQ(r["difference_mm"]["UTC"]["mean"], -16.0);
  EXPECT_EQ(r["difference_mm"]["UTC"]["min"], -20.0);
  EXPECT_EQ(r["difference_mm"]["UTC"]["max"], -12.0);
  // Sample standard deviation: sqrt((4² + 4²) / (2 − 1)) = 4√2.
  EXPECT_NEAR(r["difference_mm"]["UTC"]["sd"].get<double>(), 4.0 * std::sqrt(2.0), 1e-12);
  EXPECT_EQ(r["max_difference_mm"]["UTC"]["mean"], -24.5);
  // Drive stop: (20 - 5) - (50 - 9) = -26 and (21 - 5) - (40 - 9) = -15 -> mean -20.5.
  EXPECT_EQ(r["drive_stop_difference_mm"]["UTC"]["mean"], -20.5);
  EXPECT_EQ(r["drive_stop_difference_mm"]["UTC"]["values"], json({-26.0, -15.0}));
  EXPECT_EQ(r["final_deformation_mm"]["SDC"]["values"], json({30.0, 26.0}));
  EXPECT_FALSE(r["difference_mm"].contains("SDC"));
  // A replica without a result: null value, statistics over the rest, table incomplete.
  jobs[3].final_deformation_mm.reset();
  jobs[3].max_deformation_mm.reset();
  jobs[3].state = JobState::running;
  const json t2 = study_table(st, jobs);
  EXPECT_FALSE(t2["complete"]);
  const json& d2 = t2["rows"][0]["replicas"]["difference_mm"]["UTC"];
  EXPECT_TRUE(d2["values"][1].is_null());
  EXPECT_EQ(d2["mean"], -20.0);
  EXPECT_TRUE(d2["sd"].is_null());  // one value
  // A replica job the store did not return leaves its slot null and the table incomplete.
  jobs.pop_back();
  jobs.pop_back();
  const json t3 = study_table(st, jobs);
  EXPECT_FALSE(t3["complete"]);
  EXPECT_TRUE(t3["rows"][0]["replicas"]["final_deformation_mm"]["UTC"]["values"][1].is_null());
}

TEST(Study, ReferenceDefaultsToTheFirstScopeWithoutSdc) {
  auto s = parse_study_request(json::parse(R"({"scopes": ["PDC", "UTC"], "betas_deg": [10]})"));
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s.reference, "PDC");
}

// A custom calibre beside the presets (a designer's "10 mm against the PDC"): the object's
// "name" labels its Table I column, its other fields are a job's scope object, errors point into
// /scopes/i, and replicas repeat it like a preset.
TEST(Study, ACustomScopeIsAColumnUnderItsName) {
  auto s = parse_study_request(json::parse(
      R"({"scopes": [{"name": "D10", "diameter_mm": 10}, "PDC"], "betas_deg": [30],
          "reference": "PDC", "replicas": 2})"));
  ASSERT_TRUE(s.ok()) << s.errors.front().pointer << " " << s.errors.front().message;
  EXPECT_EQ(s.reference, "PDC");
  ASSERT_EQ(s.job_specs.size(), 4u);
  EXPECT_EQ(s.job_specs[0]["scope"]["diameter_mm"], 10.0);
  EXPECT_FALSE(s.job_specs[0]["scope"].contains("name"));
  EXPECT_EQ(s.job_specs[1]["scope"], "PDC");
  EXPECT_EQ(s.normalized["scopes"][0]["name"], "D10");
  EXPECT_EQ(study_scope_label(s.normalized["scopes"][0]), "D10");

  // The same through the store: the table's columns are the labels.
  std::string tmpl = (fs::temp_directory_path() / "colonsim-study-XXXXXX").string();
  const fs::path dir = mkdtemp(tmpl.data());
  {
    auto store = Store::open((dir / "jobs.db").string());
    ASSERT_TRUE(store);
    std::vector<SubmitRequest> reqs;
    for (const auto& j : s.job_specs) {
      SubmitRequest r;
      r.spec = j;
      reqs.push_back(r);
    }
    const auto out = store->create_study(s.normalized, s.reference, reqs, "", "h");
    ASSERT_TRUE(out.created);
    // Results by claim order: the custom scope 12 mm (+0.5 in replica 1), the PDC 20 mm.
    while (auto l = store->claim("local", "w", {"simulation"}, 30)) {
      const auto rec = store->get(l->id);
      ASSERT_TRUE(rec);
      const bool custom = rec->spec["scope"].is_object();
      const bool rep1 = rec->spec["numerics"]["dt_safety"].get<double>() < 0.8;
      ASSERT_TRUE(store->finish_succeeded(
          *l, {{"final_deformation_mm", (custom ? 12.0 : 20.0) + (rep1 ? 0.5 : 0.0)}}));
    }
    const auto st = store->study(out.id);
    ASSERT_TRUE(st);
    const auto jobs = load_study_jobs(*store, *st);
    ASSERT_EQ(jobs.size(), 4u);
    const json t = study_table(*st, jobs);
    EXPECT_TRUE(t["complete"]);
    ASSERT_EQ(t["rows"].size(), 1u);
    EXPECT_EQ(t["rows"][0]["final_deformation_mm"]["D10"], 12.0);
    EXPECT_EQ(t["rows"][0]["difference_mm"]["D10"], -8.0);
    EXPECT_EQ(t["rows"][0]["replicas"]["n"], 2);
    EXPECT_FALSE(t["trend"]["applicable"]);  // the paper's claim is against the SDC
  }
  fs::remove_all(dir);
}

TEST(Study, ACustomScopeNeedsALabelThatIsNotAPresetsName) {
  struct Case {
    const char* body;
    const char* pointer;
  };
  for (const Case& c : std::vector<Case>{
           {R"({"scopes": [{"diameter_mm": 10}], "betas_deg": [30]})", "/scopes/0/name"},
           {R"({"scopes": [{"name": "UTC", "diameter_mm": 10}], "betas_deg": [30]})",
            "/scopes/0/name"},
           {R"({"scopes": [{"name": "a b", "diameter_mm": 10}], "betas_deg": [30]})",
            "/scopes/0/name"},
           {R"({"scopes": ["SDC", {"name": "D10", "diameter_mm": 10}, {"name": "D10",
               "diameter_mm": 11}], "betas_deg": [30]})",
            "/scopes/2/name"},
           {R"({"scopes": ["SDC", {"name": "D10", "diameter_mm": 1}], "betas_deg": [30]})",
            "/scopes/1/diameter_mm"},
           {R"({"scopes": ["SDC", {"name": "D10", "diameter_mm": 10, "colour": 1}],
               "betas_deg": [30]})",
            "/scopes/1/colour"},
           {R"({"scopes": ["SDC", {"name": "D10"}], "betas_deg": [30]})", "/scopes/1/diameter_mm"},
           {R"({"scopes": ["XDC"], "betas_deg": [30]})", "/scopes/0"}}) {
    auto s = parse_study_request(json::parse(c.body));
    ASSERT_FALSE(s.ok()) << c.body;
    bool found = false;
    for (const auto& e : s.errors) found = found || e.pointer == c.pointer;
    EXPECT_TRUE(found) << c.body << ": first error " << s.errors.front().pointer << " "
                       << s.errors.front().message;
  }
}

TEST(Study, TableDifferencesAreScopeMinusReference) {
  StudyRecord st;
  st.id = 7;
  st.reference = "SDC";
  st.request = {
      {"preset", "he2019-table1"}, {"scopes", {"UTC", "PDC", "SDC"}}, {"betas_deg", {0, 30, 45}}};
  std::vector<StudyJob> jobs;
  JobId id = 1;
  for (const char* sc : {"UTC", "PDC", "SDC"}) {
    for (double b : {0.0, 30.0, 45.0}) {
      StudyJob j;
      j.id = id++;
      j.scope = sc;
      j.beta_deg = b;
      j.state = JobState::succeeded;
      j.final_deformation_mm = (sc[0] == 'U' ? 100.0 : sc[0] == 'P' ? 50.0 : 20.0) + b;
      j.max_deformation_mm = *j.final_deformation_mm + (sc[0] == 'S' ? 7.0 : 2.0);
      j.final_range_mm = 0.5 * b;
      j.drive_stop_mm = *j.final_deformation_mm + (sc[0] == 'S' ? 11.0 : 1.0);
      jobs.push_back(j);
    }
  }
  jobs.back().final_deformation_mm.reset();  // SDC at 45° not finished
  jobs.back().max_deformation_mm.reset();
  jobs.back().final_range_mm.reset();
  jobs.back().drive_stop_mm.reset();
  jobs.back().state = JobState::running;
  const json t = study_table(st, jobs);
  EXPECT_FALSE(t["complete"]);
  ASSERT_EQ(t["rows"].size(), 3u);
  EXPECT_EQ(t["rows"][0]["difference_mm"]["UTC"], 80.0);
  EXPECT_EQ(t["rows"][1]["difference_mm"]["PDC"], 30.0);
  EXPECT_TRUE(t["rows"][2]["difference_mm"]["UTC"].is_null());
  EXPECT_TRUE(t["rows"][2]["final_deformation_mm"]["SDC"].is_null());
  // Run maxima: (100 + 2) - (20 + 7) at 0°.
  EXPECT_EQ(t["rows"][0]["max_difference_mm"]["UTC"], 75.0);
  EXPECT_EQ(t["rows"][0]["max_deformation_mm"]["SDC"], 27.0);
  EXPECT_TRUE(t["rows"][2]["max_difference_mm"]["PDC"].is_null());
  // Each scope's settle range passes through; null while the job has no result.
  EXPECT_EQ(t["rows"][1]["final_range_mm"]["UTC"], 15.0);
  EXPECT_EQ(t["rows"][2]["final_range_mm"]["PDC"], 22.5);
  EXPECT_TRUE(t["rows"][2]["final_range_mm"]["SDC"].is_null());
  // At the drive stop: (50 + 30 + 1) - (20 + 30 + 11) at 30°.
  EXPECT_EQ(t["rows"][1]["drive_stop_difference_mm"]["PDC"], 20.0);
  EXPECT_EQ(t["rows"][1]["drive_stop_deformation_mm"]["SDC"], 61.0);
  EXPECT_TRUE(t["rows"][2]["drive_stop_difference_mm"]["UTC"].is_null());
  // He, Bai & Zhou 2019, Table I: UTC at 30° is 1.67 cm less than SDC.
  EXPECT_EQ(t["rows"][1]["paper_difference_mm"]["UTC"], -16.7);
  const json s = study_status(st, jobs);
  EXPECT_EQ(s["state"], "running");
  EXPECT_NEAR(s["progress"]["fraction"].get<double>(), 8.0 / 9.0, 1e-12);
}

namespace {
/// Table I rows with the given UTC / PDC differences (mm) in one observable field.
json rows_with(const std::vector<double>& betas, const std::vector<double>& utc,
               const std::vector<double>& pdc, const std::string& field = "difference_mm") {
  json rows = json::array();
  for (size_t i = 0; i < betas.size(); ++i)
    rows.push_back({{"beta_deg", betas[i]}, {field, {{"UTC", utc[i]}, {"PDC", pdc[i]}}}});
  return rows;
}
/// The criterion id/scope of an observable; null (and a test failure) when it is not there.
json criterion(const json& obs, const std::string& id, const std::string& scope) {
  for (const auto& c : obs["criteria"])
    if (c["id"] == id && c["scope"] == scope) return c;
  ADD_FAILURE() << "no criterion " << id << " " << scope << " in " << obs.dump();
  return json::object();
}
bool has_criterion(const json& obs, const std::string& id) {
  for (const auto& c : obs["criteria"])
    if (c["id"] == id) return true;
  return false;
}
}  // namespace

// Reference: He, Bai & Zhou 2019, Table I (cm × 10): UTC − SDC +3.7 / −16.7 / −48.5 mm and
// PDC − SDC +13.0 / +1.2 / −10.8 mm at 0 / 30 / 45°. The paper's own table must meet the claim
// that docs/reproduction.md ("The scenario") states from it, with the margins its numbers give.
TEST(Trend, PaperTableIMeetsEveryCriterionWithItsMargins) {
  const json t =
      trend_criteria(rows_with({0, 30, 45}, {3.7, -16.7, -48.5}, {13.0, 1.2, -10.8}), "SDC");
  const json& o = t["observables"]["final"];
  EXPECT_EQ(o["holds"], true);
  EXPECT_EQ(o["criteria"].size(), 5u);
  EXPECT_NEAR((criterion(o, "falls_with_beta", "UTC"))["margin_mm"].get<double>(), 20.4, 1e-9);
  EXPECT_NEAR((criterion(o, "falls_with_beta", "PDC"))["margin_mm"].get<double>(), 11.8, 1e-9);
  EXPECT_NEAR((criterion(o, "negative_at_largest_beta", "UTC"))["margin_mm"].get<double>(), 48.5,
              1e-9);
  EXPECT_NEAR((criterion(o, "negative_at_largest_beta", "PDC"))["margin_mm"].get<double>(), 10.8,
              1e-9);
  EXPECT_NEAR((criterion(o, "utc_below_pdc", "UTC,PDC"))["margin_mm"].get<double>(), 37.7, 1e-9);
  EXPECT_FALSE(o.contains("resolved"));  // one run per cell
  // The other observables have no cells in these rows: not known, not "holds".
  EXPECT_TRUE(t["observables"]["drive_stop"]["holds"].is_null());
  EXPECT_FALSE(t["observables"].contains("paper"));  // no paper_difference_mm
}

// A settled default-mesh Table I of an earlier solver, kept as a case of the criteria:
// UTC 0 / −7.72 / −3.03, PDC 0 / −1.14 / −2.67 mm. The UTC rises from 30° to 45° by 4.69 mm.
TEST(Trend, SettledDefaultTableFailsOnlyTheUtcFall) {
  // Rows out of β order: the criteria sort them.
  const json t =
      trend_criteria(rows_with({45, 0, 30}, {-3.03, 0.0, -7.72}, {-2.67, 0.0, -1.14}), "SDC");
  const json& o = t["observables"]["final"];
  EXPECT_EQ(o["holds"], false);
  const json utc = criterion(o, "falls_with_beta", "UTC");
  EXPECT_EQ(utc["holds"], false);
  EXPECT_NEAR(utc["margin_mm"].get<double>(), -4.69, 1e-9);
  EXPECT_NE(utc["description"].get<std::string>().find("0° → 30° → 45°"), std::string::npos);
  const json pdc = criterion(o, "falls_with_beta", "PDC");
  EXPECT_EQ(pdc["holds"], true);
  EXPECT_NEAR(pdc["margin_mm"].get<double>(), 1.14, 1e-9);  // 0 → −1.14 is the smaller step
  EXPECT_EQ((criterion(o, "negative_at_largest_beta", "UTC"))["holds"], true);
  EXPECT_EQ((criterion(o, "negative_at_largest_beta", "PDC"))["holds"], true);
  const json below = criterion(o, "utc_below_pdc", "UTC,PDC");
  EXPECT_EQ(below["holds"], true);
  EXPECT_NEAR(below["margin_mm"].get<double>(), 0.36, 1e-9);
  // Differences equal to within kTrendToleranceMm (0.01 mm) do not "fall".
  const json flat = trend_criteria(rows_with({0, 30}, {0.0, -0.009}, {0.0, -0.011}), "SDC");
  EXPECT_EQ((criterion(flat["observables"]["final"], "falls_with_beta", "UTC"))["holds"], false);
  EXPECT_EQ((criterion(flat["observables"]["final"], "falls_with_beta", "PDC"))["holds"], true);
}

TEST(Trend, MissingCellsLeaveAVerdictOpenUnlessAComparisonAlreadyFails) {
  json rows = rows_with({0, 30, 45}, {3.7, -16.7, -48.5}, {13.0, 1.2, -10.8});
  rows[1]["difference_mm"]["PDC"] = nullptr;  // a job still running (or failed)
  const json t = trend_criteria(rows, "SDC");
  const json& o = t["observables"]["final"];
  EXPECT_TRUE(criterion(o, "falls_with_beta", "PDC")["holds"].is_null());
  EXPECT_TRUE(criterion(o, "falls_with_beta", "PDC")["margin_mm"].is_null());
  EXPECT_EQ(criterion(o, "falls_with_beta", "UTC")["holds"], true);
  EXPECT_TRUE(o["holds"].is_null());
  // A rise 0° → 30° fails the fall whatever the missing 45° cell will be.
  json rises = rows_with({0, 30, 45}, {0.0, 2.0, -5.0}, {0.0, -1.0, -2.0});
  rises[2]["difference_mm"]["UTC"] = nullptr;
  const json tr = trend_criteria(rises, "SDC");
  const json fr = criterion(tr["observables"]["final"], "falls_with_beta", "UTC");
  EXPECT_EQ(fr["holds"], false);
  EXPECT_NEAR(fr["margin_mm"].get<double>(), -2.0, 1e-12);
  EXPECT_EQ(tr["observables"]["final"]["holds"], false);
  // One β: nothing to fall from; the sign at that β is still known.
  const json one = trend_criteria(rows_with({45}, {-3.0}, {-2.0}), "SDC")["observables"]["final"];
  EXPECT_TRUE(criterion(one, "falls_with_beta", "UTC")["holds"].is_null());
  EXPECT_EQ(criterion(one, "negative_at_largest_beta", "UTC")["holds"], true);
  EXPECT_EQ(criterion(one, "utc_below_pdc", "UTC,PDC")["holds"], true);
  // Without a PDC there is no UTC-below-PDC criterion.
  json only_utc = json::array({{{"beta_deg", 45}, {"difference_mm", {{"UTC", -1.0}}}}});
  EXPECT_FALSE(
      has_criterion(trend_criteria(only_utc, "SDC")["observables"]["final"], "utc_below_pdc"));
  // Only the reference scope: no criteria, nothing known.
  json sdc_only = json::array({{{"beta_deg", 45}, {"difference_mm", json::object()}}});
  const json so = trend_criteria(sdc_only, "SDC")["observables"]["final"];
  EXPECT_TRUE(so["criteria"].empty());
  EXPECT_TRUE(so["holds"].is_null());
}

// The claim is about the small calibres against the SDC: with another reference the study's
// differences are not the paper's, and the check says so instead of answering.
TEST(Trend, OtherReferenceIsNotApplicable) {
  const json t = trend_criteria(rows_with({0, 30, 45}, {1, 2, 3}, {1, 2, 3}), "UTC");
  EXPECT_EQ(t["applicable"], false);
  EXPECT_NE(t["reason"].get<std::string>().find("UTC"), std::string::npos);
  EXPECT_TRUE(t["observables"].empty());
  EXPECT_EQ(trend_criteria(json::array(), "SDC")["applicable"], true);
}

// study_table carries the trend of every observable, replica-resolved: a comparison is resolved
// when the replica ranges of its two sides are disjoint.
TEST(Trend, StudyTableResolvesTheCriteriaOverReplicas) {
  StudyRecord st;
  st.id = 9;
  st.reference = "SDC";
  st.request = {{"preset", "he2019-table1"},
                {"scopes", {"UTC", "SDC"}},
                {"betas_deg", {30, 45}},
                {"replicas", 2}};
  // Final UTC − SDC: 30°: −10 / −6, 45°: −12 / −5 (ranges [−10, −6] and [−12, −5] overlap;
  // replica 0 falls, replica 1 rises). Drive stop: 30°: −2 / −3, 45°: −20 / −22 (disjoint).
  const double fin_utc[2][2] = {{10, 14}, {8, 15}}, fin_sdc[2][2] = {{20, 20}, {20, 20}};
  const double stop_utc[2][2] = {{18, 17}, {10, 8}}, stop_sdc[2][2] = {{20, 20}, {30, 30}};
  std::vector<StudyJob> jobs;
  JobId id = 1;
  for (int k = 0; k < 2; ++k)
    for (int b = 0; b < 2; ++b)
      for (int s = 0; s < 2; ++s) {
        StudyJob j;
        j.id = id++;
        j.scope = s ? "SDC" : "UTC";
        j.beta_deg = b ? 45 : 30;
        j.replica = k;
        j.state = JobState::succeeded;
        j.final_deformation_mm = s ? fin_sdc[b][k] : fin_utc[b][k];
        j.max_deformation_mm = *j.final_deformation_mm;
        j.drive_stop_mm = s ? stop_sdc[b][k] : stop_utc[b][k];
        jobs.push_back(j);
      }
  const json t = study_table(st, jobs);
  ASSERT_TRUE(t.contains("trend"));
  const json& fin = t["trend"]["observables"]["final"];
  const json f = criterion(fin, "falls_with_beta", "UTC");
  EXPECT_EQ(f["holds"], true);  // replica 0: −10 → −12
  EXPECT_EQ(f["replicas"], 2);
  EXPECT_EQ(f["replicas_holding"], 1);  // replica 1: −6 → −5
  EXPECT_EQ(f["replicas_known"], 2);
  EXPECT_EQ(f["resolved"], false);
  EXPECT_EQ(fin["resolved"], false);
  const json& stop = t["trend"]["observables"]["drive_stop"];
  const json sf = criterion(stop, "falls_with_beta", "UTC");
  EXPECT_EQ(sf["holds"], true);
  EXPECT_EQ(sf["replicas_holding"], 2);
  EXPECT_EQ(sf["resolved"], true);
  EXPECT_NEAR(sf["margin_mm"].get<double>(), 18.0, 1e-9);  // −2 → −20
  EXPECT_EQ(stop["holds"], true);
  EXPECT_EQ(stop["resolved"], true);
  // The preset's paper row is checked as an observable of its own (one value per cell).
  const json& paper = t["trend"]["observables"]["paper"];
  EXPECT_EQ(paper["holds"], true);
  EXPECT_FALSE(paper.contains("resolved"));
  // A replica without a result: counted out; the verdict over the replicas that have every cell.
  for (auto& j : jobs)
    if (j.replica == 1 && j.scope == "UTC" && j.beta_deg == 45) {
      j.final_deformation_mm.reset();
      j.state = JobState::failed;
    }
  const json t2 = study_table(st, jobs);
  const json f2 = criterion(t2["trend"]["observables"]["final"], "falls_with_beta", "UTC");
  EXPECT_EQ(f2["replicas_known"], 1);
  EXPECT_EQ(f2["replicas_holding"], 1);
  EXPECT_TRUE(f2["resolved"].is_null());  // one replica cannot resolve anything
}

namespace {
struct TempDir {
  fs::path p;
  TempDir() {
    std::string t = (fs::temp_directory_path() / "colonsim-files-XXXXXX").string();
    p = mkdtemp(t.data());
  }
  ~TempDir() { fs::remove_all(p); }
};
}  // namespace

TEST(RunFiles, WrittenOutputsImportIntoTheStore) {
  TempDir t;
  auto store = Store::open((t.p / "jobs.db").string());
  SubmitRequest r;
  r.spec = {{"scope", "UTC"}};
  const JobId id = store->submit(r).id;
  auto lease = store->claim("slurm", "node1", {"simulation"}, 60);
  ASSERT_TRUE(lease);
  std::vector<Sample> samples(3);
  for (int i = 0; i < 3; ++i) {
    samples[i].t_s = 0.01 * i;
    samples[i].colon_internal_j = 0.5 * i;
    samples[i].transverse_deformation_m = 0.001 * i;
  }
  RunSummary sum;
  sum.final_deformation_m = 0.0425;
  sum.steps = 99;
  ASSERT_EQ(write_run_outputs(t.p / "out", Result<RunSummary>(sum), samples), "");
  const auto out = import_run_outputs(*store, *lease, t.p / "out");
  ASSERT_TRUE(out.ok) << out.reason;
  EXPECT_TRUE(out.run_succeeded);
  EXPECT_EQ(store->get(id)->state, JobState::succeeded);
  EXPECT_NEAR((*store->result(id))["final_deformation_mm"].get<double>(), 42.5, 1e-12);
  const json ser = store->series(id);
  ASSERT_EQ(ser["energies"]["colon_internal_j"].size(), 3u);
  EXPECT_EQ(ser["energies"]["colon_internal_j"][2], 1.0);
  EXPECT_NEAR(ser["deformation"]["transverse_deformation_mm"][2].get<double>(), 2.0, 1e-12);
}

TEST(RunFiles, FailedRunImportsAsFailedWithItsCode) {
  TempDir t;
  auto store = Store::open((t.p / "jobs.db").string());
  const JobId id = store->submit(SubmitRequest{}).id;
  auto lease = store->claim("slurm", "node1", {"simulation"}, 60);
  ASSERT_EQ(write_run_outputs(t.p / "out", Result<RunSummary>(Error{"nan", "NaN in forces"}), {}),
            "");
  const auto out = import_run_outputs(*store, *lease, t.p / "out");
  EXPECT_TRUE(out.ok);
  EXPECT_FALSE(out.run_succeeded);
  EXPECT_EQ(store->get(id)->error_code, "nan");
}

TEST(RunFiles, MissingOrBrokenFilesFailTheJobAsImportFailed) {
  TempDir t;
  auto store = Store::open((t.p / "jobs.db").string());
  const JobId id = store->submit(SubmitRequest{}).id;
  auto lease = store->claim("slurm", "node1", {"simulation"}, 60);
  fs::create_directories(t.p / "out");
  std::ofstream(t.p / "out" / "result.json") << R"({"final_deformation_mm": 1})";
  std::ofstream(t.p / "out" / "energies.csv") << "t_s,colon_kinetic_j\n0,1\n1\n";
  const auto out = import_run_outputs(*store, *lease, t.p / "out");
  EXPECT_FALSE(out.ok);
  EXPECT_EQ(store->get(id)->state, JobState::failed);
  EXPECT_EQ(store->get(id)->error_code, "import_failed");
}

TEST(RunFiles, ProgressLinesRoundTrip) {
  const auto p = parse_progress_line(progress_line({0.25, 0.3, 1200, 4.5}));
  ASSERT_TRUE(p);
  EXPECT_EQ(p->fraction, 0.25);
  EXPECT_EQ(p->step, 1200);
  EXPECT_FALSE(parse_progress_line("garbage"));
  EXPECT_FALSE(parse_progress_line("{\"step\": 1}"));
}

// Table I said nothing of a cell whose run warned (result "warnings"): each row's "warnings"
// names, per scope, the codes of the cells that warned, and no other scope.
TEST(Study, TableRowsNameTheWarningsOfTheirCells) {
  TempDir t;
  auto store = Store::open((t.p / "jobs.db").string());
  const json request = {{"scopes", {"UTC", "SDC"}}, {"betas_deg", {30}}};
  std::vector<SubmitRequest> reqs(2);
  reqs[0].spec = {{"scope", "UTC"}, {"beta_deg", 30}};
  reqs[1].spec = {{"scope", "SDC"}, {"beta_deg", 30}};
  const JobId sid = store->create_study(request, "SDC", reqs, "", "h").id;
  for (int i = 0; i < 2; ++i) {
    auto lease = store->claim("local", "w", {"simulation"}, 60);
    ASSERT_TRUE(lease);
    RunSummary s;  // in contact, settled, quasi-static, in the colon
    s.ratio_samples = 10;
    s.peak_contact_force_n = 1.0;
    s.fraction_time_ratio_below_10pct = 0.9;
    s.final_tip_region = s.drive_stop_tip_region = "transverse";
    if (store->get(lease->id)->spec["scope"] == "UTC") s.penetration_within_tolerance = false;
    ASSERT_TRUE(store->finish_succeeded(*lease, summary_to_json(s)));
  }
  const auto study = store->study(sid);
  ASSERT_TRUE(study);
  const json tab = study_table(*study, load_study_jobs(*store, *study));
  ASSERT_EQ(tab["rows"].size(), 1u);
  EXPECT_EQ(tab["rows"][0]["warnings"], json({{"UTC", {"penetration_beyond_tolerance"}}}))
      << tab["rows"][0].dump();
}

// colonsim run's energies.csv and deformation.csv had fewer columns than the API's series
// (no scope_kinetic_relative_j, energy_balance_error, contact_force_n, peak_wall_stretch,
// max_penetration_mm), so a Slurm job's imported series lacked them; the tip path was in
// series.csv only. Now every column of the API, tip_x/y/z_mm included, goes through the files.
TEST(RunFiles, CsvFilesCarryEveryColumnOfTheApiSeriesAndTheTipPath) {
  TempDir t;
  auto store = Store::open((t.p / "jobs.db").string());
  SubmitRequest r;
  r.spec = {{"scope", "UTC"}};
  const JobId id = store->submit(r).id;
  auto lease = store->claim("slurm", "node1", {"simulation"}, 60);
  ASSERT_TRUE(lease);
  std::vector<Sample> samples(2);
  samples[1].t_s = 0.01;
  samples[1].scope_kinetic_relative_j = 0.25;     // J
  samples[1].contact_force_n = 1.5;               // N
  samples[1].tip_position_m = {0.1, 0.25, -0.5};  // m
  ASSERT_EQ(write_run_outputs(t.p / "out", Result<RunSummary>(RunSummary{}), samples), "");
  const auto out = import_run_outputs(*store, *lease, t.p / "out");
  ASSERT_TRUE(out.ok) << out.reason;
  const json ser = store->series(id);
  const json want = samples_to_columns(samples);
  for (const char* g : {"energies", "deformation"})
    for (const auto& [name, col] : want[g].items())
      EXPECT_EQ(ser[g][name], col) << g << "/" << name;
  EXPECT_EQ(ser["deformation"]["tip_y_mm"][1], 250.0);
  EXPECT_EQ(ser["energies"]["scope_kinetic_relative_j"][1], 0.25);
}

namespace {

/// Splits CSV text into rows of cells (RFC 4180 quotes; no line break inside a cell here).
std::vector<std::vector<std::string>> parse_csv(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> cells(1);
    bool quoted = false;
    for (std::size_t i = 0; i < line.size(); ++i) {
      const char c = line[i];
      if (quoted && c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        cells.back() += '"';
        ++i;
      } else if (c == '"') {
        quoted = !quoted;
      } else if (c == ',' && !quoted) {
        cells.emplace_back();
      } else {
        cells.back() += c;
      }
    }
    rows.push_back(cells);
  }
  return rows;
}

}  // namespace

// Table I as CSV (GET /studies/{id}/table?format=csv, colonsim study's table.csv): one row per
// (β, scope) cell in the table's order, each number the JSON's own, an empty cell where the JSON
// has null or nothing (never 0).
TEST(Study, TableCsvHoldsTheJsonsNumbersAndEmptyCellsForMissingOnes) {
  StudyRecord st;
  st.id = 3;
  st.reference = "SDC";
  st.request = {{"preset", "he2019-table1"},
                {"scopes", {"UTC", {{"name", "D10, soft"}, {"diameter_mm", 10}}, "SDC"}},
                {"betas_deg", {0, 45}}};
  std::vector<StudyJob> jobs;
  JobId id = 11;
  for (const char* sc : {"UTC", "D10, soft", "SDC"})
    for (double b : {0.0, 45.0}) {
      StudyJob j;
      j.id = id++;
      j.scope = sc;
      j.beta_deg = b;
      j.state = JobState::succeeded;
      j.final_deformation_mm = 1.0 / 3.0 + b + (sc[0] == 'U' ? 0.1 : 0.0);
      j.max_deformation_mm = *j.final_deformation_mm + 0.7;
      j.final_range_mm = 0.01 * b;
      j.drive_stop_mm = *j.final_deformation_mm - 0.2;
      jobs.push_back(j);
    }
  jobs[1].warnings = {"penetration", "energy_balance"};  // UTC at 45°
  // D10 at 45° still running: no values; SDC at 0° stored before drive_stop existed.
  jobs[3].state = JobState::running;
  jobs[3].final_deformation_mm.reset();
  jobs[3].max_deformation_mm.reset();
  jobs[3].final_range_mm.reset();
  jobs[3].drive_stop_mm.reset();
  jobs[4].drive_stop_mm.reset();
  const json t = study_table(st, jobs);
  const auto rows = parse_csv(study_table_to_csv(t));
  const std::vector<std::string> header = {"beta_deg",
                                           "scope",
                                           "final_deformation_mm",
                                           "difference_mm",
                                           "max_deformation_mm",
                                           "max_difference_mm",
                                           "drive_stop_deformation_mm",
                                           "drive_stop_difference_mm",
                                           "final_range_mm",
                                           "paper_difference_mm",
                                           "warnings",
                                           "job_id"};
  ASSERT_EQ(rows.size(), 7u);
  EXPECT_EQ(rows[0], header);
  const std::vector<std::string> scopes = {"UTC", "D10, soft", "SDC"};
  for (std::size_t r = 0; r < 6; ++r) {
    const auto& cells = rows[r + 1];
    ASSERT_EQ(cells.size(), header.size()) << r;
    const json& row = t["rows"][r / 3];
    const std::string& sc = scopes[r % 3];
    EXPECT_EQ(std::stod(cells[0]), row["beta_deg"].get<double>());
    EXPECT_EQ(cells[1], sc);
    for (std::size_t c = 2; c < 10; ++c) {
      const json& o = row.value(header[c], json::object());
      const json v = o.contains(sc) ? o[sc] : json();
      if (v.is_number())
        EXPECT_EQ(std::stod(cells[c]), v.get<double>()) << header[c] << " " << sc << " " << r;
      else
        EXPECT_EQ(cells[c], "") << header[c] << " " << sc << " " << r;
    }
  }
  // Cells checked by hand: UTC 0°: 1/3 + 0.1 written so that it reads back exactly.
  EXPECT_EQ(std::stod(rows[1][2]), 1.0 / 3.0 + 0.1);
  EXPECT_EQ(std::stod(rows[1][3]), 0.1 + 1.0 / 3.0 - 1.0 / 3.0);
  EXPECT_EQ(rows[1][9], "3.7");  // He et al. 2019, Table I, UTC at 0°: 0.37 cm
  EXPECT_EQ(rows[2][9], "");     // no paper value for a custom scope
  EXPECT_EQ(rows[1][11], "11");  // job ids
  EXPECT_EQ(rows[3][3], "");     // the reference has no difference
  EXPECT_EQ(rows[4][10], "penetration;energy_balance");
  EXPECT_EQ(rows[4][9], "-48.5");  // He et al. 2019, Table I, UTC at 45°: -4.85 cm
  // The running cell: every number empty (not 0), its job id given; its difference empty too.
  for (std::size_t c = 2; c < 10; ++c) EXPECT_EQ(rows[5][c], "") << header[c];
  EXPECT_EQ(rows[5][11], "14");
  EXPECT_EQ(rows[3][6], "");  // SDC 0° without a drive-stop value
  EXPECT_EQ(rows[1][7], "");  // so UTC's drive-stop difference at 0° is empty
  // A table without the cell's job (colonsim study: no stored jobs): job_id empty.
  jobs[0].id = 0;
  EXPECT_EQ(parse_csv(study_table_to_csv(study_table(st, jobs)))[1][11], "");
}

// With replicas the cells are replica 0's and the range over the replicas follows.
TEST(Study, TableCsvWithReplicasAddsTheRangeColumns) {
  StudyRecord st;
  st.reference = "SDC";
  st.request = {{"scopes", {"UTC", "SDC"}}, {"betas_deg", {45}}, {"replicas", 2}};
  std::vector<StudyJob> jobs;
  const double fin[2][2] = {{10, 30}, {14, 26}};
  for (int k = 0; k < 2; ++k)
    for (int s = 0; s < 2; ++s) {
      StudyJob j;
      j.id = 1 + 2 * k + s;
      j.scope = s ? "SDC" : "UTC";
      j.beta_deg = 45;
      j.replica = k;
      j.state = JobState::succeeded;
      j.final_deformation_mm = fin[k][s];
      j.max_deformation_mm = fin[k][s] + 1;
      j.drive_stop_mm = fin[k][s] + 2;
      jobs.push_back(j);
    }
  const auto rows = parse_csv(study_table_to_csv(study_table(st, jobs)));
  ASSERT_EQ(rows.size(), 3u);
  const auto& h = rows[0];
  auto col = [&](const std::string& name) {
    return static_cast<std::size_t>(std::find(h.begin(), h.end(), name) - h.begin());
  };
  ASSERT_LT(col("difference_mm_max"), h.size());
  EXPECT_EQ(h.size(), 12u + 1u + 8u);
  EXPECT_EQ(rows[1][col("replicas")], "2");
  // UTC − SDC: −20 (replica 0, the main cell) and −12 (replica 1).
  EXPECT_EQ(rows[1][col("difference_mm")], "-20.0");
  EXPECT_EQ(rows[1][col("difference_mm_min")], "-20.0");
  EXPECT_EQ(rows[1][col("difference_mm_max")], "-12.0");
  EXPECT_EQ(rows[1][col("final_deformation_mm_max")], "14.0");
  EXPECT_EQ(rows[2][col("difference_mm_min")], "");  // the reference's own difference
  EXPECT_EQ(rows[2][col("final_deformation_mm_min")], "26.0");
}

// Step convergence (POST /studies "step_convergence": true): a cell converges when its value at
// the step × 1 and × 0.5 differ by at most max(2 % of |value at × 0.5|, 0.5 mm).
TEST(StepConvergence, VerdictHoldsTheSpreadAgainstTheLargerOfTwoPercentAndHalfAMillimetre) {
  // Absolute branch: |10 − 10.4| = 0.4 ≤ max(0.208, 0.5).
  StepVerdict a = step_convergence_verdict({10.0, 10.2, 10.4});
  ASSERT_TRUE(a.converged.has_value());
  EXPECT_TRUE(*a.converged);
  EXPECT_NEAR(*a.spread_mm, 0.4, 1e-12);
  EXPECT_DOUBLE_EQ(*a.tolerance_mm, 0.5);
  // At the tolerance exactly: converged.
  EXPECT_EQ(step_convergence_verdict({0.0, 0.25, 0.5}).converged, std::optional<bool>(true));
  // 1.5 mm off at 48.5 mm: the 2 % (0.97 mm) does not cover it.
  const StepVerdict b = step_convergence_verdict({50.0, 49.0, 48.5});
  EXPECT_EQ(b.converged, std::optional<bool>(false));
  EXPECT_NEAR(*b.tolerance_mm, 0.97, 1e-12);
  // Relative branch: 1.9 mm at 98.1 mm is within 2 % (1.962 mm); 2 mm at 98 mm (1.96) is not.
  EXPECT_EQ(step_convergence_verdict({100.0, 99.0, 98.1}).converged, std::optional<bool>(true));
  EXPECT_EQ(step_convergence_verdict({100.0, 99.0, 98.0}).converged, std::optional<bool>(false));
  // The tolerance is relative to |value|: −30.7 mm allows 0.614 mm, so 0.7 mm misses it.
  const StepVerdict n = step_convergence_verdict({-30.0, -30.2, -30.7});
  EXPECT_NEAR(*n.tolerance_mm, 0.614, 1e-12);
  EXPECT_EQ(n.converged, std::optional<bool>(false));
  // The × 0.75 value is reported, not compared: a far-off middle does not decide.
  EXPECT_EQ(step_convergence_verdict({5.0, 9.0, 5.1}).converged, std::optional<bool>(true));
  // A missing run: no verdict; the spread still when the × 1 and × 0.5 runs have values.
  const StepVerdict m = step_convergence_verdict({1.0, std::nullopt, 1.1});
  EXPECT_FALSE(m.converged.has_value());
  EXPECT_NEAR(*m.spread_mm, 0.1, 1e-12);
  const StepVerdict e = step_convergence_verdict({1.0, 1.0, std::nullopt});
  EXPECT_FALSE(e.converged.has_value());
  EXPECT_FALSE(e.spread_mm.has_value());
  EXPECT_FALSE(e.tolerance_mm.has_value());
  const json c = step_convergence_cell({1.0, std::nullopt, 1.1});
  EXPECT_EQ(c["values"], json({1.0, nullptr, 1.1}));
  EXPECT_TRUE(c["converged"].is_null());
  EXPECT_NEAR(c["spread_mm"].get<double>(), 0.1, 1e-12);
  EXPECT_EQ(c["tolerance_mm"], 0.5);
}

TEST(StepConvergence, StudyRequestRunsEveryCellAtTheStepTimesOneThreeQuartersAndAHalf) {
  auto s = parse_study_request(
      json::parse(R"({"scopes": ["UTC", "SDC"], "betas_deg": [0, 30], "step_convergence": true})"));
  ASSERT_TRUE(s.ok());
  EXPECT_TRUE(s.step_convergence);
  EXPECT_EQ(s.replicas, 3);
  EXPECT_EQ(s.step_factors, std::vector<double>({1.0, 0.75, 0.5}));
  EXPECT_EQ(s.normalized["step_convergence"], true);
  EXPECT_FALSE(s.normalized.contains("replicas"));  // implied; resubmitting it is valid
  EXPECT_TRUE(parse_study_request(s.normalized).ok());
  ASSERT_EQ(s.job_specs.size(), 12u);  // replica-major: 3 × (2 scopes × 2 angles)
  EXPECT_DOUBLE_EQ(s.job_specs[0]["numerics"]["dt_safety"].get<double>(), 0.8);
  EXPECT_DOUBLE_EQ(s.job_specs[4]["numerics"]["dt_safety"].get<double>(), 0.8 * 0.75);
  EXPECT_DOUBLE_EQ(s.job_specs[11]["numerics"]["dt_safety"].get<double>(), 0.8 * 0.5);
  EXPECT_DOUBLE_EQ(s.job_specs[11]["numerics"]["mass_scaling_dt_s"].get<double>(),
                   0.5 * s.job_specs[0]["numerics"]["mass_scaling_dt_s"].get<double>());
  // false is the plain study; replicas keep their own steps beside it.
  auto off = parse_study_request(
      json::parse(R"({"preset": "he2019-table1", "step_convergence": false, "replicas": 2})"));
  ASSERT_TRUE(off.ok());
  EXPECT_EQ(off.step_factors, std::vector<double>({1.0, 0.95}));
  EXPECT_FALSE(off.normalized.contains("step_convergence"));
  // Bad input, each at /step_convergence: not a boolean, given with replicas (even 1), or a
  // step × 0.5 below the smallest dt_safety (0.09 × 0.5 = 0.045 < 0.05).
  for (const char* bad :
       {R"("step_convergence": "yes")", R"("step_convergence": 1)",
        R"("step_convergence": true, "replicas": 2)", R"("step_convergence": true, "replicas": 1)",
        R"("step_convergence": true, "numerics": {"dt_safety": 0.09})"}) {
    auto b = parse_study_request(
        json::parse(std::string(R"({"preset": "he2019-table1", )") + bad + "}"));
    ASSERT_FALSE(b.ok()) << bad;
    EXPECT_EQ(b.errors.front().pointer, "/step_convergence") << bad;
    EXPECT_TRUE(b.job_specs.empty()) << bad;
  }
  // apply_step_factor is apply_replica's scaling for any factor.
  NumericsSpec n;
  EXPECT_FALSE(apply_step_factor(n, 0.5, "x").has_value());
  EXPECT_DOUBLE_EQ(n.dt_safety, 0.4);
  EXPECT_DOUBLE_EQ(n.mass_scaling_dt_s, 1e-5);
}

namespace {

/// A step-convergence study of UTC, PDC, SDC at β = 30° and 45°; final deformations (mm) by
/// [β][scope][step factor index], NaN: no result.
std::vector<StudyJob> step_jobs(const double fin[2][3][3]) {
  std::vector<StudyJob> jobs;
  const char* scopes[] = {"UTC", "PDC", "SDC"};
  const double betas[] = {30, 45};
  JobId id = 1;
  for (int k = 0; k < 3; ++k)
    for (int s = 0; s < 3; ++s)
      for (int b = 0; b < 2; ++b) {
        StudyJob j;
        j.id = id++;
        j.scope = scopes[s];
        j.beta_deg = betas[b];
        j.replica = k;
        const double v = fin[b][s][k];
        j.state = std::isnan(v) ? JobState::failed : JobState::succeeded;
        if (!std::isnan(v)) {
          j.final_deformation_mm = v;
          j.max_deformation_mm = v + 1;
          j.drive_stop_mm = v + 2;
        }
        jobs.push_back(j);
      }
  return jobs;
}

}  // namespace

TEST(StepConvergence, TableGivesEveryDifferenceItsVerdictAndTheStudyASummary) {
  StudyRecord st;
  st.id = 9;
  st.reference = "SDC";
  st.request = {
      {"scopes", {"UTC", "PDC", "SDC"}}, {"betas_deg", {30, 45}}, {"step_convergence", true}};
  const double nan = std::nan("");
  // 30°: UTC − SDC −10, −10, −9.9 (converged); PDC − SDC −5, −4.1, −3.2 (1.8 mm: not).
  // 45°: UTC − SDC −30 at every step (converged); the PDC's run at × 0.75 failed (unknown).
  const double fin[2][3][3] = {{{10, 10.1, 10.3}, {15, 16, 17}, {20, 20.1, 20.2}},
                               {{10, 10, 10}, {12, nan, 12}, {40, 40, 40}}};
  const json t = study_table(st, step_jobs(fin));
  const json& r30 = t["rows"][0];
  const json& sc = r30["step_convergence"];
  EXPECT_EQ(sc["step_factor"], json({1.0, 0.75, 0.5}));
  EXPECT_FALSE(sc["difference_mm"].contains("SDC"));
  const json& u = sc["difference_mm"]["UTC"];
  ASSERT_EQ(u["values"].size(), 3u);
  EXPECT_NEAR(u["values"][2].get<double>(), -9.9, 1e-12);
  EXPECT_NEAR(u["spread_mm"].get<double>(), 0.1, 1e-12);
  EXPECT_EQ(u["tolerance_mm"], 0.5);
  EXPECT_EQ(u["converged"], true);
  const json& p = sc["difference_mm"]["PDC"];
  EXPECT_NEAR(p["spread_mm"].get<double>(), 1.8, 1e-12);
  EXPECT_EQ(p["converged"], false);
  // The final deformation of each scope too, the reference's included (20 → 20.2: converged).
  EXPECT_EQ(sc["final_deformation_mm"]["SDC"]["converged"], true);
  EXPECT_NEAR(sc["final_deformation_mm"]["PDC"]["spread_mm"].get<double>(), 2.0, 1e-12);
  // The replicas' own summary lists the same steps.
  EXPECT_EQ(r30["replicas"]["n"], 3);
  EXPECT_EQ(r30["replicas"]["step_factor"], json({1.0, 0.75, 0.5}));
  const json& p45 = t["rows"][1]["step_convergence"]["difference_mm"]["PDC"];
  EXPECT_TRUE(p45["converged"].is_null());
  EXPECT_TRUE(p45["values"][1].is_null());
  EXPECT_EQ(p45["spread_mm"], 0.0);  // the × 1 and × 0.5 runs agree, but one step failed
  // The study's summary: 2 of 4 cells converged; PDC at 30° did not; PDC at 45° is unknown.
  const json& sum = t["step_convergence"];
  EXPECT_EQ(sum["field"], "difference_mm");
  EXPECT_EQ(sum["cells_total"], 4);
  EXPECT_EQ(sum["cells_converged"], 2);
  ASSERT_EQ(sum["cells_not_converged"].size(), 1u);
  EXPECT_EQ(sum["cells_not_converged"][0]["scope"], "PDC");
  EXPECT_EQ(sum["cells_not_converged"][0]["beta_deg"], 30.0);
  EXPECT_NEAR(sum["cells_not_converged"][0]["spread_mm"].get<double>(), 1.8, 1e-12);
  EXPECT_EQ(sum["cells_not_converged"][0]["tolerance_mm"], 0.5);
  EXPECT_EQ(sum["cells_unknown"], json::parse(R"([{"beta_deg": 45.0, "scope": "PDC"}])"));
  EXPECT_EQ(sum["converged"], false);
  EXPECT_EQ(sum["relative_tolerance"], 0.02);
  EXPECT_EQ(sum["absolute_tolerance_mm"], 0.5);
  EXPECT_FALSE(t["complete"]);
  // Without the failed cell the verdict is open (null) while a run is missing ...
  const double fin2[2][3][3] = {{{10, 10.1, 10.3}, {15, 15, 15}, {20, 20.1, 20.2}},
                                {{10, 10, 10}, {12, nan, 12}, {40, 40, 40}}};
  const json t2 = study_table(st, step_jobs(fin2));
  EXPECT_TRUE(t2["step_convergence"]["converged"].is_null());
  EXPECT_EQ(t2["step_convergence"]["cells_converged"], 3);
  // ... and true once every cell converged.
  const double fin3[2][3][3] = {{{10, 10.1, 10.3}, {15, 15, 15}, {20, 20.1, 20.2}},
                                {{10, 10, 10}, {12, 12.1, 12}, {40, 40, 40}}};
  const json t3 = study_table(st, step_jobs(fin3));
  EXPECT_EQ(t3["step_convergence"]["converged"], true);
  EXPECT_EQ(t3["step_convergence"]["cells_converged"], 4);
  EXPECT_TRUE(t3["step_convergence"]["cells_not_converged"].empty());
  // A plain study and one with replicas carry none of it.
  st.request = {{"scopes", {"UTC", "PDC", "SDC"}}, {"betas_deg", {30, 45}}, {"replicas", 3}};
  const json t4 = study_table(st, step_jobs(fin3));
  EXPECT_FALSE(t4.contains("step_convergence"));
  EXPECT_FALSE(t4["rows"][0].contains("step_convergence"));
  EXPECT_EQ(t4["rows"][0]["replicas"]["step_factor"][2], 0.9);
}

TEST(StepConvergence, TableCsvAddsTheThreeValuesTheSpreadTheToleranceAndTheVerdict) {
  StudyRecord st;
  st.reference = "SDC";
  st.request = {
      {"scopes", {"UTC", "PDC", "SDC"}}, {"betas_deg", {30, 45}}, {"step_convergence", true}};
  const double nan = std::nan("");
  const double fin[2][3][3] = {{{10, 10.1, 10.3}, {15, 16, 17}, {20, 20.1, 20.2}},
                               {{10, 10, 10}, {12, nan, 12}, {40, 40, 40}}};
  const json t = study_table(st, step_jobs(fin));
  const auto rows = parse_csv(study_table_to_csv(t));
  ASSERT_EQ(rows.size(), 7u);  // header + 2 β × 3 scopes
  const auto& h = rows[0];
  const std::vector<std::string> tail(h.end() - 6, h.end());
  EXPECT_EQ(tail, std::vector<std::string>({"difference_mm_step1", "difference_mm_step0.75",
                                            "difference_mm_step0.5", "step_spread_mm",
                                            "step_tolerance_mm", "step_converged"}));
  // 12 cell columns, replicas (n) + 4 × min/max, then the 6 step-convergence columns.
  EXPECT_EQ(h.size(), 12u + 9u + 6u);
  auto col = [&](const std::string& name) {
    return static_cast<std::size_t>(std::find(h.begin(), h.end(), name) - h.begin());
  };
  for (const auto& r : rows) ASSERT_EQ(r.size(), h.size());
  // 30°: UTC, PDC, SDC; 45°: UTC, PDC, SDC. Values as the JSON writes them.
  const json& u = t["rows"][0]["step_convergence"]["difference_mm"]["UTC"];
  EXPECT_EQ(rows[1][col("difference_mm_step0.75")], u["values"][1].dump());
  EXPECT_EQ(rows[1][col("step_spread_mm")], u["spread_mm"].dump());
  EXPECT_EQ(rows[1][col("step_tolerance_mm")], "0.5");
  EXPECT_EQ(rows[1][col("step_converged")], "true");
  EXPECT_EQ(rows[2][col("step_converged")], "false");  // PDC at 30°
  EXPECT_EQ(rows[3][col("step_converged")], "");       // the reference has no difference
  EXPECT_EQ(rows[3][col("difference_mm_step1")], "");
  EXPECT_EQ(rows[5][col("difference_mm_step0.75")], "");  // PDC at 45°: the failed run
  EXPECT_EQ(rows[5][col("difference_mm_step1")], "-28.0");
  EXPECT_EQ(rows[5][col("step_spread_mm")], "0.0");
  EXPECT_EQ(rows[5][col("step_converged")], "");  // unknown, not false
  // A study without step_convergence has none of the columns.
  st.request.erase("step_convergence");
  const auto plain = parse_csv(study_table_to_csv(study_table(st, step_jobs(fin))));
  EXPECT_EQ(std::find(plain[0].begin(), plain[0].end(), "step_converged"), plain[0].end());
}
