// `colonsim compare DIR DIR... [--ref DIR] [--json]`: the results of `colonsim run` (or study)
// run directories side by side, each number with its difference from the reference run, and the
// spec fields in which the runs differ. Reads DIR/result.json and DIR/spec.json only.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli.hpp"
#include "colonsim/jobs/spec.hpp"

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
  std::string name;  ///< column header: the shortest path suffix that no other run shares
  json spec;         ///< spec.json, or null when the directory has none
  /// the spec compared: resolved (presets written out) when it parses, plus its "/scope" name
  json compared_spec;
  json result;  ///< result.json: a summary, or {"error": {code, message}} for a failed run
};

/// spec.json as compared: jobs::resolved_spec_to_json, so that a preset scope's diameter meets a
/// custom scope's, with "/scope/preset" the preset's name (or "custom"); as read when it does not
/// parse (a calibration:N material, say).
json comparable_spec(const json& spec) {
  if (spec.is_null()) return spec;
  const auto parsed = jobs::parse_job_spec(spec);
  if (!parsed.ok()) return spec;
  json j = jobs::resolved_spec_to_json(parsed.spec);
  j["scope"]["preset"] =
      spec.contains("scope") && spec["scope"].is_string() ? spec["scope"] : "custom";
  return j;
}

/// Run directories under a study directory (those with a result.json), at most 3, for a hint.
std::string study_runs_hint(const std::filesystem::path& dir) {
  std::vector<std::string> found;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
    if (e.is_directory(ec) && std::filesystem::exists(e.path() / "result.json", ec))
      found.push_back(e.path().string());
  }
  std::sort(found.begin(), found.end());
  std::string s;
  for (std::size_t i = 0; i < found.size() && i < 3; ++i) s += (i ? " " : "") + found[i];
  return s.empty() ? "it has no run directories" : "e.g. " + s;
}

/// Column headers: the last path component of each directory, or as many as make them unique.
void name_columns(std::vector<RunDir>& runs) {
  namespace fs = std::filesystem;
  std::vector<std::vector<std::string>> parts(runs.size());
  for (std::size_t i = 0; i < runs.size(); ++i) {
    for (const auto& c : fs::path(runs[i].dir).lexically_normal())
      if (!c.empty() && c != ".") parts[i].push_back(c.string());
    if (parts[i].empty()) parts[i].push_back(runs[i].dir);
  }
  for (std::size_t depth = 1;; ++depth) {
    std::set<std::string> seen;
    bool unique = true;
    std::size_t longest = 0;
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const auto& p = parts[i];
      longest = std::max(longest, p.size());
      std::string n;
      for (std::size_t k = p.size() - std::min(depth, p.size()); k < p.size(); ++k)
        n += (n.empty() ? "" : "/") + p[k];
      runs[i].name = n;
      unique = seen.insert(n).second && unique;
    }
    if (unique || depth >= longest) return;
  }
}

/// Reads DIR's files; "" on success, else why DIR cannot be compared.
std::string read_run_dir(const std::string& dir, RunDir& out) {
  namespace fs = std::filesystem;
  out.dir = dir;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return dir + ": not a directory";
  const fs::path result = fs::path(dir) / "result.json";
  if (!fs::exists(result, ec)) {
    if (fs::exists(fs::path(dir) / "table.json", ec))
      return dir + ": a study directory (table.json); compare its run directories, " +
             study_runs_hint(dir);
    return dir + ": no result.json (not a colonsim run --out directory)";
  }
  std::ifstream in(result);
  out.result = json::parse(in, nullptr, false);
  if (out.result.is_discarded() || !out.result.is_object())
    return result.string() + ": not a JSON object";
  std::ifstream sp(fs::path(dir) / "spec.json");
  out.spec = sp ? json::parse(sp, nullptr, false) : json();
  if (out.spec.is_discarded()) out.spec = json();
  out.compared_spec = comparable_spec(out.spec);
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

/// [{pointer, values: [one per run, null where absent]}] for the spec leaves that differ, over
/// the runs that have a spec.json.
json spec_differences(const std::vector<RunDir>& runs) {
  std::vector<std::string> order;
  std::set<std::string> seen;
  std::vector<std::vector<std::pair<std::string, json>>> flat(runs.size());
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (runs[i].spec.is_null()) continue;
    leaves(runs[i].compared_spec, "", flat[i]);
    for (const auto& [p, v] : flat[i])
      if (seen.insert(p).second) order.push_back(p);
  }
  json out = json::array();
  for (const auto& p : order) {
    json values = json::array();
    for (const auto& f : flat) {
      json v;  // null when this run's spec lacks the pointer, or the run has no spec.json
      for (const auto& [q, x] : f)
        if (q == p) v = x;
      values.push_back(v);
    }
    bool differ = false;
    std::size_t first = runs.size();  // the first run with a spec.json
    for (std::size_t i = 0; i < runs.size(); ++i) {
      if (runs[i].spec.is_null()) continue;
      if (first == runs.size()) first = i;
      differ = differ || values[i] != values[first];
    }
    if (differ) out.push_back({{"pointer", p}, {"values", values}});
  }
  return out;
}

