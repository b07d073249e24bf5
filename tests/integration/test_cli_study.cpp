// `colonsim study he2019 --replicas N`: every case is run N times with the time step scaled by
// 1, 0.95, 0.90, ...; each Table I row gets the spread over the replicas; --step-convergence:
// the step × 1, 0.75, 0.5 and a verdict per difference (server/src/cli_study.cpp).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_runner.hpp"

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

using Out = colonsim::test_support::CliOut;
Out run(const std::string& args) {
  return colonsim::test_support::run_cli(args);
}

/// `colonsim ARGS` with stdout discarded: exit status (-1 if it did not exit) and stderr.
struct Err {
  int status;
  std::string text;
};
Err run_stderr(const std::string& args) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path err = fs::path(::testing::TempDir()) / (std::string(info->name()) + ".err");
  const std::string cmd =
      std::string(COLONSIM_BINARY) + " " + args + " > /dev/null 2> " + err.string();
  const int rc = std::system(cmd.c_str());
  std::ifstream in(err);
  std::stringstream ss;
  ss << in.rdbuf();
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, ss.str()};
}

json read_json(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

}  // namespace

TEST(StudyCli, ReplicasScaleTheStepAndReportTheSpreadOfEachCell) {
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_replicas";
  fs::remove_all(dir);
  // 30 ms of free flight on the coarse mesh: 6 runs of a few hundred steps.
  const Out o =
      run("study he2019 --mesh coarse --end-time 0.03 --betas 0 --scopes UTC SDC "
          "--replicas 3 --workers 2 --json --out " +
          dir.string());
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  const json t = json::parse(o.stdout_text);
  ASSERT_EQ(t["rows"].size(), 1u);
  const json& row = t["rows"][0];
  const json& rep = row["replicas"];
  EXPECT_EQ(rep["n"], 3);
  ASSERT_EQ(rep["step_factor"].size(), 3u);
  EXPECT_DOUBLE_EQ(rep["step_factor"][1].get<double>(), 0.95);
  EXPECT_DOUBLE_EQ(rep["step_factor"][2].get<double>(), 0.90);
  // Replica 0 is the plain study: its values are the main cells.
  const json& fu = rep["final_deformation_mm"]["UTC"];
  ASSERT_EQ(fu["values"].size(), 3u);
  EXPECT_EQ(fu["values"][0], row["final_deformation_mm"]["UTC"]);
  EXPECT_EQ(rep["difference_mm"]["UTC"]["values"][0], row["difference_mm"]["UTC"]);
  EXPECT_EQ(rep["drive_stop_difference_mm"]["UTC"]["values"][0],
            row["drive_stop_difference_mm"]["UTC"]);
  // The row's drive-stop cell is the run's own result (30 ms: the drive still pushes, so the
  // insertion ends with the run).
  const json res = read_json(dir / "UTC_beta0" / "result.json");
  EXPECT_EQ(row["drive_stop_deformation_mm"]["UTC"], res["drive_stop_deformation_mm"]);
  EXPECT_DOUBLE_EQ(res["drive_stop_time_s"].get<double>(), 0.03);
  // mean / min / max of the values (reference: computed here from the values).
  for (const char* group : {"difference_mm", "max_difference_mm", "drive_stop_difference_mm"}) {
    const json& st = rep[group]["UTC"];
    double sum = 0, lo = 1e300, hi = -1e300;
    for (const auto& v : st["values"]) {
      sum += v.get<double>();
      lo = std::min(lo, v.get<double>());
      hi = std::max(hi, v.get<double>());
    }
    EXPECT_DOUBLE_EQ(st["mean"].get<double>(), sum / 3) << group;
    EXPECT_EQ(st["min"].get<double>(), lo) << group;
    EXPECT_EQ(st["max"].get<double>(), hi) << group;
  }
  // Replica k runs with dt_safety = 0.8 (the default) × factor_k, in its own directory; in
  // free flight the stable step is fixed by the mesh, so dt_k / dt_0 = factor_k.
  EXPECT_DOUBLE_EQ(
      read_json(dir / "UTC_beta0" / "spec.json")["numerics"]["dt_safety"].get<double>(), 0.8);
  EXPECT_DOUBLE_EQ(read_json(dir / "replica2" / "UTC_beta0" / "spec.json")["numerics"]["dt_safety"]
                       .get<double>(),
                   0.8 * 0.9);
  // The mass-scaling floor scales with it (coarse floor 2e-5 s), so the step in contact shrinks
  // too.
  EXPECT_DOUBLE_EQ(
      read_json(dir / "replica2" / "UTC_beta0" / "spec.json")["numerics"]["mass_scaling_dt_s"]
          .get<double>(),
      2e-5 * 0.9);
  const json r0 = read_json(dir / "UTC_beta0" / "result.json");
  const json r2 = read_json(dir / "replica2" / "UTC_beta0" / "result.json");
  EXPECT_NEAR(r2["dt_s"].get<double>() / r0["dt_s"].get<double>(), 0.9, 1e-9);
  // The trend criteria (jobs::trend_criteria) read the same cells: at one β only the sign is
  // known, and its margin is minus the cell; replica-resolved over the three runs.
  const json& neg = t["trend"]["observables"]["final"]["criteria"][1];
  EXPECT_EQ(neg["id"], "negative_at_largest_beta");
  EXPECT_EQ(neg["scope"], "UTC");
  EXPECT_EQ(neg["margin_mm"].get<double>(), -row["difference_mm"]["UTC"].get<double>());
  EXPECT_EQ(neg["replicas"], 3);
  EXPECT_EQ(neg["replicas_known"], 3);
  int below = 0;  // replicas whose UTC − SDC is below −0.01 mm (jobs::kTrendToleranceMm)
  for (const auto& v : rep["difference_mm"]["UTC"]["values"]) below += v.get<double>() < -0.01;
  EXPECT_EQ(neg["replicas_holding"], below);
  EXPECT_TRUE(t["trend"]["observables"]["final"]["criteria"][0]["holds"].is_null());
  // With β = 0 alone, the paper's own UTC − SDC (+3.7 mm) is not negative: the sign criterion
  // is about the largest β of the table.
  EXPECT_EQ(t["trend"]["observables"]["paper"]["criteria"][1]["holds"], false);
  // table.json lists all six runs with their replica index.
  const json full = read_json(dir / "table.json");
  ASSERT_EQ(full["runs"].size(), 6u);
  EXPECT_EQ(full["runs"][5]["replica"], 2);
}

