// GET /jobs filtered by spec (?scope, ?beta_deg, ?material, ?mesh, ?study_id), combined with
// AND and with ?state / ?kind / paging, against a daemon of its own (the counts are exact).
#include <set>
#include <string>
#include <vector>

#include "integration/daemon.hpp"

using namespace colonsim::testing;

namespace {

class JobFilters : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(make_temp_dir("job_filters"));
    daemon_ = new Daemon(*dir_, {"--fake-runner", "--workers", "1"});
    ASSERT_TRUE(daemon_->start()) << daemon_->log();
  }
  static void TearDownTestSuite() {
    EXPECT_EQ(daemon_->stop(SIGINT), 0) << daemon_->log();
    delete daemon_;
    fs::remove_all(*dir_);
    delete dir_;
  }
  static std::string submit(const std::string& body) {
    auto [st, j] = daemon_->post("/api/v1/jobs", body);
    EXPECT_EQ(st, 202) << j.dump();
    return j.value("id", "");
  }
  /// Every id of the filtered list, page by page; each page at most page_size long.
  static std::vector<std::string> list(const std::string& query, int page_size = 100) {
    std::vector<std::string> out;
    std::string token;
    for (int pages = 0; pages < 50; ++pages) {
      auto [st, p] =
          daemon_->get("/api/v1/jobs?" + query + "&page_size=" + std::to_string(page_size) +
                       "&page_token=" + token);
      EXPECT_EQ(st, 200) << query << " " << p.dump();
      if (st != 200) break;
      EXPECT_LE(p["jobs"].size(), static_cast<std::size_t>(page_size));
      for (const auto& j : p["jobs"]) out.push_back(j["id"]);
      if (p["next_page_token"].is_null()) break;
      token = p["next_page_token"];
    }
    return out;
  }
  static fs::path* dir_;
  static Daemon* daemon_;
};
fs::path* JobFilters::dir_ = nullptr;
Daemon* JobFilters::daemon_ = nullptr;

using Ids = std::vector<std::string>;

}  // namespace

TEST_F(JobFilters, FiltersAloneCombinedAndPaged) {
  const std::string a =
      submit(R"({"scope": "UTC", "beta_deg": 30, "material": "he2019", "mesh": "coarse",
                 "end_time_s": 0.05})");
  const std::string b = submit(
      R"({"scope": "SDC", "beta_deg": 30, "material": "he2019-initial", "end_time_s": 0.05})");
  const std::string c = submit(
      R"({"scope": {"diameter_mm": 10}, "beta_deg": 45, "mesh": {"element_size_mm": 6},
          "material": {"model": "mooney-rivlin-3", "c10_pa": 652.01, "c01_pa": 42800,
                       "c11_pa": 219100, "density_kg_m3": 1040},
          "end_time_s": 0.05})");
  auto [ss, study] =
      daemon_->post("/api/v1/studies",
                    R"({"scopes": ["UTC", "PDC", "SDC"], "betas_deg": [0, 30], "mesh": "coarse",
          "end_time_s": 0.05})");
  ASSERT_EQ(ss, 202) << study.dump();
  const std::string sid = study["id"];
  Ids sj;  // the study's jobs, newest first
  for (const auto& j : study["job_ids"]) sj.insert(sj.begin(), j.get<std::string>());
  ASSERT_EQ(sj.size(), 6u);
  // Study jobs, created scope-major: UTC 0, UTC 30, PDC 0, PDC 30, SDC 0, SDC 30.
  const std::string utc30 = study["job_ids"][1], sdc30 = study["job_ids"][5];

  EXPECT_EQ(list("scope=UTC"), (Ids{utc30, study["job_ids"][0], a}));
  EXPECT_EQ(list("scope=custom"), (Ids{c}));
  EXPECT_EQ(list("beta_deg=30"), (Ids{sdc30, study["job_ids"][3], utc30, b, a}));
  EXPECT_EQ(list("beta_deg=3e1"), list("beta_deg=30"));
  EXPECT_EQ(list("beta_deg=30.00001"), Ids{});  // 1e-5 deg: outside 1e-6 deg
  EXPECT_EQ(list("material=he2019-initial"), (Ids{b}));
  EXPECT_EQ(list("material=he2019").size(), 7u);  // a and the study's six
  EXPECT_EQ(list("material=custom"), (Ids{c}));
  EXPECT_EQ(list("mesh=custom"), (Ids{c}));
  EXPECT_EQ(list("mesh=default"), (Ids{b}));
  EXPECT_EQ(list("study_id=" + sid), sj);
  EXPECT_EQ(list("study_id=999999"), Ids{});
  // Combined with AND.
  EXPECT_EQ(list("scope=UTC&beta_deg=30"), (Ids{utc30, a}));
  EXPECT_EQ(list("scope=UTC&beta_deg=30&study_id=" + sid), (Ids{utc30}));
  EXPECT_EQ(list("mesh=coarse&material=he2019&kind=simulation").size(), 7u);
  EXPECT_EQ(list("mesh=coarse&kind=calibration"), Ids{});
  // Paged over the filtered list: 6 study jobs, 4 per page, then 2 per page: no gap, no repeat.
  EXPECT_EQ(list("study_id=" + sid, 4), sj);
  EXPECT_EQ(list("study_id=" + sid, 2), sj);
  auto [ps, page] = daemon_->get("/api/v1/jobs?mesh=coarse&page_size=4");
  ASSERT_EQ(ps, 200);
  ASSERT_EQ(page["jobs"].size(), 4u);
  EXPECT_EQ(page["next_page_token"], page["jobs"][3]["id"]);
  auto [p2s, page2] = daemon_->get("/api/v1/jobs?mesh=coarse&page_size=4&page_token=" +
                                   page["next_page_token"].get<std::string>());
  ASSERT_EQ(p2s, 200);
  ASSERT_EQ(page2["jobs"].size(), 3u);  // 7 coarse jobs: the 6 of the study and a
  EXPECT_EQ(page2["jobs"][2]["id"], a);
  EXPECT_TRUE(page2["next_page_token"].is_null());
  // The state filter still applies with them.
  for (const auto& id : sj) daemon_->wait_terminal(id);
  EXPECT_EQ(list("state=succeeded&study_id=" + sid), sj);
  EXPECT_EQ(list("state=queued&study_id=" + sid), Ids{});
}

TEST_F(JobFilters, BadValuesAre400NamingTheParameter) {
  for (const auto& [query, param] :
       std::vector<std::pair<std::string, std::string>>{{"beta_deg=thirty", "beta_deg"},
                                                        {"beta_deg=nan", "beta_deg"},
                                                        {"beta_deg=", "beta_deg"},
                                                        {"scope=XYZ", "scope"},
                                                        {"scope=", "scope"},
                                                        {"material=steel", "material"},
                                                        {"material=calibration:x1", "material"},
                                                        {"mesh=medium", "mesh"},
                                                        {"study_id=-1", "study_id"},
                                                        {"study_id=abc", "study_id"}}) {
    auto [st, p] = daemon_->get("/api/v1/jobs?" + query);
    EXPECT_EQ(st, 400) << query;
    EXPECT_TRUE(has_pointer(p, "/" + param)) << query << " " << p.dump();
    // A value the filter refuses, not the unknown-parameter 400 of the old daemon.
    EXPECT_EQ(p.dump().find("is not a query parameter"), std::string::npos) << p.dump();
  }
  // calibration:042 names calibration 42, as in a spec.
  auto [st, p] = daemon_->get("/api/v1/jobs?material=calibration:042");
  EXPECT_EQ(st, 200) << p.dump();
}
