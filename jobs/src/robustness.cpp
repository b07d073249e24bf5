#include "colonsim/jobs/robustness.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <numeric>
#include <set>

#include "colonsim/jobs/study.hpp"

namespace colonsim::jobs {

using nlohmann::json;

namespace {

/// splitmix64 (Steele, Lea & Flood 2014): a 64-bit generator whose output for a seed is fixed by
/// its definition, unlike std::uniform_real_distribution and std::shuffle.
struct SplitMix64 {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1): the top 53 bits.
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  /// Uniform integer in [0, n), n ≥ 1 (Lemire's rejection keeps it unbiased).
  std::uint64_t below(std::uint64_t n) {
    const std::uint64_t limit = ~std::uint64_t{0} - (~std::uint64_t{0} % n);
    std::uint64_t x = next();
    while (x >= limit) x = next();
    return x % n;
  }
};

bool is_study_input(const std::string& p) {
  return p == kStepFactorPointer || p == kAdvanceScalePointer;
}

/// The pointer's value in j, or nullptr when it does not resolve (or is not a pointer).
const json* resolve(const json& j, const std::string& pointer) {
  try {
    const json::json_pointer ptr(pointer);
    if (!j.contains(ptr)) return nullptr;
    return &j.at(ptr);
  } catch (const std::exception&) {
    return nullptr;
  }
}

std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}

}  // namespace

std::vector<RobustInput> he2019_robustness_inputs() {
  auto num = [](const char* p, double lo, double hi) {
    RobustInput in;
    in.pointer = p;
    in.min = lo;
    in.max = hi;
    return in;
  };
  return {num("/colon/wall_thickness_mm", 1.5, 3.0),   num("/contact/friction", 0.0, 0.1),
          num("/colon/inner_diameter_mm", 40.0, 60.0), num("/colon/apex_radius_mm", 35.0, 70.0),
          num(kAdvanceScalePointer, 0.9, 1.0),         num(kStepFactorPointer, 0.5, 1.0)};
}

std::vector<std::vector<double>> latin_hypercube(int n, int d, std::uint64_t seed) {
  std::vector<std::vector<double>> u(static_cast<size_t>(std::max(n, 0)),
                                     std::vector<double>(static_cast<size_t>(std::max(d, 0))));
  SplitMix64 rng{seed};
  std::vector<int> perm(static_cast<size_t>(std::max(n, 0)));
  for (int j = 0; j < d; ++j) {
    std::iota(perm.begin(), perm.end(), 0);
    for (int i = n - 1; i > 0; --i)
      std::swap(perm[static_cast<size_t>(i)], perm[rng.below(static_cast<std::uint64_t>(i) + 1)]);
    for (int k = 0; k < n; ++k)
      u[static_cast<size_t>(k)][static_cast<size_t>(j)] =
          (perm[static_cast<size_t>(k)] + rng.uniform()) / n;
  }
  return u;
}

json input_value(const RobustInput& in, double u) {
  if (in.categorical) {
    const auto l = static_cast<double>(in.levels.size());
    const auto i = std::min(static_cast<size_t>(std::floor(u * l)), in.levels.size() - 1);
    return in.levels[i];
  }
  // Rounded to 9 significant digits, so that the value stored with the study is the one the
  // job spec holds after its own unit round trip (spec_to_json writes mm values cleaned of
  // the m conversion's round-off).
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", in.min + u * (in.max - in.min));
  return std::clamp(std::strtod(buf, nullptr), in.min, in.max);
}