TEST(StudyCli, TextOutputPrintsTheTrendCriteria) {
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_text";
  fs::remove_all(dir);
  const Out o =
      run("study he2019 --mesh coarse --end-time 0.02 --betas 0 --scopes UTC SDC "
          "--workers 2 --out " +
          dir.string());
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  EXPECT_NE(o.stdout_text.find("Trend criteria of He, Bai & Zhou 2019"), std::string::npos)
      << o.stdout_text;
  // The printed verdict of each criterion is table.json's.
  const json trend = read_json(dir / "table.json")["trend"];
  ASSERT_EQ(trend["observables"]["final"]["criteria"].size(), 2u);
  for (const auto& c : trend["observables"]["final"]["criteria"]) {
    const std::string word = c["holds"].is_null() ? "n/a" : c["holds"] == true ? "yes" : "no";
    const std::string line = "    " + word +
                             std::string(4 - std::min<size_t>(4, word.size()), ' ') + " " +
                             c["description"].get<std::string>();
    EXPECT_NE(o.stdout_text.find(line), std::string::npos) << line << "\n" << o.stdout_text;
  }
}

TEST(StudyCli, ReplicasOutOfRangeIsBadInput) {
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_bad";
  fs::remove_all(dir);
  EXPECT_EQ(run("study he2019 --replicas 9 --out " + dir.string()).status, 2);
  EXPECT_EQ(run("study he2019 --replicas 0 --out " + dir.string()).status, 2);
  // 0.05 × 0.95: the second replica's dt_safety would be below the spec's minimum.
  EXPECT_EQ(run("study he2019 --replicas 2 --set '{\"numerics\": {\"dt_safety\": 0.05}}' --out " +
                dir.string())
                .status,
            2);
  EXPECT_FALSE(fs::exists(dir / "table.json"));
}

