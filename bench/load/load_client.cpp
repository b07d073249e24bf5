// Load client for bench/load/run.sh: N threads, each with its own keep-alive connection, poll
// the given paths round-robin for D seconds. Prints one JSON line: requests, errors (transport
// failures and non-2xx), p50/p99/max latency in ms, requests per second.
// Usage: load_client PORT CLIENTS SECONDS PATH [PATH...]
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <httplib.h>

int main(int argc, char** argv) {
  if (argc < 5) {
    std::fprintf(stderr, "usage: %s PORT CLIENTS SECONDS PATH...\n", argv[0]);
    return 2;
  }
  const int port = std::atoi(argv[1]);
  const int clients = std::atoi(argv[2]);
  const double seconds = std::atof(argv[3]);
  std::vector<std::string> paths(argv + 4, argv + argc);
  std::atomic<long> errors{0};
  std::mutex mu;
  std::vector<double> all_ms;
  using Clock = std::chrono::steady_clock;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      httplib::Client cli("127.0.0.1", port);
      cli.set_keep_alive(true);
      cli.set_connection_timeout(5, 0);
      cli.set_read_timeout(10, 0);
      std::vector<double> ms;
      std::size_t k = static_cast<std::size_t>(c);
      while (Clock::now() < end) {
        const auto t0 = Clock::now();
        auto r = cli.Get(paths[k++ % paths.size()].c_str());
        ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        if (!r || r->status < 200 || r->status >= 300) ++errors;
      }
      std::lock_guard lock(mu);
      all_ms.insert(all_ms.end(), ms.begin(), ms.end());
    });
  }
  for (auto& t : threads) t.join();
  std::sort(all_ms.begin(), all_ms.end());
  auto pct = [&](double p) {
    if (all_ms.empty()) return 0.0;
    const auto i = static_cast<std::size_t>(p * static_cast<double>(all_ms.size() - 1));
    return all_ms[i];
  };
  std::printf(
      "{\"clients\": %d, \"duration_s\": %.1f, \"requests\": %zu, \"errors\": %ld, "
      "\"p50_ms\": %.3f, \"p99_ms\": %.3f, \"max_ms\": %.3f, \"requests_per_s\": %.1f}\n",
      clients, seconds, all_ms.size(), errors.load(), pct(0.50), pct(0.99),
      all_ms.empty() ? 0.0 : all_ms.back(), static_cast<double>(all_ms.size()) / seconds);
  return errors.load() == 0 ? 0 : 1;
}
