#pragma once
// Runs the colonsim binary (COLONSIM_BINARY, set by tests/CMakeLists.txt) from a test.
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace colonsim::test_support {

struct CliOut {
  int status;               ///< exit status, -1 if the process did not exit normally
  std::string stdout_text;  ///< what it printed on stdout (stderr is discarded)
};

/// `colonsim ARGS`; stdout goes through a file named after the running test, so tests run in
/// parallel by ctest do not share it.
inline CliOut run_cli(const std::string& args) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string out =
      ::testing::TempDir() + "cli_out_" + info->test_suite_name() + "_" + info->name() + ".txt";
  const std::string cmd = std::string(COLONSIM_BINARY) + " " + args + " > " + out + " 2>/dev/null";
  const int rc = std::system(cmd.c_str());
  std::ifstream in(out);
  std::stringstream ss;
  ss << in.rdbuf();
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : -1, ss.str()};
}

}  // namespace colonsim::test_support
