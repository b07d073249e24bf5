#include "colonsim/jobs/calibration_io.hpp"
#include "colonsim/jobs/spec.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <exception>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

namespace colonsim::jobs {

namespace {

using nlohmann::json;
namespace cal = colonsim::calibration;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Largest stretch accepted from a test: beyond it the column is almost surely in the wrong unit.
constexpr double kMaxStretch = 20.0;

std::string trim(const std::string& s) {
  size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  std::string t = s.substr(a, b - a);
  if (t.size() >= 2 && t.front() == '"' && t.back() == '"') t = t.substr(1, t.size() - 2);
  return t;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    if (c == sep && !quoted) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

/// Parses a number; `decimal_comma` turns ',' into '.'. NaN when the text is not a number.
double parse_number(std::string s, bool decimal_comma) {
  s = trim(s);
  if (s.empty()) return kNaN;
  if (decimal_comma) std::replace(s.begin(), s.end(), ',', '.');
  const std::string l = lower(s);
  if (l == "nan" || l == "inf" || l == "-inf" || l == "+inf" || l == "infinity") return kNaN;
  try {
    size_t used = 0;
    const double v = std::stod(s, &used);
    if (used != s.size()) return kNaN;
    return v;
  } catch (const std::exception&) {
    return kNaN;
  }
}

bool is_numeric_row(const std::vector<std::string>& f, bool decimal_comma) {
  int numbers = 0;
  for (const auto& c : f) {
    if (trim(c).empty()) continue;
    if (std::isnan(parse_number(c, decimal_comma))) return false;
    ++numbers;
  }
  return numbers >= 1;
}

/// Unit factors to SI, by kind.
const std::map<std::string, std::map<std::string, double>>& unit_table() {
  static const std::map<std::string, std::map<std::string, double>> kUnits = {
      {"time", {{"s", 1.0}, {"ms", 1e-3}, {"min", 60.0}, {"h", 3600.0}}},
      {"displacement", {{"m", 1.0}, {"cm", 1e-2}, {"mm", 1e-3}, {"um", 1e-6}, {"µm", 1e-6}}},
      {"stretch", {{"1", 1.0}}},
      {"strain", {{"1", 1.0}, {"%", 1e-2}}},
      {"force",
       {{"N", 1.0},
        {"mN", 1e-3},
        {"kN", 1e3},
        {"gf", 9.80665e-3},
        {"kgf", 9.80665},
        {"lbf", 4.4482216152605}}},
      {"stress",
       {{"Pa", 1.0},
        {"kPa", 1e3},
        {"MPa", 1e6},
        {"GPa", 1e9},
        {"N/mm2", 1e6},
        {"N/mm^2", 1e6},
        {"N/m2", 1.0},
        {"kgf/cm2", 98066.5},
        {"psi", 6894.757293168}}},
  };
  return kUnits;
}

std::string unit_list(const std::string& kind) {
  std::string s;
  for (const auto& [u, f] : unit_table().at(kind)) s += (s.empty() ? "" : ", ") + u;
  return s;
}

std::optional<double> unit_factor(const std::string& kind, const std::string& unit) {
  const auto& t = unit_table().at(kind);
  auto it = t.find(unit);
  if (it != t.end()) return it->second;
  for (const auto& [u, f] : t) {
    if (lower(u) == lower(unit) && u != "mN" && u != "MPa") return f;  // m/M are distinct
  }
  return std::nullopt;
}

/// True when every cell is a unit of some kind ("s", "[mm]", "(N)") or empty, and one is not.
bool is_units_row(const std::vector<std::string>& cells) {
  bool any = false;
  for (const auto& raw : cells) {
    std::string u = trim(raw);
    if (u.size() >= 2 && (u.front() == '[' || u.front() == '(') &&
        (u.back() == ']' || u.back() == ')'))
      u = trim(u.substr(1, u.size() - 2));
    if (u.empty()) continue;
    bool known = false;
    for (const auto& [kind, units] : unit_table())
      known = known || unit_factor(kind, u).has_value();
    if (!known) return false;
    any = true;
  }
  return any;
}

/// The unit written in a header cell: "Force [N]", "Force (N)", "stress_kPa", "time_s".
std::string header_unit(const std::string& h) {
  const auto a = h.find_last_of("[("), b = h.find_last_of("])");
  if (a != std::string::npos && b != std::string::npos && b > a)
    return trim(h.substr(a + 1, b - a - 1));
  const auto u = h.find_last_of('_');
  if (u != std::string::npos) return trim(h.substr(u + 1));
  return "";
}

std::string header_base(const std::string& h) {
  const auto a = h.find_first_of("[(");
  return lower(trim(a == std::string::npos ? h : h.substr(0, a)));
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(6);
  os << v;
  return os.str();
}

json num_or_null(double v) {
  return std::isfinite(v) ? json(v) : json(nullptr);
}

/// Reads an optional finite number in [lo, hi].
bool read_number(const json& obj, const std::string& key, const std::string& ptr, double lo,
                 double hi, double& out, std::vector<FieldError>& errors, bool required = false) {
  if (!obj.contains(key)) {
    if (required) errors.push_back({ptr + "/" + key, "is required"});
    return false;
  }
  const json& v = obj.at(key);
  if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < lo ||
      v.get<double>() > hi) {
    errors.push_back({ptr + "/" + key, "must be a number between " + fmt(lo) + " and " + fmt(hi)});
    return false;
  }
  out = v.get<double>();
  return true;
}

void reject_unknown(const json& obj, const std::string& ptr, const std::set<std::string>& allowed,
                    std::vector<FieldError>& errors) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    if (!allowed.count(it.key())) errors.push_back({ptr + "/" + it.key(), "unknown field"});
  }
}

struct Column {
  std::string kind;     // "time", "displacement", ...
  std::string name;     // as requested
  int index = -1;       // into the table
  double factor = 1.0;  // to SI
  std::string unit;     // as declared or read from the header
};

std::string orientation_list() {
  std::string s;
  for (const auto& [label, axis] : cal::orientation_vocabulary()) {
    if (!s.empty()) s += ", ";
    s.append(label).append(" (").append(axis).append(")");
  }
  return s;
}

/// An orientation label -> its fibre axis ("axial"/"circumferential"), or an error at `ptr`.
std::optional<std::string> read_orientation(const json& v, const std::string& ptr,
                                            std::vector<FieldError>& errors) {
  if (!v.is_string()) {
    errors.push_back({ptr, "must be a string, one of " + orientation_list()});
    return std::nullopt;
  }
  auto axis = cal::orientation_axis(v.get<std::string>());
  if (!axis) {
    errors.push_back({ptr, "'" + v.get<std::string>() +
                               "' is not a known orientation; use one of " + orientation_list()});
  }
  return axis;
}

