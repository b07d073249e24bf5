#include "colonsim/jobs/run_files.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace colonsim::jobs {

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::string num(const json& v) {
  if (v.is_number()) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.17g", v.get<double>());
    return buf;
  }
  return "nan";
}

bool write_csv(const fs::path& file, const json& cols, const std::vector<std::string>& order) {
  std::ofstream out(file);
  out << columns_to_csv(cols, order);
  return static_cast<bool>(out);
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::stringstream ss(line);
  while (std::getline(ss, cell, ',')) {
    while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
    while (!cell.empty() && cell.front() == ' ') cell.erase(cell.begin());
    out.push_back(cell);
  }
  return out;
}

}  // namespace

std::string columns_to_csv(const json& cols, const std::vector<std::string>& order) {
  std::vector<std::string> names;
  for (const auto& n : order)
    if (cols.contains(n) && cols.at(n).is_array()) names.push_back(n);
  for (const auto& [n, v] : cols.items())
    if (v.is_array() && std::find(names.begin(), names.end(), n) == names.end()) names.push_back(n);
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i) out += ',';
    out += names[i];
  }
  out += "\n";
  std::size_t n = 0;
  for (const auto& c : names) n = std::max(n, cols.at(c).size());
  for (std::size_t r = 0; r < n; ++r) {
    for (std::size_t i = 0; i < names.size(); ++i) {
      const json& c = cols.at(names[i]);
      if (i) out += ',';
      out += num(r < c.size() ? c[r] : json(nullptr));
    }
    out += "\n";
  }
  return out;
}

std::string write_run_outputs(const fs::path& dir, const Result<RunSummary>& outcome,
                              const std::vector<Sample>& samples, const std::string& result_label) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return "cannot create " + dir.string() + ": " + ec.message();
  const json cols = samples_to_columns(samples);
  // Every column of the API's series, in the order of its CSV (energies_columns()).
  if (!write_csv(dir / "energies.csv", cols["energies"], energies_columns()))
    return "cannot write energies.csv";
  if (!write_csv(dir / "deformation.csv", cols["deformation"], deformation_columns()))
    return "cannot write deformation.csv";
  json result =
      outcome.ok()
          ? summary_to_json(outcome.value())
          : json{{"error", {{"code", outcome.error().code}, {"message", outcome.error().message}}}};
  if (outcome.ok() && !result_label.empty()) result["runner"] = result_label;
  const fs::path tmp = dir / "result.json.tmp";
  {
    std::ofstream out(tmp);
    out << result.dump(2) << "\n";
    if (!out) return "cannot write result.json";
  }
  fs::rename(tmp, dir / "result.json", ec);
  if (ec) return "cannot write result.json: " + ec.message();
  return "";
}

std::string progress_line(const Progress& p) {
  auto f = [](double v) { return std::isfinite(v) ? json(v) : json(0.0); };
  return json{{"fraction", f(p.fraction)},
              {"sim_time_s", f(p.sim_time_s)},
              {"step", p.step},
              {"eta_s", f(p.eta_s)}}
      .dump();
}

std::optional<Progress> parse_progress_line(const std::string& line) {
  const json j = json::parse(line, nullptr, false);
  if (!j.is_object() || !j.contains("fraction") || !j["fraction"].is_number()) return std::nullopt;
  Progress p;
  p.fraction = j["fraction"].get<double>();
  if (j.contains("sim_time_s") && j["sim_time_s"].is_number())
    p.sim_time_s = j["sim_time_s"].get<double>();
  if (j.contains("step") && j["step"].is_number()) p.step = j["step"].get<long long>();
  if (j.contains("eta_s") && j["eta_s"].is_number()) p.eta_s = j["eta_s"].get<double>();
  return p;
}

std::optional<json> read_csv_columns(const fs::path& file, std::string& error) {
  std::ifstream in(file);
  if (!in) {
    error = "cannot read " + file.string();
    return std::nullopt;
  }
  std::string line;
  if (!std::getline(in, line)) {
    error = file.filename().string() + " is empty";
    return std::nullopt;
  }
  const auto names = split(line);
  json cols = json::object();
  for (const auto& n : names) cols[n] = json::array();
  int row = 1;
  while (std::getline(in, line)) {
    ++row;
    if (line.empty() || line == "\r") continue;
    const auto cells = split(line);
    if (cells.size() != names.size()) {
      error = file.filename().string() + " row " + std::to_string(row) + ": " +
              std::to_string(cells.size()) + " cells, header has " + std::to_string(names.size());
      return std::nullopt;
    }
    for (std::size_t i = 0; i < cells.size(); ++i) {
      char* end = nullptr;
      const double v = std::strtod(cells[i].c_str(), &end);
      if (end == cells[i].c_str()) {
        error = file.filename().string() + " row " + std::to_string(row) + ": not a number";
        return std::nullopt;
      }
      cols[names[i]].push_back(std::isfinite(v) ? json(v) : json(nullptr));
    }
  }
  return cols;
}

ImportOutcome import_run_outputs(Store& store, const Lease& lease, const fs::path& dir,
                                 const std::string& result_label) {
  ImportOutcome out;
  auto fail_import = [&](const std::string& why) {
    out.reason = why;
    store.finish_failed(lease, "import_failed", why);
    return out;
  };
  std::ifstream rin(dir / "result.json");
  if (!rin) return fail_import("no result.json in " + dir.string());
  std::stringstream ss;
  ss << rin.rdbuf();
  json result = json::parse(ss.str(), nullptr, false);
  if (!result.is_object()) return fail_import("result.json is not a JSON object");
  std::string err;
  json series = {{"energies", json::object()}, {"deformation", json::object()}};
  for (const char* group : {"energies", "deformation"}) {
    const fs::path f = dir / (std::string(group) + ".csv");
    if (!fs::exists(f)) {
      if (result.contains("error")) continue;  // a failed run may stop before writing series
      return fail_import("no " + f.filename().string() + " in " + dir.string());
    }
    auto cols = read_csv_columns(f, err);
    if (!cols) return fail_import(err);
    series[group] = *cols;
  }
  if (!store.append_series(lease, series)) {
    out.reason = "lease lost";
    return out;
  }
  out.ok = true;
  if (result.contains("error")) {
    const json& e = result["error"];
    out.error_code = e.is_object() && e.contains("code") && e["code"].is_string()
                         ? e["code"].get<std::string>()
                         : "failed";
    out.error_message = e.is_object() && e.contains("message") && e["message"].is_string()
                            ? e["message"].get<std::string>()
                            : "the run failed";
    store.finish_failed(lease, out.error_code, out.error_message);
    return out;
  }
  if (!result_label.empty()) result["runner"] = result_label;
  out.run_succeeded = true;
  out.result = result;
  store.finish_succeeded(lease, result);
  return out;
}

}  // namespace colonsim::jobs
