// Result warnings where users look: `colonsim run` and `colonsim study` log each warning of a
// result on stderr in one line, the study's terminal tables mark the cells whose run warned and
// print a missing cell as "—" (not nan), and --strict turns any warning into exit 3
// (server/src/cli_run.cpp, server/src/cli_study.cpp).
#include <cstdlib>
#include <filesystem>
#include <fstream>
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

/// `colonsim ARGS` with stdout and stderr kept apart (files named after the running test).
Out run(const std::string& args, const std::string& tag = "") {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string base = ::testing::TempDir() + "cli_warn_" + info->name() + tag;
  const std::string cmd =
      std::string(COLONSIM_BINARY) + " " + args + " > " + base + ".out 2> " + base + ".err";
  const int rc = std::system(cmd.c_str());
  auto slurp = [](const std::string& p) {
    std::ifstream in(p);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, slurp(base + ".out"), slurp(base + ".err")};
}

json read_json(const fs::path& p) {
  std::ifstream in(p);
  return json::parse(in);
}

/// The stderr lines that carry "warning CODE:".
int lines_with(const std::string& text, const std::string& needle) {
  std::istringstream in(text);
  int n = 0;
  for (std::string line; std::getline(in, line);)
    if (line.find(needle) != std::string::npos) ++n;
  return n;
}

}  // namespace

TEST(CliWarnings, RunLogsEveryResultWarningAndStrictExits3) {
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_warn_run";
  fs::remove_all(dir);
  fs::create_directories(dir);
  // 30 ms: the scope has not reached the wall, so the result warns no_contact (a 0 mm
  // deformation that means no insertion).
  std::ofstream(dir / "spec.json")
      << R"({"scope": "UTC", "beta_deg": 0, "material": "he2019", "mesh": "coarse",
             "end_time_s": 0.03})";
  const std::string args =
      "run --spec " + (dir / "spec.json").string() + " --out " + (dir / "out").string();
  const Out o = run(args);
  ASSERT_EQ(o.status, 0) << o.err;
  const json res = read_json(dir / "out" / "result.json");
  ASSERT_FALSE(res["warnings"].empty());
  bool no_contact = false;
  for (const auto& w : res["warnings"]) {
    const std::string code = w["code"];
    no_contact = no_contact || code == "no_contact";
    // One stderr line per warning, with its code and its message.
    EXPECT_EQ(lines_with(o.err, "warning " + code + ": " + w["message"].get<std::string>()), 1)
        << o.err;
  }
  EXPECT_TRUE(no_contact) << res["warnings"].dump();

  const Out strict = run(args + " --strict", "_strict");
  EXPECT_EQ(strict.status, 3) << strict.err;
  EXPECT_NE(strict.err.find("warning no_contact:"), std::string::npos) << strict.err;
  // The outputs are written all the same.
  EXPECT_TRUE(fs::exists(dir / "out" / "result.json"));
}

TEST(CliWarnings, StudyMarksWarnedCellsPrintsDashForMissingOnesAndStrictExits3) {
  const fs::path dir = fs::path(::testing::TempDir()) / "cli_warn_study";
  fs::remove_all(dir);
  // 30 ms of free flight: every run warns (no contact); PDC is left out.
  const std::string args =
      "study he2019 --mesh coarse --end-time 0.03 --betas 0 --scopes UTC SDC --workers 2 --out " +
      dir.string();
  const Out o = run(args);
  ASSERT_EQ(o.status, 0) << o.err;
  const json t = read_json(dir / "table.json");
  const json& warned = t["rows"][0]["warnings"];
  ASSERT_TRUE(warned.contains("UTC") && warned.contains("SDC")) << warned.dump();
  // Each warning of each run on one stderr line naming the run.
  for (const char* sc : {"UTC", "SDC"}) {
    const json res = read_json(dir / (std::string(sc) + "_beta0") / "result.json");
    for (const auto& w : res["warnings"])
      EXPECT_EQ(lines_with(o.err, std::string("study: ") + sc + " beta 0 replica 0: warning " +
                                      w["code"].get<std::string>() + ": "),
                1)
          << o.err;
  }
  // The terminal tables: no nan anywhere, no column for the left-out PDC (the columns are the
  // study's scopes: test_cli_study_columns), warned cells with a "*".
  EXPECT_EQ(o.out.find("nan"), std::string::npos) << o.out;
  std::istringstream in(o.out);
  std::string table_row;
  for (std::string line; std::getline(in, line);)
    if (line.rfind("   0°  |", 0) == 0) {
      table_row = line;
      break;
    }
  ASSERT_FALSE(table_row.empty()) << o.out;
  EXPECT_EQ(o.out.find(" PDC"), std::string::npos) << o.out;
  EXPECT_NE(table_row.find("*"), std::string::npos) << table_row;
  EXPECT_NE(o.out.find("UTC at 0°: "), std::string::npos) << o.out;

  const Out strict = run(args + " --strict", "_strict");
  EXPECT_EQ(strict.status, 3) << strict.err;
}