TEST(StudyCli, InvalidSetPatchIsRefusedWithItsPointerBeforeAnyRun) {
  // spec.cpp: colon.inner_diameter_mm must lie in [20, 100] mm; 5 mm is outside.
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_bad_set";
  fs::remove_all(dir);
  const Err bad = run_stderr(
      "study he2019 --betas 0 --scopes UTC SDC --set "
      "'{\"colon\": {\"inner_diameter_mm\": 5}, \"end_time_s\": -1}' --out " +
      dir.string());
  EXPECT_EQ(bad.status, 2);
  // Every error, each with its pointer.
  EXPECT_NE(bad.text.find("--set: /colon/inner_diameter_mm: "), std::string::npos) << bad.text;
  EXPECT_NE(bad.text.find("--set: /end_time_s: "), std::string::npos) << bad.text;
  EXPECT_FALSE(fs::exists(dir / "table.json"));
  EXPECT_FALSE(fs::exists(dir / "UTC_beta0"));
  // An out-of-range --end-time (spec: at most 100 s) is named as the option it came from.
  const Err end = run_stderr("study he2019 --end-time 200 --out " + dir.string());
  EXPECT_EQ(end.status, 2);
  EXPECT_NE(end.text.find("--end-time: /end_time_s: "), std::string::npos) << end.text;
  EXPECT_FALSE(fs::exists(dir / "table.json"));
}

TEST(StudyCli, JsonIsTheApiTableForAnyAngleAndReference) {
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_api_table";
  fs::remove_all(dir);
  // β = 15° is not in the paper, and without the SDC the reference falls back to the first
  // scope, as in POST /studies (jobs::parse_study_request).
  const Out o =
      run("study he2019 --mesh coarse --end-time 0.02 --betas 15 15 --scopes UTC PDC "
          "--workers 2 --json --out " +
          dir.string());
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  const json t = json::parse(o.stdout_text);
  EXPECT_EQ(t["reference"], "UTC");
  EXPECT_EQ(t["complete"], true);
  EXPECT_EQ(t["paper_source"], "He, Bai & Zhou 2019, Table I (cm converted to mm)");
  // The API table's members, every one: study_id too, null without a stored study (it was
  // left out, while docs/api.md says "the same object with \"study_id\": null").
  ASSERT_TRUE(t.contains("study_id"));
  EXPECT_TRUE(t["study_id"].is_null());
  for (const char* k : {"reference", "complete", "rows", "trend"}) EXPECT_TRUE(t.contains(k)) << k;
  ASSERT_EQ(t["rows"].size(), 1u);  // the repeated 15 runs once
  const json& row = t["rows"][0];
  EXPECT_EQ(row["beta_deg"].get<double>(), 15.0);
  EXPECT_FALSE(row.contains("paper_difference_mm"));
  EXPECT_FALSE(row["difference_mm"].contains("UTC"));
  EXPECT_EQ(row["difference_mm"]["PDC"].get<double>(),
            row["final_deformation_mm"]["PDC"].get<double>() -
                row["final_deformation_mm"]["UTC"].get<double>());
  EXPECT_EQ(read_json(dir / "table.json")["runs"].size(), 2u);
  EXPECT_TRUE(t["trend"].contains("applicable"));
  // The row's warnings are its runs' result warnings by scope, as in the API's table (0.02 s
  // from 10 mm inside: the scope has not reached the wall, no_contact at least).
  json want = json::object();
  const json full = read_json(dir / "table.json");
  for (const auto& r : full["runs"]) {
    json codes = json::array();
    for (const auto& w : r["result"]["warnings"]) codes.push_back(w["code"]);
    if (!codes.empty()) want[r["scope"].get<std::string>()] = codes;
  }
  EXPECT_FALSE(want.empty());
  EXPECT_EQ(row["warnings"], want) << row.dump();
  // table.csv beside table.json: the same cells, one line per (β, scope), codes joined by ';',
  // no job id (the runs are not stored jobs).
  std::ifstream csv(dir / "table.csv");
  ASSERT_TRUE(csv.good());
  std::string header, line;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("beta_deg,scope,final_deformation_mm,difference_mm,", 0), 0u) << header;
  int lines = 0;
  while (std::getline(csv, line)) {
    ++lines;
    std::vector<std::string> cells;
    std::stringstream ls(line);
    std::string c;
    while (std::getline(ls, c, ',')) cells.push_back(c);
    if (line.back() == ',') cells.emplace_back();
    ASSERT_EQ(cells.size(), 12u) << line;
    const std::string sc = cells[1];
    EXPECT_EQ(std::stod(cells[2]), row["final_deformation_mm"][sc].get<double>()) << line;
    std::string codes;
    for (const auto& w : want.value(sc, json::array()))
      codes += (codes.empty() ? "" : ";") + w.get<std::string>();
    EXPECT_EQ(cells[10], codes) << line;
    EXPECT_EQ(cells[11], "") << line;
  }
  EXPECT_EQ(lines, 2);
}