std::optional<RobustnessPlan> parse_robustness(const json& member, const json& spec_json,
                                               const std::vector<RobustInput>& defaults,
                                               std::vector<FieldError>& e) {
  const size_t errors_before = e.size();
  if (!member.is_object()) {
    e.push_back({"/robustness", "must be an object {\"samples\", \"seed\", \"vary\"}"});
    return std::nullopt;
  }
  for (const auto& [k, v] : member.items())
    if (k != "samples" && k != "seed" && k != "vary")
      e.push_back({"/robustness/" + k, "unknown field"});
  RobustnessPlan plan;
  plan.samples = kDefaultRobustnessSamples;
  plan.seed = kDefaultRobustnessSeed;
  if (member.contains("samples")) {
    const json& n = member["samples"];
    if (!n.is_number_integer() || n.get<long long>() < kMinRobustnessSamples ||
        n.get<long long>() > kMaxRobustnessSamples)
      e.push_back({"/robustness/samples", "must be an integer from " +
                                              std::to_string(kMinRobustnessSamples) + " to " +
                                              std::to_string(kMaxRobustnessSamples)});
    else
      plan.samples = n.get<int>();
  }
  if (member.contains("seed")) {
    const json& s = member["seed"];
    if (!s.is_number_integer() || s.get<long long>() < 0 ||
        (s.is_number_unsigned() && s.get<std::uint64_t>() > (std::uint64_t{1} << 53)))
      e.push_back({"/robustness/seed", "must be an integer from 0 to 2^53"});
    else
      plan.seed = s.get<std::uint64_t>();
  }
  std::vector<RobustInput> inputs = defaults;
  if (member.contains("vary")) {
    const json& v = member["vary"];
    if (!v.is_array() || (v.empty() && defaults.empty()) ||
        v.size() > static_cast<size_t>(kMaxRobustnessInputs)) {
      e.push_back({"/robustness/vary", "must be an array of 1 to " +
                                           std::to_string(kMaxRobustnessInputs) +
                                           " inputs {\"pointer\", \"min\", \"max\"} or "
                                           "{\"pointer\", \"values\"}"});
    } else {
      std::set<std::string> seen;
      for (size_t i = 0; i < v.size(); ++i) {
        const std::string at = "/robustness/vary/" + std::to_string(i);
        const json& x = v[i];
        if (!x.is_object()) {
          e.push_back({at,
                       "must be an object {\"pointer\", \"min\", \"max\"} or {\"pointer\", "
                       "\"values\"}"});
          continue;
        }
        bool bad = false;
        for (const auto& [k, val] : x.items())
          if (k != "pointer" && k != "min" && k != "max" && k != "values") {
            e.push_back({at + "/" + k, "unknown field"});
            bad = true;
          }
        if (!x.contains("pointer") || !x["pointer"].is_string()) {
          e.push_back({at + "/pointer",
                       "is required: a JSON pointer into the job spec, e.g. "
                       "\"/colon/wall_thickness_mm\""});
          continue;
        }
        RobustInput in;
        in.pointer = x["pointer"].get<std::string>();
        if (!seen.insert(in.pointer).second) {
          e.push_back({at + "/pointer", "the input " + in.pointer + " is given twice"});
          continue;
        }
        const bool axis = in.pointer == "/beta_deg" || in.pointer == "/scope" ||
                          in.pointer.rfind("/scope/", 0) == 0;
        const json* field = is_study_input(in.pointer) ? nullptr : resolve(spec_json, in.pointer);
        if (axis) {
          e.push_back({at + "/pointer", in.pointer + " is an axis of the study (its scopes and "
                                                     "betas_deg), not an input to vary"});
          continue;
        }
        if (x.contains("values")) {
          in.categorical = true;
          if (x.contains("min") || x.contains("max")) {
            e.push_back({at + "/values", "give either min and max or values, not both"});
            continue;
          }
          const json& lv = x["values"];
          if (!lv.is_array() || lv.size() < 2 || lv.size() > 16) {
            e.push_back({at + "/values", "must be an array of 2 to 16 values"});
            continue;
          }
          if (!is_study_input(in.pointer) && !field) {
            e.push_back({at + "/pointer", in.pointer + " is not a field of the job spec"});
            continue;
          }
          std::set<std::string> lseen;
          for (size_t l = 0; l < lv.size(); ++l)
            if (!lseen.insert(lv[l].dump()).second) {
              e.push_back({at + "/values/" + std::to_string(l), "duplicate value"});
              bad = true;
            }
          in.levels.assign(lv.begin(), lv.end());
        } else {
          if (!is_study_input(in.pointer) && (!field || !field->is_number())) {
            e.push_back({at + "/pointer",
                         in.pointer + (field ? " is not a numeric field of the job spec (give "
                                               "a list of values for a categorical one)"
                                             : " is not a field of the job spec")});
            continue;
          }
          for (const char* k : {"min", "max"})
            if (!x.contains(k) || !x[k].is_number() || !std::isfinite(x[k].get<double>())) {
              e.push_back({at + "/" + k, "is required: a finite number"});
              bad = true;
            }
          if (bad) continue;
          in.min = x["min"].get<double>();
          in.max = x["max"].get<double>();
          if (in.min >= in.max) {
            e.push_back({at + "/max", "must be greater than min (" + fmt(in.min) + ")"});
            continue;
          }
          if (is_study_input(in.pointer) && (in.min <= 0.0 || in.max > 2.0)) {
            e.push_back({at + "/min", in.pointer + " is a factor in (0, 2]"});
            continue;
          }
        }
        if (bad) continue;
        auto same = std::find_if(inputs.begin(), inputs.end(),
                                 [&](const RobustInput& d) { return d.pointer == in.pointer; });
        if (same != inputs.end())
          *same = in;
        else
          inputs.push_back(in);
      }
    }
  }
  if (inputs.empty() && e.size() == errors_before)
    e.push_back({"/robustness/vary", "is required: the inputs to vary (no preset gives them)"});
  if (inputs.size() > static_cast<size_t>(kMaxRobustnessInputs))
    e.push_back({"/robustness/vary",
                 "at most " + std::to_string(kMaxRobustnessInputs) + " inputs with the preset's"});
  if (e.size() != errors_before) return std::nullopt;

  plan.inputs = inputs;
  const auto u = latin_hypercube(plan.samples, static_cast<int>(inputs.size()), plan.seed);
  plan.values.assign(inputs.size(), {});
  json ins = json::array();
  for (size_t j = 0; j < inputs.size(); ++j) {
    json vals = json::array();
    for (int k = 0; k < plan.samples; ++k) {
      plan.values[j].push_back(input_value(inputs[j], u[static_cast<size_t>(k)][j]));
      vals.push_back(plan.values[j].back());
    }
    json o = {{"pointer", inputs[j].pointer}};
    if (inputs[j].categorical) {
      o["levels"] = inputs[j].levels;
    } else {
      o["min"] = inputs[j].min;
      o["max"] = inputs[j].max;
    }
    o["values"] = vals;
    ins.push_back(o);
  }
  plan.normalized = {{"design", "latin_hypercube"},
                     {"samples", plan.samples},
                     {"seed", plan.seed},
                     {"inputs", ins}};
  return plan;
}

