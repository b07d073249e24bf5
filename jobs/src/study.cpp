#include "colonsim/jobs/study.hpp"

#include "colonsim/jobs/robustness.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <limits>
#include <map>
#include <set>

namespace colonsim::jobs {

using nlohmann::json;

namespace {

/// He, Bai & Zhou 2019, Table I: difference of final transverse deformation to SDC, cm -> mm.
const std::map<int, std::map<std::string, double>> kPaperDifferenceMm = {
    {0, {{"UTC", 3.7}, {"PDC", 13.0}}},
    {30, {{"UTC", -16.7}, {"PDC", 1.2}}},
    {45, {{"UTC", -48.5}, {"PDC", -10.8}}}};

const std::set<std::string> kShared = {"material", "mesh",           "colon",
                                       "motion",   "release_time_s", "end_time_s",
                                       "contact",  "numerics",       "output"};

}  // namespace

std::vector<size_t> longest_first_order(const std::vector<RunShape>& runs) {
  std::vector<size_t> order(runs.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    const RunShape& x = runs[a];
    const RunShape& y = runs[b];
    const bool bent_x = x.beta_deg > 0.0, bent_y = y.beta_deg > 0.0;
    if (bent_x != bent_y) return bent_x;
    if (x.diameter_m != y.diameter_m) return x.diameter_m > y.diameter_m;
    return x.beta_deg > y.beta_deg;
  });
  return order;
}

double replica_step_factor(int k) {
  return 1.0 - 0.05 * k;
}

std::vector<double> study_step_factors(int replicas, bool step_convergence) {
  if (step_convergence) return {kStepConvergenceFactors.begin(), kStepConvergenceFactors.end()};
  std::vector<double> f;
  for (int k = 0; k < std::max(replicas, 1); ++k) f.push_back(replica_step_factor(k));
  return f;
}

std::optional<std::string> apply_step_factor(NumericsSpec& numerics, double f,
                                             const std::string& what) {
  if (numerics.dt_safety * f < kMinDtSafety * (1.0 - 1e-12)) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "%s would run with dt_safety %.4g × %.2f = %.4g, below the minimum %.2g",
                  what.c_str(), numerics.dt_safety, f, numerics.dt_safety * f, kMinDtSafety);
    return std::string(buf);
  }
  numerics.dt_safety *= f;
  numerics.mass_scaling_dt_s *= f;  // 0 (off) stays 0
  return std::nullopt;
}

std::optional<std::string> apply_replica(NumericsSpec& numerics, int k) {
  return apply_step_factor(numerics, replica_step_factor(k), "replica " + std::to_string(k));
}

StepVerdict step_convergence_verdict(const std::vector<std::optional<double>>& values) {
  StepVerdict v;
  if (values.size() < 2 || !values.front() || !values.back()) return v;
  const double coarse = *values.front(), fine = *values.back();
  v.spread_mm = std::fabs(coarse - fine);
  v.tolerance_mm = std::max(kStepConvergenceRelTol * std::fabs(fine), kStepConvergenceAbsTolMm);
  bool all = true;
  for (const auto& x : values) all = all && x.has_value();
  if (all) v.converged = *v.spread_mm <= *v.tolerance_mm;
  return v;
}

json step_convergence_cell(const std::vector<std::optional<double>>& values) {
  json vals = json::array();
  for (const auto& x : values) vals.push_back(x ? json(*x) : json(nullptr));
  const StepVerdict v = step_convergence_verdict(values);
  auto opt = [](const auto& o) { return o ? json(*o) : json(nullptr); };
  return {{"values", vals},
          {"spread_mm", opt(v.spread_mm)},
          {"tolerance_mm", opt(v.tolerance_mm)},
          {"converged", opt(v.converged)}};
}

json step_convergence_row(const ReplicaValues& final_mm, const std::string& reference) {
  const std::size_t n = kStepConvergenceFactors.size();
  auto at = [&](const std::string& s, std::size_t k) -> std::optional<double> {
    const auto it = final_mm.find(s);
    if (it == final_mm.end() || k >= it->second.size()) return std::nullopt;
    return it->second[k];
  };
  json fin = json::object(), diff = json::object();
  for (const auto& [s, v] : final_mm) {
    std::vector<std::optional<double>> f(n), d(n);
    for (std::size_t k = 0; k < n; ++k) {
      f[k] = at(s, k);
      const auto r = at(reference, k);
      if (f[k] && r) d[k] = *f[k] - *r;
    }
    fin[s] = step_convergence_cell(f);
    if (s != reference) diff[s] = step_convergence_cell(d);
  }
  return {{"step_factor", kStepConvergenceFactors},
          {"final_deformation_mm", fin},
          {"difference_mm", diff}};
}

json step_convergence_summary(const json& rows) {
  int total = 0, converged = 0;
  json failed = json::array(), unknown = json::array();
  if (rows.is_array())
    for (const auto& row : rows) {
      if (!row.is_object() || !row.contains("step_convergence")) continue;
      const json& cells = row["step_convergence"].value("difference_mm", json::object());
      for (const auto& [scope, c] : cells.items()) {
        ++total;
        const json& ok = c.value("converged", json());
        if (ok.is_boolean() && ok.get<bool>()) {
          ++converged;
        } else if (ok.is_boolean()) {
          failed.push_back({{"beta_deg", row.value("beta_deg", json())},
                            {"scope", scope},
                            {"spread_mm", c.value("spread_mm", json())},
                            {"tolerance_mm", c.value("tolerance_mm", json())}});
        } else {
          unknown.push_back({{"beta_deg", row.value("beta_deg", json())}, {"scope", scope}});
        }
      }
    }
  json all = !failed.empty()                  ? json(false)
             : !unknown.empty() || total == 0 ? json(nullptr)
                                              : json(true);
  return {{"field", "difference_mm"},
          {"step_factor", kStepConvergenceFactors},
          {"relative_tolerance", kStepConvergenceRelTol},
          {"absolute_tolerance_mm", kStepConvergenceAbsTolMm},
          {"cells_total", total},
          {"cells_converged", converged},
          {"cells_not_converged", failed},
          {"cells_unknown", unknown},
          {"converged", all}};
}