TEST(StudyCli, ACustomCalibreRunsBesideThePresetsUnderItsName) {
  // --scopes NAME=DIAMETER_MM, as {"name", "diameter_mm"} in POST /studies (device review: a
  // 10 mm scope could not be compared with the PDC in a study, so it had no replicas).
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_custom_scope";
  fs::remove_all(dir);
  const Out o =
      run("study he2019 --mesh coarse --end-time 0.02 --betas 30 --scopes D10=10 PDC "
          "--workers 2 --json --out " +
          dir.string());
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  const json t = json::parse(o.stdout_text);
  EXPECT_EQ(t["reference"], "D10");  // no SDC: the first scope, as in POST /studies
  ASSERT_EQ(t["rows"].size(), 1u);
  EXPECT_TRUE(t["rows"][0]["final_deformation_mm"]["D10"].is_number());
  EXPECT_TRUE(t["rows"][0]["difference_mm"]["PDC"].is_number());
  EXPECT_EQ(read_json(dir / "D10_beta30" / "spec.json")["scope"]["diameter_mm"], 10.0);
  EXPECT_EQ(read_json(dir / "PDC_beta30" / "spec.json")["scope"], "PDC");
  for (const char* bad : {"UTC=10", "D10", "D10=1", "D10=10mm"}) {
    const Err e = run_stderr(std::string("study he2019 --scopes ") + bad + " --out " +
                             (dir / "bad").string());
    EXPECT_EQ(e.status, 2) << bad;
    EXPECT_NE(e.text.find("--scopes"), std::string::npos) << bad << ": " << e.text;
  }
  const Err twice = run_stderr("study he2019 --end-time 0.01 --scopes D10=10 D10=11 --out " +
                               (dir / "twice").string());
  EXPECT_EQ(twice.status, 2);
  EXPECT_NE(twice.text.find("given twice"), std::string::npos) << twice.text;
}

