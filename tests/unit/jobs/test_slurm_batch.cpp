// The Slurm executor's plumbing (jobs/src/slurm_batch.cpp) without a Slurm cluster. The end-to-end
// check against a real one-node Slurm is tests/integration/slurm.test.sh.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "colonsim/jobs/run_files.hpp"
#include "colonsim/jobs/slurm_executor.hpp"
#include "colonsim/jobs/store.hpp"
#include "colonsim/jobs/slurm_batch.hpp"
#include "colonsim/jobs/slurm_run_step.hpp"

namespace fs = std::filesystem;
using namespace colonsim::jobs::slurm;

namespace {

// `squeue --json` of Slurm 22.05.8 (Debian bookworm) with a completed, a running and a pending
// job, cut down to the fields read here (captured from deploy/slurm/start-test-cluster.sh).
constexpr const char* kSqueue2205 =
    R"({"meta": {"plugin": {"type": "openapi/v0.0.38", "name": "Slurm OpenAPI v0.0.38"},
 "Slurm": {"version": {"major": 22, "micro": 8, "minor": 5}, "release": "22.05.8"}}, "errors": [],
 "jobs": [{"job_id": 1, "name": "wrap", "job_state": "COMPLETED", "state_reason": "None",
 "nodes": "colonsim-node1", "partition": "colonsim", "batch_flag": true},
 {"job_id": 2, "name": "colonsim-7", "job_state": "RUNNING", "state_reason": "None",
 "nodes": "colonsim-node1", "partition": "colonsim", "batch_flag": true},
 {"job_id": 3, "name": "colonsim-8", "job_state": "PENDING", "state_reason": "Resources",
 "nodes": "", "partition": "colonsim", "batch_flag": true}]})";

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() /
                     ("colonsim-test-slurm-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void write(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary | std::ios::app);
  out << text;
}

}  // namespace

TEST(SlurmSqueueJson, ParsesSlurm2205StringStates) {
  std::string err;
  const auto jobs = parse_squeue_json(kSqueue2205, &err);
  ASSERT_TRUE(jobs.has_value()) << err;
  ASSERT_EQ(jobs->size(), 3u);
  EXPECT_EQ(jobs->at(1).state, "COMPLETED");
  EXPECT_EQ(jobs->at(2).state, "RUNNING");
  EXPECT_EQ(jobs->at(2).name, "colonsim-7");
  EXPECT_EQ(jobs->at(3).state, "PENDING");
  EXPECT_EQ(jobs->at(3).reason, "Resources");
}

TEST(SlurmSqueueJson, ParsesLaterVersionsArrayStates) {
  // Slurm 23.02+ (openapi v0.0.39+): job_state is ["BASE", "FLAG", ...], job_id still a number.
  const auto jobs = parse_squeue_json(
      R"({"jobs": [{"job_id": 42, "name": "colonsim-1", "job_state": ["NODE_FAIL", "REQUEUED"]}]})",
      nullptr);
  ASSERT_TRUE(jobs.has_value());
  EXPECT_EQ(jobs->at(42).state, "NODE_FAIL");
}

TEST(SlurmSqueueJson, RejectsTextThatIsNotASqueueDocument) {
  std::string err;
  EXPECT_FALSE(parse_squeue_json("squeue: error: Invalid user", &err).has_value());
  EXPECT_FALSE(err.empty());
  EXPECT_FALSE(parse_squeue_json(R"({"errors": []})", &err).has_value());
}

TEST(SlurmStates, TerminalStatesAreTheOnesThatNeverRunAgain) {
  for (const char* s : {"COMPLETED", "FAILED", "CANCELLED", "TIMEOUT", "NODE_FAIL", "BOOT_FAIL",
                        "OUT_OF_MEMORY", "PREEMPTED"}) {
    EXPECT_TRUE(is_terminal_state(s)) << s;
  }
  for (const char* s :
       {"PENDING", "RUNNING", "COMPLETING", "CONFIGURING", "SUSPENDED", "REQUEUED"}) {
    EXPECT_FALSE(is_terminal_state(s)) << s;
  }
}