namespace {

json spread(const std::vector<std::optional<double>>& values) {
  json vals = json::array();
  double sum = 0.0, lo = 0.0, hi = 0.0;
  int n = 0;
  for (const auto& v : values) {
    vals.push_back(v ? json(*v) : json(nullptr));
    if (!v) continue;
    lo = n ? std::min(lo, *v) : *v;
    hi = n ? std::max(hi, *v) : *v;
    sum += *v;
    ++n;
  }
  if (n == 0)
    return {
        {"mean", nullptr}, {"min", nullptr}, {"max", nullptr}, {"sd", nullptr}, {"values", vals}};
  const double mean = sum / n;
  double ss = 0.0;  // mm², sum of squared deviations
  for (const auto& v : values)
    if (v) ss += (*v - mean) * (*v - mean);
  return {{"mean", mean},
          {"min", lo},
          {"max", hi},
          {"sd", n > 1 ? json(std::sqrt(ss / (n - 1))) : json(nullptr)},
          {"values", vals}};
}

}  // namespace

json replica_summary(int n, const ReplicaValues& final_mm, const ReplicaValues& max_mm,
                     const ReplicaValues& stop_mm, const std::string& reference) {
  return replica_summary(study_step_factors(n, false), final_mm, max_mm, stop_mm, reference);
}

json replica_summary(const std::vector<double>& step_factors, const ReplicaValues& final_mm,
                     const ReplicaValues& max_mm, const ReplicaValues& stop_mm,
                     const std::string& reference) {
  const int n = static_cast<int>(step_factors.size());
  const json steps = step_factors;
  json fin = json::object(), diff = json::object(), mdiff = json::object();
  json sdiff = json::object();
  auto at = [](const ReplicaValues& m, const std::string& s, int k) -> std::optional<double> {
    const auto it = m.find(s);
    if (it == m.end() || k >= static_cast<int>(it->second.size())) return std::nullopt;
    return it->second[k];
  };
  // Replica-wise scope minus reference of one observable.
  auto minus_ref = [&](const ReplicaValues& m, const std::string& s) {
    std::vector<std::optional<double>> d(n);
    for (int k = 0; k < n; ++k) {
      const auto a = at(m, s, k), r = at(m, reference, k);
      if (a && r) d[k] = *a - *r;
    }
    return spread(d);
  };
  for (const auto& [s, v] : final_mm) {
    std::vector<std::optional<double>> f(n);
    for (int k = 0; k < n; ++k) f[k] = at(final_mm, s, k);
    fin[s] = spread(f);
    if (s != reference) {
      diff[s] = minus_ref(final_mm, s);
      mdiff[s] = minus_ref(max_mm, s);
      sdiff[s] = minus_ref(stop_mm, s);
    }
  }
  return {{"n", n},
          {"step_factor", steps},
          {"final_deformation_mm", fin},
          {"difference_mm", diff},
          {"max_difference_mm", mdiff},
          {"drive_stop_difference_mm", sdiff}};
}

namespace {

/// A Table I cell of one observable: index into the β-sorted rows and scope; row < 0 is 0 mm.
struct Cell {
  int row = -1;
  std::string scope;
};
/// A comparison a < b that a criterion needs.
struct Less {
  Cell a, b;
};

/// r[k1][k2]... when every level is an object holding the key; nullptr otherwise.
const json* dig(const json& r, std::initializer_list<const char*> keys) {
  const json* p = &r;
  for (const char* k : keys) {
    if (!p->is_object() || !p->contains(k)) return nullptr;
    p = &(*p)[k];
  }
  return p;
}

/// mm, the plain cell (replica < 0) or replica k's value; nullopt when it has none.
std::optional<double> cell_value(const std::vector<json>& rows, const std::string& field,
                                 const Cell& c, int replica) {
  if (c.row < 0) return 0.0;
  const json& r = rows[static_cast<size_t>(c.row)];
  const json* v = replica < 0 ? dig(r, {field.c_str(), c.scope.c_str()})
                              : dig(r, {"replicas", field.c_str(), c.scope.c_str(), "values"});
  if (v && replica >= 0) {
    if (!v->is_array() || replica >= static_cast<int>(v->size())) return std::nullopt;
    v = &(*v)[static_cast<size_t>(replica)];
  }
  if (!v || !v->is_number()) return std::nullopt;
  return v->get<double>();
}

/// Verdict of comparisons that all must hold: the smallest b − a over those with both cells,
/// false once one of them fails, null while one is missing and none fails.
struct Verdict {
  std::optional<bool> holds;
  std::optional<double> margin_mm;
};
Verdict verdict(const std::vector<json>& rows, const std::string& field,
                const std::vector<Less>& comps, int replica) {
  double margin = std::numeric_limits<double>::infinity();
  bool missing = comps.empty(), any = false;
  for (const auto& q : comps) {
    const auto a = cell_value(rows, field, q.a, replica);
    const auto b = cell_value(rows, field, q.b, replica);
    if (!a || !b) {
      missing = true;
      continue;
    }
    margin = std::min(margin, *b - *a);
    any = true;
  }
  Verdict v;
  if (any) v.margin_mm = margin;
  if (any && margin <= kTrendToleranceMm)
    v.holds = false;
  else if (!missing)
    v.holds = true;
  return v;
}

json evaluate(const std::vector<json>& rows, const std::string& field,
              const std::vector<Less>& comps, int n) {
  const Verdict v = verdict(rows, field, comps, -1);
  json c = {{"holds", v.holds ? json(*v.holds) : json(nullptr)},
            {"margin_mm", v.margin_mm ? json(*v.margin_mm) : json(nullptr)}};
  if (n <= 1) return c;
  // Over the replicas with every cell: how many hold, and whether every comparison's replica
  // ranges are apart by more than the tolerance.
  std::vector<int> known;
  int holding = 0;
  for (int k = 0; k < n; ++k) {
    bool all = !comps.empty();
    for (const auto& q : comps)
      all = all && cell_value(rows, field, q.a, k) && cell_value(rows, field, q.b, k);
    if (!all) continue;
    known.push_back(k);
    if (verdict(rows, field, comps, k).holds.value_or(false)) ++holding;
  }
  bool resolved = known.size() >= 2;
  for (const auto& q : comps) {
    if (!resolved) break;
    double alo = 0, ahi = 0, blo = 0, bhi = 0;
    for (size_t i = 0; i < known.size(); ++i) {
      const double x = *cell_value(rows, field, q.a, known[i]);
      const double y = *cell_value(rows, field, q.b, known[i]);
      alo = i ? std::min(alo, x) : x;
      ahi = i ? std::max(ahi, x) : x;
      blo = i ? std::min(blo, y) : y;
      bhi = i ? std::max(bhi, y) : y;
    }
    resolved = ahi + kTrendToleranceMm < blo || alo > bhi + kTrendToleranceMm;
  }
  c["replicas"] = n;
  c["replicas_known"] = static_cast<int>(known.size());
  c["replicas_holding"] = known.empty() ? json(nullptr) : json(holding);
  c["resolved"] = known.size() >= 2 ? json(resolved) : json(nullptr);
  return c;
}

std::string deg(double b) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g°", b);
  return buf;
}

}  // namespace