double apply_sample_to_json(const RobustnessPlan& plan, int k, json& spec) {
  double step = 1.0;
  for (size_t j = 0; j < plan.inputs.size(); ++j) {
    const std::string& p = plan.inputs[j].pointer;
    const json& v = plan.values[j][static_cast<size_t>(k)];
    if (p == kStepFactorPointer) {
      step = v.get<double>();
    } else if (p == kAdvanceScalePointer) {
      if (spec.contains("motion") && spec["motion"].is_array())
        for (auto& pt : spec["motion"])
          if (pt.is_object() && pt.contains("velocity_mm_s") && pt["velocity_mm_s"].is_number())
            pt["velocity_mm_s"] = pt["velocity_mm_s"].get<double>() * v.get<double>();
    } else {
      spec[json::json_pointer(p)] = v;
    }
  }
  return step;
}

double quantile_sorted(const std::vector<double>& x, double p) {
  if (x.empty()) return std::nan("");
  const double h = (static_cast<double>(x.size()) - 1.0) * p;
  const auto lo = static_cast<size_t>(std::floor(h));
  const size_t hi = std::min(lo + 1, x.size() - 1);
  return x[lo] + (h - static_cast<double>(lo)) * (x[hi] - x[lo]);
}

std::optional<BandStats> band_stats(const std::vector<std::optional<double>>& values) {
  std::vector<double> x;
  for (const auto& v : values)
    if (v) x.push_back(*v);
  if (x.empty()) return std::nullopt;
  std::sort(x.begin(), x.end());
  BandStats b;
  b.n = static_cast<int>(x.size());
  b.median = quantile_sorted(x, 0.5);
  b.p05 = quantile_sorted(x, 0.05);
  b.p95 = quantile_sorted(x, 0.95);
  b.min = x.front();
  b.max = x.back();
  return b;
}

json band_json(const std::vector<std::optional<double>>& values) {
  json vals = json::array();
  for (const auto& v : values) vals.push_back(v ? json(*v) : json(nullptr));
  const auto b = band_stats(values);
  auto num = [&](double BandStats::*f) { return b ? json((*b).*f) : json(nullptr); };
  return {{"n", b ? b->n : 0},
          {"median", num(&BandStats::median)},
          {"p05", num(&BandStats::p05)},
          {"p95", num(&BandStats::p95)},
          {"min", num(&BandStats::min)},
          {"max", num(&BandStats::max)},
          {"values", vals}};
}

