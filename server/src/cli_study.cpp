// `colonsim study he2019 [--mesh coarse|default|fine] --out DIR [--json]`: the paper's 3 scopes
// × 3 droop angles (He, Bai & Zhou 2019, Table I), run two at a time, printed beside the paper.
// --replicas N or --step-convergence run every case again at scaled time steps.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <set>
#include <thread>
#include <utility>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "cli.hpp"
#include "cli_run_common.hpp"
#include "cli_study_robustness.hpp"
#include "colonsim/jobs/calibration_io.hpp"
#include "colonsim/jobs/calibration_jobs.hpp"
#include "colonsim/jobs/spec.hpp"
#include "colonsim/jobs/study.hpp"
#include "colonsim/run.hpp"

namespace colonsim::cli {

namespace {

/// Run directory suffix: "30" for a whole angle, "12.2" otherwise, so no two angles share one.
std::string beta_label(double beta_deg) {
  char buf[32];
  if (beta_deg == std::round(beta_deg))
    std::snprintf(buf, sizeof buf, "%d", static_cast<int>(beta_deg));
  else
    std::snprintf(buf, sizeof buf, "%.6g", beta_deg);
  return buf;
}

/// A --scopes value: a preset name, or NAME=DIAMETER_MM (a custom calibre). Its label (Table I
/// column, run directory) and the job body's "scope".
std::string scope_label(const std::string& v) {
  return v.substr(0, v.find('='));
}
nlohmann::json scope_body(const std::string& v) {
  const auto eq = v.find('=');
  if (eq == std::string::npos) return v;
  return {{"diameter_mm", std::strtod(v.c_str() + eq + 1, nullptr)}};
}

struct Case {
  std::string scope;      ///< label: the preset's name or a custom scope's NAME
  std::string scope_arg;  ///< the --scopes value
  double beta_deg = 0.0;
  int replica = 0;  ///< replica k runs at the step × jobs::study_step_factors(...)[k]
  Result<RunSummary> result = Error{"not_run", ""};
  std::vector<Sample> samples;
  nlohmann::json spec_json;
};

class SampleObserver : public RunObserver {
 public:
  explicit SampleObserver(std::atomic<double>* progress) : progress_(progress) {}
  void on_sample(const Sample& s) override { samples.push_back(s); }
  void on_progress(const Progress& p) override { progress_->store(p.fraction); }
  std::vector<Sample> samples;

 private:
  std::atomic<double>* progress_;
};

/// A run's directory under --out: SCOPE_betaB, under replicaK/ for --replicas and under
/// step0.75/, step0.5/ for --step-convergence (the plain run, step × 1, at the top).
std::filesystem::path case_dir(const std::string& out, const Case& c, bool step_convergence,
                               double factor) {
  auto dir = std::filesystem::path(out);
  if (c.replica > 0) {
    char buf[32];
    if (step_convergence)
      std::snprintf(buf, sizeof buf, "step%g", factor);
    else
      std::snprintf(buf, sizeof buf, "replica%d", c.replica);
    dir /= buf;
  }
  return dir / (c.scope + "_beta" + beta_label(c.beta_deg));
}

/// The table's step-convergence cells (jobs::step_convergence_row) and summary: one line per
/// (β, scope) difference, then the count and the cells that missed the tolerance.
void print_step_convergence(const nlohmann::json& table, const std::string& reference) {
  const nlohmann::json& sum = table["step_convergence"];
  std::printf(
      "Step convergence of SC minus %s (mm): the step x 1, 0.75, 0.5; spread |x1 - x0.5| "
      "against the tolerance max(%.0f %% of |x0.5|, %.1f mm)\n",
      reference.c_str(), 100 * jobs::kStepConvergenceRelTol, jobs::kStepConvergenceAbsTolMm);
  std::printf("%-6s %-6s | %9s %9s %9s | %9s %9s | %s\n", "beta", "scope", "x1", "x0.75", "x0.5",
              "spread", "tolerance", "converged");
  auto num = [](const nlohmann::json& v) {
    char buf[32];
    if (v.is_number())
      std::snprintf(buf, sizeof buf, "%9.2f", v.get<double>());
    else
      std::snprintf(buf, sizeof buf, "%9s", "n/a");
    return std::string(buf);
  };
  for (const auto& r : table["rows"]) {
    if (!r.contains("step_convergence")) continue;
    for (const auto& sc : table["scopes"]) {
      const std::string s = sc.get<std::string>();
      const nlohmann::json& cells = r["step_convergence"]["difference_mm"];
      if (!cells.contains(s)) continue;
      const nlohmann::json& c = cells[s];
      const nlohmann::json& v = c["values"];
      const std::string ok = c["converged"].is_null() ? "n/a"
                             : c["converged"] == true ? "yes"
                                                      : "no";
      std::printf("%4.0f°  %-6s | %s %s %s | %s %s | %s\n", r["beta_deg"].get<double>(), s.c_str(),
                  num(v[0]).c_str(), num(v[1]).c_str(), num(v[2]).c_str(),
                  num(c["spread_mm"]).c_str(), num(c["tolerance_mm"]).c_str(), ok.c_str());
    }
  }
  std::string missed;
  for (const auto& c : sum["cells_not_converged"]) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "%s%s at %g° (spread %.2f > %.2f mm)",
                  missed.empty() ? "" : ", ", c["scope"].get<std::string>().c_str(),
                  c["beta_deg"].get<double>(), c["spread_mm"].get<double>(),
                  c["tolerance_mm"].get<double>());
    missed += buf;
  }
  std::printf("  %d of %d cells converged%s%s%s\n", sum["cells_converged"].get<int>(),
              sum["cells_total"].get<int>(), missed.empty() ? "" : "; not: ", missed.c_str(),
              sum["cells_unknown"].empty() ? "" : "; some cells have a run without a result");
}