void parse_test(const json& t, const std::string& ptr, int idx, cal::TestData& out,
                std::vector<std::string>& warnings, std::vector<FieldError>& errors) {
  if (!t.is_object()) {
    errors.push_back({ptr, "must be an object"});
    return;
  }
  const size_t n_err = errors.size();
  reject_unknown(t, ptr, {"name", "mode", "specimen", "csv", "columns", "units", "weight"}, errors);
  if (t.contains("weight")) {  // Σ_tests w Σ_points r² (docs/calibration.md, "Weights")
    if (!t["weight"].is_number() || !std::isfinite(t["weight"].get<double>()) ||
        !(t["weight"].get<double>() > 0.0) || t["weight"].get<double>() > 1e6)
      errors.push_back({ptr + "/weight", "must be a number in (0, 1e6]"});
    else
      out.weight = t["weight"].get<double>();
  }
  out.name = "test-" + std::to_string(idx + 1);
  if (t.contains("name")) {
    if (t["name"].is_string() && !t["name"].get<std::string>().empty())
      out.name = t["name"];
    else
      errors.push_back({ptr + "/name", "must be a non-empty string"});
  }
  if (!t.contains("mode"))
    errors.push_back({ptr + "/mode", "is required"});
  else if (!t["mode"].is_string() || !cal::mode_from_string(t["mode"].get<std::string>())) {
    errors.push_back({ptr + "/mode", "must be uniaxial, equibiaxial or pure_shear"});
  } else {
    out.mode = *cal::mode_from_string(t["mode"].get<std::string>());
  }
  double gauge_mm = 0, width_mm = 0, thick_mm = 0;
  bool has_gauge = false, has_area = false;
  if (t.contains("specimen")) {
    const json& s = t["specimen"];
    const std::string sp = ptr + "/specimen";
    if (!s.is_object()) {
      errors.push_back({sp, "must be an object"});
    } else {
      reject_unknown(s, sp, {"gauge_length_mm", "width_mm", "thickness_mm", "orientation"}, errors);
      has_gauge = read_number(s, "gauge_length_mm", sp, 1e-6, 1e6, gauge_mm, errors);
      const bool w = read_number(s, "width_mm", sp, 1e-6, 1e6, width_mm, errors);
      const bool th = read_number(s, "thickness_mm", sp, 1e-6, 1e6, thick_mm, errors);
      has_area = w && th;
      // Stored as the fibre axis it names, so synonyms (longitudinal, axial) are one group.
      if (s.contains("orientation")) {
        if (auto axis = read_orientation(s["orientation"], sp + "/orientation", errors)) {
          out.orientation = *axis;
        }
      }
    }
  }
  // Columns and units.
  std::vector<Column> cols;
  std::map<std::string, std::string> units;
  if (t.contains("units")) {
    if (!t["units"].is_object()) {
      errors.push_back({ptr + "/units", "must be an object"});
    } else {
      for (auto it = t["units"].begin(); it != t["units"].end(); ++it) {
        if (!unit_table().count(it.key())) {
          errors.push_back({ptr + "/units/" + it.key(), "unknown column kind"});
        } else if (!it.value().is_string()) {
          errors.push_back({ptr + "/units/" + it.key(), "must be a string"});
        } else {
          units[it.key()] = it.value().get<std::string>();
        }
      }
    }
  }
  std::map<std::string, json> colspec;
  if (!t.contains("columns")) {
    errors.push_back({ptr + "/columns", "is required"});
  } else if (!t["columns"].is_object()) {
    errors.push_back({ptr + "/columns", "must be an object"});
  } else {
    const json& c = t["columns"];
    reject_unknown(c, ptr + "/columns",
                   {"time", "displacement", "stretch", "strain", "force", "stress"}, errors);
    for (auto it = c.begin(); it != c.end(); ++it) {
      if (!(it.value().is_string() && !it.value().get<std::string>().empty()) &&
          !(it.value().is_number_integer() && it.value().get<int>() >= 1)) {
        errors.push_back(
            {ptr + "/columns/" + it.key(), "must be a header name or a 1-based column number"});
      } else {
        colspec[it.key()] = it.value();
      }
    }
    const int nk =
        static_cast<int>(c.contains("displacement")) + c.contains("stretch") + c.contains("strain");
    const int nf = static_cast<int>(c.contains("force")) + c.contains("stress");
    if (nk != 1)
      errors.push_back({ptr + "/columns", "give exactly one of displacement, stretch, strain"});
    if (nf != 1) errors.push_back({ptr + "/columns", "give exactly one of force, stress"});
    if (c.contains("displacement") && !has_gauge) {
      errors.push_back(
          {ptr + "/specimen/gauge_length_mm", "is required with a displacement column"});
    }
    if (c.contains("force") && !has_area) {
      errors.push_back(
          {ptr + "/specimen", "width_mm and thickness_mm are required with a force column"});
    }
  }
  if (!t.contains("csv")) {
    errors.push_back({ptr + "/csv", "is required"});
    return;
  }
  if (!t["csv"].is_string()) {
    errors.push_back({ptr + "/csv", "must be the CSV file's text"});
    return;
  }
  if (errors.size() != n_err) return;
  auto table = read_csv(t["csv"].get<std::string>());
  if (!table) {
    errors.push_back({ptr + "/csv", table.error().message});
    return;
  }
  const CsvTable& tab = table.value();
  std::string available;
  for (const auto& h : tab.header) available += (available.empty() ? "" : ", ") + ("'" + h + "'");
  for (const auto& [kind, spec] : colspec) {
    Column col;
    col.kind = kind;
    if (spec.is_number_integer()) {
      col.index = spec.get<int>() - 1;
      col.name = "column " + std::to_string(col.index + 1);
      if (col.index >= static_cast<int>(tab.header.size())) {
        errors.push_back({ptr + "/columns/" + kind,
                          "the file has only " + std::to_string(tab.header.size()) + " columns"});
        continue;
      }
    } else {
      col.name = spec.get<std::string>();
      for (size_t i = 0; i < tab.header.size() && col.index < 0; ++i) {
        if (trim(tab.header[i]) == trim(col.name)) col.index = static_cast<int>(i);
      }
      for (size_t i = 0; i < tab.header.size() && col.index < 0; ++i) {
        if (header_base(tab.header[i]) == header_base(col.name)) col.index = static_cast<int>(i);
      }
      if (col.index < 0) {
        errors.push_back({ptr + "/columns/" + kind,
                          "column '" + col.name + "' is not in the header (" + available + ")"});
        continue;
      }
    }
    // The header's unit, when it names one of this kind; a "units" entry must agree with it.
    std::string hu = header_unit(tab.header[col.index]);
    if (hu.empty() || !unit_factor(kind, hu)) hu.clear();
    std::string unit;
    if (units.count(kind)) {
      unit = units[kind];
      const auto fu = unit_factor(kind, unit);
      if (!hu.empty() && fu && *fu != *unit_factor(kind, hu)) {
        std::string why = "'";
        why.append(unit).append("' conflicts with the unit '").append(hu);
        why.append("' in the header '").append(tab.header[col.index]);
        why.append("'; give one or make them agree");
        errors.push_back({ptr + "/units/" + kind, why});
        continue;
      }
    } else if (!hu.empty()) {
      unit = hu;
    } else if (kind == "stretch") {
      unit = "1";
    } else if (kind == "time") {
      unit = "s";  // docs/api.md: times are in s
    }
    if (unit.empty()) {
      errors.push_back({ptr + "/units/" + kind, "is required: the header '" +
                                                    tab.header[col.index] + "' gives no unit (" +
                                                    unit_list(kind) + ")"});
      continue;
    }
    auto f = unit_factor(kind, unit);
    if (!f) {
      errors.push_back({ptr + "/units/" + kind,
                        "'" + unit + "' is not a " + kind + " unit (" + unit_list(kind) + ")"});
      continue;
    }
    col.factor = *f;
    col.unit = unit;
    cols.push_back(col);
  }
  for (const auto& [kind, u] : units) {
    if (!colspec.count(kind)) {
      errors.push_back({ptr + "/units/" + kind, "no such column in columns"});
    }
  }
  if (errors.size() != n_err) return;

  const size_t n = tab.line_of_row.size();
  if (n < 5) {
    errors.push_back({ptr + "/csv", std::to_string(n) + " data rows; at least 5 are needed"});
    return;
  }
  // Values in SI, checked cell by cell.
  out.has_time = false;
  out.t_s.assign(n, 0.0);
  out.stretch.assign(n, 0.0);
  out.stress_pa.assign(n, 0.0);
  const double area_m2 = width_mm * thick_mm * 1e-6;
  const std::string kin_kind = colspec.count("displacement") ? "displacement"
                               : colspec.count("stretch")    ? "stretch"
                                                             : "strain";
  const Column* kin = nullptr;
  const Column* time = nullptr;
  for (const auto& c : cols) {
    if (c.kind == "time") time = &c;
    if (c.kind == kin_kind) kin = &c;
  }
  int reported = 0;
  for (const auto& c : cols) {
    for (size_t i = 0; i < n; ++i) {
      const double v = tab.columns[c.index][i];
      if (!std::isfinite(v)) {
        if (reported++ < 5) {
          errors.push_back({ptr + "/csv", "row " + std::to_string(i + 1) + " (line " +
                                              std::to_string(tab.line_of_row[i]) + "), column '" +
                                              tab.header[c.index] + "': '" +
                                              trim(tab.raw[i][c.index]) +
                                              "' is not a finite number"});
        }
        continue;
      }
      const double si = v * c.factor;
      if (c.kind == "time")
        out.t_s[i] = si;
      else if (c.kind == "displacement")
        out.stretch[i] = 1.0 + si / (gauge_mm * 1e-3);
      else if (c.kind == "stretch")
        out.stretch[i] = si;
      else if (c.kind == "strain")
        out.stretch[i] = 1.0 + si;
      else if (c.kind == "force")
        out.stress_pa[i] = si / area_m2;
      else
        out.stress_pa[i] = si;
    }
  }
  if (reported) return;
  auto cell_error = [&](size_t i, const Column* c, const std::string& msg) {
    errors.push_back({ptr + "/csv", "row " + std::to_string(i + 1) + " (line " +
                                        std::to_string(tab.line_of_row[i]) + "), column '" +
                                        tab.header[c->index] + "': " + msg});
  };
  for (size_t i = 0; i < n; ++i) {
    if (!(out.stretch[i] > 0.0)) {
      cell_error(i, kin, "stretch " + fmt(out.stretch[i]) + " is not positive");
      return;
    }
  }
  if (time) {
    out.has_time = true;
    for (size_t i = 1; i < n; ++i) {
      if (!(out.t_s[i] > out.t_s[i - 1])) {
        cell_error(i, time,
                   "time " + fmt(out.t_s[i]) + " s does not increase (previous " +
                       fmt(out.t_s[i - 1]) + " s)");
        return;
      }
    }
  } else {
    // Without time the rows are a quasi-static loading curve: stretch must not decrease.
    for (size_t i = 0; i < n; ++i) out.t_s[i] = static_cast<double>(i);
    for (size_t i = 1; i < n; ++i) {
      if (out.stretch[i] < out.stretch[i - 1]) {
        cell_error(i, kin,
                   "stretch decreases (" + fmt(out.stretch[i]) + " after " +
                       fmt(out.stretch[i - 1]) +
                       "); without a time column the rows must be a monotonic loading "
                       "curve (give a time column for load histories)");
        return;
      }
    }
  }
  // Every mode is a tension test: the stretch must vary and exceed 1, the stress be positive.
  const auto [lmin, lmax] = std::minmax_element(out.stretch.begin(), out.stretch.end());
  const std::string kin_ptr = ptr + "/columns/" + kin_kind;
  if (!(*lmax - *lmin > 1e-9)) {
    errors.push_back({kin_ptr, "the stretch is constant (" + fmt(*lmin) +
                                   "): a calibration needs a range of stretch"});
    return;
  }
  // What to check when the stretch is impossible depends on where it came from.
  std::string umax_text;  // the largest displacement, when the stretch comes from one
  if (kin_kind == "displacement") {
    const auto& u = tab.columns[kin->index];
    const double umax = *std::max_element(u.begin(), u.end());
    umax_text = fmt(umax) + " " + kin->unit;
    if (kin->factor != 1e-3) umax_text += " (" + fmt(umax * kin->factor * 1e3) + " mm)";
  }
  if (!(*lmax > 1.0 + 1e-9)) {
    errors.push_back(
        {kin_ptr, "the stretch never exceeds 1 (largest " + fmt(*lmax) +
                      "): every mode is a tension test; " +
                      (umax_text.empty() ? "is a strain (λ − 1) column given as stretch?"
                                         : "the largest displacement is " + umax_text +
                                               ": is the sign convention compressive?")});
    return;
  }
  if (*lmax > kMaxStretch) {
    std::string why = "the stretch reaches " + fmt(*lmax) + " (at most " + fmt(kMaxStretch) +
                      "; no tissue or elastomer test gets there): ";
    if (!umax_text.empty()) {
      why += "it is 1 + u/L0 with the largest displacement " + umax_text +
             " on a gauge length of " + fmt(gauge_mm) + " mm; check the gauge length (" + ptr +
             "/specimen/gauge_length_mm) and the displacement unit (" + ptr +
             "/units/displacement)";
    } else if (kin_kind == "strain") {
      why += "is the strain in percent but declared as unit \"1\"?";
    } else {
      why += "is a strain in percent given as the stretch column?";
    }
    errors.push_back({kin_ptr, why});
    return;
  }
  const std::string st_kind = colspec.count("force") ? "force" : "stress";
  const double pmax = *std::max_element(out.stress_pa.begin(), out.stress_pa.end());
  if (!(pmax > 0.0)) {
    errors.push_back({ptr + "/columns/" + st_kind,
                      "the stress is nowhere positive (largest " + fmt(pmax) +
                          " Pa): tension data need positive nominal stress; is the sign "
                          "convention compressive, or the column empty?"});
    return;
  }
  // Exact duplicate rows (same time, stretch and stress) are one measurement written twice:
  // kept once, so that AIC/BIC do not count them as independent points.
  std::set<std::tuple<double, double, double>> seen;
  std::vector<size_t> keep, dropped;
  for (size_t i = 0; i < n; ++i) {
    const double ti = out.has_time ? out.t_s[i] : 0.0;
    if (seen.insert({ti, out.stretch[i], out.stress_pa[i]}).second)
      keep.push_back(i);
    else
      dropped.push_back(i);
  }
  if (!dropped.empty()) {
    if (keep.size() < 5) {
      errors.push_back({ptr + "/csv", std::to_string(keep.size()) +
                                          " distinct data rows after removing exact duplicates; "
                                          "at least 5 are needed"});
      return;
    }
    std::string lines;
    for (size_t k = 0; k < dropped.size() && k < 5; ++k) {
      lines += (k ? ", " : "") + std::to_string(tab.line_of_row[dropped[k]]);
    }
    if (dropped.size() > 5) lines += ", ...";
    warnings.push_back("test '" + out.name + "': " + std::to_string(dropped.size()) +
                       " exact duplicate rows (same stretch and stress) collapsed, lines " + lines +
                       "; " + std::to_string(keep.size()) + " rows fitted");
    cal::TestData c = out;
    c.t_s.clear();
    c.stretch.clear();
    c.stress_pa.clear();
    for (size_t i : keep) {
      c.t_s.push_back(out.has_time ? out.t_s[i] : static_cast<double>(c.t_s.size()));
      c.stretch.push_back(out.stretch[i]);
      c.stress_pa.push_back(out.stress_pa[i]);
    }
    out = std::move(c);
  }
}

