// Calibrations through the daemon: queued as jobs of kind "calibration", the report served at
// /calibrations/{id}, predictions from it, and its material usable by a job. Data: Treloar 1944,
// 20 °C uniaxial (a local copy of the data set of docs/calibration.md §4.1, not shipped with the
// repository), fitted with the base model alone.
#include "integration/daemon.hpp"

using namespace colonsim::testing;

namespace {

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Treloar's data are not shipped with the repository (docs/calibration.md §4); the tests that
/// post them are skipped without them.
bool treloar_present() {
  return fs::exists(fs::path(COLONSIM_SHARED_DIR) /
                    "data/measured/treloar1944/treloar1944_20C_uniaxial.csv");
}

json treloar_request() {
  const std::string csv = read_text(fs::path(COLONSIM_SHARED_DIR) /
                                    "data/measured/treloar1944/treloar1944_20C_uniaxial.csv");
  return {{"tests",
           {{{"name", "treloar-uniaxial"},
             {"mode", "uniaxial"},
             {"csv", csv},
             {"columns",
              {{"stretch", "stretch"}, {"stress", "nominal_stress_MPa(=kgf/cm2*0.0980665)"}}},
             {"units", {{"stress", "MPa"}}}}}},
          {"base_model", "mooney-rivlin-3"},
          {"effects", json::array()}};
}

}  // namespace

