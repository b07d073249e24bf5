// `colonsim calibrate --request REQ.json [--json]` and
// `colonsim calibrate --predict REPORT.json --protocol P.json [--json]`
// (docs/api.md "Calibrations", docs/calibration.md §6). Exit 0 ok, 2 bad input, 1 calibration
// failed.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "cli.hpp"
#include "colonsim/jobs/calibration_io.hpp"

namespace colonsim::cli {

namespace {

/// Reads a JSON file; on failure prints a one-line reason and returns nullopt.
std::optional<nlohmann::json> read_json_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    std::fprintf(stderr, "error: cannot read %s\n", path.c_str());
    return std::nullopt;
  }
  std::stringstream ss;
  ss << in.rdbuf();
  try {
    return nlohmann::json::parse(ss.str());
  } catch (const nlohmann::json::parse_error& e) {
    std::fprintf(stderr, "error: %s is not valid JSON: %s\n", path.c_str(), e.what());
    return std::nullopt;
  }
}

void print_errors(const std::vector<jobs::FieldError>& errors) {
  std::string line;
  for (const auto& e : errors) line += (line.empty() ? "" : "; ") + e.pointer + ": " + e.message;
  std::fprintf(stderr, "error: invalid input: %s\n", line.c_str());
}

/// The report in a few lines, for a person at a terminal (stderr; stdout carries the JSON).
void print_summary(const nlohmann::json& r) {
  const auto& b = r["base"];
  std::fprintf(stderr, "base mooney-rivlin-3: RMSE %.6g Pa, NRMSE %.4g, R2 %.5f, AIC %.1f\n",
               b["rmse_pa"].get<double>(), b["nrmse"].is_number() ? b["nrmse"].get<double>() : 0.0,
               b["r2"].is_number() ? b["r2"].get<double>() : 0.0, b["aic"].get<double>());
  for (auto it = b["params"].begin(); it != b["params"].end(); ++it) {
    const auto& sd = b["std_error"][it.key()];
    std::fprintf(stderr, "  %-18s %.6g +- %s\n", it.key().c_str(), it.value().get<double>(),
                 sd.is_number() ? std::to_string(sd.get<double>()).c_str() : "n/a");
  }
  for (const auto& c : r["candidates"]) {
    std::fprintf(stderr, "candidate %-18s RMSE %.6g Pa, dAIC %.1f, held-out %s: %s\n",
                 c["effect"].get<std::string>().c_str(), c["rmse_pa"].get<double>(),
                 c["delta_aic"].get<double>(),
                 c["held_out_rmse_pa"].is_number()
                     ? std::to_string(c["held_out_rmse_pa"].get<double>()).c_str()
                     : "n/a",
                 c["accepted"].get<bool>() ? "accepted" : "rejected");
  }
  for (const auto& w : r["warnings"]) {
    std::fprintf(stderr, "warning: %s\n", w.get<std::string>().c_str());
  }
  std::fprintf(stderr, "selected %s: error %.6g -> %.6g Pa (x%.3g)\n",
               r["selected_effect"].get<std::string>().c_str(), r["error_before_pa"].get<double>(),
               r["error_after_pa"].get<double>(), r["improvement_factor"].get<double>());
  if (!r.contains("bootstrap")) return;
  // The bootstrapped fit's 95 % intervals: the Jacobian ones and the bootstrap ones.
  const auto& bs = r["bootstrap"];
  const nlohmann::json* fit = &b;
  for (const auto& c : r["candidates"]) {
    if (c["effect"] == bs["fit"]) fit = &c;
  }
  std::fprintf(stderr,
               "bootstrap (%s, rho %.3g, %d of %d refits, seed %u): 95 %% intervals, Jacobian | "
               "bootstrap\n",
               bs["method"].get<std::string>().c_str(), bs["ar1_coefficient"].get<double>(),
               bs["refits"].get<int>(), bs["resamples"].get<int>(), bs["seed"].get<unsigned>());
  if (!fit->contains("bootstrap_ci95")) return;
  for (auto it = (*fit)["params"].begin(); it != (*fit)["params"].end(); ++it) {
    const auto& ci = (*fit)["ci95"][it.key()];
    const auto& bc = (*fit)["bootstrap_ci95"][it.key()];
    auto num = [](const nlohmann::json& v) { return v.is_number() ? v.get<double>() : NAN; };
    std::fprintf(stderr, "  %-18s %.6g  [%.6g, %.6g] | [%.6g, %.6g]\n", it.key().c_str(),
                 it.value().get<double>(), num(ci[0]), num(ci[1]), num(bc[0]), num(bc[1]));
  }
}