void parse_options(const json& o, cal::Options& out, std::vector<FieldError>& errors) {
  const std::string p = "/options";
  if (!o.is_object()) {
    errors.push_back({p, "must be an object"});
    return;
  }
  reject_unknown(o, p,
                 {"bounds", "initial", "fixed", "loss", "loss_scale", "multistart", "seed",
                  "held_out", "widen_bounds", "bootstrap_resamples", "bootstrap_seed"},
                 errors);
  if (o.contains("bounds")) {
    if (!o["bounds"].is_object())
      errors.push_back({p + "/bounds", "must be an object"});
    else {
      for (auto it = o["bounds"].begin(); it != o["bounds"].end(); ++it) {
        const json& b = it.value();
        if (!b.is_array() || b.size() != 2 || !b[0].is_number() || !b[1].is_number() ||
            !(b[0].get<double>() <= b[1].get<double>()) || !std::isfinite(b[0].get<double>()) ||
            !std::isfinite(b[1].get<double>())) {
          errors.push_back(
              {p + "/bounds/" + it.key(), "must be [lower, upper] with lower <= upper"});
        } else {
          out.bounds[it.key()] = {b[0].get<double>(), b[1].get<double>()};
        }
      }
    }
  }
  if (o.contains("initial")) {
    if (!o["initial"].is_object())
      errors.push_back({p + "/initial", "must be an object"});
    else {
      for (auto it = o["initial"].begin(); it != o["initial"].end(); ++it) {
        if (!it.value().is_number() || !std::isfinite(it.value().get<double>())) {
          errors.push_back({p + "/initial/" + it.key(), "must be a number"});
        } else {
          out.initial[it.key()] = it.value().get<double>();
        }
      }
    }
  }
  if (o.contains("fixed")) {  // parameter name -> value held (SI); the name is checked by the fit
    if (!o["fixed"].is_object())
      errors.push_back({p + "/fixed", "must be an object of parameter name -> value"});
    else {
      for (auto it = o["fixed"].begin(); it != o["fixed"].end(); ++it) {
        if (!it.value().is_number() || !std::isfinite(it.value().get<double>())) {
          errors.push_back({p + "/fixed/" + it.key(), "must be a number"});
        } else {
          out.fixed[it.key()] = it.value().get<double>();
        }
      }
    }
  }
  if (o.contains("loss")) {
    if (!o["loss"].is_string() ||
        (o["loss"] != "none" && o["loss"] != "huber" && o["loss"] != "cauchy")) {
      errors.push_back({p + "/loss", "must be none, huber or cauchy"});
    } else {
      out.loss = o["loss"];
    }
  }
  read_number(o, "loss_scale", p, 1e-6, 10.0, out.loss_scale, errors);
  double ms = out.multistart;
  if (read_number(o, "multistart", p, 1, 32, ms, errors)) out.multistart = static_cast<int>(ms);
  double seed = out.seed;
  if (read_number(o, "seed", p, 0, 4294967295.0, seed, errors))
    out.seed = static_cast<unsigned>(seed);
  double nb = out.bootstrap_resamples;
  if (read_number(o, "bootstrap_resamples", p, 0, 2000, nb, errors)) {
    out.bootstrap_resamples = static_cast<int>(nb);
  }
  double bseed = out.bootstrap_seed;
  if (read_number(o, "bootstrap_seed", p, 0, 4294967295.0, bseed, errors)) {
    out.bootstrap_seed = static_cast<unsigned>(bseed);
  }
  for (const char* k : {"held_out", "widen_bounds"}) {
    if (!o.contains(k)) continue;
    if (!o[k].is_boolean())
      errors.push_back({p + "/" + k, "must be true or false"});
    else if (std::string(k) == "held_out")
      out.held_out = o[k];
    else
      out.widen_bounds = o[k];
  }
}