TEST(SlurmProgressTail, ReturnsTheNewestCompleteLineOnly) {
  const fs::path d = temp_dir("tail");
  ProgressTail tail(d / "progress.jsonl");
  EXPECT_FALSE(tail.poll().has_value());  // no file yet

  colonsim::Progress a{0.25, 0.3, 100, 9.0}, b{0.5, 0.6, 200, 6.0};
  write(d / "progress.jsonl",
        colonsim::jobs::progress_line(a) + "\n" + colonsim::jobs::progress_line(b) + "\n");
  const auto p = tail.poll();
  ASSERT_TRUE(p.has_value());
  EXPECT_DOUBLE_EQ(p->fraction, 0.5);
  EXPECT_EQ(p->step, 200);
  EXPECT_FALSE(tail.poll().has_value());  // nothing new

  // A line still being written is not read until its newline arrives.
  const std::string c = colonsim::jobs::progress_line({0.75, 0.9, 300, 3.0});
  write(d / "progress.jsonl", "not json\n" + c.substr(0, 5));
  EXPECT_FALSE(tail.poll().has_value());
  write(d / "progress.jsonl", c.substr(5) + "\n");
  const auto q = tail.poll();
  ASSERT_TRUE(q.has_value());
  EXPECT_DOUBLE_EQ(q->fraction, 0.75);
  fs::remove_all(d);
}

TEST(SlurmCommand, CapturesOutputAndExitStatus) {
  const auto r = run_command({"sh", "-c", "echo out; echo err >&2; exit 3"}, 10.0);
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_EQ(r.out, "out\n");
  EXPECT_EQ(r.err, "err\n");
  EXPECT_FALSE(r.timed_out);
  const auto missing = run_command({"colonsim-no-such-command"}, 10.0);
  EXPECT_NE(missing.exit_code, 0);
}

TEST(SlurmCommand, KillsAChildThatOutlivesItsTimeout) {
  const auto r = run_command({"sleep", "30"}, 0.2);
  EXPECT_TRUE(r.timed_out);
  EXPECT_EQ(r.exit_code, 128 + 9);
}

// The batch script run by plain bash (as slurmd would run it) with stand-ins for colonsim.
TEST(SlurmBatchScript, WritesTheStatusFileWhateverTheRunDid) {
  const fs::path d = temp_dir("script");
  const auto paths = attempt_paths(d, 7, 1);
  fs::create_directories(paths.dir);
  const fs::path fake = d / "fake-colonsim";
  // Fails like a solver error: result.json with an error member, exit status 1.
  write(fake,
        "#!/bin/sh\n"
        "[ \"$1\" = run ] || exit 9\n"
        "printf '%s\\n' \"$@\" > \"$(dirname \"$3\")/args.txt\"\n"
        "echo '{\"error\": {\"code\": \"unstable\", \"message\": \"dt collapsed\"}}' > "
        "\"$5/result.json\"\n"
        "exit 1\n");
  fs::permissions(fake, fs::perms::owner_all);
  write(paths.script, batch_script(paths, {fake.string(), 2, "--progress", {"--fake-runner"}}));
  ASSERT_EQ(run_command({"bash", paths.script.string()}, 30.0).exit_code, 1);
  const auto st = read_status(paths.status);
  ASSERT_TRUE(st.has_value());
  EXPECT_EQ(st->exit_code, 1);
  const auto f = read_failure(paths, st->exit_code);
  EXPECT_EQ(f.code, "unstable");
  EXPECT_EQ(f.message, "dt collapsed");
  std::ifstream args(paths.dir / "args.txt");
  std::string all((std::istreambuf_iterator<char>(args)), std::istreambuf_iterator<char>());
  EXPECT_EQ(all, "run\n--spec\n" + paths.spec.string() + "\n--out\n" + paths.out.string() +
                     "\n--progress\n" + paths.progress.string() + "\n--fake-runner\n");

  // A binary that does not exist still ends with a status file (bash: exit status 127).
  fs::remove(paths.status);
  write(paths.script.string() + "2", batch_script(paths, {(d / "missing").string(), 1, "", {}}));
  run_command({"bash", paths.script.string() + "2"}, 30.0);
  const auto st2 = read_status(paths.status);
  ASSERT_TRUE(st2.has_value());
  EXPECT_EQ(st2->exit_code, 127);
  fs::remove_all(d);
}

