// Checkpoint and resume in the daemon (docs/deploy.md, "Checkpoints"): a real solver job killed
// with -9 after a checkpoint exists resumes from it when the daemon restarts, shows the resumed
// fraction at once, and ends with the result, series and frames of the same job run without
// interruption; a damaged checkpoint is refused and the job starts from zero; a job's checkpoint
// is gone when it ends.
#include "integration/daemon.hpp"

using namespace colonsim::testing;

namespace {

// A scope 100 mm inside touches the flexure within 0.1 s (coarse mesh): ~3 s of wall time
// with contact state in the checkpoints.
const std::string kJob = R"({"scope": "UTC", "beta_deg": 30, "material": "he2019",
    "mesh": "coarse", "end_time_s": 0.15, "release_time_s": 0.05, "contact": {"friction": 0.2},
    "numerics": {"tip_inside_mm": 100}})";

const std::vector<std::string> kArgs = {"--workers",
                                        "1",
                                        "--threads-per-job",
                                        "1",
                                        "--checkpoint-interval-s",
                                        "0.25",
                                        "--progress-interval-s",
                                        "0.05"};

/// Everything a finished job gives that must not depend on an interruption.
struct Outputs {
  json result, energies, deformation;
  std::vector<json> frames;
};

Outputs outputs(const Daemon& d, const std::string& id) {
  Outputs o;
  const std::string base = "/api/v1/jobs/" + id;
  o.result = d.get(base + "/result").second;
  o.result.erase("wall_time_s");
  o.result.erase("job_id");
  o.energies = d.get(base + "/energies").second;
  o.deformation = d.get(base + "/deformation").second;
  for (auto* j : {&o.energies, &o.deformation}) j->erase("job_id");
  for (double t : {0.0, 0.04, 0.08, 0.12, 0.15}) {
    json f = d.get(base + "/frames?t_s=" + std::to_string(t)).second;
    f.erase("job_id");
    o.frames.push_back(f);
  }
  return o;
}

void expect_same(const Outputs& a, const Outputs& b) {
  ASSERT_TRUE(a.result.is_object()) << a.result.dump();
  EXPECT_EQ(a.result, b.result);
  ASSERT_TRUE(a.energies.contains("energies") || a.energies.is_object());
  EXPECT_EQ(a.energies, b.energies);
  EXPECT_EQ(a.deformation, b.deformation);
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (std::size_t i = 0; i < a.frames.size(); ++i) EXPECT_EQ(a.frames[i], b.frames[i]) << i;
}