json trend_criteria(const json& rows_in, const std::string& reference) {
  json out = {{"source", "He, Bai & Zhou 2019, Table I; trend criteria in docs/reproduction.md"},
              {"reference", reference},
              {"applicable", reference == "SDC"},
              {"observables", json::object()}};
  if (reference != "SDC") {
    out["reason"] =
        "the paper's claim is about the small calibres against the SDC; the study's "
        "reference is " +
        reference;
    return out;
  }
  std::vector<json> rows;
  if (rows_in.is_array())
    for (const auto& r : rows_in)
      if (r.is_object() && r.contains("beta_deg") && r["beta_deg"].is_number()) rows.push_back(r);
  std::stable_sort(rows.begin(), rows.end(), [](const json& a, const json& b) {
    return a["beta_deg"].get<double>() < b["beta_deg"].get<double>();
  });
  std::vector<std::string> scopes;  // the paper's order
  for (const char* s : {"UTC", "PDC"})
    for (const auto& r : rows)
      if (dig(r, {"difference_mm", s})) {
        scopes.emplace_back(s);
        break;
      }
  int n = 1;
  for (const auto& r : rows)
    if (const json* k = dig(r, {"replicas", "n"}); k && k->is_number_integer())
      n = std::max(n, k->get<int>());
  const int last = static_cast<int>(rows.size()) - 1;
  std::string path;
  for (const auto& r : rows) path += (path.empty() ? "" : " → ") + deg(r["beta_deg"].get<double>());
  const std::string at_last = last >= 0 ? deg(rows[last]["beta_deg"].get<double>()) : "";
  bool paper = !rows.empty();
  for (const auto& r : rows) paper = paper && r.contains("paper_difference_mm");

  for (const auto& observable :
       std::vector<std::pair<std::string, std::string>>{{"final", "difference_mm"},
                                                        {"drive_stop", "drive_stop_difference_mm"},
                                                        {"max", "max_difference_mm"},
                                                        {"paper", "paper_difference_mm"}}) {
    const std::string& name = observable.first;
    const std::string& field = observable.second;
    if (name == "paper" && !paper) continue;
    const int reps = name == "paper" ? 1 : n;
    json criteria = json::array();
    auto add = [&](const std::string& id, const std::string& scope, const std::string& text,
                   const std::vector<Less>& comps) {
      json c = evaluate(rows, field, comps, reps);
      c["id"] = id;
      c["scope"] = scope;
      c["description"] = text;
      criteria.push_back(c);
    };
    for (const auto& s : scopes) {
      std::vector<Less> falls;
      falls.reserve(static_cast<size_t>(std::max(last, 0)));
      for (int i = 0; i < last; ++i) falls.push_back({{i + 1, s}, {i, s}});
      std::string falls_text = s;
      falls_text.append(" − SDC falls as β grows (").append(path).append(")");
      add("falls_with_beta", s, falls_text, falls);
      std::string sign_text = s;
      sign_text.append(" − SDC < 0 at β = ").append(at_last);
      add("negative_at_largest_beta", s, sign_text, {{{last, s}, {}}});
    }
    if (scopes.size() == 2)
      add("utc_below_pdc", "UTC,PDC", "UTC − SDC < PDC − SDC at β = " + at_last,
          {{{last, "UTC"}, {last, "PDC"}}});
    bool any_false = false, any_null = criteria.empty(), resolved = !criteria.empty();
    bool resolved_null = criteria.empty();
    for (const auto& c : criteria) {
      any_null = any_null || c["holds"].is_null();
      any_false = any_false || c["holds"] == false;
      if (reps > 1) {
        resolved_null = resolved_null || c["resolved"].is_null();
        resolved = resolved && c["resolved"] == true;
      }
    }
    json o = {{"field", field},
              {"holds", any_false  ? json(false)
                        : any_null ? json(nullptr)
                                   : json(true)},
              {"criteria", criteria}};
    if (reps > 1) o["resolved"] = resolved_null ? json(nullptr) : json(resolved);
    out["observables"][name] = o;
  }
  return out;
}

std::string study_scope_label(const json& entry) {
  if (entry.is_string()) return entry.get<std::string>();
  if (entry.is_object() && entry.contains("name") && entry["name"].is_string())
    return entry["name"].get<std::string>();
  return "";
}