TEST(Calibrations, QueuedCalibrationGivesAReportPredictionsAndAMaterial) {
  if (!treloar_present()) GTEST_SKIP() << "measured data not found: " << COLONSIM_SHARED_DIR;
  const fs::path dir = make_temp_dir("calib");
  Daemon d(dir, {"--fake-runner"});
  ASSERT_TRUE(d.start()) << d.log();
  auto [st, c] = d.post("/api/v1/calibrations", treloar_request().dump());
  ASSERT_EQ(st, 202) << c.dump();
  const std::string id = c["id"];
  EXPECT_EQ(c["kind"], "calibration");
  json rep;
  for (int i = 0; i < 6000; ++i) {
    rep = d.get("/api/v1/calibrations/" + id).second;
    const std::string s = rep.value("state", "");
    if (s == "succeeded" || s == "failed" || s == "cancelled") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(rep.value("state", ""), "succeeded") << rep.dump() << d.log();
  for (const char* k : {"base", "candidates", "selected_effect", "material"})
    EXPECT_TRUE(rep.contains(k)) << k;
  EXPECT_EQ(rep["material_name"], "calibration:" + id);
  // A good fit is usable as a material: material_refusal is there, and null.
  ASSERT_TRUE(rep.contains("material_refusal")) << rep.dump();
  EXPECT_TRUE(rep["material_refusal"].is_null()) << rep["material_refusal"];

  // The list: calibrations only, newest first, each a summary of its report.
  const auto [sim_status, sim] = d.post("/api/v1/jobs", R"({"scope": "UTC", "beta_deg": 0,
                                                   "material": "he2019"})");
  ASSERT_EQ(sim_status, 202) << sim.dump();
  auto [ls, list] = d.get("/api/v1/calibrations");
  ASSERT_EQ(ls, 200) << list.dump();
  ASSERT_EQ(list["calibrations"].size(), 1u) << list.dump();
  EXPECT_EQ(list["calibrations"][0]["id"], id);
  EXPECT_EQ(list["calibrations"][0]["selected_effect"], rep["selected_effect"]);
  EXPECT_EQ(list["calibrations"][0]["material_name"], "calibration:" + id);
  ASSERT_TRUE(list["calibrations"][0].contains("material_refusal"));
  EXPECT_TRUE(list["calibrations"][0]["material_refusal"].is_null());
  EXPECT_FALSE(list["calibrations"][0].contains("base"));  // a summary, not the report
  EXPECT_TRUE(list.contains("next_page_token"));
  auto [ks, kinds] = d.get("/api/v1/jobs?kind=calibration");
  ASSERT_EQ(ks, 200);
  ASSERT_EQ(kinds["jobs"].size(), 1u);
  EXPECT_EQ(kinds["jobs"][0]["id"], id);
  EXPECT_EQ(d.get("/api/v1/jobs?kind=simulation").second["jobs"][0]["id"], sim["id"]);
  auto [bk, badkind] = d.get("/api/v1/jobs?kind=rocket");
  EXPECT_EQ(bk, 400);
  EXPECT_EQ(badkind["errors"][0]["pointer"], "/kind") << badkind.dump();

  auto [ps, pred] = d.post("/api/v1/calibrations/" + id + "/predict",
                           R"({"mode": "uniaxial", "t_s": [0, 1, 2], "stretch": [1.0, 1.5, 2.0]})");
  ASSERT_EQ(ps, 200) << pred.dump();
  ASSERT_EQ(pred["nominal_stress_pa"].size(), 3u);
  EXPECT_NEAR(pred["nominal_stress_pa"][0].get<double>(), 0.0, 1e-6);  // no stress at stretch 1
  EXPECT_GT(pred["nominal_stress_pa"][2].get<double>(), pred["nominal_stress_pa"][1].get<double>());

  auto [bs, bad] = d.post("/api/v1/calibrations/" + id + "/predict", R"({"mode": "twisting"})");
  EXPECT_EQ(bs, 422);
  EXPECT_TRUE(has_pointer(bad, "/mode")) << bad.dump();
  auto [as, arr] = d.post("/api/v1/calibrations/" + id + "/predict", "[]");
  EXPECT_EQ(as, 422);
  EXPECT_TRUE(has_pointer(arr, "")) << arr.dump();  // RFC 6901: "" is the whole document

  // The same Idempotency-Key and body replay the calibration, and say so.
  const httplib::Headers key = {{"Idempotency-Key", "calibration-key-1"}};
  auto first =
      d.client().Post("/api/v1/calibrations", key, treloar_request().dump(), "application/json");
  auto again =
      d.client().Post("/api/v1/calibrations", key, treloar_request().dump(), "application/json");
  ASSERT_TRUE(first && again);
  EXPECT_EQ(first->status, 202);
  EXPECT_EQ(again->status, 202);
  EXPECT_FALSE(first->has_header("Idempotent-Replayed"));
  EXPECT_EQ(again->get_header_value("Idempotent-Replayed"), "true");
  EXPECT_EQ(json::parse(first->body)["id"], json::parse(again->body)["id"]);

  // The calibrated material is a job material; an unknown calibration is not.
  auto [js, job] = d.post("/api/v1/jobs", json{{"scope", "UTC"},
                                               {"beta_deg", 0},
                                               {"material", "calibration:" + id},
                                               {"end_time_s", 0.05}}
                                              .dump());
  EXPECT_EQ(js, 202) << job.dump();
  EXPECT_EQ(d.wait_terminal(job.value("id", "0")).value("state", ""), "succeeded");
  // Leading zeros name the same calibration and the job's spec says calibration:<id>; a sign
  // or a space is refused at /material (before: "calibration:0<id>" was kept as given and
  // "calibration:+<id>" was reported as an unknown id).
  auto [zs, zero] = d.post("/api/v1/jobs", json{{"scope", "UTC"},
                                                {"beta_deg", 0},
                                                {"material", "calibration:00" + id},
                                                {"end_time_s", 0.05}}
                                               .dump());
  ASSERT_EQ(zs, 202) << zero.dump();
  EXPECT_EQ(zero["spec"]["material"], "calibration:" + id) << zero.dump();
  for (const std::string& bad : {"calibration:+" + id, "calibration: " + id}) {
    auto [bs2, b2] =
        d.post("/api/v1/jobs", json{{"scope", "UTC"}, {"beta_deg", 0}, {"material", bad}}.dump());
    EXPECT_EQ(bs2, 422) << bad;
    ASSERT_TRUE(has_pointer(b2, "/material")) << b2.dump();
    EXPECT_NE(b2["errors"][0]["message"].get<std::string>().find("decimal digits"),
              std::string::npos)
        << b2.dump();
  }
  auto [us, unk] =
      d.post("/api/v1/jobs", R"({"scope": "UTC", "beta_deg": 0, "material": "calibration:999"})");
  EXPECT_EQ(us, 422);
  EXPECT_TRUE(has_pointer(unk, "/material"));
  EXPECT_EQ(d.stop(SIGINT), 0);
  fs::remove_all(dir);
}