TEST(StudyCli, APatchMayNotReplaceTheStudysScopesOrAngles) {
  // --set '{"scope": "SDC"}' ran the SDC in every column labelled UTC / PDC (API review).
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_set_scope";
  fs::remove_all(dir);
  const Err s = run_stderr("study he2019 --set '{\"scope\": \"SDC\"}' --out " + dir.string());
  EXPECT_EQ(s.status, 2);
  EXPECT_NE(s.text.find("--set: /scope: "), std::string::npos) << s.text;
  const Err b = run_stderr("study he2019 --set '{\"beta_deg\": 10}' --out " + dir.string());
  EXPECT_EQ(b.status, 2);
  EXPECT_NE(b.text.find("--set: /beta_deg: "), std::string::npos) << b.text;
  EXPECT_FALSE(fs::exists(dir / "table.json"));
}

TEST(StudyCli, AnUnwritableOutOrANonPositiveEndTimeIsBadInputBeforeAnyRun) {
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_out_file";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path file = dir / "a-file";
  std::ofstream(file) << "x";
  // A file as --out: the runs used to go ahead and the table was lost at the end (status 1).
  const Err o =
      run_stderr("study he2019 --betas 0 --scopes UTC --end-time 0.002 --out " + file.string());
  EXPECT_EQ(o.status, 2);
  EXPECT_NE(o.text.find("--out "), std::string::npos) << o.text;
  EXPECT_EQ(run("run --spec /dev/null --out " + file.string()).status, 2);
  // --end-time 0 or -1 used to run the full-length study.
  for (const char* t : {"0", "-1"}) {
    const Err e =
        run_stderr(std::string("study he2019 --end-time ") + t + " --out " + (dir / "e").string());
    EXPECT_EQ(e.status, 2) << t;
    EXPECT_NE(e.text.find("--end-time: /end_time_s: "), std::string::npos) << e.text;
  }
  EXPECT_FALSE(fs::exists(dir / "e" / "table.json"));
}

TEST(StudyCli, AnglesThatRoundAlikeGetTheirOwnRunDirectories) {
  // 12.2° and 12.7° both wrote UTC_beta12, one run overwriting the other (API review).
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_beta_dirs";
  fs::remove_all(dir);
  const Out o =
      run("study he2019 --mesh coarse --end-time 0.002 --betas 12.2 12.7 30 "
          "--scopes UTC --json --out " +
          dir.string());
  ASSERT_EQ(o.status, 0);
  EXPECT_TRUE(fs::exists(dir / "UTC_beta12.2" / "result.json"));
  EXPECT_TRUE(fs::exists(dir / "UTC_beta12.7" / "result.json"));
  EXPECT_TRUE(fs::exists(dir / "UTC_beta30" / "result.json"));
}

TEST(StudyCli, PaperValuesStandOnlyBesideTheSmallScopesRunAgainstTheSdc) {
  // The paper's Table I is UTC − SDC and PDC − SDC: a UTC-only study against the SDC shows the
  // UTC's, and a study whose reference is not the SDC shows none.
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_paper_cells";
  fs::remove_all(dir);
  const Out a =
      run("study he2019 --mesh coarse --end-time 0.002 --betas 30 --scopes UTC SDC "
          "--json --out " +
          dir.string());
  ASSERT_EQ(a.status, 0);
  const json row = json::parse(a.stdout_text)["rows"][0];
  ASSERT_TRUE(row.contains("paper_difference_mm"));
  EXPECT_EQ(row["paper_difference_mm"]["UTC"].get<double>(), -16.7);  // He et al. Table I, cm
  EXPECT_FALSE(row["paper_difference_mm"].contains("PDC"));
  const Out b =
      run("study he2019 --mesh coarse --end-time 0.002 --betas 30 --scopes UTC PDC "
          "--json --out " +
          dir.string());
  ASSERT_EQ(b.status, 0);
  EXPECT_FALSE(json::parse(b.stdout_text)["rows"][0].contains("paper_difference_mm"));
}

