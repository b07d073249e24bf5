// POST /jobs/{id}/cancel answers from the state the store's cancel found, not from a read made
// before or after it. The races (the job ends around the cancel) are made deterministic by a
// store that finishes the job inside request_cancel. In-process ApiServer on 127.0.0.1.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <thread>

#include <httplib.h>
#include <nlohmann/json.hpp>

#include "api.hpp"
#include "colonsim/jobs/executor.hpp"
#include "colonsim/jobs/store.hpp"

namespace fs = std::filesystem;
using colonsim::jobs::JobId;
using colonsim::jobs::JobState;
using nlohmann::json;

namespace {

/// Forwards to a real store; `before_cancel` / `after_cancel` run around request_cancel.
class RacingStore : public colonsim::jobs::Store {
 public:
  explicit RacingStore(std::unique_ptr<Store> s) : s_(std::move(s)) {}
  std::function<void(JobId)> before_cancel, after_cancel;

  std::optional<JobState> request_cancel(JobId id) override {
    if (before_cancel) before_cancel(id);
    auto st = s_->request_cancel(id);
    if (after_cancel) after_cancel(id);
    return st;
  }

  colonsim::jobs::SubmitOutcome submit(const colonsim::jobs::SubmitRequest& r) override {
    return s_->submit(r);
  }
  std::optional<colonsim::jobs::JobRecord> get(JobId id) override { return s_->get(id); }
  colonsim::jobs::JobPage list_jobs(const colonsim::jobs::JobFilter& f, int n,
                                    std::optional<JobId> before) override {
    return s_->list_jobs(f, n, before);
  }
  std::vector<colonsim::jobs::JobRecord> jobs_in_state(JobState st,
                                                       const std::string& ex) override {
    return s_->jobs_in_state(st, ex);
  }
  std::optional<colonsim::jobs::Lease> claim(const std::string& ex, const std::string& w,
                                             const std::vector<std::string>& kinds,
                                             double lease_s) override {
    return s_->claim(ex, w, kinds, lease_s);
  }
  bool heartbeat(const colonsim::jobs::Lease& l, double lease_s) override {
    return s_->heartbeat(l, lease_s);
  }
  bool set_executor_ref(const colonsim::jobs::Lease& l, const std::string& ref) override {
    return s_->set_executor_ref(l, ref);
  }
  bool record_progress(const colonsim::jobs::Lease& l, const colonsim::Progress& p,
                       const std::vector<colonsim::Sample>& samples,
                       const std::vector<colonsim::jobs::StoredFrame>& frames) override {
    return s_->record_progress(l, p, samples, frames);
  }
  bool append_series(const colonsim::jobs::Lease& l, const json& c) override {
    return s_->append_series(l, c);
  }
  bool put_mesh(const colonsim::jobs::Lease& l, const json& m) override {
    return s_->put_mesh(l, m);
  }
  bool finish_succeeded(const colonsim::jobs::Lease& l, const json& r) override {
    return s_->finish_succeeded(l, r);
  }
  bool finish_failed(const colonsim::jobs::Lease& l, const std::string& c,
                     const std::string& m) override {
    return s_->finish_failed(l, c, m);
  }
  bool finish_cancelled(const colonsim::jobs::Lease& l) override { return s_->finish_cancelled(l); }
  bool release(const colonsim::jobs::Lease& l) override { return s_->release(l); }
  std::vector<colonsim::jobs::Lease> cancel_requests(const std::string& ex) override {
    return s_->cancel_requests(ex);
  }
  int requeue_expired(const std::string& own) override { return s_->requeue_expired(own); }
  int recover_orphans(const std::string& ex) override { return s_->recover_orphans(ex); }
  std::optional<json> result(JobId id) override { return s_->result(id); }
  json series(JobId id) override { return s_->series(id); }
  std::optional<json> mesh(JobId id) override { return s_->mesh(id); }
  std::vector<double> frame_times(JobId id) override { return s_->frame_times(id); }
  std::optional<colonsim::jobs::StoredFrame> frame_nearest(JobId id, double t) override {
    return s_->frame_nearest(id, t);
  }
  colonsim::jobs::SubmitOutcome create_study(const json& req, const std::string& ref,
                                             const std::vector<colonsim::jobs::SubmitRequest>& j,
                                             const std::string& key,
                                             const std::string& hash) override {
    return s_->create_study(req, ref, j, key, hash);
  }
  std::optional<colonsim::jobs::StudyRecord> study(JobId id) override { return s_->study(id); }
  colonsim::jobs::StudyPage list_studies(int n, std::optional<JobId> before) override {
    return s_->list_studies(n, before);
  }
  colonsim::jobs::StoreStats stats() override { return s_->stats(); }
  long long queue_depth() override { return s_->queue_depth(); }
  std::string integrity_check() override { return s_->integrity_check(); }
  [[nodiscard]] std::uint64_t generation() const override { return s_->generation(); }