/// Waits (≤ 120 s) until job `id` is running at a fraction of at least `f` and its checkpoint
/// file exists; returns the fraction then (-1 on timeout).
double wait_checkpoint(const Daemon& d, const std::string& id, const fs::path& file, double f) {
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 120) {
    auto [st, j] = d.get("/api/v1/jobs/" + id);
    if (st == 200 && j["state"] == "running" && fs::exists(file)) {
      const double fr = j["progress"]["fraction"].get<double>();
      if (fr >= f) return fr;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return -1.0;
}

/// After a restart: the first non-zero progress fraction job `id` shows while it runs (-1 when
/// it ended first or on timeout).
double first_fraction(const Daemon& d, const std::string& id) {
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 120) {
    auto [st, j] = d.get("/api/v1/jobs/" + id);
    if (st == 200) {
      if (j["state"] == "succeeded" || j["state"] == "failed") return -1.0;
      const double fr = j["progress"]["fraction"].get<double>();
      if (j["state"] == "running" && fr > 0.0) return fr;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return -1.0;
}

std::string submit(const Daemon& d) {
  auto [st, j] = d.post("/api/v1/jobs", kJob);
  EXPECT_EQ(st, 202) << j.dump();
  return j.value("id", "");
}

bool no_checkpoint_files(const fs::path& dir) {
  if (!fs::exists(dir)) return true;
  return fs::directory_iterator(dir) == fs::directory_iterator();
}

}  // namespace

TEST(CheckpointResume, KilledMidRunTheJobResumesAndEndsBitIdentical) {
  const fs::path dir = make_temp_dir("ckpt");
  const fs::path ckdir = dir / "jobs.db.checkpoints";
  Daemon d(dir, kArgs);
  ASSERT_TRUE(d.start()) << d.log();

  // The reference: the same spec without interruption. Its checkpoints are gone at the end.
  const std::string ref = submit(d);
  ASSERT_EQ(d.wait_terminal(ref, 300).value("state", ""), "succeeded") << d.log();
  const Outputs want = outputs(d, ref);
  EXPECT_TRUE(no_checkpoint_files(ckdir)) << "a finished job left its checkpoint";

  const std::string id = submit(d);
  const fs::path file = ckdir / ("job-" + id + ".ckpt");
  const double at_kill = wait_checkpoint(d, id, file, 0.5);
  ASSERT_GT(at_kill, 0.0) << d.log();
  d.kill_hard();
  ASSERT_TRUE(fs::exists(file));
  EXPECT_GT(fs::file_size(file), 1000u);

  ASSERT_TRUE(d.start()) << d.log();
  // Resumed: the first progress it shows is the checkpoint's, not a restart from zero.
  const double first = first_fraction(d, id);
  EXPECT_GE(first, 0.3) << "at the kill " << at_kill << "\n" << d.log();
  const json done = d.wait_terminal(id, 300);
  ASSERT_EQ(done.value("state", ""), "succeeded") << done.dump() << d.log();
  EXPECT_NE(d.log().find("resuming from its checkpoint"), std::string::npos) << d.log();
  EXPECT_EQ(done.value("attempt", 0), 1) << "a daemon crash is not an attempt";
  expect_same(want, outputs(d, id));
  EXPECT_FALSE(fs::exists(file)) << "the ended job's checkpoint is still there";
  EXPECT_TRUE(no_checkpoint_files(ckdir));
  EXPECT_EQ(d.stop(SIGTERM), 0);
  fs::remove_all(dir);
}

TEST(CheckpointResume, ADamagedCheckpointIsRefusedAndTheJobStartsFromZero) {
  const fs::path dir = make_temp_dir("ckpt-bad");
  const fs::path ckdir = dir / "jobs.db.checkpoints";
  Daemon d(dir, kArgs);
  ASSERT_TRUE(d.start()) << d.log();
  const std::string ref = submit(d);
  ASSERT_EQ(d.wait_terminal(ref, 300).value("state", ""), "succeeded") << d.log();
  const Outputs want = outputs(d, ref);

  const std::string id = submit(d);
  const fs::path file = ckdir / ("job-" + id + ".ckpt");
  ASSERT_GT(wait_checkpoint(d, id, file, 0.5), 0.0) << d.log();
  d.kill_hard();
  {  // one byte of the state flipped
    std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(static_cast<std::streamoff>(fs::file_size(file) / 2));
    char c = 0;
    f.read(&c, 1);
    c = static_cast<char>(c ^ 0x20);
    f.seekp(static_cast<std::streamoff>(fs::file_size(file) / 2));
    f.write(&c, 1);
  }
  ASSERT_TRUE(d.start()) << d.log();
  const double first = first_fraction(d, id);
  EXPECT_GT(first, 0.0);
  EXPECT_LT(first, 0.3) << "started from zero";
  const json done = d.wait_terminal(id, 300);
  ASSERT_EQ(done.value("state", ""), "succeeded") << done.dump() << d.log();
  EXPECT_NE(d.log().find("checkpoint refused"), std::string::npos) << d.log();
  EXPECT_NE(d.log().find("checksum"), std::string::npos) << d.log();
  expect_same(want, outputs(d, id));
  EXPECT_TRUE(no_checkpoint_files(ckdir));
  EXPECT_EQ(d.stop(SIGTERM), 0);
  fs::remove_all(dir);
}

TEST(CheckpointResume, SigtermWritesACheckpointAndTheRequeuedJobResumes) {
  const fs::path dir = make_temp_dir("ckpt-term");
  const fs::path ckdir = dir / "jobs.db.checkpoints";
  std::vector<std::string> args = kArgs;
  args[5] = "1000";  // no periodic checkpoint: only the one of the shutdown
  args.insert(args.end(), {"--shutdown-grace-s", "0"});
  Daemon d(dir, args);
  ASSERT_TRUE(d.start()) << d.log();
  const std::string ref = submit(d);
  ASSERT_EQ(d.wait_terminal(ref, 300).value("state", ""), "succeeded") << d.log();
  const Outputs want = outputs(d, ref);

  const std::string id = submit(d);
  const fs::path file = ckdir / ("job-" + id + ".ckpt");
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 120) {
    auto [st, j] = d.get("/api/v1/jobs/" + id);
    if (st == 200 && j["state"] == "running" && j["progress"]["fraction"].get<double>() >= 0.5)
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_FALSE(fs::exists(file));
  ASSERT_EQ(d.stop(SIGTERM), 0) << d.log();
  ASSERT_TRUE(fs::exists(file)) << d.log();
  ASSERT_TRUE(d.start()) << d.log();
  EXPECT_GE(first_fraction(d, id), 0.5);
  const json done = d.wait_terminal(id, 300);
  ASSERT_EQ(done.value("state", ""), "succeeded") << done.dump() << d.log();
  expect_same(want, outputs(d, id));
  EXPECT_TRUE(no_checkpoint_files(ckdir));
  EXPECT_EQ(d.stop(SIGTERM), 0);
  fs::remove_all(dir);
}