// `--end-time 0.01 --set '{"end_time_s": 0.03}'` gives the end time twice, and the patch would
// win without a word: the pair is bad input, before any run.
TEST(StudyCli, EndTimeGivenByBothTheOptionAndThePatchIsBadInput) {
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_end_time_twice";
  fs::remove_all(dir);
  const Err both = run_stderr(
      "study he2019 --betas 0 --scopes UTC --end-time 0.01 --set '{\"end_time_s\": 0.03}' --out " +
      dir.string());
  EXPECT_EQ(both.status, 2) << both.text;
  EXPECT_NE(both.text.find("--set: /end_time_s: given with --end-time as well"), std::string::npos)
      << both.text;
  EXPECT_FALSE(fs::exists(dir / "table.json"));
  const Out help = run("study --help");
  EXPECT_NE(help.stdout_text.find("not together with end_time_s in"), std::string::npos)
      << help.stdout_text;
}

// `--material REPORT` took any report's material: a fit that ended on its bounds (c10_pa = 6e8,
// a specimen given in metres) or constants outside a material object's ranges ran. Refused as
// the daemon refuses calibration:<id>.
TEST(StudyCli, AMaterialReportThatTheApiWouldRefuseIsBadInput) {
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_bad_material";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const json metres = {{"model", "mooney-rivlin-3"}, {"c10_pa", 6e8},         {"c01_pa", 6e8},
                       {"c11_pa", 2.5e10},           {"density_kg_m3", 1040}, {"effect", "none"}};
  const json pinned = {
      {"material", metres},
      {"warnings",
       {"the base fit ends on its bounds (c10_pa = 6e+08 Pa, c01_pa = 6e+08 Pa, c11_pa = 2.5e+10 "
        "Pa): check the units of stress and stretch; no candidate is accepted against a base fit "
        "limited by its bounds"}}};
  std::ofstream(dir / "pinned.json") << pinned.dump();
  const Err a = run_stderr("study he2019 --betas 0 --scopes UTC --end-time 0.01 --material " +
                           (dir / "pinned.json").string() + " --out " + (dir / "out").string());
  EXPECT_EQ(a.status, 2) << a.text;
  EXPECT_NE(a.text.find("cannot be used: its report warns \"the base fit ends on its bounds"),
            std::string::npos)
      << a.text;
  const json unwarned = {{"material", metres}, {"warnings", json::array()}};
  std::ofstream(dir / "unwarned.json") << unwarned.dump();
  const Err b = run_stderr("study he2019 --betas 0 --scopes UTC --end-time 0.01 --material " +
                           (dir / "unwarned.json").string() + " --out " + (dir / "out").string());
  EXPECT_EQ(b.status, 2) << b.text;
  EXPECT_NE(b.text.find("c10_pa = 600000000.0: must be between 0.0 and 100000000.0 Pa"),
            std::string::npos)
      << b.text;
  EXPECT_FALSE(fs::exists(dir / "out" / "table.json"));
}