 private:
  std::unique_ptr<Store> s_;
};

/// Runs nothing; the test drives the store by hand.
class IdleExecutor : public colonsim::jobs::Executor {
 public:
  [[nodiscard]] std::string name() const override { return "local"; }
  void start() override {}
  void wake() override {}
  void cancel(JobId) override {}
  void stop(double) override {}
  [[nodiscard]] colonsim::jobs::ExecutorStats stats() const override { return {0, 1}; }
};

class CancelRace : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("colonsim-cancel-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
            "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    store_ = std::make_unique<RacingStore>(colonsim::jobs::Store::open((dir_ / "j.db").string()));
    colonsim::server::ApiConfig cfg;
    cfg.port = 0;
    cfg.http_threads = 2;
    api_ = std::make_unique<colonsim::server::ApiServer>(cfg, *store_, executor_);
    port_ = api_->bind();
    ASSERT_GT(port_, 0);
    server_ = std::thread([this] { api_->run(); });
  }
  void TearDown() override {
    api_->stop();
    if (server_.joinable()) server_.join();
    api_.reset();
    store_.reset();
    fs::remove_all(dir_);
  }
  /// A job claimed by worker "w": running.
  colonsim::jobs::Lease running_job() {
    colonsim::jobs::SubmitRequest r;
    r.spec = {{"scope", "UTC"}, {"beta_deg", 0}, {"material", "he2019"}};
    const JobId id = store_->submit(r).id;
    auto lease = store_->claim("local", "w", {"simulation"}, 60.0);
    EXPECT_TRUE(lease && lease->id == id);
    return lease ? *lease : colonsim::jobs::Lease{};
  }
  std::pair<int, std::string> get(const std::string& path) {
    httplib::Client c("127.0.0.1", port_);
    c.set_connection_timeout(5, 0);
    c.set_read_timeout(10, 0);
    auto r = c.Get(path);
    if (!r) return {0, ""};
    return {r->status, r->body};
  }
  json job(JobId id) {
    return json::parse(get("/api/v1/jobs/" + std::to_string(id)).second, nullptr, false);
  }
  std::pair<int, json> cancel(JobId id) {
    httplib::Client c("127.0.0.1", port_);
    c.set_connection_timeout(5, 0);
    c.set_read_timeout(10, 0);
    auto r = c.Post("/api/v1/jobs/" + std::to_string(id) + "/cancel");
    if (!r) return {0, json()};
    return {r->status, json::parse(r->body, nullptr, false)};
  }

  fs::path dir_;
  std::unique_ptr<RacingStore> store_;
  IdleExecutor executor_;
  std::unique_ptr<colonsim::server::ApiServer> api_;
  std::thread server_;
  int port_ = 0;
};

}  // namespace