TEST(Calibrations, BadRequestsAre4xxProblems) {
  const fs::path dir = make_temp_dir("calib-bad");
  Daemon d(dir, {"--fake-runner"});
  ASSERT_TRUE(d.start()) << d.log();
  auto [s1, j1] = d.post("/api/v1/calibrations", "{}");
  EXPECT_EQ(s1, 422);
  EXPECT_TRUE(has_pointer(j1, "/tests")) << j1.dump();
  auto [s2, j2] = d.post("/api/v1/calibrations", "{");
  EXPECT_EQ(s2, 400);
  EXPECT_TRUE(is_problem(j2, 400));
  EXPECT_EQ(d.get("/api/v1/calibrations/12345").first, 404);
  auto [s3, j3] = d.post("/api/v1/calibrations/12345/predict", R"({"mode": "uniaxial"})");
  EXPECT_EQ(s3, 404);
  EXPECT_TRUE(is_problem(j3, 404));
  // A simulation job is not a calibration.
  auto [s4, j4] =
      d.post("/api/v1/jobs",
             R"({"scope": "UTC", "beta_deg": 0, "material": "he2019", "end_time_s": 0.05})");
  ASSERT_EQ(s4, 202);
  EXPECT_EQ(d.get("/api/v1/calibrations/" + j4["id"].get<std::string>()).first, 404);
  EXPECT_EQ(d.get("/api/v1/health").first, 200);
  EXPECT_EQ(d.stop(SIGINT), 0);
  fs::remove_all(dir);
}

// A calibration job runs no simulation: its mesh and frames are a 404 that says so. A retried
// calibration whose numbers are written otherwise (50 / 50.0) is the same request.
TEST(Calibrations, JobEndpointsSayACalibrationHasNoMeshAndRetriesCompareNumbersByValue) {
  if (!treloar_present()) GTEST_SKIP() << "measured data not found: " << COLONSIM_SHARED_DIR;
  const fs::path dir = make_temp_dir("calib-kind");
  Daemon d(dir, {"--fake-runner"});
  ASSERT_TRUE(d.start()) << d.log();
  json body = treloar_request();
  body["tests"][0]["specimen"] = {{"gauge_length_mm", 50}, {"width_mm", 10}, {"thickness_mm", 2}};
  const httplib::Headers key = {{"Idempotency-Key", "calibration-numbers"}};
  auto [st, c] = d.post("/api/v1/calibrations", body.dump(), key);
  ASSERT_EQ(st, 202) << c.dump();
  const std::string id = c["id"];
  json same = body;
  same["tests"][0]["specimen"] = {
      {"gauge_length_mm", 50.0}, {"width_mm", 10.0}, {"thickness_mm", 2.0}};
  ASSERT_NE(same.dump(), body.dump());  // written otherwise
  auto [s2, again] = d.post("/api/v1/calibrations", same.dump(), key);
  EXPECT_EQ(s2, 202) << again.dump();
  EXPECT_EQ(again.value("id", ""), id);
  json other = body;
  other["tests"][0]["specimen"]["gauge_length_mm"] = 51;
  EXPECT_EQ(d.post("/api/v1/calibrations", other.dump(), key).first, 422);

  for (const char* sub : {"mesh", "frames"}) {
    auto [ms, m] = d.get("/api/v1/jobs/" + id + "/" + sub);
    EXPECT_EQ(ms, 404) << sub << ": " << m.dump();
    EXPECT_TRUE(is_problem(m, 404)) << m.dump();
    EXPECT_NE(m.value("detail", "").find("calibration"), std::string::npos) << m.dump();
  }
  // GET /jobs lists it with the calibration request as its spec (openapi: Job.spec by kind).
  auto [js, job] = d.get("/api/v1/jobs/" + id);
  ASSERT_EQ(js, 200);
  EXPECT_EQ(job["kind"], "calibration");
  EXPECT_TRUE(job["spec"].contains("tests")) << job.dump().substr(0, 300);
  d.post("/api/v1/jobs/" + id + "/cancel", "");
  EXPECT_EQ(d.stop(SIGINT), 0);
  fs::remove_all(dir);
}