namespace {

/// A custom scope's label: 1 to 32 of [A-Za-z0-9._+-], and not a preset's name (a column "UTC"
/// that is not the UTC would mislabel Table I and the paper's values).
std::string label_error(const json& name) {
  if (!name.is_string()) return "must be a string naming the scope in Table I";
  const std::string n = name.get<std::string>();
  if (n.empty() || n.size() > 32 ||
      n.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789._+-") !=
          std::string::npos)
    return "must be 1 to 32 letters, digits or . _ + -";
  if (scope_preset(n)) return "is a preset's name; give the preset as the string \"" + n + "\"";
  return "";
}

/// The job body's "scope" for a study scope entry: the preset name, or the object without
/// "name".
json job_scope(const json& entry) {
  if (!entry.is_object()) return entry;
  json o = entry;
  o.erase("name");
  return o;
}

}  // namespace

namespace {

/// Sample k's inputs as text, for an error message: "/colon/wall_thickness_mm = 2.1, ...".
std::string sample_text(const RobustnessPlan& plan, int k) {
  std::string t;
  for (size_t j = 0; j < plan.inputs.size(); ++j)
    t += (j ? ", " : "") + plan.inputs[j].pointer + " = " +
         plan.values[j][static_cast<size_t>(k)].dump();
  return t;
}

/// The robustness plan of a study request, or nullopt with errors: the "robustness" member
/// (with the he2019-robustness preset's inputs as its defaults) checked against the study's
/// first job, then every input's ends (each categorical value) against every job of the study,
/// so that a range the job spec refuses names its end: /robustness/vary/i/min or /max.
std::optional<RobustnessPlan> robustness_plan(const json& body, const std::string& preset,
                                              const json& base, const json& scopes,
                                              const json& betas,
                                              const CalibrationResolver& resolver,
                                              std::vector<FieldError>& e) {
  std::vector<json> specs;  // normalized job spec of every (scope, β)
  std::set<std::pair<std::string, std::string>> seen;
  for (std::size_t si = 0; si < scopes.size(); ++si)
    for (const auto& b : betas) {
      json job = base;
      job["scope"] = job_scope(scopes[si]);
      job["beta_deg"] = b;
      SpecParse p = parse_job_spec(job, resolver);
      for (auto fe : p.errors) {
        if (fe.pointer == "/scope" || fe.pointer.rfind("/scope/", 0) == 0)
          fe.pointer = "/scopes/" + std::to_string(si) + fe.pointer.substr(6);
        if (seen.insert({fe.pointer, fe.message}).second) e.push_back(fe);
      }
      if (p.ok()) specs.push_back(spec_to_json(p.spec));
    }
  if (!e.empty() || specs.empty()) return std::nullopt;
  const std::vector<RobustInput> defaults =
      preset == "he2019-robustness" ? he2019_robustness_inputs() : std::vector<RobustInput>{};
  const json member = body.value("robustness", json::object());
  auto plan = parse_robustness(member, specs.front(), defaults, e);
  if (!plan) return std::nullopt;
  // Where an input was given: its "vary" entry, or the preset that brought it.
  auto where = [&](const std::string& pointer) {
    const json vary = member.is_object() ? member.value("vary", json::array()) : json::array();
    for (std::size_t i = 0; i < vary.size(); ++i)
      if (vary[i].is_object() && vary[i].value("pointer", "") == pointer)
        return "/robustness/vary/" + std::to_string(i);
    return std::string("/preset");
  };
  auto refuse = [&](const std::string& at, const std::string& msg) {
    if (seen.insert({at, msg}).second) e.push_back({at, msg});
  };
  for (const auto& in : plan->inputs) {
    std::vector<std::pair<std::string, json>> ends;
    if (in.categorical) {
      for (std::size_t l = 0; l < in.levels.size(); ++l)
        ends.emplace_back("/values/" + std::to_string(l), in.levels[l]);
    } else {
      ends = {{"/min", in.min}, {"/max", in.max}};
    }
    for (const auto& [end, value] : ends) {
      const std::string at = where(in.pointer) == "/preset" ? "/preset" : where(in.pointer) + end;
      for (const auto& sj : specs) {
        RobustnessPlan one;
        one.inputs = {in};
        one.values = {{value}};
        json probe = sj;
        const double step = apply_sample_to_json(one, 0, probe);
        SpecParse p = parse_job_spec(probe, resolver);
        for (const auto& fe : p.errors)
          refuse(at, in.pointer + " = " + value.dump() + " is refused by the job spec at scope " +
                         sj["scope"].dump() + ", beta " + sj["beta_deg"].dump() + ": " +
                         fe.pointer + ": " + fe.message);
        if (p.ok())
          if (auto err =
                  apply_step_factor(p.spec.numerics, step, in.pointer + " = " + value.dump()))
            refuse(at, *err);
      }
    }
  }
  if (!e.empty()) return std::nullopt;
  return plan;
}

}  // namespace

