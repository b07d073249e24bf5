// `colonsim study he2019 --robustness [--samples N] [--seed S] [--vary POINTER=MIN:MAX ...]`:
// Table I over a Latin hypercube of the inputs the paper does not state (the he2019-robustness
// preset's, docs/reproduction.md "Robustness"), the jobs that POST /studies would create, run
// two at a time; table.json and table.csv carry the table's "robustness" object.
#include "cli_study_robustness.hpp"

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <thread>

#include <spdlog/spdlog.h>

#include "cli.hpp"
#include "cli_run_common.hpp"
#include "colonsim/jobs/robustness.hpp"
#include "colonsim/jobs/spec.hpp"
#include "colonsim/jobs/study.hpp"
#include "colonsim/run.hpp"

namespace colonsim::cli {

namespace {

class ProgressObserver : public RunObserver {
 public:
  explicit ProgressObserver(std::atomic<double>* progress) : progress_(progress) {}
  void on_sample(const Sample& s) override { samples.push_back(s); }
  void on_progress(const Progress& p) override { progress_->store(p.fraction); }
  std::vector<Sample> samples;

 private:
  std::atomic<double>* progress_;
};

std::string beta_dir(double b) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", b);
  return buf;
}

/// The he2019-robustness inputs as a POST /studies "vary" array.
nlohmann::json preset_vary() {
  nlohmann::json v = nlohmann::json::array();
  for (const auto& in : jobs::he2019_robustness_inputs())
    v.push_back({{"pointer", in.pointer}, {"min", in.min}, {"max", in.max}});
  return v;
}

/// "%+6.2f" or "   n/a".
std::string num(const nlohmann::json& v, const char* f = "%+7.2f") {
  char buf[32];
  if (v.is_number())
    std::snprintf(buf, sizeof buf, f, v.get<double>());
  else
    std::snprintf(buf, sizeof buf, "%7s", "n/a");
  return buf;
}

void print_robustness(const nlohmann::json& rob, const std::vector<std::string>& scopes,
                      const std::string& reference) {
  std::printf("Robustness: %d samples (Latin hypercube, seed %s) over\n", rob["samples"].get<int>(),
              rob["seed"].dump().c_str());
  for (const auto& in : rob["inputs"]) {
    if (in.contains("levels"))
      std::printf("  %-28s values %s\n", in["pointer"].get<std::string>().c_str(),
                  in["levels"].dump().c_str());
    else
      std::printf("  %-28s %g to %g\n", in["pointer"].get<std::string>().c_str(),
                  in["min"].get<double>(), in["max"].get<double>());
  }
  std::printf(
      "Table I over the samples, SC minus %s, final (mm): median [p05, p95] (min, max), n\n",
      reference.c_str());
  for (const auto& r : rob["rows"]) {
    for (const auto& s : scopes) {
      if (!r["difference_mm"].contains(s)) continue;
      const auto& c = r["difference_mm"][s];
      std::printf("%4.0f°  %-6s %s [%s, %s] (%s, %s)  n %d", r["beta_deg"].get<double>(), s.c_str(),
                  num(c["median"]).c_str(), num(c["p05"]).c_str(), num(c["p95"]).c_str(),
                  num(c["min"]).c_str(), num(c["max"]).c_str(), c["n"].get<int>());
      // The input with the largest |Spearman| for this cell.
      std::string top;
      double best = -1.0;
      for (const auto& x : r["sensitivity"]["difference_mm"][s])
        if (x["spearman"].is_number() && std::fabs(x["spearman"].get<double>()) > best) {
          best = std::fabs(x["spearman"].get<double>());
          char buf[96];
          std::snprintf(buf, sizeof buf, "%s %+.2f", x["pointer"].get<std::string>().c_str(),
                        x["spearman"].get<double>());
          top = buf;
        }
      std::printf("  strongest rank correlation: %s\n", top.empty() ? "n/a" : top.c_str());
    }
  }
  std::printf("Trend criteria over the samples: fraction of the samples with every cell\n");
  for (const auto& [obs, list] : rob["trend"].items())
    for (const auto& c : list)
      std::printf("  %-10s %s  %s (%d of %d)\n", obs.c_str(),
                  num(c["fraction_holds"], "%5.2f").c_str(),
                  c["description"].get<std::string>().c_str(), c["samples_holding"].get<int>(),
                  c["samples_known"].get<int>());
  const auto& w = rob["warned"];
  std::printf("Runs: %d, with a warning %d, failed %d\n", w["runs"].get<int>(),
              w["runs_warned"].get<int>(), w["runs_failed"].get<int>());
  for (const auto& c : w["cells"])
    std::printf("  sample %d %g° %s: %s\n", c["sample"].get<int>(), c["beta_deg"].get<double>(),
                c["scope"].get<std::string>().c_str(), c["warnings"].dump().c_str());
}

}  // namespace

