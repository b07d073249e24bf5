// `colonsim compare DIR DIR... [--ref DIR] [--json]`: the results of `colonsim run` (or study)
// run directories side by side, each number with its difference from the reference run, and the
// spec fields in which the runs differ. Reads DIR/result.json and DIR/spec.json only.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"

namespace colonsim::cli {

namespace {

using nlohmann::json;

/// Result fields of the table: [field of result.json, label, printf precision].
struct Row {
  const char* field;
  const char* label;
  int digits;
};
constexpr Row kRows[] = {
    {"final_deformation_mm", "final transverse deformation (mm)", 2},
    {"final_deformation_range_mm", "range over the last 0.1 s (mm)", 2},
    {"max_deformation_mm", "max transverse deformation (mm)", 2},
    {"drive_stop_deformation_mm", "deformation at the drive stop (mm)", 2},
    {"final_lateral_deformation_mm", "final lateral deformation (mm)", 2},
    {"final_tip_region", "tip region at the end", 0},
    {"final_tip_arc_length_mm", "tip at the end, centre-line s (mm)", 1},
    {"peak_insertion_force_n", "peak insertion force (N)", 3},
    {"peak_contact_force_n", "peak contact force (N)", 3},
    {"peak_wall_stretch", "peak wall stretch (1)", 3},
    {"fraction_time_ratio_below_10pct", "time with KE/IE < 10 % (1)", 3},
    {"energy_balance_error", "energy balance error (1)", 4},
    {"max_penetration_mm", "max penetration (mm)", 3},
    {"wall_time_s", "wall time (s)", 1},
};

struct RunDir {  // NOLINT(bugprone-exception-escape): nlohmann::json's special members
  std::string dir;
  json spec;    ///< spec.json, or null when the directory has none
  json result;  ///< result.json: a summary, or {"error": {code, message}} for a failed run
};

/// Reads DIR's files; "" on success, else why DIR cannot be compared.
std::string read_run_dir(const std::string& dir, RunDir& out) {
  namespace fs = std::filesystem;
  out.dir = dir;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return dir + ": not a directory";
  const fs::path result = fs::path(dir) / "result.json";
  if (!fs::exists(result, ec)) {
    if (fs::exists(fs::path(dir) / "table.json", ec))
      return dir + ": a study directory (table.json); compare its run directories, e.g. " +
             (fs::path(dir) / "UTC_beta30").string();
    return dir + ": no result.json (not a colonsim run --out directory)";
  }
  std::ifstream in(result);
  out.result = json::parse(in, nullptr, false);
  if (out.result.is_discarded() || !out.result.is_object())
    return result.string() + ": not a JSON object";
  std::ifstream sp(fs::path(dir) / "spec.json");
  out.spec = sp ? json::parse(sp, nullptr, false) : json();
  if (out.spec.is_discarded()) out.spec = json();
  return "";
}

/// Every JSON pointer of a leaf value in j (objects and arrays flattened), with the value.
void leaves(const json& j, const std::string& at, std::vector<std::pair<std::string, json>>& out) {
  if (j.is_object() && !j.empty()) {
    for (const auto& [k, v] : j.items()) {
      std::string p = at;
      p += '/';
      p += k;
      leaves(v, p, out);
    }
  } else if (j.is_array() && !j.empty()) {
    for (std::size_t i = 0; i < j.size(); ++i) {
      std::string p = at;
      p += '/';
      p += std::to_string(i);
      leaves(j[i], p, out);
    }
  } else {
    out.emplace_back(at, j);
  }
}

/// [{pointer, values: [one per run, null where absent]}] for the spec leaves that differ.
json spec_differences(const std::vector<RunDir>& runs) {
  std::vector<std::string> order;
  std::set<std::string> seen;
  std::vector<std::vector<std::pair<std::string, json>>> flat(runs.size());
  for (std::size_t i = 0; i < runs.size(); ++i) {
    leaves(runs[i].spec, "", flat[i]);
    for (const auto& [p, v] : flat[i])
      if (seen.insert(p).second) order.push_back(p);
  }
  json out = json::array();
  for (const auto& p : order) {
    json values = json::array();
    for (const auto& f : flat) {
      json v;  // null when this run's spec lacks the pointer
      for (const auto& [q, x] : f)
        if (q == p) v = x;
      values.push_back(v);
    }
    bool differ = false;
    for (const auto& v : values) differ = differ || v != values[0];
    if (differ) out.push_back({{"pointer", p}, {"values", values}});
  }
  return out;
}

std::string cell(const json& v, int digits) {
  if (v.is_number()) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", digits, v.get<double>());
    return buf;
  }
  if (v.is_string()) return v.get<std::string>();
  return v.is_null() ? "-" : v.dump();
}

std::string warnings_text(const json& r) {
  if (r.contains("error")) return "run failed";
  if (!r.contains("warnings") || !r["warnings"].is_array()) return "not computed";
  std::string s;
  for (const auto& w : r["warnings"]) s += (s.empty() ? "" : ",") + w.value("code", std::string());
  return s.empty() ? "none" : s;
}

void print_table(const std::vector<RunDir>& runs, std::size_t ref, const json& diffs) {
  constexpr int kLabel = 36;
  constexpr int kCol = 22;
  std::printf("%-*s", kLabel, "run");
  for (std::size_t i = 0; i < runs.size(); ++i)
    std::printf(
        " %*s", kCol,
        (std::filesystem::path(runs[i].dir).filename().string() + (i == ref ? "*" : "")).c_str());
  std::printf("\n");
  for (const auto& row : kRows) {
    std::printf("%-*s", kLabel, row.label);
    const json& rv = runs[ref].result.value(row.field, json());
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const json& v = runs[i].result.value(row.field, json());
      std::string s = cell(v, row.digits);
      if (i != ref && v.is_number() && rv.is_number()) {
        char buf[64];
        std::snprintf(buf, sizeof buf, " (%+.*f)", row.digits, v.get<double>() - rv.get<double>());
        s += buf;
      }
      std::printf(" %*s", kCol, s.c_str());
    }
    std::printf("\n");
  }
  std::printf("%-*s", kLabel, "warnings");
  for (const auto& r : runs) std::printf(" %*s", kCol, warnings_text(r.result).c_str());
  std::printf("\n* reference; (+x) = the value minus the reference's\n");
  if (diffs.empty()) {
    std::printf("the specs do not differ%s\n",
                runs[0].spec.is_null() ? " (or a run directory has no spec.json)" : "");
    return;
  }
  std::printf("spec fields that differ:\n");
  for (const auto& d : diffs) {
    std::printf("  %-*s", kLabel - 2, d["pointer"].get<std::string>().c_str());
    for (const auto& v : d["values"]) std::printf(" %*s", kCol, cell(v, 6).c_str());
    std::printf("\n");
  }
}

}  // namespace