StudyParse parse_study_request(const json& body, const CalibrationResolver& resolver) {
  StudyParse r;
  auto& e = r.errors;
  if (!body.is_object()) {
    e.push_back({"", "the study must be a JSON object"});
    return r;
  }
  for (const auto& [k, v] : body.items()) {
    if (k != "preset" && k != "scopes" && k != "betas_deg" && k != "reference" && k != "replicas" &&
        k != "step_convergence" && k != "robustness" && !kShared.count(k))
      e.push_back({"/" + k, "unknown field"});
  }
  json scopes = json::array({"UTC", "PDC", "SDC"});
  json betas = json::array({0, 30, 45});
  std::string preset;
  if (body.contains("preset")) {
    const json& p = body["preset"];
    if (!p.is_string() ||
        (p.get<std::string>() != "he2019-table1" && p.get<std::string>() != "he2019-robustness")) {
      e.push_back({"/preset", "unknown preset; use \"he2019-table1\" or \"he2019-robustness\""});
    } else {
      // he2019-robustness: the scopes and angles of he2019-table1, and a robustness study over
      // he2019_robustness_inputs() unless "robustness" says otherwise.
      preset = p.get<std::string>();
    }
    if (body.contains("scopes")) e.push_back({"/scopes", "not allowed together with preset"});
    if (body.contains("betas_deg")) e.push_back({"/betas_deg", "not allowed together with preset"});
  } else {
    if (!body.contains("scopes")) e.push_back({"/scopes", "is required (or give a preset)"});
    if (!body.contains("betas_deg")) e.push_back({"/betas_deg", "is required (or give a preset)"});
  }
  if (body.contains("scopes") && preset.empty()) {
    const json& s = body["scopes"];
    if (!s.is_array() || s.empty() || s.size() > 10) {
      e.push_back({"/scopes", "must be an array of 1 to 10 scopes (preset names or objects)"});
    } else {
      std::set<std::string> seen;
      for (std::size_t i = 0; i < s.size(); ++i) {
        const std::string ptr = "/scopes/" + std::to_string(i);
        if (s[i].is_object()) {
          if (!s[i].contains("name")) {
            e.push_back({ptr + "/name", "is required: the scope's label in Table I"});
            continue;
          }
          if (const std::string why = label_error(s[i]["name"]); !why.empty()) {
            e.push_back({ptr + "/name", why});
            continue;
          }
          // Its other fields are a job's scope object, checked with each job below.
        } else if (!s[i].is_string() || !scope_preset(s[i].get<std::string>())) {
          e.push_back({ptr, "must be UTC, PDC, SDC or an object {\"name\", \"diameter_mm\", ...}"});
          continue;
        }
        if (!seen.insert(study_scope_label(s[i])).second)
          e.push_back({s[i].is_object() ? ptr + "/name" : ptr, "duplicate scope"});
      }
      scopes = s;
    }
  }
  if (body.contains("betas_deg") && preset.empty()) {
    const json& b = body["betas_deg"];
    if (!b.is_array() || b.empty() || b.size() > 20) {
      e.push_back({"/betas_deg", "must be an array of 1 to 20 angles in degrees"});
    } else {
      std::set<double> seen;
      for (std::size_t i = 0; i < b.size(); ++i) {
        const std::string ptr = "/betas_deg/" + std::to_string(i);
        if (!b[i].is_number() || !std::isfinite(b[i].get<double>()) || b[i].get<double>() < 0 ||
            b[i].get<double>() > 60) {
          e.push_back({ptr, "must be a number between 0 and 60"});
        } else if (!seen.insert(b[i].get<double>()).second) {
          e.push_back({ptr, "duplicate angle"});
        }
      }
      betas = b;
    }
  }
  if (body.contains("replicas")) {
    const json& n = body["replicas"];
    if (!n.is_number_integer() || n.get<long long>() < 1 || n.get<long long>() > kMaxReplicas) {
      e.push_back({"/replicas", "must be an integer from 1 to " + std::to_string(kMaxReplicas)});
    } else {
      r.replicas = n.get<int>();
    }
  }
  if (body.contains("step_convergence")) {
    const json& sc = body["step_convergence"];
    if (!sc.is_boolean()) {
      e.push_back({"/step_convergence", "must be true or false"});
    } else if (sc.get<bool>() && body.contains("replicas")) {
      // Both set the replicas' steps: step_convergence runs its own three.
      e.push_back({"/step_convergence",
                   "not allowed together with replicas (step_convergence runs every cell at the "
                   "step × 1, 0.75 and 0.5)"});
    } else if (sc.get<bool>()) {
      r.step_convergence = true;
      r.replicas = static_cast<int>(kStepConvergenceFactors.size());
    }
  }
  const bool robust = body.contains("robustness") || preset == "he2019-robustness";
  if (robust && (body.contains("replicas") || r.step_convergence))
    e.push_back({body.contains("replicas") ? "/replicas" : "/step_convergence",
                 "not allowed together with a robustness study (its samples vary the time step "
                 "through /study/step_factor)"});
  r.step_factors = study_step_factors(r.replicas, r.step_convergence);
  if (!e.empty()) return r;

  r.reference = "SDC";
  if (body.contains("reference")) {
    const json& ref = body["reference"];
    bool found = false;
    if (ref.is_string())
      for (const auto& s : scopes) found = found || study_scope_label(s) == ref.get<std::string>();
    if (!found) {
      e.push_back({"/reference", "must be one of the study's scopes"});
      return r;
    }
    r.reference = ref.get<std::string>();
  } else {
    bool has_sdc = false;
    for (const auto& s : scopes) has_sdc = has_sdc || s == "SDC";
    if (!has_sdc) r.reference = study_scope_label(scopes[0]);
  }

  json base = json::object();
  for (const auto& k : kShared)
    if (body.contains(k)) base[k] = body[k];
  if (!base.contains("material")) base["material"] = "he2019";
  std::set<std::pair<std::string, std::string>> seen_errors;
  std::vector<RunShape> shapes;  // per job_specs entry
  std::optional<RobustnessPlan> plan;
  if (robust) {
    plan = robustness_plan(body, preset, base, scopes, betas, resolver, e);
    if (!plan) return r;
    r.replicas = plan->samples;
  }
  for (int k = 0; k < r.replicas; ++k) {
    for (std::size_t si = 0; si < scopes.size(); ++si) {
      const json& s = scopes[si];
      for (const auto& b : betas) {
        json job = base;
        job["scope"] = job_scope(s);
        job["beta_deg"] = b;
        SpecParse p = parse_job_spec(job, resolver);
        double step = r.step_factors[plan ? 0 : static_cast<size_t>(k)];
        if (plan && p.ok()) {
          // Sample k's inputs, the same for every scope and β of the sample.
          json sj = spec_to_json(p.spec);
          step = apply_sample_to_json(*plan, k, sj);
          p = parse_job_spec(sj, resolver);
          for (const auto& fe : p.errors) {
            const std::string msg = "sample " + std::to_string(k) + " (" + sample_text(*plan, k) +
                                    ") at " + study_scope_label(s) + ", beta " + b.dump() + ": " +
                                    fe.pointer + ": " + fe.message;
            if (seen_errors.insert({"/robustness", msg}).second) e.push_back({"/robustness", msg});
          }
          if (!p.ok()) continue;
        }
        for (auto fe : p.errors) {
          // The scope's errors at the study's pointer: /scope/diameter_mm -> /scopes/1/diameter_mm.
          if (fe.pointer == "/scope" || fe.pointer.rfind("/scope/", 0) == 0)
            fe.pointer = "/scopes/" + std::to_string(si) + fe.pointer.substr(6);
          if (seen_errors.insert({fe.pointer, fe.message}).second) e.push_back(fe);
        }
        if (!p.ok()) continue;
        const std::string field = plan                 ? "/robustness"
                                  : r.step_convergence ? "/step_convergence"
                                                       : "/replicas";
        char what[64];
        std::snprintf(what, sizeof what, "%s %d (step × %g)",
                      plan                 ? "sample"
                      : r.step_convergence ? "step-convergence run"
                                           : "replica",
                      k, step);
        if (auto err = apply_step_factor(p.spec.numerics, step, what)) {
          if (seen_errors.insert({field, *err}).second) e.push_back({field, *err});
          continue;
        }
        r.job_specs.push_back(spec_to_json(p.spec));
        shapes.push_back({p.spec.scope.diameter_m, b.get<double>()});
      }
    }
  }
  if (!e.empty()) {
    r.job_specs.clear();
    return r;
  }
  r.dispatch_order = longest_first_order(shapes);
  if (plan) {
    // Sample by sample (the longest run of each first), so that a study stopped part of the way
    // holds whole samples, each a Table I of its own.
    const std::size_t per = shapes.size() / static_cast<std::size_t>(plan->samples);
    r.dispatch_order.clear();
    for (int k = 0; k < plan->samples; ++k) {
      const auto first = shapes.begin() + static_cast<std::ptrdiff_t>(k * per);
      for (std::size_t i : longest_first_order({first, first + static_cast<std::ptrdiff_t>(per)}))
        r.dispatch_order.push_back(k * per + i);
    }
  }
  r.normalized = base;
  // A material named by a string reads as each job names it (calibration:042 -> calibration:42).
  if (r.normalized["material"].is_string() && !r.job_specs.empty())
    r.normalized["material"] = r.job_specs.front()["material"];
  if (!preset.empty()) r.normalized["preset"] = preset;
  r.normalized["scopes"] = scopes;
  r.normalized["betas_deg"] = betas;
  r.normalized["reference"] = r.reference;
  if (r.step_convergence)
    r.normalized["step_convergence"] = true;
  else if (r.replicas > 1 && !plan)
    r.normalized["replicas"] = r.replicas;
  if (plan) r.normalized["robustness"] = plan->normalized;
  return r;
}