std::optional<nlohmann::json> parse_vary_arg(const std::string& arg, std::string& error) {
  const auto eq = arg.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 >= arg.size()) {
    error = "must be POINTER=MIN:MAX or POINTER=V1,V2,... (e.g. /colon/wall_thickness_mm=1.5:3)";
    return std::nullopt;
  }
  const std::string ptr = arg.substr(0, eq), rest = arg.substr(eq + 1);
  const auto colon = rest.find(':');
  if (colon != std::string::npos) {
    char *e1 = nullptr, *e2 = nullptr;
    const std::string a = rest.substr(0, colon), b = rest.substr(colon + 1);
    const double lo = std::strtod(a.c_str(), &e1), hi = std::strtod(b.c_str(), &e2);
    if (a.empty() || b.empty() || *e1 != '\0' || *e2 != '\0') {
      error = "MIN:MAX must be two numbers";
      return std::nullopt;
    }
    return nlohmann::json{{"pointer", ptr}, {"min", lo}, {"max", hi}};
  }
  // A list of values: each read as JSON when it is (numbers, true/false), else as a string.
  nlohmann::json values = nlohmann::json::array();
  std::size_t start = 0;
  while (start <= rest.size()) {
    const auto comma = rest.find(',', start);
    const std::string v =
        rest.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const auto parsed = nlohmann::json::parse(v, nullptr, false);
    values.push_back(!parsed.is_discarded() && !parsed.is_object() && !parsed.is_array()
                         ? parsed
                         : nlohmann::json(v));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return nlohmann::json{{"pointer", ptr}, {"values", values}};
}

nlohmann::json robustness_study_body(const RobustnessCliOptions& o, const nlohmann::json& vary) {
  nlohmann::json body = o.patch;
  body["mesh"] = o.mesh;
  if (!std::isnan(o.end_time_s)) body["end_time_s"] = o.end_time_s;
  body["scopes"] = o.scopes;
  body["betas_deg"] = o.betas;
  // The preset's inputs, each replaced by a --vary of the same pointer; the others added.
  nlohmann::json v = preset_vary();
  for (const auto& x : vary) {
    bool replaced = false;
    for (auto& d : v)
      if (d["pointer"] == x["pointer"]) {
        d = x;
        replaced = true;
      }
    if (!replaced) v.push_back(x);
  }
  body["robustness"] = {{"samples", o.samples}, {"seed", o.seed}, {"vary", v}};
  return body;
}