json params_json(const std::vector<cal::Param>& ps, json& sd, json& ci, json& bounds,
                 json& at_bound) {
  json v = json::object();
  sd = json::object();
  ci = json::object();
  bounds = json::object();
  at_bound = json::array();
  for (const auto& p : ps) {
    v[p.name] = p.value;
    sd[p.name] = num_or_null(p.std_error);
    ci[p.name] = {num_or_null(p.ci95_lower), num_or_null(p.ci95_upper)};
    bounds[p.name] = {p.lower, p.upper};
    if (p.at_bound) at_bound.push_back(p.name);
  }
  return v;
}

json fit_json(const cal::Fit& f, const std::vector<cal::TestData>& tests) {
  json sd, ci, b, ab;
  // `params` is an object (its keys sorted by name), so the matrix says which row and column is
  // which: param_names[i] is row i and column i, in the fit's parameter order.
  json names = json::array();
  for (const auto& p : f.params) names.push_back(p.name);
  json corr = json::array();
  for (const auto& row : f.correlation) {
    json r = json::array();
    for (double v : row) r.push_back(num_or_null(v));
    corr.push_back(r);
  }
  json j = {{"params", params_json(f.params, sd, ci, b, ab)},
            {"std_error", sd},
            {"ci95", ci},
            {"correlation", corr},
            {"param_names", names},
            {"residual_lag1", f.residual_lag1},
            {"bounds", b},
            {"at_bound", ab},
            {"fixed",
             [&] {
               json fx = json::array();
               for (const auto& p : f.params)
                 if (p.fixed) fx.push_back(p.name);
               return fx;
             }()},
            {"rmse_pa", f.stats.rmse_pa},
            {"nrmse", num_or_null(f.stats.nrmse)},
            {"r2", num_or_null(f.stats.r2)},
            {"aic", f.stats.aic},
            {"bic", f.stats.bic},
            {"n_points", f.stats.n_points},
            {"n_params", f.stats.n_params},
            {"held_out_rmse_pa", num_or_null(f.stats.held_out_rmse_pa)},
            {"iterations", f.stats.iterations},
            {"converged", f.stats.converged}};
  json per = json::array();
  for (size_t i = 0; i < tests.size() && i < f.test_rmse_pa.size(); ++i) {
    per.push_back({{"name", tests[i].name},
                   {"rmse_pa", f.test_rmse_pa[i]},
                   {"held_out_rmse_pa", i < f.held_out_test_rmse_pa.size()
                                            ? num_or_null(f.held_out_test_rmse_pa[i])
                                            : json(nullptr)}});
  }
  j["per_test"] = per;
  // The bootstrapped (selected) fit only: percentile intervals beside the Jacobian ones.
  bool boot = false;
  json bci = json::object();
  for (const auto& p : f.params) {
    boot |= std::isfinite(p.boot_ci95_lower);
    bci[p.name] = {num_or_null(p.boot_ci95_lower), num_or_null(p.boot_ci95_upper)};
  }
  if (boot) j["bootstrap_ci95"] = bci;
  return j;
}