void add_compare(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand(
      "compare", "Compare the results of run directories (colonsim run --out, or a study's runs)");
  auto dirs = std::make_shared<std::vector<std::string>>();
  auto ref = std::make_shared<std::string>();
  auto as_json = std::make_shared<bool>(false);
  cmd->add_option("dirs", *dirs, "Run directories (2 or more), each with result.json")->required();
  cmd->add_option("--ref", *ref, "The reference run directory (default: the first)");
  cmd->add_flag("--json", *as_json, "JSON on stdout");
  cmd->callback([&action, dirs, ref, as_json] {
    action = [dirs, ref, as_json]() {
      if (dirs->size() < 2) {
        std::cerr << "compare needs at least two run directories\n";
        return kExitBadInput;
      }
      std::vector<RunDir> runs(dirs->size());
      for (std::size_t i = 0; i < dirs->size(); ++i) {
        if (const auto why = read_run_dir((*dirs)[i], runs[i]); !why.empty()) {
          std::cerr << why << "\n";
          return kExitBadInput;
        }
      }
      std::size_t r = 0;
      if (!ref->empty()) {
        r = dirs->size();
        for (std::size_t i = 0; i < dirs->size(); ++i) {
          std::error_code ec;
          if (std::filesystem::equivalent((*dirs)[i], *ref, ec)) r = i;
        }
        if (r == dirs->size()) {
          std::cerr << "--ref " << *ref << " is not one of the compared directories\n";
          return kExitBadInput;
        }
      }
      const json diffs = spec_differences(runs);
      if (!*as_json) {
        print_table(runs, r, diffs);
        return kExitOk;
      }
      json out = {{"reference", runs[r].dir}, {"spec_differences", diffs}};
      json list = json::array();
      for (std::size_t i = 0; i < runs.size(); ++i) {
        json d = json::object();  // field -> value minus the reference's, in the field's unit
        if (i != r)
          for (const auto& [k, v] : runs[i].result.items())
            if (v.is_number() && runs[r].result.contains(k) && runs[r].result[k].is_number())
              d[k] = v.get<double>() - runs[r].result[k].get<double>();
        list.push_back({{"dir", runs[i].dir},
                        {"spec", runs[i].spec},
                        {"result", runs[i].result},
                        {"difference", i == r ? json() : d}});
      }
      out["runs"] = list;
      std::cout << out.dump(2) << "\n";
      return kExitOk;
    };
  });
}

}  // namespace colonsim::cli