/// The prediction and its 95 % band, one line per point (stderr), for a person at a terminal.
void print_prediction(const nlohmann::json& protocol, const nlohmann::json& body) {
  if (!body.contains("band95_lower_pa")) {
    std::fprintf(stderr, "no prediction band (the report has no bootstrap)\n");
    return;
  }
  std::fprintf(stderr, "%12s %14s %14s %14s   (95 %% band of a new measurement, %d refits)\n",
               "stretch", "stress_pa", "lower_pa", "upper_pa", body["band_replicates"].get<int>());
  const auto& p = body["nominal_stress_pa"];
  for (size_t i = 0; i < p.size(); ++i) {
    std::fprintf(stderr, "%12.6g %14.6g %14.6g %14.6g\n", protocol["stretch"][i].get<double>(),
                 p[i].get<double>(), body["band95_lower_pa"][i].get<double>(),
                 body["band95_upper_pa"][i].get<double>());
  }
}

}  // namespace

void add_calibrate(CLI::App& app, Action& action) {
  auto* cmd =
      app.add_subcommand("calibrate", "Calibrate the tissue model, or predict from a report");
  auto request = std::make_shared<std::string>();
  auto report = std::make_shared<std::string>();
  auto protocol = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  auto base_model = std::make_shared<std::string>();
  auto* req_opt = cmd->add_option("--request", *request, "Calibration request JSON file");
  auto* pred_opt = cmd->add_option("--predict", *report, "A calibration report JSON file");
  auto* prot_opt =
      cmd->add_option("--protocol", *protocol, "Protocol {mode, t_s, stretch} JSON file");
  cmd->add_option("--base-model", *base_model,
                  "Base model (mooney-rivlin-3, yeoh-3, ogden-1..3, gent, hgo); overrides the "
                  "request's base_model");
  cmd->add_flag("--json", *json,
                "JSON on stdout only (it is printed either way); no summary on stderr");
  req_opt->excludes(pred_opt);
  pred_opt->needs(prot_opt);
  prot_opt->needs(pred_opt);
  cmd->callback([&action, request, report, protocol, json, base_model] {
    action = [request, report, protocol, json, base_model]() -> int {
      if (!report->empty()) {
        auto rep = read_json_file(*report);
        auto prot = read_json_file(*protocol);
        if (!rep || !prot) return kExitBadInput;
        auto p = jobs::predict(*rep, *prot);
        if (!p.ok()) {
          print_errors(p.errors);
          return kExitBadInput;
        }
        if (!*json && p.body.contains("warnings")) {
          for (const auto& w : p.body["warnings"]) {
            std::fprintf(stderr, "warning: %s\n", w.get<std::string>().c_str());
          }
        }
        if (!*json) print_prediction(*prot, p.body);
        std::cout << p.body.dump() << "\n";
        return kExitOk;
      }
      if (request->empty()) {
        std::fprintf(stderr, "error: give --request REQ.json or --predict REPORT --protocol P\n");
        return kExitBadInput;
      }
      auto body = read_json_file(*request);
      if (!body) return kExitBadInput;
      if (!base_model->empty() && body->is_object()) (*body)["base_model"] = *base_model;
      auto parsed = jobs::parse_calibration_request(*body);
      if (!parsed.ok()) {
        print_errors(parsed.errors);
        return kExitBadInput;
      }
      const bool tty = stderr_is_tty();
      auto progress = [tty](double f, const std::string& stage) {
        if (tty) {
          std::fprintf(stderr, "\rcalibrate: %3.0f %% %-40s", 100 * f, stage.c_str());
          if (f >= 1.0) std::fprintf(stderr, "\n");
        } else {
          spdlog::info("calibrate: {:.0f} % {}", 100 * f, stage);
        }
      };
      auto r = jobs::run_calibration(parsed.request, progress);
      if (!r) {
        std::fprintf(stderr, "error: calibration failed (%s): %s\n", r.error().code.c_str(),
                     r.error().message.c_str());
        return r.error().code == "invalid_model" ? kExitBadInput : kExitFailure;
      }
      // docs/calibration.md §6: the report is printed as JSON; --json leaves stderr to the logs
      // alone.
      if (!*json) print_summary(r.value());
      std::cout << r.value().dump(2) << "\n";
      return kExitOk;
    };
  });
}

}  // namespace colonsim::cli