TEST(SlurmSqueueText, ParsesTheFormatFallbackAndSkipsArrayJobs) {
  // `squeue --noheader --states=all --format=%i|%j|%T|%r` as Slurm 22.05 prints it.
  const auto jobs = parse_squeue_text(
      "11|colonsim-10|RUNNING|None\n"
      "12|colonsim-11|PENDING|Resources\n"
      "13_2|array|PENDING|Priority\n"
      "garbage line\n"
      "14|colonsim-12|NODE_FAIL|NodeDown\n");
  ASSERT_EQ(jobs.size(), 3u);
  EXPECT_EQ(jobs.at(11).state, "RUNNING");
  EXPECT_EQ(jobs.at(12).reason, "Resources");
  EXPECT_EQ(jobs.at(14).state, "NODE_FAIL");
  EXPECT_EQ(squeue_text_command().back(), "--format=%i|%j|%T|%r");
}

// jobs::run_step, the `colonsim run` body offered to cli_run.cpp, with the fake runner.
TEST(SlurmRunStep, WritesTheFilesTheExecutorImportsAndProgressLines) {
  const fs::path d = temp_dir("step");
  write(d / "spec.json", R"({"scope": "UTC", "beta_deg": 30, "material": "he2019",
                             "end_time_s": 0.1})");
  colonsim::jobs::RunStepOptions o{d / "spec.json",         d / "out", d / "progress.jsonl", 0.0, 1,
                                   colonsim::jobs::fake_run};
  std::string err;
  ASSERT_EQ(colonsim::jobs::run_step(o, err), 0) << err;
  for (const char* f : {"result.json", "energies.csv", "deformation.csv"}) {
    EXPECT_TRUE(fs::exists(d / "out" / f)) << f;
  }
  ProgressTail tail(d / "progress.jsonl");
  const auto last = tail.poll();
  ASSERT_TRUE(last.has_value());
  EXPECT_DOUBLE_EQ(last->fraction, 1.0);

  write(d / "bad.json", R"({"scope": "UTC", "beta_deg": 300, "material": "he2019"})");
  o.spec = d / "bad.json";
  o.out = d / "bad-out";
  EXPECT_EQ(colonsim::jobs::run_step(o, err), 2);
  EXPECT_NE(err.find("/beta_deg"), std::string::npos) << err;
  // The executor reads the failure from result.json's "error" member.
  AttemptPaths bad = attempt_paths(d, 0, 0);
  bad.out = d / "bad-out";
  const auto f = read_failure(bad, 2);
  EXPECT_EQ(f.code, "invalid_spec");
  EXPECT_NE(f.message.find("/beta_deg"), std::string::npos) << f.message;
  fs::remove_all(d);
}

// docs/deploy.md's --executor-opt table: a misspelt key or an impossible value stops the daemon at
// start-up (serve exits 2) instead of being ignored.
TEST(SlurmExecutorOptions, UnknownKeysAndImpossibleValuesAreRefused) {
  const fs::path d = temp_dir("opts");
  auto store = colonsim::jobs::Store::open((d / "jobs.db").string());
  auto refused = [&](const std::string& key, const std::string& value) {
    colonsim::jobs::ExecutorOptions o;
    o.work_dir = (d / "work").string();
    o.binary = "/bin/true";
    o.extra[key] = value;
    try {
      colonsim::jobs::make_slurm_executor(*store, o);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(refused("lost-grace-s", "60").find("unknown key"), std::string::npos);
  EXPECT_NE(refused("max_jobs", "0").find("max_jobs"), std::string::npos);
  EXPECT_NE(refused("max_jobs", "1e12").find("max_jobs"), std::string::npos);
  EXPECT_NE(refused("lost_grace_s", "-1").find("lost_grace_s"), std::string::npos);
  EXPECT_NE(refused("squeue_interval_s", "fast").find("not a number"), std::string::npos);
  fs::remove_all(d);
}