/// A cell of the terminal tables, right-aligned in `width` columns: the number with 2 decimals
/// (with its sign when `sign`), "—" when there is none (a scope left out or a run without a
/// result), and "*" after a number when `warned` (a warning of the cell's run or of the
/// reference's).
std::string table_cell(const nlohmann::json& v, bool sign, bool warned, int width = 9) {
  char buf[48];
  std::string text;
  int shown = 0;  // display columns: "—" is one column in three bytes
  if (v.is_number()) {
    std::snprintf(buf, sizeof buf, sign ? "%+.2f" : "%.2f", v.get<double>());
    text = buf;
    shown = static_cast<int>(text.size());
  } else {
    text = "—";
    shown = 1;
  }
  if (warned && v.is_number()) {
    text += "*";
    ++shown;
  }
  return std::string(static_cast<size_t>(std::max(0, width - shown)), ' ') + text;
}

/// The table's "trend" (jobs::trend_criteria): one line per criterion and observable.
void print_trend(const nlohmann::json& trend) {
  std::printf("Trend criteria of He, Bai & Zhou 2019: yes / no, margin mm (holds when > %.2f)\n",
              jobs::kTrendToleranceMm);
  if (!trend.value("applicable", true)) {
    std::printf("  not applicable: %s\n", trend.value("reason", "").c_str());
    return;
  }
  for (const char* name : {"final", "drive_stop", "max", "paper"}) {
    if (!trend["observables"].contains(name)) continue;
    const nlohmann::json& o = trend["observables"][name];
    const char* all = o["holds"].is_null() ? "n/a" : o["holds"].get<bool>() ? "yes" : "no";
    std::printf("  %-10s all: %s%s\n", name, all,
                o.contains("resolved") && o["resolved"].is_boolean()
                    ? (o["resolved"].get<bool>() ? " (resolved over replicas)"
                                                 : " (not resolved over replicas)")
                    : "");
    for (const auto& c : o["criteria"]) {
      const std::string verdict = c["holds"].is_null()     ? "n/a"
                                  : c["holds"].get<bool>() ? "yes"
                                                           : "no";
      std::string tail;
      if (c["margin_mm"].is_number()) {
        char buf[48];
        std::snprintf(buf, sizeof buf, ", margin %+.3f", c["margin_mm"].get<double>());
        tail = buf;
      }
      if (c.contains("replicas_holding") && c["replicas_holding"].is_number()) {
        char buf[80];
        std::snprintf(
            buf, sizeof buf, "; %d of %d replicas with every cell, %s",
            c["replicas_holding"].get<int>(), c["replicas_known"].get<int>(),
            c["resolved"].is_boolean() && c["resolved"].get<bool>() ? "resolved" : "not resolved");
        tail += buf;
      }
      std::printf("    %-4s %s%s\n", verdict.c_str(), c["description"].get<std::string>().c_str(),
                  tail.c_str());
    }
  }
}

}  // namespace