// The job ends after the API read it as running but before the store's cancel: 409, as for any
// job that had ended.
TEST_F(CancelRace, JobThatEndsJustBeforeTheCancelIsAConflict) {
  const auto lease = running_job();
  store_->before_cancel = [&](JobId) { store_->finish_succeeded(lease, json::object()); };
  auto [st, j] = cancel(lease.id);
  EXPECT_EQ(st, 409) << j.dump();
  EXPECT_EQ(j.value("type", ""), "https://colonsim.invalid/problems/job-ended") << j.dump();
  EXPECT_EQ(store_->get(lease.id)->state, JobState::succeeded);
}

// The cancel flags the running job, which then ends before the answer is built: 202 with the
// state the cancel found (running, cancel_requested), not the later "succeeded".
TEST_F(CancelRace, JobThatEndsJustAfterTheCancelIsAnsweredAsTheCancelFoundIt) {
  const auto lease = running_job();
  store_->after_cancel = [&](JobId) { store_->finish_succeeded(lease, json::object()); };
  auto [st, j] = cancel(lease.id);
  EXPECT_EQ(st, 202) << j.dump();
  EXPECT_EQ(j.value("state", ""), "running") << j.dump();
  EXPECT_EQ(j.value("cancel_requested", false), true) << j.dump();
}

// A 202 does not promise that the job ends cancelled: the job, its final SSE event and its
// calibration view say what became of the cancel (cancel_outcome). Before, a job that ended
// succeeded after a 202 cancel looked like any other succeeded job but for cancel_requested,
// and the calibration view did not carry even that.
TEST_F(CancelRace, TheJobSaysWhetherTheCancelTookEffect) {
  const auto lease = running_job();
  EXPECT_TRUE(job(lease.id).at("cancel_outcome").is_null()) << job(lease.id).dump();
  store_->after_cancel = [&](JobId) { store_->finish_succeeded(lease, json::object()); };
  auto [st, j] = cancel(lease.id);
  ASSERT_EQ(st, 202) << j.dump();
  EXPECT_EQ(j.value("cancel_outcome", ""), "pending") << j.dump();
  const json after = job(lease.id);
  EXPECT_EQ(after.value("state", ""), "succeeded") << after.dump();
  EXPECT_EQ(after.value("cancel_requested", false), true) << after.dump();
  EXPECT_EQ(after.value("cancel_outcome", ""), "too_late") << after.dump();
  const auto [es, events] = get("/api/v1/jobs/" + std::to_string(lease.id) + "/events");
  ASSERT_EQ(es, 200);
  const auto data = events.find("data: ");
  ASSERT_NE(data, std::string::npos) << events;
  const json final_event = json::parse(events.substr(data + 6, events.find('\n', data) - data - 6));
  EXPECT_EQ(final_event.value("cancel_outcome", ""), "too_late") << events;

  // A queued job's cancel takes effect at once; a running one's is pending until its worker
  // stops it.
  store_->after_cancel = nullptr;
  colonsim::jobs::SubmitRequest r;
  r.spec = {{"scope", "UTC"}, {"beta_deg", 0}, {"material", "he2019"}};
  const JobId queued = store_->submit(r).id;
  EXPECT_EQ(cancel(queued).second.value("cancel_outcome", ""), "cancelled");
  EXPECT_EQ(job(queued).value("cancel_outcome", ""), "cancelled");
  const auto running = running_job();
  EXPECT_EQ(cancel(running.id).second.value("cancel_outcome", ""), "pending");
  ASSERT_TRUE(store_->finish_cancelled(running));
  EXPECT_EQ(job(running.id).value("cancel_outcome", ""), "cancelled");

  // A calibration job's view carries the same fields.
  colonsim::jobs::SubmitRequest cal;
  cal.kind = "calibration";
  cal.spec = json::object();
  const JobId cid = store_->submit(cal).id;
  cancel(cid);
  const json cv =
      json::parse(get("/api/v1/calibrations/" + std::to_string(cid)).second, nullptr, false);
  EXPECT_EQ(cv.value("cancel_outcome", ""), "cancelled") << cv.dump();
  EXPECT_EQ(cv.value("cancel_requested", false), true) << cv.dump();
}
