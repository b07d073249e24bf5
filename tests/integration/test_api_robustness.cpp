// A robustness study against a real daemon (--fake-runner, whose numbers are in
// colonsim/jobs/executor.hpp, fake_run): POST /studies with "robustness" creates one set of jobs
// per sample through the executor, each sample's inputs in its jobs' specs, and GET
// /studies/{id}/table gives the "robustness" object; bad input is a 422 naming the field.
#include "integration/daemon.hpp"

using namespace colonsim::testing;

namespace {

class Robustness : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(make_temp_dir("robustness"));
    daemon_ = new Daemon(*dir_, {"--fake-runner"});
    ASSERT_TRUE(daemon_->start()) << daemon_->log();
  }
  static void TearDownTestSuite() {
    EXPECT_EQ(daemon_->stop(SIGINT), 0);
    delete daemon_;
    fs::remove_all(*dir_);
    delete dir_;
  }
  static void expect_422(const std::string& body, const std::string& pointer) {
    auto [st, j] = daemon_->post("/api/v1/studies", body);
    EXPECT_EQ(st, 422) << body << " -> " << j.dump();
    EXPECT_TRUE(is_problem(j, 422)) << j.dump();
    EXPECT_TRUE(has_pointer(j, pointer)) << body << " wanted " << pointer << " -> " << j.dump();
  }
  static fs::path* dir_;
  static Daemon* daemon_;
};
fs::path* Robustness::dir_ = nullptr;
Daemon* Robustness::daemon_ = nullptr;

}  // namespace

TEST_F(Robustness, BadInputIs422NamingTheField) {
  const std::string head = R"({"scopes": ["UTC", "SDC"], "betas_deg": [30], "robustness": )";
  // A pointer that is not a field, one that is not numeric, min ≥ max.
  expect_422(head + R"({"vary": [{"pointer": "/colon/nope", "min": 1, "max": 2}]}})",
             "/robustness/vary/0/pointer");
  expect_422(head + R"({"vary": [{"pointer": "/mesh", "min": 1, "max": 2}]}})",
             "/robustness/vary/0/pointer");
  expect_422(head + R"({"vary": [{"pointer": "/contact/friction", "min": 0.1, "max": 0.1}]}})",
             "/robustness/vary/0/max");
  // samples < 2 or above the cap (64).
  for (const char* n : {"1", "65", "0", "-3"})
    expect_422(head + R"({"samples": )" + n +
                   R"(, "vary": [{"pointer": "/contact/friction", "min": 0, "max": 0.1}]}})",
               "/robustness/samples");
  // An end the job spec refuses, and the preset with replicas.
  expect_422(head + R"({"vary": [{"pointer": "/colon/inner_diameter_mm", "min": 5, "max": 60}]}})",
             "/robustness/vary/0/min");
  expect_422(R"({"preset": "he2019-robustness", "replicas": 2})", "/replicas");
  expect_422(R"({"preset": "he2019-robustness", "robustness": {"seed": -1}})", "/robustness/seed");
}

TEST_F(Robustness, StudyRunsEverySampleAndTheTableGivesItsBands) {
  auto [st, s] = daemon_->post("/api/v1/studies", R"({
      "scopes": ["UTC", "SDC"], "betas_deg": [30, 45], "end_time_s": 0.1,
      "robustness": {"samples": 3, "seed": 5,
                     "vary": [{"pointer": "/colon/wall_thickness_mm", "min": 1.5, "max": 3}]}})");
  ASSERT_EQ(st, 202) << s.dump();
  ASSERT_EQ(s["job_ids"].size(), 12u);  // 3 samples × 2 scopes × 2 β
  const json& rob = s["request"]["robustness"];
  EXPECT_EQ(rob["design"], "latin_hypercube");
  ASSERT_EQ(rob["inputs"][0]["values"].size(), 3u);
  for (size_t i = 0; i < 12; ++i) {
    const std::string jid = s["job_ids"][i];
    EXPECT_EQ(daemon_->wait_terminal(jid).value("state", ""), "succeeded");
    // Sample-major: job i belongs to sample i / 4, whose wall thickness its spec holds.
    auto [js, job] = daemon_->get("/api/v1/jobs/" + jid);
    ASSERT_EQ(js, 200);
    EXPECT_EQ(job["spec"]["colon"]["wall_thickness_mm"], rob["inputs"][0]["values"][i / 4]) << i;
  }
  auto [ts, table] = daemon_->get("/api/v1/studies/" + s["id"].get<std::string>() + "/table");
  ASSERT_EQ(ts, 200);
  EXPECT_TRUE(table["complete"]);
  const json& r = table["robustness"];
  EXPECT_EQ(r["samples"], 3);
  EXPECT_EQ(r["sensitivity_measure"], "spearman");
  // fake_run: UTC − SDC = 13.3 − 9.2 = 4.1 mm in every sample, whatever the wall.
  const json& d = r["rows"][1]["difference_mm"]["UTC"];
  EXPECT_EQ(d["n"], 3);
  EXPECT_NEAR(d["median"].get<double>(), 4.1, 1e-9);
  EXPECT_NEAR(d["p05"].get<double>(), 4.1, 1e-9);
  EXPECT_NEAR(d["p95"].get<double>(), 4.1, 1e-9);
  // A constant cell has no rank correlation.
  EXPECT_TRUE(r["rows"][1]["sensitivity"]["difference_mm"]["UTC"][0]["spearman"].is_null());
  // Nothing falls (the difference is constant in β) and nothing is negative: fraction 0.
  ASSERT_EQ(r["trend"]["final"].size(), 2u);
  EXPECT_EQ(r["trend"]["final"][0]["fraction_holds"], 0.0);
  EXPECT_EQ(r["trend"]["final"][0]["samples_known"], 3);
  EXPECT_EQ(r["warned"]["runs"], 12);
  // The CSV has the bands.
  auto csv = daemon_->client().Get(
      ("/api/v1/studies/" + s["id"].get<std::string>() + "/table?format=csv").c_str());
  ASSERT_TRUE(csv);
  EXPECT_NE(csv->body.find("difference_mm_median"), std::string::npos) << csv->body;
}