json material_json(const cal::Model& m) {
  // The job-body form (spec.cpp: every effect's fields) plus the chain both as one name
  // ("a+b", "none") and as the list, and two informational fields of the report.
  const MaterialSpec spec = cal::to_material_spec(m, "");
  json j = material_to_json(spec);
  j["effect"] = effect_chain_name(spec.effects);
  j["effects"] = spec.effects;
  const cal::Model mat = cal::without_measurement(m);
  if (cal::has_effect(mat, "strain_stiffening"))
    j["stiffening_form"] = m.jm > 0 ? "gent" : "exponential";
  if (cal::has_effect(mat, "anisotropy")) j["fibre_orientation"] = m.fibre_orientation;
  return j;
}

json diagnostics_json(const cal::Diagnostics& d) {
  return {{"runs_z", d.runs_z},
          {"lag1_autocorr", d.lag1_autocorr},
          {"corr_strain", d.corr_strain},
          {"tail_residual", d.tail_residual},
          {"toe_residual", d.toe_residual},
          {"corr_strain_rate", d.corr_strain_rate},
          {"load_unload_gap", d.load_unload_gap},
          {"corr_below_peak", d.corr_below_peak},
          {"orientation_eta2", d.orientation_eta2},
          {"corr_hold_time", d.corr_hold_time},
          {"structured", d.structured},
          {"has_time", d.has_time},
          {"has_unloading", d.has_unloading},
          {"has_reloading", d.has_reloading},
          {"has_holds", d.has_holds},
          {"multiple_rates", d.multiple_rates},
          {"n_orientations", d.n_orientations},
          {"nominated", d.nominated}};
}

}  // namespace

Result<CsvTable> read_csv(const std::string& text) {
  std::vector<std::pair<int, std::string>> lines;
  {
    std::string cur;
    int no = 1;
    for (size_t i = 0; i <= text.size(); ++i) {
      if (i == text.size() || text[i] == '\n') {
        if (!cur.empty() && cur.back() == '\r') cur.pop_back();
        if (no == 1 && cur.size() >= 3 && static_cast<unsigned char>(cur[0]) == 0xEF)
          cur = cur.substr(3);
        const std::string t = trim(cur);
        if (!t.empty() && t[0] != '#') lines.emplace_back(no, cur);
        cur.clear();
        ++no;
      } else {
        cur += text[i];
      }
    }
  }
  if (lines.empty()) return Error{"invalid_csv", "the CSV text is empty"};
  // Separator: ';' or tab when present in the first data line, else ','.
  char sep = ',';
  size_t first_data = lines.size();
  bool decimal_comma = false;
  for (char cand : {';', '\t', ','}) {
    for (size_t i = 0; i < lines.size(); ++i) {
      if (lines[i].second.find(cand) == std::string::npos) continue;
      const bool dc = cand != ',';
      const auto f = split(lines[i].second, cand);
      if (f.size() >= 2 && is_numeric_row(f, dc)) {
        sep = cand;
        first_data = i;
        decimal_comma = dc;
        break;
      }
    }
    if (first_data < lines.size()) break;
  }
  if (first_data == lines.size()) {
    return Error{"invalid_csv", "no numeric data rows found (separators tried: ';', tab, ',')"};
  }
  const size_t ncol = split(lines[first_data].second, sep).size();
  CsvTable tab;
  // Header: the nearest line above the data with as many fields.
  bool have_header = false;
  size_t header_line = 0;  // index into lines
  for (size_t i = first_data; i-- > 0;) {
    const auto f = split(lines[i].second, sep);
    if (f.size() == ncol) {
      for (const auto& h : f) tab.header.push_back(trim(h));
      have_header = true;
      header_line = i;
      break;
    }
  }
  if (!have_header) {
    for (size_t c = 0; c < ncol; ++c) tab.header.push_back("column " + std::to_string(c + 1));
  }
  // A testing machine's export often puts a units row under the names ("Zeit,Weg,Kraft" then
  // "s,mm,N"): merge it into the names above as "Zeit [s]", so the header gives each unit.
  if (have_header && header_line > 0 && is_units_row(tab.header)) {
    const auto names = split(lines[header_line - 1].second, sep);
    if (names.size() == ncol && !is_units_row(names)) {
      for (size_t c = 0; c < ncol; ++c) {
        const std::string u = trim(tab.header[c]);
        const std::string bare =
            u.size() >= 2 && (u.front() == '[' || u.front() == '(') ? u.substr(1, u.size() - 2) : u;
        tab.header[c] = bare.empty() ? trim(names[c]) : trim(names[c]) + " [" + bare + "]";
      }
    }
  }
  tab.columns.assign(ncol, {});
  for (size_t i = first_data; i < lines.size(); ++i) {
    const auto f = split(lines[i].second, sep);
    if (f.size() != ncol) {
      return Error{"invalid_csv", "line " + std::to_string(lines[i].first) + " has " +
                                      std::to_string(f.size()) + " fields, the header has " +
                                      std::to_string(ncol)};
    }
    tab.line_of_row.push_back(lines[i].first);
    tab.raw.push_back(f);
    for (size_t c = 0; c < ncol; ++c) tab.columns[c].push_back(parse_number(f[c], decimal_comma));
  }
  return tab;
}