std::vector<StudyJob> load_study_jobs(Store& store, const StudyRecord& study) {
  std::vector<StudyJob> out;
  // Jobs were created replica-major (parse_study_request): replica = position / cells.
  std::size_t cells = 1;
  if (study.request.contains("scopes") && study.request.contains("betas_deg"))
    cells = std::max<std::size_t>(
        1, study.request["scopes"].size() * study.request["betas_deg"].size());
  std::size_t pos = 0;
  for (JobId id : study.job_ids) {
    const std::size_t at = pos++;
    const int replica = static_cast<int>(at / cells);
    auto rec = store.get(id);
    if (!rec) continue;
    StudyJob j;
    j.id = id;
    j.replica = replica;
    j.state = rec->state;
    j.fraction = is_terminal(rec->state) ? 1.0 : rec->progress.fraction;
    if (rec->spec.contains("scope") && rec->spec["scope"].is_string()) {
      j.scope = rec->spec["scope"].get<std::string>();
    } else {
      // A custom scope: its label from the job's position (scope-major within a replica); none
      // without the request's scopes.
      const json& sc = study.request.value("scopes", json::array());
      const std::size_t nb =
          std::max<std::size_t>(1, study.request.value("betas_deg", json::array()).size());
      const std::size_t si = (at % cells) / nb;
      if (sc.is_array() && si < sc.size()) j.scope = study_scope_label(sc[si]);
    }
    if (rec->spec.contains("beta_deg") && rec->spec["beta_deg"].is_number())
      j.beta_deg = rec->spec["beta_deg"].get<double>();
    if (rec->state == JobState::succeeded) {
      if (auto res = store.result(id)) {
        auto num = [&](const char* k) -> std::optional<double> {
          if (res->contains(k) && (*res)[k].is_number()) return (*res)[k].get<double>();
          return std::nullopt;
        };
        j.final_deformation_mm = num("final_deformation_mm");
        j.max_deformation_mm = num("max_deformation_mm");
        j.final_range_mm = num("final_deformation_range_mm");
        j.drive_stop_mm = num("drive_stop_deformation_mm");
        // The result's warnings as the API gives them (derived for a result stored before
        // they existed; null, none listed, when they cannot be).
        const json warnings = stored_result_warnings(*res);
        if (warnings.is_array())
          for (const auto& w : warnings)
            if (w.is_object() && w.contains("code") && w["code"].is_string())
              j.warnings.push_back(w["code"].get<std::string>());
      }
    }
    out.push_back(j);
  }
  return out;
}