std::vector<double> average_ranks(const std::vector<double>& x) {
  std::vector<size_t> idx(x.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::stable_sort(idx.begin(), idx.end(), [&](size_t a, size_t b) { return x[a] < x[b]; });
  std::vector<double> r(x.size());
  for (size_t i = 0; i < idx.size();) {
    size_t j = i;
    while (j + 1 < idx.size() && x[idx[j + 1]] == x[idx[i]]) ++j;
    const double avg = 0.5 * static_cast<double>(i + j) + 1.0;  // ranks i+1..j+1
    for (size_t t = i; t <= j; ++t) r[idx[t]] = avg;
    i = j + 1;
  }
  return r;
}

std::optional<double> spearman(const std::vector<std::optional<double>>& x,
                               const std::vector<std::optional<double>>& y) {
  std::vector<double> a, b;
  for (size_t i = 0; i < std::min(x.size(), y.size()); ++i)
    if (x[i] && y[i]) {
      a.push_back(*x[i]);
      b.push_back(*y[i]);
    }
  if (a.size() < 3) return std::nullopt;
  const auto ra = average_ranks(a), rb = average_ranks(b);
  const double n = static_cast<double>(ra.size());
  const double ma = std::accumulate(ra.begin(), ra.end(), 0.0) / n;
  const double mb = std::accumulate(rb.begin(), rb.end(), 0.0) / n;
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < ra.size(); ++i) {
    sab += (ra[i] - ma) * (rb[i] - mb);
    saa += (ra[i] - ma) * (ra[i] - ma);
    sbb += (rb[i] - mb) * (rb[i] - mb);
  }
  if (saa <= 0 || sbb <= 0) return std::nullopt;
  return sab / std::sqrt(saa * sbb);
}