// `--material REPORT` with a calibration chain of two effects (the report's material.effect
// "mullins+viscoelastic" and its list material.effects): the wall takes both, and a short coarse
// run finishes. The same report with a chain the shell cannot take (stiffening with anisotropy,
// which share k1 and k2) is bad input, so the accepted run did read the chain.
TEST(StudyCli, AReportWithAChainOfTwoEffectsRunsAShortCoarseJob) {
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_chain";
  fs::remove_all(dir);
  fs::create_directories(dir);
  json material = {{"model", "mooney-rivlin-3"},
                   {"c10_pa", 652.01},
                   {"c01_pa", 42800.0},
                   {"c11_pa", 219100.0},
                   {"density_kg_m3", 1040},
                   {"effect", "mullins+viscoelastic"},
                   {"effects", {"mullins", "viscoelastic"}},
                   {"mullins_r", 1.8},
                   {"mullins_m_pa", 8000.0},
                   {"prony_g", {0.35, 0.25}},
                   {"prony_tau_s", {0.04, 0.6}}};
  std::ofstream(dir / "chain.json") << json{{"material", material}, {"warnings", json::array()}};
  const Out o =
      run("study he2019 --mesh coarse --betas 0 --scopes UTC --end-time 0.01 --json "
          "--material " +
          (dir / "chain.json").string() + " --out " + (dir / "out").string());
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  const json res = read_json(dir / "out" / "UTC_beta0" / "result.json");
  EXPECT_FALSE(res.contains("error")) << res.dump();
  EXPECT_TRUE(res.contains("final_deformation_mm")) << res.dump();

  json bad = material;
  bad["effect"] = "strain_stiffening+anisotropy";
  bad["effects"] = {"strain_stiffening", "anisotropy"};
  bad["k1_pa"] = 1e4;
  bad["k2"] = 1.0;
  bad["fibre_orientation"] = "axial";
  std::ofstream(dir / "bad.json") << json{{"material", bad}, {"warnings", json::array()}};
  const Err b = run_stderr(
      "study he2019 --mesh coarse --betas 0 --scopes UTC --end-time 0.01 "
      "--material " +
      (dir / "bad.json").string() + " --out " + (dir / "bad_out").string());
  EXPECT_EQ(b.status, 2) << b.text;
  EXPECT_NE(b.text.find("share k1_pa and k2"), std::string::npos) << b.text;
  fs::remove_all(dir);
}

// `--step-convergence`: every case at the step × 1, 0.75, 0.5 (step0.75/, step0.5/ beside the
// plain runs), and each difference's spread against max(2 % of |× 0.5|, 0.5 mm).
TEST(StudyCli, StepConvergenceRunsThreeStepsAndGivesEachDifferenceAVerdict) {
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_step_convergence";
  fs::remove_all(dir);
  // 20 ms of free flight on the coarse mesh: 6 runs of a few hundred steps.
  const Out o =
      run("study he2019 --mesh coarse --end-time 0.02 --betas 0 --scopes UTC SDC "
          "--step-convergence --workers 2 --json --out " +
          dir.string());
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  const json t = json::parse(o.stdout_text);
  const json& row = t["rows"][0];
  const json& sc = row["step_convergence"];
  EXPECT_EQ(sc["step_factor"], json({1.0, 0.75, 0.5}));
  EXPECT_EQ(row["replicas"]["step_factor"], json({1.0, 0.75, 0.5}));
  const json& d = sc["difference_mm"]["UTC"];
  // The values are the runs' differences, step by step (replica k: the step × factor k).
  EXPECT_EQ(d["values"], row["replicas"]["difference_mm"]["UTC"]["values"]);
  EXPECT_EQ(d["values"][0], row["difference_mm"]["UTC"]);
  const double v1 = d["values"][0].get<double>(), v5 = d["values"][2].get<double>();
  EXPECT_DOUBLE_EQ(d["spread_mm"].get<double>(), std::fabs(v1 - v5));
  EXPECT_DOUBLE_EQ(d["tolerance_mm"].get<double>(), std::max(0.02 * std::fabs(v5), 0.5));
  EXPECT_EQ(d["converged"], d["spread_mm"].get<double>() <= d["tolerance_mm"].get<double>());
  const json& sum = t["step_convergence"];
  EXPECT_EQ(sum["cells_total"], 1);
  EXPECT_EQ(sum["cells_converged"], d["converged"] == true ? 1 : 0);
  EXPECT_EQ(sum["converged"], d["converged"]);
  // The runs' own steps: dt_safety 0.8 × factor, the mass-scaling floor with it (coarse 2e-5 s).
  for (const auto& [sub, f] :
       {std::pair<std::string, double>{"", 1.0}, {"step0.75", 0.75}, {"step0.5", 0.5}}) {
    const json spec = read_json(dir / sub / "UTC_beta0" / "spec.json");
    EXPECT_DOUBLE_EQ(spec["numerics"]["dt_safety"].get<double>(), 0.8 * f) << sub;
    EXPECT_DOUBLE_EQ(spec["numerics"]["mass_scaling_dt_s"].get<double>(), 2e-5 * f) << sub;
  }
  const json r0 = read_json(dir / "UTC_beta0" / "result.json");
  const json r2 = read_json(dir / "step0.5" / "UTC_beta0" / "result.json");
  EXPECT_NEAR(r2["dt_s"].get<double>() / r0["dt_s"].get<double>(), 0.5, 1e-9);
  const json full = read_json(dir / "table.json");
  ASSERT_EQ(full["runs"].size(), 6u);
  EXPECT_EQ(full["runs"][5]["step_factor"], 0.5);
  EXPECT_EQ(full["step_convergence"], sum);
  // table.csv: the step-convergence columns of the UTC row are the JSON's.
  std::ifstream csv(dir / "table.csv");
  std::string header, utc;
  std::getline(csv, header);
  std::getline(csv, utc);
  EXPECT_NE(header.find(",difference_mm_step1,difference_mm_step0.75,difference_mm_step0.5,"
                        "step_spread_mm,step_tolerance_mm,step_converged"),
            std::string::npos)
      << header;
  const std::string want_tail = "," + d["values"][0].dump() + "," + d["values"][1].dump() + "," +
                                d["values"][2].dump() + "," + d["spread_mm"].dump() + "," +
                                d["tolerance_mm"].dump() + "," + d["converged"].dump();
  ASSERT_GE(utc.size(), want_tail.size());
  EXPECT_EQ(utc.substr(utc.size() - want_tail.size()), want_tail) << utc;
}