namespace {
/// A uniaxial test of the he2019 material on a 30 x 10 x 2 mm strip, every length written in m
/// in fields and a column labelled mm: stresses 10^6 too large, so the base fit ends on its
/// bounds (c10_pa = c01_pa = 6e8).
json specimen_in_metres_request() {
  constexpr double kC10 = 652.01, kC01 = 42.8e3, kC11 = 219.1e3;
  std::string csv = "time_s,disp,force_n\n";
  for (int i = 0; i <= 25; ++i) {
    const double l = 1.0 + 0.5 * i / 25.0;
    const double i1 = l * l + 2.0 / l, i2 = 2.0 * l + 1.0 / (l * l);
    const double p =
        2.0 * (l - 1.0 / (l * l)) * ((kC10 + kC11 * (i2 - 3.0)) + (kC01 + kC11 * (i1 - 3.0)) / l);
    char row[96];
    std::snprintf(row, sizeof row, "%.2f,%.10g,%.10g\n", 0.1 * i, (l - 1.0) * 30e-3, p * 20e-6);
    csv += row;
  }
  return {{"tests",
           {{{"name", "metres"},
             {"mode", "uniaxial"},
             {"specimen", {{"gauge_length_mm", 0.03}, {"width_mm", 0.01}, {"thickness_mm", 0.002}}},
             {"csv", csv},
             {"columns", {{"time", "time_s"}, {"displacement", "disp"}, {"force", "force_n"}}},
             {"units", {{"time", "s"}, {"displacement", "mm"}, {"force", "N"}}}}}},
          {"effects", "auto"}};
}

json wait_calibration(const Daemon& d, const std::string& id) {
  json rep;
  for (int i = 0; i < 6000; ++i) {
    rep = d.get("/api/v1/calibrations/" + id).second;
    const std::string s = rep.value("state", "");
    if (s == "succeeded" || s == "failed" || s == "cancelled") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return rep;
}
}  // namespace

// A specimen given in metres but labelled mm gives 5 GPa stresses: the data guards refuse it
// (physical_range, docs/calibration.md §3a) before any fit, so it can never end on its bounds and
// become a job's material (the refusal of a pinned report is tested in
// tests/unit/jobs/test_calibration_jobs.cpp); a job or a study with it is a 422 at /material.
TEST(Calibrations, AStressBeyondASoftSolidIsRefusedAndCannotBeAJobsMaterial) {
  const fs::path dir = make_temp_dir("calib-bounds");
  Daemon d(dir, {"--fake-runner"});
  ASSERT_TRUE(d.start()) << d.log();
  auto [st, c] = d.post("/api/v1/calibrations", specimen_in_metres_request().dump());
  ASSERT_EQ(st, 202) << c.dump();
  const std::string id = c["id"];
  const json rep = wait_calibration(d, id);
  ASSERT_EQ(rep.value("state", ""), "failed") << rep.dump();
  EXPECT_EQ(rep["error"].value("code", ""), "invalid_model") << rep.dump();
  const std::string why = rep["error"].value("message", "");
  EXPECT_NE(why.find("physical_range"), std::string::npos) << why;
  EXPECT_NE(why.find("check the stress unit"), std::string::npos) << why;
  auto [js, job] = d.post("/api/v1/jobs", json{{"scope", "UTC"},
                                               {"beta_deg", 0},
                                               {"material", "calibration:" + id},
                                               {"end_time_s", 0.05}}
                                              .dump());
  EXPECT_EQ(js, 422) << job.dump();
  ASSERT_TRUE(has_pointer(job, "/material")) << job.dump();
  const std::string message = job["errors"][0]["message"];
  EXPECT_NE(message.find("no finished calibration with id '" + id + "'"), std::string::npos)
      << message;
  auto [ss, study] =
      d.post("/api/v1/studies",
             json{{"preset", "he2019-table1"}, {"material", "calibration:" + id}}.dump());
  EXPECT_EQ(ss, 422) << study.dump();
  EXPECT_EQ(d.stop(SIGINT), 0);
  fs::remove_all(dir);
}

// Calibrations have their own Idempotency-Keys, as studies have: a key a simulation job used is
// free for POST /calibrations (not a 422 "was used for a different request body"). A conflict
// names the earlier resource.
TEST(Calibrations, HaveTheirOwnIdempotencyKeysAndAConflictNamesTheEarlierOne) {
  const fs::path dir = make_temp_dir("calib-keys");
  Daemon d(dir, {"--fake-runner"});
  ASSERT_TRUE(d.start()) << d.log();
  const httplib::Headers key = {{"Idempotency-Key", "shared-key"}};
  auto [js, job] =
      d.post("/api/v1/jobs",
             R"({"scope": "UTC", "beta_deg": 0, "material": "he2019", "end_time_s": 0.05})", key);
  ASSERT_EQ(js, 202) << job.dump();
  auto [cs, cal] = d.post("/api/v1/calibrations", specimen_in_metres_request().dump(), key);
  ASSERT_EQ(cs, 202) << cal.dump();
  EXPECT_EQ(cal["kind"], "calibration");
  EXPECT_NE(cal["id"], job["id"]);
  auto [rs, replay] = d.post("/api/v1/calibrations", specimen_in_metres_request().dump(), key);
  EXPECT_EQ(rs, 202);
  EXPECT_EQ(replay["id"], cal["id"]);
  json other = specimen_in_metres_request();
  other["effects"] = json::array();
  auto [xs, conflict] = d.post("/api/v1/calibrations", other.dump(), key);
  EXPECT_EQ(xs, 422) << conflict.dump();
  const std::string cal_path = "/api/v1/calibrations/" + cal["id"].get<std::string>();
  EXPECT_EQ(conflict.value("existing", ""), cal_path) << conflict.dump();
  EXPECT_NE(conflict.value("detail", "").find("calibration " + cal["id"].get<std::string>()),
            std::string::npos)
      << conflict.dump();
  auto [ys, job_conflict] =
      d.post("/api/v1/jobs", R"({"scope": "PDC", "beta_deg": 0, "material": "he2019"})", key);
  EXPECT_EQ(ys, 422);
  EXPECT_EQ(job_conflict.value("existing", ""), "/api/v1/jobs/" + job["id"].get<std::string>())
      << job_conflict.dump();
  auto [ts, study] = d.post("/api/v1/studies",
                            R"({"scopes": ["UTC"], "betas_deg": [0], "end_time_s": 0.05})", key);
  ASSERT_EQ(ts, 202) << study.dump();
  auto [us, study_conflict] = d.post(
      "/api/v1/studies", R"({"scopes": ["PDC"], "betas_deg": [0], "end_time_s": 0.05})", key);
  EXPECT_EQ(us, 422);
  EXPECT_EQ(study_conflict.value("existing", ""),
            "/api/v1/studies/" + study["id"].get<std::string>())
      << study_conflict.dump();
  EXPECT_EQ(d.stop(SIGINT), 0);
  fs::remove_all(dir);
}