/// A number with `digits` decimals, or an exponent when it is tiny or huge (as the dashboard's
/// fmt); `sign` adds + to a positive value.
std::string number(double v, int digits, bool sign = false) {
  char buf[64];
  const double a = std::abs(v);
  if (v != 0.0 && (a < 1e-3 || a >= 1e6))
    std::snprintf(buf, sizeof buf, sign ? "%+.*e" : "%.*e", std::max(digits, 1), v);
  else
    std::snprintf(buf, sizeof buf, sign ? "%+.*f" : "%.*f", digits, v);
  return buf;
}

std::string cell(const json& v, int digits) {
  if (v.is_number()) return number(v.get<double>(), digits);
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
    std::printf(" %*s", kCol, (runs[i].name + (i == ref ? "*" : "")).c_str());
  std::printf("\n");
  for (const auto& row : kRows) {
    std::printf("%-*s", kLabel, row.label);
    const json& rv = runs[ref].result.value(row.field, json());
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const json& v = runs[i].result.value(row.field, json());
      std::string s = cell(v, row.digits);
      if (i != ref && v.is_number() && rv.is_number()) {
        s += " (" + number(v.get<double>() - rv.get<double>(), row.digits, true) + ")";
      }
      std::printf(" %*s", kCol, s.c_str());
    }
    std::printf("\n");
  }
  std::printf("%-*s", kLabel, "warnings");
  for (const auto& r : runs) std::printf(" %*s", kCol, warnings_text(r.result).c_str());
  std::printf("\n* reference; (+x) = the value minus the reference's\n");
  for (const auto& r : runs)
    if (r.result.contains("error"))
      std::printf("%s failed: %s: %s\n", r.name.c_str(),
                  r.result["error"].value("code", std::string()).c_str(),
                  r.result["error"].value("message", std::string()).c_str());
  for (const auto& r : runs)
    if (r.spec.is_null())
      std::printf("%s has no spec.json: its spec is not compared\n", r.name.c_str());
  std::size_t with_spec = 0;
  for (const auto& r : runs) with_spec += r.spec.is_null() ? 0 : 1;
  if (diffs.empty()) {
    std::printf(with_spec < 2 ? "fewer than two runs have a spec.json\n"
                              : "the specs do not differ\n");
    return;
  }
  std::printf("spec fields that differ (presets written out):\n");
  for (const auto& d : diffs) {
    std::printf("  %-*s", kLabel - 2, d["pointer"].get<std::string>().c_str());
    for (const auto& v : d["values"]) {
      char buf[64];
      if (v.is_number()) std::snprintf(buf, sizeof buf, "%.6g", v.get<double>());
      std::printf(" %*s", kCol, v.is_number() ? buf : cell(v, 0).c_str());
    }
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
      if (runs[r].result.contains("error")) {
        std::cerr << runs[r].dir << ": the reference run failed ("
                  << runs[r].result["error"].value("code", std::string())
                  << "), so there is nothing to take differences from; choose another with --ref\n";
        return kExitBadInput;
      }
      name_columns(runs);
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
                        {"name", runs[i].name},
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