TEST(StudyCli, StepConvergenceTextOutputPrintsTheVerdictsAndTheCount) {
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_step_convergence_text";
  fs::remove_all(dir);
  const Out o =
      run("study he2019 --mesh coarse --end-time 0.01 --betas 30 --scopes UTC SDC "
          "--step-convergence --workers 2 --out " +
          dir.string());
  ASSERT_EQ(o.status, 0) << o.stdout_text;
  EXPECT_NE(o.stdout_text.find("Step convergence of SC minus SDC (mm): the step x 1, 0.75, 0.5"),
            std::string::npos)
      << o.stdout_text;
  const json sum = read_json(dir / "table.json")["step_convergence"];
  const std::string count =
      std::to_string(sum["cells_converged"].get<int>()) + " of 1 cells converged";
  EXPECT_NE(o.stdout_text.find(count), std::string::npos) << o.stdout_text;
}

TEST(StudyCli, StepConvergenceWithReplicasOrTooSmallAStepIsBadInput) {
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_study_step_convergence_bad";
  fs::remove_all(dir);
  for (const char* n : {"1", "3"}) {
    const Err e = run_stderr(std::string("study he2019 --step-convergence --replicas ") + n +
                             " --out " + dir.string());
    EXPECT_EQ(e.status, 2) << n;
    EXPECT_NE(e.text.find("--step-convergence: not together with --replicas"), std::string::npos)
        << e.text;
  }
  // 0.09 × 0.5 = 0.045: the step × 0.5 run's dt_safety would be below the minimum 0.05.
  const Err s = run_stderr(
      "study he2019 --step-convergence --set '{\"numerics\": {\"dt_safety\": 0.09}}' --out " +
      dir.string());
  EXPECT_EQ(s.status, 2);
  EXPECT_NE(s.text.find("--step-convergence: step-convergence run 2 (step × 0.5) would run with "
                        "dt_safety 0.09"),
            std::string::npos)
      << s.text;
  EXPECT_FALSE(fs::exists(dir / "table.json"));
  EXPECT_FALSE(fs::exists(dir / "UTC_beta0"));
  const Out help = run("study --help");
  EXPECT_NE(help.stdout_text.find("--step-convergence"), std::string::npos);
}