CalibrationParse parse_calibration_request(const json& body) {
  CalibrationParse out;
  auto& e = out.errors;
  if (!body.is_object()) {
    e.push_back({"", "the request must be a JSON object"});
    return out;
  }
  reject_unknown(body, "", {"tests", "base_model", "effects", "options"}, e);
  if (!body.contains("tests")) {
    e.push_back({"/tests", "is required"});
  } else if (!body["tests"].is_array() || body["tests"].empty()) {
    e.push_back({"/tests", "must be a non-empty array"});
  } else if (body["tests"].size() > 64) {
    e.push_back({"/tests", "at most 64 tests"});
  } else {
    std::set<std::string> names;
    for (size_t i = 0; i < body["tests"].size(); ++i) {
      cal::TestData t;
      const std::string ptr = "/tests/" + std::to_string(i);
      parse_test(body["tests"][i], ptr, static_cast<int>(i), t, out.request.warnings, e);
      if (!names.insert(t.name).second) e.push_back({ptr + "/name", "duplicate test name"});
      out.request.tests.push_back(std::move(t));
    }
  }
  if (body.contains("base_model")) {
    if (!body["base_model"].is_string() ||
        !cal::is_base_model(body["base_model"].get<std::string>())) {
      std::string names;
      for (const auto& n : cal::base_model_names()) names += (names.empty() ? "" : ", ") + n;
      e.push_back({"/base_model", "must be one of " + names});
    } else {
      out.request.options.base_model = body["base_model"].get<std::string>();
    }
  }
  if (body.contains("effects")) {
    const json& ef = body["effects"];
    if (ef.is_string() && ef == "auto") {
      out.request.options.auto_effects = true;
    } else if (ef.is_array()) {
      out.request.options.auto_effects = false;
      for (size_t i = 0; i < ef.size(); ++i) {
        if (!ef[i].is_string() || !cal::is_effect_name(ef[i].get<std::string>())) {
          std::string names;
          for (const auto& n : cal::effect_names()) names += (names.empty() ? "" : ", ") + n;
          e.push_back({"/effects/" + std::to_string(i), "must be one of " + names});
        } else {
          out.request.options.effects.push_back(ef[i]);
        }
      }
    } else {
      e.push_back({"/effects", "must be \"auto\" or a list of effect names"});
    }
  }
  if (body.contains("options")) parse_options(body["options"], out.request.options, e);
  return out;
}

namespace {

json range_json(const cal::CalibratedRange& g) {
  json modes = json::array();
  for (auto m : g.modes) modes.push_back(cal::to_string(m));
  return {{"stretch", {g.stretch_min, g.stretch_max}},
          {"rate_per_s", std::isfinite(g.rate_min_per_s) ? json{g.rate_min_per_s, g.rate_max_per_s}
                                                         : json(nullptr)},
          {"modes", modes}};
}

/// The calibrated range of a report; nullopt for a report stored before it existed.
std::optional<cal::CalibratedRange> range_from_json(const json& report) {
  if (!report.is_object() || !report.contains("calibrated_range")) return std::nullopt;
  const json& g = report["calibrated_range"];
  if (!g.is_object() || !g.contains("stretch") || !g["stretch"].is_array() ||
      g["stretch"].size() != 2 || !g["stretch"][0].is_number() || !g["stretch"][1].is_number()) {
    return std::nullopt;
  }
  cal::CalibratedRange r;
  r.stretch_min = g["stretch"][0].get<double>();
  r.stretch_max = g["stretch"][1].get<double>();
  if (g.contains("rate_per_s") && g["rate_per_s"].is_array() && g["rate_per_s"].size() == 2 &&
      g["rate_per_s"][0].is_number() && g["rate_per_s"][1].is_number()) {
    r.rate_min_per_s = g["rate_per_s"][0].get<double>();
    r.rate_max_per_s = g["rate_per_s"][1].get<double>();
  }
  if (g.contains("modes") && g["modes"].is_array()) {
    for (const auto& m : g["modes"]) {
      if (m.is_string()) {
        if (auto mode = cal::mode_from_string(m.get<std::string>())) r.modes.push_back(*mode);
      }
    }
  }
  if (r.modes.empty()) return std::nullopt;
  return r;
}

}  // namespace