json study_status(const StudyRecord& study, const std::vector<StudyJob>& jobs) {
  std::map<std::string, int> counts = {
      {"queued", 0}, {"running", 0}, {"succeeded", 0}, {"failed", 0}, {"cancelled", 0}};
  double frac = 0.0;
  json ids = json::array();
  for (const auto& j : jobs) {
    ++counts[to_string(j.state)];
    frac += is_terminal(j.state) ? 1.0 : j.fraction;
    ids.push_back(std::to_string(j.id));
  }
  const int n = static_cast<int>(jobs.size());
  std::string state;
  if (counts["queued"] + counts["running"] == 0) {
    state = counts["failed"] ? "failed" : counts["cancelled"] ? "cancelled" : "succeeded";
  } else {
    state = counts["queued"] == n ? "queued" : "running";
  }
  return {{"id", std::to_string(study.id)},
          {"state", state},
          {"request", study.request},
          {"reference", study.reference},
          {"created_at", format_time(study.created_at)},
          {"job_ids", ids},
          {"progress",
           {{"fraction", n ? frac / n : 1.0}, {"jobs_total", n}, {"jobs_by_state", counts}}}};
}

json study_table(const StudyRecord& study, const std::vector<StudyJob>& jobs) {
  std::vector<std::string> scopes;
  std::vector<double> betas;
  if (study.request.contains("scopes"))
    for (const auto& s : study.request["scopes"]) scopes.push_back(study_scope_label(s));
  if (study.request.contains("betas_deg"))
    for (const auto& b : study.request["betas_deg"]) betas.push_back(b.get<double>());
  const bool preset = study.request.value("preset", "") == "he2019-table1" ||
                      study.request.value("preset", "") == "he2019-robustness";
  // A step-convergence study stores "step_convergence": true and no "replicas" (its three
  // replicas are implied); its jobs are replica-major as any study's.
  const bool step_conv = study.request.value("step_convergence", false);
  const std::vector<double> factors =
      study_step_factors(study.request.value("replicas", 1), step_conv);
  const int replicas = static_cast<int>(factors.size());
  bool complete = true;
  json rows = json::array();
  for (double beta : betas) {
    json fd = json::object(), diff = json::object(), md = json::object(), mdiff = json::object();
    json range = json::object(), sd = json::object(), sdiff = json::object();
    json warned = json::object();  // scope -> codes of result_warnings, scopes that warned only
    json ids = json::object();     // scope -> id of the replica-0 job of the cell, when stored
    const StudyJob* ref = nullptr;
    for (const auto& j : jobs)
      if (j.replica == 0 && j.scope == study.reference && std::fabs(j.beta_deg - beta) < 1e-9)
        ref = &j;
    for (const auto& s : scopes) {
      const StudyJob* v = nullptr;
      for (const auto& j : jobs)
        if (j.replica == 0 && j.scope == s && std::fabs(j.beta_deg - beta) < 1e-9) v = &j;
      if (!v || !v->final_deformation_mm) complete = false;
      auto put = [&](json& abs, json& dif, std::optional<double> StudyJob::*f) {
        const std::optional<double> x = v ? v->*f : std::nullopt;
        const std::optional<double> r = ref ? ref->*f : std::nullopt;
        abs[s] = x ? json(*x) : json(nullptr);
        if (s != study.reference) dif[s] = x && r ? json(*x - *r) : json(nullptr);
      };
      put(fd, diff, &StudyJob::final_deformation_mm);
      put(md, mdiff, &StudyJob::max_deformation_mm);
      put(sd, sdiff, &StudyJob::drive_stop_mm);
      range[s] = v && v->final_range_mm ? json(*v->final_range_mm) : json(nullptr);
      if (v && !v->warnings.empty()) warned[s] = v->warnings;
      if (v && v->id > 0) ids[s] = std::to_string(v->id);
    }
    json row = {{"beta_deg", beta},
                {"final_deformation_mm", fd},
                {"difference_mm", diff},
                {"max_deformation_mm", md},
                {"max_difference_mm", mdiff},
                {"final_range_mm", range},
                {"drive_stop_deformation_mm", sd},
                {"drive_stop_difference_mm", sdiff},
                {"warnings", warned},
                {"job_ids", ids}};
    if (replicas > 1) {
      ReplicaValues fin, mx, stop;
      for (const auto& s : scopes) {
        fin[s].resize(replicas);
        mx[s].resize(replicas);
        stop[s].resize(replicas);
      }
      for (const auto& j : jobs) {
        if (std::fabs(j.beta_deg - beta) >= 1e-9 || j.replica >= replicas || !fin.count(j.scope))
          continue;
        fin[j.scope][j.replica] = j.final_deformation_mm;
        mx[j.scope][j.replica] = j.max_deformation_mm;
        stop[j.scope][j.replica] = j.drive_stop_mm;
      }
      for (const auto& [s, v] : fin)
        for (const auto& x : v) complete = complete && x.has_value();
      row["replicas"] = replica_summary(factors, fin, mx, stop, study.reference);
      if (step_conv) row["step_convergence"] = step_convergence_row(fin, study.reference);
    }
    const double rb = std::round(beta);
    // The paper's differences are against the SDC: only beside the small scopes run here.
    if (preset && study.reference == "SDC" && rb == beta &&
        kPaperDifferenceMm.count(static_cast<int>(rb))) {
      json paper = json::object();
      for (const auto& [sc, v] : kPaperDifferenceMm.at(static_cast<int>(rb)))
        if (std::find(scopes.begin(), scopes.end(), sc) != scopes.end()) paper[sc] = v;
      if (!paper.empty()) row["paper_difference_mm"] = paper;
    }
    rows.push_back(row);
  }
  json out = {{"study_id", std::to_string(study.id)},
              {"reference", study.reference},
              {"complete", complete},
              {"scopes", scopes},
              {"rows", rows}};
  if (preset) out["paper_source"] = "He, Bai & Zhou 2019, Table I (cm converted to mm)";
  out["trend"] = trend_criteria(rows, study.reference);
  if (step_conv) out["step_convergence"] = step_convergence_summary(rows);
  if (study.request.contains("robustness") && study.request["robustness"].is_object()) {
    // The rows above are sample 0's; the robustness object is Table I over every sample.
    std::vector<RobustRun> runs;
    for (const auto& j : jobs)
      runs.push_back({j.replica, j.scope, j.beta_deg, is_terminal(j.state), j.final_deformation_mm,
                      j.drive_stop_mm, j.warnings});
    out["robustness"] =
        robustness_summary(study.request["robustness"], scopes, betas, study.reference, runs);
    out["complete"] = complete && out["robustness"]["complete"].get<bool>();
  }
  return out;
}