json robustness_summary(const json& rob, const std::vector<std::string>& scopes,
                        const std::vector<double>& betas, const std::string& reference,
                        const std::vector<RobustRun>& runs) {
  const int n = rob.value("samples", 0);
  const json inputs = rob.value("inputs", json::array());
  // Each input's per-sample values as numbers for the rank correlation (a categorical input by
  // its level's index: the order in which its values are listed).
  std::vector<std::vector<std::optional<double>>> xs;
  for (const auto& in : inputs) {
    std::vector<std::optional<double>> x(static_cast<size_t>(n));
    const json vals = in.value("values", json::array());
    const json levels = in.value("levels", json::array());
    for (int k = 0; k < n && k < static_cast<int>(vals.size()); ++k) {
      const json& v = vals[static_cast<size_t>(k)];
      if (levels.is_array() && !levels.empty()) {
        for (size_t l = 0; l < levels.size(); ++l)
          if (levels[l] == v) x[static_cast<size_t>(k)] = static_cast<double>(l);
      } else if (v.is_number()) {
        x[static_cast<size_t>(k)] = v.get<double>();
      }
    }
    xs.push_back(x);
  }
  auto find = [&](int k, const std::string& s, double b) -> const RobustRun* {
    for (const auto& r : runs)
      if (r.sample == k && r.scope == s && std::fabs(r.beta_deg - b) < 1e-9) return &r;
    return nullptr;
  };
  using Series = std::vector<std::optional<double>>;
  bool complete = true;
  json rows = json::array();
  // Per sample, the rows trend_criteria reads (difference_mm, drive_stop_difference_mm).
  std::vector<json> sample_rows(static_cast<size_t>(n), json::array());
  for (double b : betas) {
    json fd = json::object(), diff = json::object(), sdiff = json::object();
    json sens_fd = json::object(), sens_diff = json::object();
    std::vector<json> srow(static_cast<size_t>(n));
    for (int k = 0; k < n; ++k)
      srow[static_cast<size_t>(k)] = {{"beta_deg", b},
                                      {"difference_mm", json::object()},
                                      {"drive_stop_difference_mm", json::object()}};
    for (const auto& s : scopes) {
      Series f(static_cast<size_t>(n)), d(static_cast<size_t>(n)), sd(static_cast<size_t>(n));
      for (int k = 0; k < n; ++k) {
        const RobustRun* r = find(k, s, b);
        const RobustRun* ref = find(k, reference, b);
        if (!r || !r->final_deformation_mm) complete = false;
        if (!r) continue;
        const auto K = static_cast<size_t>(k);
        f[K] = r->final_deformation_mm;
        if (s != reference && ref) {
          if (r->final_deformation_mm && ref->final_deformation_mm)
            d[K] = *r->final_deformation_mm - *ref->final_deformation_mm;
          if (r->drive_stop_mm && ref->drive_stop_mm)
            sd[K] = *r->drive_stop_mm - *ref->drive_stop_mm;
        }
        if (s != reference) {
          srow[K]["difference_mm"][s] = d[K] ? json(*d[K]) : json(nullptr);
          srow[K]["drive_stop_difference_mm"][s] = sd[K] ? json(*sd[K]) : json(nullptr);
        }
      }
      fd[s] = band_json(f);
      auto sens = [&](const Series& y) {
        // A cell constant to the table's resolution (range under kTrendToleranceMm, e.g. every
        // β = 0 difference at 1e-12 mm) has no ranks to correlate: its ρ is null, not the rank
        // order of round-off.
        const auto band = band_stats(y);
        const bool flat = !band || band->max - band->min < kTrendToleranceMm;
        json arr = json::array();
        for (size_t j = 0; j < xs.size(); ++j) {
          const auto rho = flat ? std::nullopt : spearman(xs[j], y);
          int pairs = 0;
          for (size_t k = 0; k < y.size(); ++k) pairs += xs[j][k] && y[k] ? 1 : 0;
          arr.push_back({{"pointer", inputs[j].value("pointer", "")},
                         {"spearman", rho ? json(*rho) : json(nullptr)},
                         {"n", pairs}});
        }
        return arr;
      };
      sens_fd[s] = sens(f);
      if (s != reference) {
        diff[s] = band_json(d);
        sdiff[s] = band_json(sd);
        sens_diff[s] = sens(d);
      }
    }
    for (int k = 0; k < n; ++k)
      sample_rows[static_cast<size_t>(k)].push_back(srow[static_cast<size_t>(k)]);
    rows.push_back(
        {{"beta_deg", b},
         {"final_deformation_mm", fd},
         {"difference_mm", diff},
         {"drive_stop_difference_mm", sdiff},
         {"sensitivity", {{"final_deformation_mm", sens_fd}, {"difference_mm", sens_diff}}}});
  }
  // The trend criteria of the table (trend_criteria) on each sample's own Table I.
  json trend = json::object();
  if (reference == "SDC" && n > 0) {
    struct Count {
      std::string id, scope, description;
      int known = 0, holding = 0;
    };
    std::map<std::string, std::vector<Count>> counts;
    for (int k = 0; k < n; ++k) {
      const json t = trend_criteria(sample_rows[static_cast<size_t>(k)], reference);
      for (const char* obs : {"final", "drive_stop"}) {
        if (!t["observables"].contains(obs)) continue;
        auto& list = counts[obs];
        for (const auto& c : t["observables"][obs]["criteria"]) {
          const std::string id = c["id"], scope = c["scope"];
          auto it = std::find_if(list.begin(), list.end(),
                                 [&](const Count& x) { return x.id == id && x.scope == scope; });
          if (it == list.end()) {
            list.push_back({id, scope, c["description"], 0, 0});
            it = list.end() - 1;
          }
          if (c["holds"].is_boolean()) {
            ++it->known;
            if (c["holds"].get<bool>()) ++it->holding;
          }
        }
      }
    }
    for (const auto& [obs, list] : counts) {
      json arr = json::array();
      for (const auto& c : list)
        arr.push_back({{"id", c.id},
                       {"scope", c.scope},
                       {"description", c.description},
                       {"samples_known", c.known},
                       {"samples_holding", c.holding},
                       {"fraction_holds",
                        c.known ? json(static_cast<double>(c.holding) / c.known) : json(nullptr)}});
      trend[obs] = arr;
    }
  }
  json warned_cells = json::array(), failed = json::array();
  int warned_runs = 0, failed_runs = 0;
  for (int k = 0; k < n; ++k)
    for (double b : betas)
      for (const auto& s : scopes) {
        const RobustRun* r = find(k, s, b);
        if (!r) continue;
        if (!r->warnings.empty()) {
          ++warned_runs;
          warned_cells.push_back(
              {{"sample", k}, {"beta_deg", b}, {"scope", s}, {"warnings", r->warnings}});
        }
        if (r->finished && !r->final_deformation_mm) {
          ++failed_runs;
          failed.push_back({{"sample", k}, {"beta_deg", b}, {"scope", s}});
        }
      }
  return {{"design", rob.value("design", "latin_hypercube")},
          {"samples", n},
          {"seed", rob.value("seed", json(nullptr))},
          {"inputs", inputs},
          {"sensitivity_measure", "spearman"},
          {"complete", complete},
          {"rows", rows},
          {"trend", trend},
          {"warned",
           {{"runs", n * static_cast<int>(betas.size() * scopes.size())},
            {"runs_warned", warned_runs},
            {"runs_failed", failed_runs},
            {"cells", warned_cells},
            {"failed", failed}}}};
}

}  // namespace colonsim::jobs