json report_to_json(const cal::Report& r, const std::vector<cal::TestData>& tests) {
  json base = fit_json(r.base, tests);
  base["residual_diagnostics"] = diagnostics_json(r.diagnostics);
  json cands = json::array();
  for (const auto& c : r.candidates) {
    json j = fit_json(c.fit, tests);
    j["effect"] = c.fit.effect;
    j["delta_aic"] = c.delta_aic;
    j["delta_bic"] = c.delta_bic;
    j["held_out_base_rmse_pa"] = num_or_null(c.held_out_base_rmse_pa);
    j["held_out_ratio"] = num_or_null(c.held_out_ratio);
    j["accepted"] = c.accepted;
    j["reason"] = c.reason;
    if (c.fit.effect == "anisotropy") j["fibre_orientation"] = c.fit.model.fibre_orientation;
    cands.push_back(j);
  }
  json mr3b = json::object();
  for (const auto& [k, b] : r.mr3_bounds) mr3b[k] = {b.lower, b.upper};
  json steps = json::array();
  for (const auto& st : r.steps) {
    steps.push_back({{"effect", st.effect},
                     {"error_after_pa", st.error_after_pa},
                     {"delta_aic", st.delta_aic},
                     {"reason", st.reason}});
  }
  json tj = json::array();
  json curves = json::array();
  const cal::Fit* sel = &r.base;
  const std::string chain = [&] {
    std::string c;
    for (const auto& e : r.selected_effects) c += (c.empty() ? "" : "+") + e;
    return c;
  }();
  for (const auto& c : r.candidates) {
    if (!chain.empty() && c.fit.effect == chain) sel = &c.fit;
  }
  for (size_t i = 0; i < tests.size(); ++i) {
    const auto& t = tests[i];
    tj.push_back({{"name", t.name},
                  {"mode", cal::to_string(t.mode)},
                  {"orientation", t.orientation},
                  {"n_points", t.stretch.size()},
                  {"has_time", t.has_time}});
    json c = {{"name", t.name}, {"stretch", t.stretch}, {"measured_pa", t.stress_pa}};
    if (t.has_time) c["t_s"] = t.t_s;
    if (i < r.base.model_pa.size()) c["base_pa"] = r.base.model_pa[i];
    if (i < sel->model_pa.size()) c["selected_pa"] = sel->model_pa[i];
    if (r.bootstrap.refits > 1 && i < r.bootstrap.band_lower_pa.size()) {
      c["band95_lower_pa"] = r.bootstrap.band_lower_pa[i];
      c["band95_upper_pa"] = r.bootstrap.band_upper_pa[i];
    }
    curves.push_back(c);
  }
  json j = {{"base", base},
            {"candidates", cands},
            {"selected_effect", r.selected_effect},
            {"selected_effects", r.selected_effects},
            {"steps", steps},
            {"error_before_pa", r.error_before_pa},
            {"error_after_pa", r.error_after_pa},
            {"improvement_factor", r.improvement_factor},
            {"material", material_json(r.material)},
            {"mr3_bounds", mr3b},
            {"notes", r.notes},
            {"warnings", r.warnings},
            {"candidates_tried", r.candidates_tried},
            {"delivered_material_error_pa", num_or_null(r.delivered_material_error_pa)},
            {"residual_unexplained", r.residual_unexplained},
            {"noise_estimate_pa", r.noise_estimate_pa},
            {"calibrated_range", range_json(r.range)},
            {"selected_residual_diagnostics", diagnostics_json(r.selected_diagnostics)},
            {"tests", tj},
            {"curves", curves}};
  if (!r.no_candidate_reason.empty()) j["no_candidate_reason"] = r.no_candidate_reason;
  if (r.bootstrap.resamples > 0) {
    const auto& b = r.bootstrap;
    json mats = json::array();
    for (const auto& m : b.models) mats.push_back(material_json(m));
    j["bootstrap"] = {{"method", b.method},
                      {"fit", b.fit},
                      {"requested_resamples", b.requested_resamples},
                      {"resamples", b.resamples},
                      {"refits", b.refits},
                      {"max_iterations", b.max_iterations},
                      {"seed", b.seed},
                      {"ar1_coefficient", b.ar1_coefficient},
                      {"noise_sd_pa", b.noise_sd_pa},
                      {"materials", mats}};
  }
  json dpt = json::array();
  for (size_t i = 0; i < tests.size() && i < r.delivered_test_rmse_pa.size(); ++i) {
    dpt.push_back({{"name", tests[i].name}, {"rmse_pa", num_or_null(r.delivered_test_rmse_pa[i])}});
  }
  j["delivered_material_per_test"] = dpt;
  if (cal::has_effect(r.model, "slack")) {
    j["measurement"] = {{"effect", "slack"}, {"slack_stretch", r.model.slack_stretch}};
  } else if (cal::has_effect(r.model, "compliance")) {
    j["measurement"] = {{"effect", "compliance"}, {"series_modulus_pa", r.model.series_modulus_pa}};
  } else if (cal::has_effect(r.model, "offset")) {
    j["measurement"] = {{"effect", "offset"}, {"offset_pa", r.model.offset_pa}};
  }
  return j;
}

Result<nlohmann::json> run_calibration(const CalibrationRequest& request,
                                       const CalibrationProgress& progress,
                                       const std::function<bool()>& cancel) {
  try {
    auto rep = cal::calibrate(request.tests, request.options, progress, cancel);
    if (!rep) return rep.error();
    auto& r = rep.value();
    r.warnings.insert(r.warnings.begin(), request.warnings.begin(), request.warnings.end());
    return report_to_json(r, request.tests);
  } catch (const std::exception& ex) {
    return Error{"internal", std::string("calibration failed: ") + ex.what()};
  }
}

Result<cal::Model> model_from_report(const json& report) {
  if (!report.is_object() || !report.contains("material") || !report["material"].is_object()) {
    return Error{"invalid_model", "/material: the report has no material"};
  }
  const json& m = report["material"];
  cal::Model out;
  auto num = [&](const char* k, double& v) -> bool {
    if (!m.contains(k)) return true;
    if (!m[k].is_number() || !std::isfinite(m[k].get<double>())) return false;
    v = m[k].get<double>();
    return true;
  };
  if (!num("c10_pa", out.c10_pa) || !num("c01_pa", out.c01_pa) || !num("c11_pa", out.c11_pa) ||
      !num("k1_pa", out.k1_pa) || !num("k2", out.k2) || !num("mullins_r", out.mullins_r) ||
      !num("mullins_m_pa", out.mullins_m_pa) || !num("jm", out.jm)) {
    return Error{"invalid_model", "/material: a parameter is not a finite number"};
  }
  out.base_model = m.value("model", std::string("mooney-rivlin-3"));
  if (!cal::is_base_model(out.base_model)) {
    return Error{"invalid_model", "/material/model: '" + out.base_model + "' is not a base model"};
  }
  if (out.base_model != "mooney-rivlin-3") {  // its constants by name (spec.cpp, material_to_json)
    out.c10_pa = out.c01_pa = out.c11_pa = 0.0;
    for (const auto& [name, unit] : cal::base_parameters(out.base_model)) {
      const std::string key = name == "fibre_angle_rad" ? "fibre_angle_deg" : name;
      if (!m.contains(key) || !m[key].is_number() || !std::isfinite(m[key].get<double>()))
        return Error{"invalid_model", "/material/" + key + ": a finite number is required"};
      const double v = m[key].get<double>();
      out.base_params.push_back(name == "fibre_angle_rad" ? v * 3.14159265358979323846 / 180.0 : v);
    }
  } else if (!m.contains("c10_pa") || !m.contains("c01_pa") || !m.contains("c11_pa")) {
    return Error{"invalid_model", "/material: c10_pa, c01_pa and c11_pa are required"};
  }
  // The chain: "effect" ("none", one name, or "a+b") and, in reports since the chain, "effects"
  // (the list); given both, they must agree.
  if (!m.value("effect", json("none")).is_string()) {
    return Error{"invalid_model", "/material/effect: must be a string"};
  }
  std::vector<std::string> chain;
  if (const std::string e = m.value("effect", std::string("none")); e != "none") {
    std::string rest = e;
    for (size_t at; (at = rest.find('+')) != std::string::npos; rest = rest.substr(at + 1)) {
      chain.push_back(rest.substr(0, at));
    }
    chain.push_back(rest);
  }
  if (m.contains("effects")) {
    std::vector<std::string> list;
    try {
      list = m["effects"].get<std::vector<std::string>>();
    } catch (const std::exception&) {
      return Error{"invalid_model", "/material/effects: must be an array of effect names"};
    }
    if (m.contains("effect") && list != chain) {
      return Error{"invalid_model", "/material/effects: names another chain than /material/effect"};
    }
    chain = list;
  }
  out.effect = chain.empty() ? "none" : chain[0];
  out.more_effects.assign(chain.begin() + (chain.empty() ? 0 : 1), chain.end());
  for (const std::string& e : [&] {
         std::vector<std::string> all = {out.effect};
         all.insert(all.end(), out.more_effects.begin(), out.more_effects.end());
         return all;
       }()) {
    if (e != "none" && (!cal::is_effect_name(e) || cal::is_measurement_effect(e))) {
      return Error{"invalid_model", "/material/effect: '" + e + "' is not a material effect"};
    }
  }
  out.fibre_orientation = m.value("fibre_orientation", std::string());
  if (cal::has_effect(out, "anisotropy")) {
    // The fibre axis comes from the orientation vocabulary, never from a guess at a free label.
    const std::string label = !out.fibre_orientation.empty() ? out.fibre_orientation
                                                             : m.value("fibre_axis", std::string());
    const auto axis = cal::orientation_axis(label);
    if (!axis) {
      return Error{"invalid_model", "/material/fibre_orientation: '" + label +
                                        "' is not a known orientation (" + orientation_list() +
                                        ")"};
    }
    out.fibre_orientation = *axis;
  }
  try {
    if (m.contains("prony_g")) out.prony_g = m["prony_g"].get<std::vector<double>>();
    if (m.contains("prony_tau_s")) out.prony_tau_s = m["prony_tau_s"].get<std::vector<double>>();
  } catch (const std::exception&) {
    return Error{"invalid_model", "/material/prony_g: must be arrays of numbers"};
  }
  if (out.prony_g.size() != out.prony_tau_s.size()) {
    return Error{"invalid_model", "/material: prony_g and prony_tau_s differ in length"};
  }
  for (double tau : out.prony_tau_s) {
    if (!(tau > 0)) return Error{"invalid_model", "/material/prony_tau_s: must be positive"};
  }
  if (cal::has_effect(out, "mullins") && !(out.mullins_r >= 1 && out.mullins_m_pa > 0)) {
    return Error{"invalid_model", "/material: mullins_r must be >= 1 and mullins_m_pa positive"};
  }
  return out;
}