void add_study(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("study", "Run a preset study (he2019: the paper's Table I)");
  auto preset = std::make_shared<std::string>();
  auto mesh = std::make_shared<std::string>("coarse");
  auto out = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  auto workers = std::make_shared<int>(2);
  auto replicas = std::make_shared<int>(1);
  auto step_conv = std::make_shared<bool>(false);
  auto strict = std::make_shared<bool>(false);
  auto end_time = std::make_shared<double>(std::nan(""));  // NaN: not given
  auto mfile = std::make_shared<std::string>();            // --material
  auto patch = std::make_shared<std::string>();
  auto betas = std::make_shared<std::vector<double>>(std::vector<double>{0.0, 30.0, 45.0});
  auto scopes =
      std::make_shared<std::vector<std::string>>(std::vector<std::string>{"UTC", "PDC", "SDC"});
  cmd->add_option("preset", *preset, "Study preset")->required()->check(CLI::IsMember({"he2019"}));
  cmd->add_option("--mesh", *mesh, "Mesh preset")
      ->capture_default_str()
      ->check(CLI::IsMember({"coarse", "default", "fine"}));
  cmd->add_option("--out", *out, "Output directory")->required();
  cmd->add_flag("--json", *json, "Print the table as JSON (GET /studies/{id}/table)");
  cmd->add_option("--workers", *workers, "Runs in parallel")
      ->capture_default_str()
      ->check(CLI::Range(1, 16));
  cmd->add_option("--end-time", *end_time,
                  "Override end_time_s (s), for quick checks; not together with end_time_s in "
                  "--set (bad input)");
  cmd->add_option("--material", *mfile,
                  "Calibration report JSON (colonsim calibrate --json): run with its material "
                  "(refused, as by the API, when its base fit ends on its bounds or a constant "
                  "is out of a material object's range)");
  cmd->add_option("--set", *patch,
                  "JSON merge patch applied to every job body, e.g. "
                  "'{\"colon\": {\"inner_diameter_mm\": 40}}' (sensitivity runs)");
  cmd->add_option("--betas", *betas, "Subset of the droop angles 0 30 45 (deg)")
      ->check(CLI::Range(0.0, 60.0));
  cmd->add_option("--scopes", *scopes,
                  "Scopes to run: UTC PDC SDC, or a custom calibre NAME=DIAMETER_MM (e.g. "
                  "D10=10; NAME as a custom scope's name in POST /studies)")
      ->check(CLI::Validator(
          [](std::string& v) -> std::string {
            if (jobs::scope_preset(v)) return "";
            const auto eq = v.find('=');
            if (eq == std::string::npos || eq + 1 >= v.size())
              return "must be UTC, PDC, SDC or NAME=DIAMETER_MM";
            char* end = nullptr;
            const double mm = std::strtod(v.c_str() + eq + 1, &end);
            if (*end != '\0') return "DIAMETER_MM must be a number of millimetres";
            // The checks of a custom scope in POST /studies (label, diameter range).
            const nlohmann::json entry = {{"name", v.substr(0, eq)}, {"diameter_mm", mm}};
            const auto p = jobs::parse_study_request({{"scopes", {entry}}, {"betas_deg", {0}}});
            return p.ok() ? ""
                          : p.errors.front().pointer.substr(9) + ": " + p.errors.front().message;
          },
          "UTC|PDC|SDC|NAME=MM", "scope"));
  auto* replicas_opt =
      cmd->add_option("--replicas", *replicas,
                      "Run every case N times with the time step scaled by 1, 0.95, 0.90, ...; "
                      "Table I then gives each cell's mean and range (its numerical uncertainty)")
          ->check(CLI::Range(1, jobs::kMaxReplicas));
  cmd->add_flag("--strict", *strict,
                "Exit 3 when every run succeeded but one warned (not_settled, no_contact, ...; "
                "each warning is logged on stderr and its cells carry a * either way)");
  cmd->add_flag("--step-convergence", *step_conv,
                "Run every case at the time step x 1, 0.75 and 0.5 (runs under DIR/step0.75, "
                "DIR/step0.5) and give each Table I difference's spread |x1 - x0.5| against "
                "max(2 % of |x0.5|, 0.5 mm): converged or not (POST /studies "
                "\"step_convergence\": true); not together with --replicas (bad input)");
  auto robust = std::make_shared<RobustnessCliOptions>();
  auto robust_on = std::make_shared<bool>(false);
  cmd->add_flag(
      "--robustness", *robust_on,
      "Run Table I once per sample of a Latin hypercube over the he2019-robustness inputs (wall "
      "thickness, friction, lumen, V apex radius, advance, time step; docs/reproduction.md) and "
      "give each cell's median, p05-p95 band, the fraction of samples per trend criterion and "
      "each input's Spearman rank correlation (POST /studies \"robustness\")");
  cmd->add_option("--samples", robust->samples, "Samples of --robustness")
      ->capture_default_str()
      ->check(CLI::Range(jobs::kMinRobustnessSamples, jobs::kMaxRobustnessSamples));
  cmd->add_option("--seed", robust->seed, "Seed of the --robustness design")->capture_default_str();
  cmd->add_option("--vary", robust->vary,
                  "An input of --robustness: POINTER=MIN:MAX (a numeric job-spec field, e.g. "
                  "/colon/wall_thickness_mm=1.5:3, or /study/step_factor, /study/advance_scale) "
                  "or POINTER=V1,V2,... (a list of values); replaces the preset's range of the "
                  "same pointer");
  cmd->callback([&action, preset, mesh, out, json, workers, end_time, patch, betas, scopes, mfile,
                 replicas, step_conv, replicas_opt, strict, robust, robust_on] {
    if (*robust_on && (*step_conv || replicas_opt->count() > 0)) {
      action = [] {
        std::fprintf(stderr,
                     "--robustness: not together with --replicas or --step-convergence (its "
                     "samples vary the time step through /study/step_factor)\n");
        return kExitBadInput;
      };
      return;
    }
    if (!*robust_on) robust->samples = 0;  // not a robustness study
    if (*step_conv && replicas_opt->count() > 0) {
      action = [] {
        std::fprintf(stderr,
                     "--step-convergence: not together with --replicas (it runs every case at "
                     "the step x 1, 0.75 and 0.5)\n");
        return kExitBadInput;
      };
      return;
    }
    if (*step_conv) *replicas = static_cast<int>(jobs::kStepConvergenceFactors.size());
    action = [preset, mesh, out, json, workers, end_time, patch, betas, scopes, mfile, replicas,
              step_conv, strict, robust]() {
      const std::vector<double> factors = jobs::study_step_factors(*replicas, *step_conv);
      const char* step_flag = *step_conv ? "--step-convergence" : "--replicas";
      auto what = [&](int k) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%s %d (step × %g)",
                      *step_conv ? "step-convergence run" : "replica", k,
                      factors[static_cast<size_t>(k)]);
        return std::string(buf);
      };
      const auto wall0 = std::chrono::steady_clock::now();
      std::optional<MaterialSpec> mat;  // --material: a calibration report's material (issue 7)
      if (!mfile->empty()) {
        std::ifstream in(*mfile);
        const auto rep = nlohmann::json::parse(in, nullptr, false);
        if (!rep.is_discarded()) mat = jobs::material_from_report(rep, "calibration:file");
        if (!mat) {
          std::fprintf(stderr, "--material %s: not a calibration report\n", mfile->c_str());
          return kExitBadInput;
        }
        // As the daemon refuses calibration:<id> (and colonsim run the written-out object).
        if (const auto why = jobs::calibration_refusal(rep); !why.empty()) {
          std::fprintf(stderr, "--material %s: cannot be used: %s\n", mfile->c_str(), why.c_str());
          return kExitBadInput;
        }
        if (const auto bad = jobs::check_resolved_material(*mat, "--material " + *mfile);
            !bad.empty()) {
          for (const auto& e : bad) std::fprintf(stderr, "%s\n", e.message.c_str());
          return kExitBadInput;
        }
      }
      nlohmann::json merge = nlohmann::json::object();
      if (!patch->empty()) {
        std::string err;
        auto j = jobs::parse_json_body(*patch, err);
        if (!j || !j->is_object()) {
          std::fprintf(stderr, "--set: %s\n", j ? "must be a JSON object" : err.c_str());
          return kExitBadInput;
        }
        merge = *j;
        // Both would set end_time_s and the patch would win silently: refuse the pair.
        if (!std::isnan(*end_time) && merge.contains("end_time_s")) {
          std::fprintf(stderr,
                       "--set: /end_time_s: given with --end-time as well; give it once (either "
                       "--end-time or end_time_s in --set)\n");
          return kExitBadInput;
        }
        // Table I compares the scopes and angles of the study: a patch that replaced them would
        // label every column wrongly.
        for (const auto& [key, flag] :
             {std::pair<const char*, const char*>{"scope", "--scopes"}, {"beta_deg", "--betas"}})
          if (merge.contains(key)) {
            std::fprintf(stderr, "--set: /%s: not allowed in a study patch; use %s\n", key, flag);
            return kExitBadInput;
          }
      }
      {
        // Every patched job body (each scope and angle: the geometry checks depend on both) and
        // the smallest replica step must be valid: refuse before running anything, with a JSON
        // pointer per error.
        std::set<std::string> seen;
        bool bad = false;
        for (const auto& sc : *scopes)
          for (double b : *betas) {
            nlohmann::json body = {{"scope", scope_body(sc)},
                                   {"beta_deg", b},
                                   {"material", "he2019"},
                                   {"mesh", *mesh}};
            if (!std::isnan(*end_time)) body["end_time_s"] = *end_time;
            body.merge_patch(merge);
            auto parsed = jobs::parse_job_spec(body);
            for (const auto& e : parsed.errors) {
              const bool from_end_time =
                  e.pointer == "/end_time_s" && !merge.contains("end_time_s");
              const std::string line = std::string(from_end_time ? "--end-time" : "--set") + ": " +
                                       e.pointer + ": " + e.message;
              if (seen.insert(line).second) std::fprintf(stderr, "%s\n", line.c_str());
              bad = true;
            }
            if (!parsed.ok()) continue;
            // The smallest step is the last replica's.
            if (auto err = jobs::apply_step_factor(parsed.spec.numerics, factors.back(),
                                                   what(*replicas - 1))) {
              if (seen.insert(*err).second)
                std::fprintf(stderr, "%s: %s\n", step_flag, err->c_str());
              bad = true;
            }
          }
        if (bad) return kExitBadInput;
      }
      // The output directory must be writable before hours of runs, not after.
      if (const auto why = check_output_dir(*out); !why.empty()) {
        std::fprintf(stderr, "--out %s: %s\n", out->c_str(), why.c_str());
        return kExitBadInput;
      }
      // A repeated --betas or --scopes value runs once (a Table I row per angle).
      {
        std::vector<double> u;
        for (double x : *betas)
          if (std::find(u.begin(), u.end(), x) == u.end()) u.push_back(x);
        *betas = u;
      }
      {
        std::vector<std::string> u;
        for (const auto& x : *scopes)
          if (std::find(u.begin(), u.end(), x) == u.end()) u.push_back(x);
        *scopes = u;
        std::set<std::string> labels;
        for (const auto& x : *scopes)
          if (!labels.insert(scope_label(x)).second) {
            std::fprintf(stderr, "--scopes: %s: the name %s is given twice\n", x.c_str(),
                         scope_label(x).c_str());
            return kExitBadInput;
          }
      }
      if (robust->samples > 0) {
        RobustnessCliOptions o = *robust;
        o.mesh = *mesh;
        o.out = *out;
        o.json = *json;
        o.workers = *workers;
        o.end_time_s = *end_time;
        o.patch = merge;
        o.material = mat;
        o.betas = *betas;
        for (const auto& sc : *scopes) {
          nlohmann::json b = scope_body(sc);
          if (b.is_object()) b["name"] = scope_label(sc);
          o.scopes.push_back(b);
        }
        return run_robustness_study(o);
      }
      std::vector<Case> cases;
      for (int k = 0; k < *replicas; ++k)
        for (double b : *betas)
          for (const std::string& s : *scopes) {
            Case c;
            c.scope = scope_label(s);
            c.scope_arg = s;
            c.beta_deg = b;
            c.replica = k;
            cases.push_back(std::move(c));
          }
      // Longest expected run first (as the daemon dispatches a study's jobs).
      std::vector<jobs::RunShape> shapes;
      for (const Case& c : cases) {
        const auto p = jobs::scope_preset(c.scope);
        const nlohmann::json b = scope_body(c.scope_arg);
        shapes.push_back({p ? p->diameter_m : b.value("diameter_mm", 0.0) * 1e-3, c.beta_deg});
      }
      const std::vector<size_t> order = jobs::longest_first_order(shapes);
      std::vector<std::atomic<double>> progress(cases.size());
      for (auto& p : progress) p.store(0.0);
      std::atomic<size_t> next{0};
      std::atomic<bool> outputs_ok{true};
      std::mutex log_mu;
      auto worker = [&]() {
        for (size_t k = next++; k < cases.size(); k = next++) {
          const size_t i = order[k];
          Case& c = cases[i];
          nlohmann::json body = {{"scope", scope_body(c.scope_arg)},
                                 {"beta_deg", c.beta_deg},
                                 {"material", "he2019"},
                                 {"mesh", *mesh}};
          if (!std::isnan(*end_time)) body["end_time_s"] = *end_time;
          body.merge_patch(merge);
          auto parsed = jobs::parse_job_spec(body);
          if (!parsed.ok()) {
            c.result = Error{"invalid_model",
                             parsed.errors.front().pointer + ": " + parsed.errors.front().message};
            continue;
          }
          if (mat) parsed.spec.material = *mat;
          if (auto err = jobs::apply_step_factor(
                  parsed.spec.numerics, factors[static_cast<size_t>(c.replica)], what(c.replica))) {
            c.result = Error{"invalid_model", *err};
            continue;
          }
          c.spec_json = jobs::spec_to_json(parsed.spec);
          SampleObserver obs(&progress[i]);
          c.result = run(parsed.spec, obs);
          c.samples = std::move(obs.samples);
          const auto dir = case_dir(*out, c, *step_conv, factors[static_cast<size_t>(c.replica)]);
          if (!write_run_outputs(dir, c.spec_json, c.result, c.samples)) {
            std::lock_guard<std::mutex> lk(log_mu);
            spdlog::error("study: could not write the outputs of {} beta {} under {}", c.scope,
                          c.beta_deg, dir.string());
            outputs_ok = false;
          }
          std::lock_guard<std::mutex> lk(log_mu);
          if (c.result) {
            spdlog::info("study: {} beta {} replica {} -> final deformation {:.2f} mm ({:.0f} s)",
                         c.scope, c.beta_deg, c.replica, c.result.value().final_deformation_m * 1e3,
                         c.result.value().wall_time_s);
            log_result_warnings(
                jobs::result_warnings(c.result.value()),
                fmt::format("study: {} beta {} replica {}", c.scope, c.beta_deg, c.replica));
          } else
            spdlog::error("study: {} beta {} failed: {}: {}", c.scope, c.beta_deg,
                          c.result.error().code, c.result.error().message);
        }
      };
      std::vector<std::thread> pool;
      pool.reserve(static_cast<std::size_t>(*workers));
      for (int w = 0; w < *workers; ++w) pool.emplace_back(worker);
      const bool bar = stderr_is_tty() && !*json;
      while (bar) {
        double f = 0.0;
        for (auto& p : progress) f += p.load();
        f /= static_cast<double>(cases.size());
        const double el =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
        std::fprintf(stderr, "\rstudy %5.1f%%  elapsed %.0f s  ETA %.0f s   ", 100 * f, el,
                     f > 0 ? el * (1 - f) / f : 0.0);
        std::fflush(stderr);
        if (next.load() >= cases.size() + static_cast<size_t>(*workers)) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
      }
      for (auto& t : pool) t.join();
      if (bar) std::fprintf(stderr, "\n");
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

      // Table I is built by the API's own function, so `--json` prints what GET
      // /studies/{id}/table gives for the same runs, every member included ("study_id" null:
      // there is no stored study; docs/api.md, "Read Table I").
      bool all_ok = true;
      jobs::StudyRecord rec;
      rec.reference = std::find(scopes->begin(), scopes->end(), "SDC") != scopes->end()
                          ? std::string("SDC")
                          : scope_label(scopes->front());
      nlohmann::json scope_entries = nlohmann::json::array();
      for (const auto& sc : *scopes) {
        nlohmann::json b = scope_body(sc);
        if (b.is_object()) b["name"] = scope_label(sc);
        scope_entries.push_back(b);
      }
      rec.request = {{"preset", "he2019-table1"}, {"scopes", scope_entries}, {"betas_deg", *betas}};
      if (*step_conv)
        rec.request["step_convergence"] = true;
      else if (*replicas > 1)
        rec.request["replicas"] = *replicas;
      std::vector<jobs::StudyJob> study_jobs;
      nlohmann::json runs = nlohmann::json::array();
      int warned_cells = 0;  // runs whose result warned
      for (const auto& c : cases) {
        jobs::StudyJob j;
        j.scope = c.scope;
        j.beta_deg = c.beta_deg;
        j.replica = c.replica;
        j.fraction = 1.0;
        nlohmann::json r = {{"scope", c.scope},
                            {"beta_deg", c.beta_deg},
                            {"replica", c.replica},
                            {"step_factor", factors[static_cast<size_t>(c.replica)]}};
        if (c.result) {
          const RunSummary& v = c.result.value();
          j.state = jobs::JobState::succeeded;
          j.final_deformation_mm = v.final_deformation_m * 1e3;
          j.max_deformation_mm = v.max_deformation_m * 1e3;
          j.final_range_mm = v.final_deformation_range_m * 1e3;
          j.drive_stop_mm = v.drive_stop_deformation_m * 1e3;
          r["result"] = jobs::summary_to_json(v);
          for (const auto& w : r["result"]["warnings"]) j.warnings.push_back(w["code"]);
          if (!j.warnings.empty()) ++warned_cells;
        } else {
          j.state = jobs::JobState::failed;
          all_ok = false;
          r["error"] = {{"code", c.result.error().code}, {"message", c.result.error().message}};
        }
        study_jobs.push_back(j);
        runs.push_back(r);
      }
      nlohmann::json table = jobs::study_table(rec, study_jobs);
      table["study_id"] = nullptr;
      const nlohmann::json& rows = table["rows"];
      nlohmann::json full = table;
      full["mesh"] = *mesh;
      full["set"] = merge;
      full["runs"] = runs;
      full["wall_time_s"] = wall;
      {
        // Written whole or not at all: a sweep that resumes (bench/sensitivity) trusts a
        // table.json. A failure still prints the table below.
        std::error_code ec;
        std::filesystem::create_directories(*out, ec);
        // table.csv: the same Table I as GET /studies/{id}/table?format=csv.
        const std::pair<const char*, std::string> files[] = {
            {"table.csv", jobs::study_table_to_csv(table)}, {"table.json", full.dump(2) + "\n"}};
        for (const auto& [name, text] : files) {
          ec.clear();
          const auto path = std::filesystem::path(*out) / name;
          const auto tmp = std::filesystem::path(path).concat(".tmp");
          const bool written = static_cast<bool>(std::ofstream(tmp) << text);
          if (written) std::filesystem::rename(tmp, path, ec);
          if (!written || ec) {
            spdlog::error("study: could not write {}{}{}", path.string(), ec ? ": " : "",
                          ec ? ec.message() : "");
            outputs_ok = false;
          }
        }
      }
      if (*json) {
        std::cout << table.dump(2) << "\n";
      } else {
        // The study's own scopes are the columns (presets and custom calibres under their
        // names, in the --scopes order), each non-reference scope's difference after them and
        // the paper's value only for a scope the paper gives one for. A missing cell (a run
        // without a result, a β the paper does not have) prints as "—"; a cell whose run warned
        // (or whose reference run warned, for a difference) carries a "*".
        std::vector<std::string> cols, difs, papers;
        for (const auto& sc : *scopes) cols.push_back(scope_label(sc));
        for (const auto& c : cols)
          if (c != rec.reference) difs.push_back(c);
        auto at = [](const nlohmann::json& o, const std::string& k) {
          return o.is_object() && o.contains(k) ? o.at(k) : nlohmann::json();
        };
        for (const auto& d : difs)
          if (std::any_of(rows.begin(), rows.end(), [&](const nlohmann::json& r) {
                return at(at(r, "paper_difference_mm"), d).is_number();
              }))
            papers.push_back(d);
        // Column widths: at least 9 (11 for the paper's), wider for a long scope name.
        auto width = [](const std::string& head, int least) {
          return std::max(least, static_cast<int>(head.size()));
        };
        auto dif_head = [&](const std::string& c) { return c + "-" + rec.reference; };
        auto paper_head = [](const std::string& c) { return "paper " + c; };
        auto warned = [&](const nlohmann::json& r, const std::string& sc) {
          const nlohmann::json w = at(r, "warnings");
          return w.is_object() && w.contains(sc) && !w.at(sc).empty();
        };
        auto print_head = [&](bool dif, bool paper) {
          char b[64];
          std::snprintf(b, sizeof b, "%-6s |", "beta");
          std::string line = b;
          auto add = [&line](const std::string& head, int w) {
            line += " " +
                    std::string(static_cast<size_t>(std::max(0, w - static_cast<int>(head.size()))),
                                ' ') +
                    head;
          };
          for (const auto& c : cols) add(c, width(c, 9));
          if (dif && !difs.empty()) {
            line += " |";
            for (const auto& c : difs) add(dif_head(c), width(dif_head(c), 9));
          }
          if (paper && !papers.empty()) {
            line += " |";
            for (const auto& c : papers) add(paper_head(c), width(paper_head(c), 11));
          }
          std::printf("%s\n", line.c_str());
        };
        auto print_rows = [&](const char* abs, const char* dif, bool paper) {
          for (const auto& r : rows) {
            char b[32];
            std::snprintf(b, sizeof b, "%4.0f°  |", r["beta_deg"].get<double>());
            std::string line = b;
            for (const auto& sc : cols)
              line += " " + table_cell(at(at(r, abs), sc), false, warned(r, sc), width(sc, 9));
            if (dif != nullptr && !difs.empty()) {
              line += " |";
              for (const auto& sc : difs)
                line += " " + table_cell(at(at(r, dif), sc), true,
                                         warned(r, sc) || warned(r, rec.reference),
                                         width(dif_head(sc), 9));
            }
            if (paper && !papers.empty()) {
              line += " |";
              for (const auto& sc : papers) {
                const nlohmann::json p = at(at(r, "paper_difference_mm"), sc);
                const int w = width(paper_head(sc), 11);
                char pb[48];
                if (p.is_number())
                  std::snprintf(pb, sizeof pb, " %+*.1f", w, p.get<double>());
                else
                  std::snprintf(pb, sizeof pb, " %s", table_cell(p, true, false, w).c_str());
                line += pb;
              }
            }
            std::printf("%s\n", line.c_str());
          }
        };
        std::printf("Table I: final transverse-colon deformation, SC minus %s (mm); mesh %s\n",
                    rec.reference.c_str(), mesh->c_str());
        print_head(true, true);
        print_rows("final_deformation_mm", "difference_mm", true);
        std::printf("Run maximum of the same deformation, SC minus %s (mm)\n",
                    rec.reference.c_str());
        print_head(true, false);
        print_rows("max_deformation_mm", "max_difference_mm", false);
        std::printf("At the drive stop (end of the insertion), SC minus %s (mm)\n",
                    rec.reference.c_str());
        print_head(true, false);
        print_rows("drive_stop_deformation_mm", "drive_stop_difference_mm", false);
        std::printf("Range of the final value over the last %.1f s of each run (mm; 0 = settled)\n",
                    kFinalWindowS);
        print_head(false, false);
        print_rows("final_range_mm", nullptr, false);
        if (warned_cells > 0) {
          std::printf("* %d of %zu runs warned (logged on stderr; table.json \"warnings\"):\n",
                      warned_cells, cases.size());
          for (const auto& r : rows) {
            const nlohmann::json w = at(r, "warnings");
            for (const auto& [sc, codes] : w.items()) {
              std::string list;
              for (const auto& c : codes) list += (list.empty() ? "" : ", ") + c.get<std::string>();
              std::printf("  %s at %g°: %s\n", sc.c_str(), r["beta_deg"].get<double>(),
                          list.c_str());
            }
          }
        }
        if (*replicas > 1) {
          std::printf(
              "Table I over %d replicas (time step x %s): mean [min, max] of SC minus "
              "%s (mm)\n",
              *replicas, *step_conv ? "1, 0.75, 0.5" : "1, 0.95, ...", rec.reference.c_str());
          // One column per non-reference scope and observable: mean [min, max].
          std::string head = "beta   ";
          for (const char* obs : {"final", "max", "drive stop"}) {
            head += "|";
            for (const auto& c : difs) {
              const std::string h = std::string(obs) + " " + dif_head(c);
              head += " " + h +
                      std::string(static_cast<size_t>(std::max(0, 26 - static_cast<int>(h.size()))),
                                  ' ') +
                      " ";
            }
          }
          while (!head.empty() && head.back() == ' ') head.pop_back();
          std::printf("%s\n", head.c_str());
          auto cell = [&at](const nlohmann::json& st) {
            return table_cell(at(st, "mean"), true, false, 7) + " [" +
                   table_cell(at(st, "min"), true, false, 7) + ", " +
                   table_cell(at(st, "max"), true, false, 7) + "]";
          };
          for (const auto& r : rows) {
            const nlohmann::json rr = at(r, "replicas");
            char b[32];
            std::snprintf(b, sizeof b, "%4.0f°  ", r["beta_deg"].get<double>());
            std::string line = b;
            for (const char* group :
                 {"difference_mm", "max_difference_mm", "drive_stop_difference_mm"}) {
              line += "|";
              for (const auto& c : difs) {
                const nlohmann::json st = at(at(rr, group), c);
                line += " " + cell(st.is_object() ? st : nlohmann::json::object()) + " ";
              }
            }
            while (!line.empty() && line.back() == ' ') line.pop_back();
            std::printf("%s\n", line.c_str());
          }
        }
        if (table.contains("step_convergence")) print_step_convergence(table, rec.reference);
        print_trend(table["trend"]);
        if (warned_cells > 0)
          std::printf("  (the criteria read the cells as they are, * cells included)\n");
        std::printf("wall time %.0f s\n", wall);
      }
      if (!all_ok || !outputs_ok) return kExitFailure;
      if (warned_cells > 0)
        spdlog::warn("study: {} of {} runs warned{}", warned_cells, cases.size(),
                     *strict ? "; --strict: exit 3" : "");
      return warned_cells > 0 && *strict ? kExitWarnings : kExitOk;
    };
  });
}

}  // namespace colonsim::cli