int run_robustness_study(const RobustnessCliOptions& o) {
  const auto wall0 = std::chrono::steady_clock::now();
  nlohmann::json vary = nlohmann::json::array();
  for (const auto& a : o.vary) {
    std::string err;
    const auto v = parse_vary_arg(a, err);
    if (!v) {
      std::fprintf(stderr, "--vary %s: %s\n", a.c_str(), err.c_str());
      return kExitBadInput;
    }
    vary.push_back(*v);
  }
  const nlohmann::json body = robustness_study_body(o, vary);
  const jobs::StudyParse sp = jobs::parse_study_request(body);
  if (!sp.ok()) {
    // A vary entry's error names the --vary argument (or the preset's range) it comes from.
    const auto& v = body["robustness"]["vary"];
    for (const auto& e : sp.errors) {
      std::string where = e.pointer;
      const std::string pre = "/robustness/vary/";
      if (e.pointer.rfind(pre, 0) == 0) {
        const std::size_t i = std::strtoul(e.pointer.c_str() + pre.size(), nullptr, 10);
        if (i < v.size()) {
          bool given = false;
          for (const auto& x : vary) given = given || x["pointer"] == v[i]["pointer"];
          where = (given ? "--vary " : "the he2019-robustness range of ") +
                  v[i]["pointer"].get<std::string>() + " (" + e.pointer + ")";
        }
      } else if (e.pointer == "/robustness/samples") {
        where = "--samples";
      } else if (e.pointer == "/robustness/seed") {
        where = "--seed";
      }
      std::fprintf(stderr, "%s: %s\n", where.c_str(), e.message.c_str());
    }
    return kExitBadInput;
  }
  if (const auto why = check_output_dir(o.out); !why.empty()) {
    std::fprintf(stderr, "--out %s: %s\n", o.out.c_str(), why.c_str());
    return kExitBadInput;
  }
  const std::size_t nb = o.betas.size(), cells = o.scopes.size() * nb;
  struct Run {
    int sample = 0;
    std::string scope;
    double beta_deg = 0.0;
    nlohmann::json spec;
    Result<RunSummary> result = Error{"not_run", ""};
    bool done = false;
  };
  std::vector<Run> runs(sp.job_specs.size());
  for (std::size_t i = 0; i < runs.size(); ++i) {
    runs[i].sample = static_cast<int>(i / cells);
    runs[i].scope = jobs::study_scope_label(sp.normalized["scopes"][(i % cells) / nb]);
    runs[i].beta_deg = sp.normalized["betas_deg"][i % nb].get<double>();
    runs[i].spec = sp.job_specs[i];
  }
  std::vector<std::atomic<double>> progress(runs.size());
  for (auto& p : progress) p.store(0.0);
  std::atomic<std::size_t> next{0};
  std::atomic<bool> outputs_ok{true};
  std::mutex log_mu;
  jobs::StudyRecord rec;
  rec.reference = sp.reference;
  rec.request = sp.normalized;
  rec.request["preset"] = "he2019-robustness";  // the paper's values beside the table
  // Table I of the runs done so far (queued: not yet run), written to table.json and
  // table.csv; after each run as well, so that a study stopped part of the way leaves its
  // finished samples (the table then says "complete": false).
  auto write_table = [&](double wall, bool& all_ok) {
    std::vector<jobs::StudyJob> study_jobs;
    nlohmann::json out_runs = nlohmann::json::array();
    all_ok = true;
    for (const auto& c : runs) {
      jobs::StudyJob j;
      j.scope = c.scope;
      j.beta_deg = c.beta_deg;
      j.replica = c.sample;
      j.fraction = c.done ? 1.0 : 0.0;
      nlohmann::json r = {{"sample", c.sample}, {"scope", c.scope}, {"beta_deg", c.beta_deg}};
      if (!c.done) {
        j.state = jobs::JobState::queued;
        all_ok = false;
      } else if (c.result) {
        const RunSummary& v = c.result.value();
        j.state = jobs::JobState::succeeded;
        j.final_deformation_mm = v.final_deformation_m * 1e3;
        j.max_deformation_mm = v.max_deformation_m * 1e3;
        j.final_range_mm = v.final_deformation_range_m * 1e3;
        j.drive_stop_mm = v.drive_stop_deformation_m * 1e3;
        r["result"] = jobs::summary_to_json(v);
        for (const auto& w : r["result"]["warnings"]) j.warnings.push_back(w["code"]);
      } else {
        j.state = jobs::JobState::failed;
        all_ok = false;
        r["error"] = {{"code", c.result.error().code}, {"message", c.result.error().message}};
      }
      study_jobs.push_back(j);
      out_runs.push_back(r);
    }
    nlohmann::json table = jobs::study_table(rec, study_jobs);
    table["study_id"] = nullptr;
    nlohmann::json full = table;
    full["mesh"] = o.mesh;
    full["set"] = o.patch;
    full["runs"] = out_runs;
    full["wall_time_s"] = wall;
    bool ok = true;
    std::error_code ec;
    std::filesystem::create_directories(o.out, ec);
    const std::pair<const char*, std::string> files[] = {
        {"table.csv", jobs::study_table_to_csv(table)}, {"table.json", full.dump(2) + "\n"}};
    for (const auto& [name, text] : files) {
      ec.clear();
      const auto path = std::filesystem::path(o.out) / name;
      const auto tmp = std::filesystem::path(path).concat(".tmp");
      const bool written = static_cast<bool>(std::ofstream(tmp) << text);
      if (written) std::filesystem::rename(tmp, path, ec);
      if (!written || ec) {
        spdlog::error("study: could not write {}", path.string());
        ok = false;
      }
    }
    if (!ok) outputs_ok = false;
    return table;
  };
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  };
  auto worker = [&]() {
    for (std::size_t k = next++; k < runs.size(); k = next++) {
      Run& c = runs[sp.dispatch_order[k]];
      auto parsed = jobs::parse_job_spec(c.spec);
      if (!parsed.ok()) {
        std::lock_guard<std::mutex> lk(log_mu);
        c.result = Error{"invalid_model",
                         parsed.errors.front().pointer + ": " + parsed.errors.front().message};
        c.done = true;
        continue;
      }
      if (o.material) parsed.spec.material = *o.material;
      ProgressObserver obs(&progress[sp.dispatch_order[k]]);
      c.result = run(parsed.spec, obs);
      const auto dir = std::filesystem::path(o.out) / ("sample" + std::to_string(c.sample)) /
                       (c.scope + "_beta" + beta_dir(c.beta_deg));
      if (!write_run_outputs(dir, jobs::spec_to_json(parsed.spec), c.result, obs.samples))
        outputs_ok = false;
      std::lock_guard<std::mutex> lk(log_mu);
      c.done = true;
      bool unused = false;
      write_table(elapsed(), unused);
      if (c.result)
        spdlog::info("study: sample {} {} beta {} -> final deformation {:.2f} mm ({:.0f} s)",
                     c.sample, c.scope, c.beta_deg, c.result.value().final_deformation_m * 1e3,
                     c.result.value().wall_time_s);
      else
        spdlog::error("study: sample {} {} beta {} failed: {}: {}", c.sample, c.scope, c.beta_deg,
                      c.result.error().code, c.result.error().message);
    }
  };
  std::vector<std::thread> pool;
  for (int w = 0; w < o.workers; ++w) pool.emplace_back(worker);
  const bool bar = stderr_is_tty() && !o.json;
  while (bar) {
    double f = 0.0;
    for (auto& p : progress) f += p.load();
    f /= static_cast<double>(runs.size());
    const double el =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    std::fprintf(stderr, "\rstudy %5.1f%%  elapsed %.0f s  ETA %.0f s   ", 100 * f, el,
                 f > 0 ? el * (1 - f) / f : 0.0);
    std::fflush(stderr);
    if (next.load() >= runs.size() + static_cast<std::size_t>(o.workers)) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  for (auto& t : pool) t.join();
  if (bar) std::fprintf(stderr, "\n");
  const double wall = elapsed();
  bool all_ok = true;
  const nlohmann::json table = write_table(wall, all_ok);

  if (o.json) {
    std::cout << table.dump(2) << "\n";
  } else {
    std::vector<std::string> labels;
    for (const auto& s : table["scopes"]) labels.push_back(s.get<std::string>());
    print_robustness(table["robustness"], labels, rec.reference);
    std::printf("wall time %.0f s\n", wall);
  }
  return all_ok && outputs_ok ? kExitOk : kExitFailure;
}

}  // namespace colonsim::cli