std::optional<MaterialSpec> material_from_report(const json& report, const std::string& name) {
  auto m = model_from_report(report);
  if (!m) return std::nullopt;
  return cal::to_material_spec(m.value(), name);
}

PredictParse predict(const json& report, const json& protocol) {
  PredictParse out;
  auto& e = out.errors;
  if (!protocol.is_object()) {
    e.push_back({"", "the protocol must be a JSON object"});
    return out;
  }
  reject_unknown(protocol, "", {"mode", "t_s", "stretch", "orientation"}, e);
  cal::Protocol p;
  if (!protocol.contains("mode"))
    e.push_back({"/mode", "is required"});
  else if (!protocol["mode"].is_string() ||
           !cal::mode_from_string(protocol["mode"].get<std::string>())) {
    e.push_back({"/mode", "must be uniaxial, equibiaxial or pure_shear"});
  } else {
    p.mode = *cal::mode_from_string(protocol["mode"].get<std::string>());
  }
  // true when the array is present and every entry parsed; each fault is reported once.
  auto read_array = [&](const char* key, std::vector<double>& v, bool required) {
    const std::string ptr = std::string("/") + key;
    if (!protocol.contains(key)) {
      if (required) e.push_back({ptr, "is required"});
      return false;
    }
    const json& a = protocol[key];
    if (!a.is_array() || a.size() > 100000) {
      e.push_back({ptr, "must be an array of 1 to 100000 numbers"});
      return false;
    }
    if (a.empty()) {
      e.push_back({ptr, "is empty: give at least one value"});
      return false;
    }
    for (size_t i = 0; i < a.size(); ++i) {
      if (!a[i].is_number() || !std::isfinite(a[i].get<double>())) {
        e.push_back({ptr + "/" + std::to_string(i), "must be a finite number"});
        return false;
      }
      v.push_back(a[i].get<double>());
    }
    return true;
  };
  const bool stretch_ok = read_array("stretch", p.stretch, true);
  const bool t_ok = read_array("t_s", p.t_s, false);
  for (size_t i = 0; stretch_ok && i < p.stretch.size(); ++i) {
    if (!(p.stretch[i] > 0.05 && p.stretch[i] < 100)) {
      e.push_back({"/stretch/" + std::to_string(i), "must be between 0.05 and 100"});
      break;
    }
  }
  if (t_ok) {
    for (size_t i = 1; i < p.t_s.size(); ++i) {
      if (!(p.t_s[i] > p.t_s[i - 1])) {
        e.push_back({"/t_s/" + std::to_string(i), "must increase"});
        break;
      }
    }
    // Compared only when both arrays parsed: a partial one has no length to compare.
    if (stretch_ok && p.t_s.size() != p.stretch.size()) {
      e.push_back({"/t_s", "must have as many entries as stretch (" + std::to_string(p.t_s.size()) +
                               " against " + std::to_string(p.stretch.size()) + ")"});
    }
  }
  if (protocol.contains("orientation")) {
    if (auto axis = read_orientation(protocol["orientation"], "/orientation", e)) {
      p.orientation = *axis;
    }
  }
  if (!e.empty()) return out;
  auto model = model_from_report(report);
  if (!model) {
    out.no_material = true;
    e.push_back({"", model.error().message});
    return out;
  }
  auto s = cal::predict(model.value(), p);
  if (!s) {
    e.push_back(
        {"/stretch", "the model cannot be evaluated on this protocol: " + s.error().message});
    return out;
  }
  out.body = {{"nominal_stress_pa", s.value()}};
  json warnings = json::array();
  // The 95 % band of a new measurement, from the report's bootstrap refits and noise (a report
  // without them has none).
  if (report.contains("bootstrap") && report["bootstrap"].is_object() &&
      report["bootstrap"].contains("materials") && report["bootstrap"]["materials"].is_array() &&
      report["bootstrap"].contains("noise_sd_pa") &&
      report["bootstrap"]["noise_sd_pa"].is_number()) {
    std::vector<cal::Model> reps;
    for (const auto& m : report["bootstrap"]["materials"]) {
      if (auto rm = model_from_report(json{{"material", m}})) reps.push_back(rm.value());
    }
    auto band = cal::prediction_band(model.value(), reps,
                                     report["bootstrap"]["noise_sd_pa"].get<double>(), p);
    if (band) {
      out.body["band95_lower_pa"] = band.value().lower_pa;
      out.body["band95_upper_pa"] = band.value().upper_pa;
      out.body["band_replicates"] = band.value().replicates_used;
    } else {
      warnings.push_back("no prediction band: " + band.error().message);
    }
  }
  if (auto range = range_from_json(report)) {
    for (auto& w : cal::range_warnings(*range, p)) warnings.push_back(std::move(w));
  }
  out.body["warnings"] = warnings;
  return out;
}

}  // namespace colonsim::jobs