namespace {

/// A CSV cell: RFC 4180 quoting when it holds a comma, a quote or a line break.
std::string csv_cell(const std::string& v) {
  if (v.find_first_of(",\"\r\n") == std::string::npos) return v;
  std::string out = "\"";
  for (char c : v) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

/// A number as JSON writes it (the shortest text that reads back as the same double); "" for
/// null or a missing value.
std::string csv_number(const json& v) {
  return v.is_number() ? v.dump() : std::string();
}

/// obj[key][scope], or null.
const json& at_scope(const json& obj, const char* key, const std::string& scope) {
  static const json null_value;
  if (!obj.contains(key) || !obj.at(key).is_object()) return null_value;
  const json& o = obj.at(key);
  return o.contains(scope) ? o.at(scope) : null_value;
}

}  // namespace

std::string study_table_to_csv(const json& table) {
  static const char* const cell_fields[] = {"final_deformation_mm",
                                            "difference_mm",
                                            "max_deformation_mm",
                                            "max_difference_mm",
                                            "drive_stop_deformation_mm",
                                            "drive_stop_difference_mm",
                                            "final_range_mm",
                                            "paper_difference_mm"};
  static const char* const spread_fields[] = {"final_deformation_mm", "difference_mm",
                                              "max_difference_mm", "drive_stop_difference_mm"};
  const json& rows = table.value("rows", json::array());
  bool replicas = false, step_conv = false;
  for (const auto& row : rows) {
    replicas = replicas || row.contains("replicas");
    step_conv = step_conv || row.contains("step_convergence");
  }
  std::vector<std::string> scopes;
  if (table.contains("scopes") && table["scopes"].is_array())
    for (const auto& s : table["scopes"]) scopes.push_back(s.get<std::string>());
  std::string out = "beta_deg,scope";
  for (const char* c : cell_fields) out += std::string(",") + c;
  out += ",warnings,job_id";
  if (replicas) {
    out += ",replicas";
    for (const char* c : spread_fields) out += std::string(",") + c + "_min," + c + "_max";
  }
  if (step_conv) {
    for (double f : kStepConvergenceFactors) {
      char buf[32];
      std::snprintf(buf, sizeof buf, ",difference_mm_step%g", f);
      out += buf;
    }
    out += ",step_spread_mm,step_tolerance_mm,step_converged";
  }
  static const char* const band_fields[] = {"final_deformation_mm", "difference_mm"};
  static const char* const band_stats[] = {"median", "p05", "p95", "min", "max"};
  const json rob = table.value("robustness", json());
  const bool robust = rob.is_object();
  if (robust) {
    out += ",samples,samples_with_value";
    for (const char* c : band_fields)
      for (const char* st : band_stats) out += std::string(",") + c + "_" + st;
  }
  out += "\n";
  for (const auto& row : rows) {
    for (const auto& s : scopes) {
      out += csv_number(row.at("beta_deg")) + "," + csv_cell(s);
      for (const char* c : cell_fields) out += "," + csv_number(at_scope(row, c, s));
      std::string codes;
      for (const auto& w : at_scope(row, "warnings", s))
        codes += (codes.empty() ? "" : ";") + w.get<std::string>();
      out += "," + csv_cell(codes);
      const json& id = at_scope(row, "job_ids", s);
      out += "," + (id.is_string() ? id.get<std::string>() : std::string());
      if (replicas) {
        const json& r = row.value("replicas", json::object());
        out += "," + csv_number(r.value("n", json()));
        for (const char* c : spread_fields) {
          const json& spread = at_scope(r, c, s);
          out += "," + csv_number(spread.is_object() ? spread.value("min", json()) : json());
          out += "," + csv_number(spread.is_object() ? spread.value("max", json()) : json());
        }
      }
      if (step_conv) {
        const json sc = row.value("step_convergence", json::object());
        const json& cell = at_scope(sc, "difference_mm", s);
        const json vals = cell.is_object() ? cell.value("values", json::array()) : json::array();
        for (std::size_t k = 0; k < kStepConvergenceFactors.size(); ++k)
          out += "," + csv_number(k < vals.size() ? vals[k] : json());
        for (const char* f : {"spread_mm", "tolerance_mm"})
          out += "," + csv_number(cell.is_object() ? cell.value(f, json()) : json());
        const json ok = cell.is_object() ? cell.value("converged", json()) : json();
        out += "," + (ok.is_boolean() ? ok.dump() : std::string());
      }
      if (robust) {
        json rrow = json::object();
        for (const auto& x : rob.value("rows", json::array()))
          if (x.value("beta_deg", json()) == row.at("beta_deg")) rrow = x;
        out += "," + csv_number(rob.value("samples", json()));
        const json& fband = at_scope(rrow, "final_deformation_mm", s);
        out += "," + csv_number(fband.is_object() ? fband.value("n", json()) : json());
        for (const char* c : band_fields) {
          const json& band = at_scope(rrow, c, s);
          for (const char* st : band_stats)
            out += "," + csv_number(band.is_object() ? band.value(st, json()) : json());
        }
      }
      out += "\n";
    }
  }
  return out;
}

}  // namespace colonsim::jobs
