#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "colonsim/bench.hpp"

namespace colonsim::bench {

namespace {
std::string read_field(const std::string& path, const std::string& key) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key, 0) == 0) {
      const auto colon = line.find(':');
      if (colon == std::string::npos) continue;
      std::string v = line.substr(colon + 1);
      const auto b = v.find_first_not_of(" \t");
      return b == std::string::npos ? "" : v.substr(b);
    }
  }
  return "";
}
}  // namespace

nlohmann::json machine_info() {
  nlohmann::json m;
  m["cpu"] = read_field("/proc/cpuinfo", "model name");
  m["hardware_threads"] = std::thread::hardware_concurrency();
  m["mem_total"] = read_field("/proc/meminfo", "MemTotal");
  return m;
}

long long peak_rss_bytes() {
  std::istringstream s(read_field("/proc/self/status", "VmHWM"));
  long long kb = 0;
  s >> kb;
  return kb * 1024;
}

}  // namespace colonsim::bench
