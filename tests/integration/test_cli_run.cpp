// `colonsim run` without a terminal: a progress line on stderr every --progress-every seconds
// (10 by default) with the fraction, the simulated time and the ETA; and a spec without "mesh"
// runs on the coarse mesh, as `colonsim study` does (server/src/cli_run.cpp).
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

struct Out {
  int status;
  std::string out, err;
};

/// `colonsim ARGS` with stdout and stderr in files (stderr is then not a terminal).
Out run(const std::string& args, const std::string& tag) {
  const std::string base = ::testing::TempDir() + "cli_run_" + tag;
  const std::string cmd = std::string(COLONSIM_BINARY) + " " + args + " > " + base + ".out 2> " +
                          base + ".err < /dev/null";
  const int rc = std::system(cmd.c_str());
  auto slurp = [](const std::string& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, slurp(base + ".out"), slurp(base + ".err")};
}

fs::path write_spec(const std::string& name, const std::string& text) {
  const fs::path dir = fs::path(::testing::TempDir()) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "spec.json") << text;
  return dir;
}

}  // namespace

TEST(RunCli, LogsAProgressLineEveryIntervalWhenStderrIsNotATerminal) {
  const fs::path dir = write_spec(
      "cli_run_progress",
      R"({"scope": "UTC", "beta_deg": 0, "material": "he2019", "mesh": "coarse", "end_time_s": 0.1})");
  const std::string args =
      "run --spec " + (dir / "spec.json").string() + " --out " + (dir / "out").string();
  const Out o = run(args + " --progress-every 0.05", "progress");
  ASSERT_EQ(o.status, 0) << o.err;
  const std::regex line(
      R"(run: ([0-9.]+) %, simulated ([0-9.]+) of 0\.100 s, step [0-9]+, ETA [0-9]+ s)");
  int n = 0;
  double last_pct = -1, last_t = -1;
  std::istringstream in(o.err);
  for (std::string l; std::getline(in, l);) {
    std::smatch m;
    if (!std::regex_search(l, m, line)) continue;
    ++n;
    const double pct = std::stod(m[1]), t = std::stod(m[2]);
    EXPECT_GT(pct, last_pct) << l;
    EXPECT_GE(t, last_t) << l;
    EXPECT_NEAR(pct / 100.0, t / 0.1, 0.02) << l;  // the fraction is of end_time_s
    last_pct = pct;
    last_t = t;
  }
  EXPECT_GE(n, 1) << o.err;

  // 0: no progress lines; the default is one every 10 s (the run takes about a second here).
  const Out quiet = run(args + " --progress-every 0", "quiet");
  ASSERT_EQ(quiet.status, 0) << quiet.err;
  EXPECT_EQ(quiet.err.find("simulated"), std::string::npos) << quiet.err;
  const Out help = run("run --help", "help");
  EXPECT_NE(help.out.find("--progress-every"), std::string::npos) << help.out;
  EXPECT_NE(help.out.find("86400]=10"), std::string::npos) << help.out;
}

TEST(RunCli, ASpecWithoutAMeshRunsOnTheCoarseMeshAsTheStudyDoes) {
  const fs::path dir =
      write_spec("cli_run_mesh",
                 R"({"scope": "UTC", "beta_deg": 0, "material": "he2019", "end_time_s": 0.01})");
  const Out o = run("run --spec " + (dir / "spec.json").string() + " --out " +
                        (dir / "out").string() + " --fake-runner",
                    "mesh");
  ASSERT_EQ(o.status, 0) << o.err;
  std::ifstream in(dir / "out" / "spec.json");
  const json spec = json::parse(in);
  EXPECT_EQ(spec["mesh"], "coarse") << spec.dump();
}
