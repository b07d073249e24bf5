// Base fit, diagnosis, candidate fits, held-out error and selection (docs/calibration.md).
#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "calibration/internal.hpp"

namespace colonsim::calibration {

namespace {

using detail::FitOutcome;
using detail::Space;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Selection thresholds (docs/calibration.md, "Selection").
constexpr double kMaxDeltaAic = -10.0;     // AIC must drop by at least 10
constexpr double kMinImprovement = 1.05;   // RMSE before / after
constexpr double kMaxHeldOutRatio = 0.97;  // held-out RMSE candidate / base
// Compliance: largest share of a test's measured extension at its peak stretch that the grips
// may take, (λ_meas − λ)/(λ_meas − 1) (docs/calibration.md, "Plausibility").
constexpr double kMaxGripShare = 0.6;
// Slack: largest share of a test's measured extension, (λ0 − 1)/(λ_max − 1), the slack may take.
constexpr double kMaxSlackShare = 0.6;
// A test whose largest stretch is below this barely stretches (a strain column given as stretch?).
constexpr double kMinPeakStretch = 1.01;
// Slack and compliance are stripped from the delivered material, so they must explain the
// residual: rejected when theirs is still structured at 3σ, runs z < −3 or lag-1 √n > 3 (the
// lag-1 autocorrelation of white noise has s.d. ≈ 1/√n). The report's flag uses −2 and 0.3.
constexpr double kArtefactWhiteZ = 3.0;
// Physical ranges of a tension test on a soft solid: no elastomer or tissue carries a nominal
// stress of 1 GPa (rubber breaks near 30 MPa, soft tissue near 10 MPa), stretches beyond 20 or
// below 0.05 are not reached by any of them (the importer refuses a stretch beyond 20 too).
constexpr double kMaxStressPa = 1e9;
constexpr double kMaxStretch = 20.0;
constexpr double kMinStretch = 0.05;
// The shear-modulus level 2 c_ref (detail::DataScales) of soft solids: hydrogels from about
// 10 Pa, filled rubbers up to about 30 MPa. Outside, a stress unit is probably wrong.
constexpr double kMinShearModulusPa = 10.0;
constexpr double kMaxShearModulusPa = 30e6;
// A derived bound (one the code set from the data, not a physical limit) that a fit ends on is
// widened ×10 and the fit repeated, at most this many times.
constexpr int kMaxDerivedWidenings = 3;
// residual_unexplained: the selected model's RMSE must exceed this multiple of the noise.
constexpr double kUnexplainedNoiseFactor = 1.5;
// Forward selection: the longest chain of effects.
constexpr int kMaxChain = 3;

Result<Ok> validate(const std::vector<TestData>& tests, const Options& o) {
  if (tests.empty()) return Error{"invalid_model", "no tests"};
  if (auto e = detail::base_options_error(o); !e.empty()) return Error{"invalid_model", e};
  for (const auto& t : tests) {
    const size_t n = t.stretch.size();
    if (n < 5) return Error{"invalid_model", "test '" + t.name + "' has fewer than 5 points"};
    if (!(std::isfinite(t.weight) && t.weight > 0.0))
      return Error{"invalid_model", "test '" + t.name + "': weight must be finite and > 0"};
    if (!t.orientation.empty() && !orientation_axis(t.orientation)) {
      return Error{"invalid_model", "test '" + t.name + "': orientation '" + t.orientation +
                                        "' is not one of " +
                                        "longitudinal, axial, circumferential, hoop"};
    }
    if (t.stress_pa.size() != n || t.t_s.size() != n) {
      return Error{"invalid_model", "test '" + t.name + "': columns differ in length"};
    }
    for (size_t i = 0; i < n; ++i) {
      if (!std::isfinite(t.stretch[i]) || !std::isfinite(t.stress_pa[i]) ||
          !std::isfinite(t.t_s[i]) || t.stretch[i] <= 0) {
        return Error{"invalid_model",
                     "test '" + t.name + "': bad value at row " + std::to_string(i + 1)};
      }
      if (std::abs(t.stress_pa[i]) > kMaxStressPa) {
        std::ostringstream os;
        os << "test '" << t.name << "': physical_range: the stress " << t.stress_pa[i]
           << " Pa at row " << i + 1
           << " is beyond what a soft solid carries (|P| <= 1 GPa); check the stress unit";
        return Error{"invalid_model", os.str()};
      }
      if (i > 0 && t.t_s[i] <= t.t_s[i - 1]) {
        return Error{"invalid_model",
                     "test '" + t.name + "': time not increasing at row " + std::to_string(i + 1)};
      }
    }
    // Every mode is a tension test: the stretch must exceed 1 and the stress be positive.
    const auto [lmin, lmax] = std::minmax_element(t.stretch.begin(), t.stretch.end());
    if (!(*lmax > 1.0 + 1e-9) || !(*lmax - *lmin > 1e-9)) {
      return Error{"invalid_model", "test '" + t.name +
                                        "': the stretch is constant or never above 1 (not a "
                                        "tension test)"};
    }
    if (!(*std::max_element(t.stress_pa.begin(), t.stress_pa.end()) > 0.0)) {
      return Error{"invalid_model", "test '" + t.name + "': the stress is nowhere positive"};
    }
    for (size_t i = 0; i < n; ++i) {
      if (t.stretch[i] > kMaxStretch || t.stretch[i] < kMinStretch) {
        std::ostringstream os;
        os << "test '" << t.name << "': physical_range: the stretch " << t.stretch[i] << " at row "
           << i + 1 << " is outside 0.05 to 20 (no soft solid's tension test); is it a strain in "
           << "percent or a displacement?";
        return Error{"invalid_model", os.str()};
      }
    }
  }
  for (const auto& [k, b] : o.bounds) {
    if (!(b.lower <= b.upper) || !std::isfinite(b.lower) || !std::isfinite(b.upper)) {
      return Error{"invalid_model", "bound of '" + k + "' is empty or not finite"};
    }
  }
  return Ok{};
}

std::string fmt(double v) {
  std::ostringstream os;
  os.precision(4);
  os << v;
  return os.str();
}

/// The deterministic starts of a fit of `s`: the base is started from its initial guess; a
/// candidate from `base_mr3` (the base optimum, Pa) with its effect at the initial guess and at
/// neutral, plus short and long relaxation times for viscoelastic. The random starts follow.
std::vector<std::vector<double>> fit_starts(const Space& s, const std::vector<double>& base_mr3,
                                            const std::map<std::string, Bound>& /*mr3*/) {
  if (s.effect == "none") return {s.x0};
  std::vector<double> start = s.x0;
  const int nb = std::min(s.n_base, static_cast<int>(base_mr3.size()));
  for (int j = 0; j < nb; ++j) {  // SI -> internal: log10 v, or v / scale
    const double x = s.is_log[j] ? std::log10(std::max(base_mr3[j], 1e-300))
                                 : base_mr3[j] / (s.xscale[j] > 0 ? s.xscale[j] : 1.0);
    start[j] = std::clamp(x, s.lo[j], s.hi[j]);
  }
  std::vector<double> neutral = s.neutral;
  for (int j = 0; j < nb; ++j) neutral[j] = start[j];
  std::vector<std::vector<double>> starts = {start, neutral};
  const auto tau = std::find(s.xname.begin(), s.xname.end(), "tau1_s");
  if (tau != s.xname.end() && tau + 1 != s.xname.end()) {  // tau1_s, then tau_ratio
    const size_t j = static_cast<size_t>(tau - s.xname.begin());
    std::vector<double> s2 = start;
    s2[j] = s.lo[j] + 0.25 * (s.hi[j] - s.lo[j]);
    s2[j + 1] = s.lo[j + 1] + 0.75 * (s.hi[j + 1] - s.lo[j + 1]);
    starts.push_back(s2);
  }
  return starts;
}

/// The base model's parameter count.
int nbase(const Options& o) {
  return static_cast<int>(base_parameters(o.base_model).size());
}

/// Random starts after fit_starts(): multistart − 1 for the base, − 2 for a candidate.
int n_random_starts(const std::string& effect, const Options& o) {
  return std::max(0, o.multistart - (effect == "none" ? 1 : 2));
}

/// Upper bounds the code derives from the data (not physical limits): a fit that ends on one is
/// widened and refitted rather than judged. The base models' moduli are derived; Ogden's
/// exponents, Gent's Jm and the HGO fibre angle are not.
bool is_derived_upper(const std::string& name) {
  static const std::set<std::string> kDerived = {
      "c10_pa", "c01_pa", "c11_pa", "k1_pa",  "k2",          "c20_pa",  "c30_pa",
      "mu_pa",  "mu1_pa", "mu2_pa", "mu3_pa", "k1_fibre_pa", "k2_fibre"};
  return kDerived.count(name) > 0;
}

/// The base MR3 fit of §2: an upper bound it ends on that the user did not set is widened ×10
/// and the fit repeated (at most 4 times). `mr3` starts as the default bounds and ends as the
/// final ones; each widening goes to `notes` when given.
Result<FitOutcome> fit_base_widening(const std::vector<TestData>& tests, const Options& o,
                                     std::map<std::string, Bound>& mr3,
                                     std::vector<std::string>* notes, const CancelFn& cancel) {
  for (int attempt = 0;; ++attempt) {
    const Space s = detail::make_space("none", tests, o, mr3, "");
    auto f = detail::fit_space(s, tests, o, {s.x0}, n_random_starts("none", o), cancel);
    if (!f) return f.error();
    bool widened = false;
    if (o.widen_bounds && attempt < 4) {
      for (const auto& p : f.value().fit.params) {
        if (o.bounds.count(p.name) || p.fixed || !mr3.count(p.name) || !is_derived_upper(p.name))
          continue;
        Bound& b = mr3[p.name];
        if (p.value >= b.upper * (1.0 - 1e-4)) {
          if (notes) {
            notes->push_back("upper bound of " + p.name + " widened from " + fmt(b.upper) + " to " +
                             fmt(10 * b.upper) + " Pa (the fit ended on it)");
          }
          b.upper *= 10.0;
          widened = true;
        }
      }
    }
    if (!widened) return f;
  }
}

/// Widens the derived bounds (is_derived_upper) that the candidate `best` ends on ×10 and refits
/// from its optimum, at most kMaxDerivedWidenings times, while the room lowers its AIC by more
/// than 2. `o` and `mr3` come in as the candidate's bounds and end as the final ones;
/// `not_binding` gets the bounds that more room did not help (the fit drifted along a flat
/// valley, e.g. the C10/C01 trade-off of one equibiaxial test); `notes` each widening kept.
Result<FitOutcome> widen_derived(const std::string& effect, const std::string& variant,
                                 const std::vector<TestData>& tests, Options& o,
                                 std::map<std::string, Bound>& mr3, FitOutcome best,
                                 std::set<std::string>& not_binding,
                                 std::vector<std::string>* notes, const CancelFn& cancel) {
  const std::map<std::string, Bound> user = o.bounds;
  for (int w = 0; w < kMaxDerivedWidenings && o.widen_bounds; ++w) {
    std::vector<std::string> hit;
    auto wide_mr3 = mr3;
    Options wide_o = o;
    std::vector<std::string> msgs;
    for (const auto& p : best.fit.params) {
      if (!is_derived_upper(p.name) || user.count(p.name) || p.fixed ||
          !(p.value >= p.upper * (1.0 - 1e-4)))
        continue;
      hit.push_back(p.name);
      msgs.push_back(effect + (variant.empty() ? "" : " (" + variant + ")") + ": upper bound of " +
                     p.name + " widened from " + fmt(p.upper) + " to " + fmt(10 * p.upper) + " " +
                     p.unit + " (a derived bound the candidate ended on)");
      if (wide_mr3.count(p.name)) {
        wide_mr3[p.name].upper *= 10.0;
      } else {
        wide_o.bounds[p.name] = {p.lower, 10.0 * p.upper};
      }
    }
    if (hit.empty()) break;
    const Space before = detail::make_space(effect, tests, o, mr3, variant);
    const Space after = detail::make_space(effect, tests, wide_o, wide_mr3, variant);
    auto g =
        detail::fit_space(after, tests, wide_o, {detail::remap(before, after, best.x)}, 0, cancel);
    if (!g && g.error().code == "cancelled") return g.error();
    if (!g || !(g.value().fit.stats.aic < best.fit.stats.aic - 2.0)) {
      for (const auto& n : hit) not_binding.insert(n);
      break;
    }
    best = std::move(g.value());
    mr3 = std::move(wide_mr3);
    o = std::move(wide_o);
    if (notes) {
      for (auto& m : msgs) notes->push_back(std::move(m));
    }
  }
  return best;
}

/// The state a forward-selection step builds on: its fit (the base, or the chain so far), the
/// chain label with variants ("a@v+b"), its optimum in internal coordinates, its options and
/// MR3 bounds after any widening, and its per-test held-out RMSE.
struct StepState {
  const Fit* fit = nullptr;
  std::string label;
  std::vector<double> x;
  Options o;
  std::map<std::string, Bound> mr3;
  std::vector<double> loto;
  std::string variant;  ///< the first effect's variant (make_space's last argument)
};

/// One held-out fold: its base optimum (Pa, empty when the fold's base fit failed) and final
/// MR3 bounds, which its candidates take, as the full fit's candidates take the full base's.
struct Fold {
  std::vector<double> base_mr3;
  std::map<std::string, Bound> mr3;
};

/// Held-out (leave-one-test-out) error: each test predicted by a fit to the others. Each fold
/// repeats the full procedure on its training tests, nothing comes from the full-data fit: the
/// base (`effect` "none") from the default bounds with their widening, filling `folds`; a
/// candidate in its fold's final bounds, started from its fold's base optimum. Per-test RMSE
/// (NaN where the fit failed).
Result<std::vector<double>> leave_one_out(const std::string& effect,
                                          const std::vector<TestData>& tests, const Options& o,
                                          const std::string& fibre, std::vector<Fold>& folds,
                                          const CancelFn& cancel) {
  std::vector<double> out(tests.size(), kNaN);
  const bool base = effect == "none";
  if (base) folds.assign(tests.size(), {});
  for (size_t i = 0; i < tests.size() && i < folds.size(); ++i) {
    std::vector<TestData> train;
    for (size_t j = 0; j < tests.size(); ++j) {
      if (j != i) train.push_back(tests[j]);
    }
    if (base) folds[i].mr3 = detail::mr3_bounds(o, train);
    Result<FitOutcome> f = Error{"invalid_model", "no fold fit"};
    if (base) {
      f = fit_base_widening(train, o, folds[i].mr3, nullptr, cancel);
      if (f) {
        const auto& q = f.value().fit.params;
        folds[i].base_mr3.clear();
        for (int j = 0; j < static_cast<int>(q.size()) && j < nbase(o); ++j)
          folds[i].base_mr3.push_back(q[j].value);
      }
    } else {
      const Space s = detail::make_space(effect, train, o, folds[i].mr3, fibre);
      std::vector<double> base_mr3 = folds[i].base_mr3;
      if (static_cast<int>(base_mr3.size()) != s.n_base) {       // the fold's base failed: its
        base_mr3.assign(s.x0.begin(), s.x0.begin() + s.n_base);  // initial guess, scaled
        for (int j = 0; j < s.n_base; ++j)
          base_mr3[j] = s.is_log[j] ? std::pow(10.0, base_mr3[j]) : base_mr3[j] * s.xscale[j];
      }
      f = detail::fit_space(s, train, o, fit_starts(s, base_mr3, folds[i].mr3),
                            n_random_starts(effect, o), cancel);
      if (f) {  // the fold widens its candidate's derived bounds as the full fit does
        Options fo = o;
        auto fmr3 = folds[i].mr3;
        std::set<std::string> nb;
        f = widen_derived(effect, fibre, train, fo, fmr3, std::move(f.value()), nb, nullptr,
                          cancel);
      }
    }
    if (!f) {
      if (f.error().code == "cancelled") return f.error();
      continue;
    }
    auto sim = simulate(f.value().fit.model, tests[i]);
    if (!sim) continue;  // outside the model's range (e.g. beyond a Gent limit): NaN
    out[i] = detail::stats_of({tests[i]}, {sim.value()}, 0).rmse_pa;
  }
  return out;
}

double pooled(const std::vector<TestData>& tests, const std::vector<double>& per_test,
              const std::vector<bool>& use) {
  double s = 0;
  int n = 0;
  for (size_t i = 0; i < tests.size(); ++i) {
    if (!use[i]) continue;
    if (!std::isfinite(per_test[i])) return kNaN;
    const int ni = static_cast<int>(tests[i].stretch.size());
    s += per_test[i] * per_test[i] * ni;
    n += ni;
  }
  return n ? std::sqrt(s / n) : kNaN;
}

/// The applicable-effect check: returns "" when `effect` can be fitted to these tests.
std::string not_applicable(const std::string& effect, const std::vector<TestData>& tests,
                           const Diagnostics& d) {
  if (effect == "viscoelastic" && !d.has_time) return "needs a time column";
  if (effect == "mullins" && !d.has_unloading) return "needs unloading in the history";
  if (effect == "anisotropy" && d.n_orientations < 2) return "needs tests of two orientations";
  (void)tests;
  return "";
}

/// Why a candidate's parameters are not to be trusted: a parameter on a physical limit (the
/// model is saturated there), on a derived bound it still reached after kMaxDerivedWidenings
/// widenings (a runaway), or an implausible measurement artefact. Empty when none applies.
/// Physical limits: slack λ0 on either bound; K on its lower bound (the grips take the whole
/// extension); Gent jm on its lower bound (P infinite in the data); mullins_r on its floor 1.01
/// (η < 0 possible for r < 1); g_total = Σg on its edge 0.98 (no long-term stiffness); the
/// offset on ±half the stress range. Derived: the MR3 upper bounds, k1 and k2 upper bounds.
/// Bounds the user set, lower bounds 0 (a term absent), neutral values and `not_binding` (derived
/// bounds ×10 more room did not lower the AIC by 2 for) are exempt.
std::vector<std::string> bound_or_artefact_problems(const Fit& fit,
                                                    const std::vector<TestData>& tests,
                                                    const Options& o,
                                                    const std::set<std::string>& not_binding) {
  std::vector<std::string> out;
  for (const auto& p : fit.params) {
    if (!p.at_bound || o.bounds.count(p.name) || not_binding.count(p.name)) continue;
    const bool upper = std::abs(p.value - p.upper) < std::abs(p.value - p.lower);
    const bool derived = upper && is_derived_upper(p.name);
    const bool physical = p.name == "slack_stretch" || p.name == "offset_pa" ||
                          (p.name == "series_modulus_pa" && !upper) ||
                          ((p.name == "jm" || p.name == "mullins_r") && !upper);
    if (derived) {
      out.push_back(p.name + " ended on its upper bound " + fmt(p.upper) +
                    ", a derived bound it still reached after widening (a runaway)");
    } else if (physical) {
      out.push_back(p.name + " ended on its " + (upper ? "upper" : "lower") + " bound " +
                    fmt(upper ? p.upper : p.lower) + ", a physical limit of the model");
    }
  }
  // g_total is an internal coordinate: the reported g1, g2 cannot tell its edge from the share's.
  if (has_effect(fit.model, "viscoelastic") && !o.bounds.count("g_total")) {
    double g = 0;
    for (double gi : fit.model.prony_g) g += gi;
    if (g >= detail::kGTotalMax * (1.0 - 1e-6)) {
      out.push_back("g_total = g1 + g2 ended on its upper bound " + fmt(detail::kGTotalMax) +
                    " (almost no long-term stiffness left; the fit wanted less)");
    }
  }
  if (has_effect(fit.model, "slack")) {
    for (const auto& t : tests) {
      const double lm = *std::max_element(t.stretch.begin(), t.stretch.end());
      const double share = (fit.model.slack_stretch - 1.0) / (lm - 1.0);
      if (std::isfinite(share) && share > kMaxSlackShare) {
        out.push_back("implausible artefact: the slack (λ0 = " + fmt(fit.model.slack_stretch) +
                      ") would take " + fmt(100 * share) + " % of test '" + t.name +
                      "''s measured extension (at most " + fmt(100 * kMaxSlackShare) + " %)");
      }
    }
  }
  if (has_effect(fit.model, "compliance")) {
    for (const auto& t : tests) {
      const auto it = std::max_element(t.stretch.begin(), t.stretch.end());
      const double lm = *it;
      const double l = detail::true_stretch_compliance(fit.model, t.mode, lm, false);
      const double share = (lm - l) / (lm - 1.0);
      if (std::isfinite(share) && share > kMaxGripShare) {
        out.push_back("implausible artefact: the grips would take " + fmt(100 * share) +
                      " % of test '" + t.name + "''s measured extension at its peak (at most " +
                      fmt(100 * kMaxGripShare) + " %)");
      }
    }
  }
  return out;
}

/// Pa, RMSE of `material` (measurement corrections removed) against the data, on the measured
/// stretch; per test in `per_test` when given.
double delivered_rmse(const Model& material, const std::vector<TestData>& tests,
                      std::vector<double>* per_test = nullptr) {
  const Model m = without_measurement(material);
  double sse = 0;
  int n = 0;
  if (per_test) per_test->clear();
  for (const auto& t : tests) {
    auto sim = simulate(m, t);
    double s = 0;
    for (size_t i = 0; i < t.stress_pa.size(); ++i) {
      const double r = sim ? sim.value()[i] - t.stress_pa[i] : kNaN;
      s += r * r;
    }
    if (per_test) per_test->push_back(std::sqrt(s / std::max<size_t>(1, t.stress_pa.size())));
    sse += s;
    n += static_cast<int>(t.stress_pa.size());
  }
  return n ? std::sqrt(sse / n) : kNaN;
}

/// "" when the residual of the artefact candidate `fit` is white at 3σ (kArtefactWhiteZ), else
/// why the correction is not trusted. Not judged below 10 points (the tests have no power).
std::string artefact_unexplained(const Fit& fit, const std::vector<TestData>& tests,
                                 double base_rmse_pa) {
  const Diagnostics d = detail::diagnose(tests, fit);
  int n = 0;
  for (const auto& t : tests) n += static_cast<int>(t.stretch.size());
  const double lag1_z = d.lag1_autocorr * std::sqrt(static_cast<double>(n));
  if (n < 10 || !(d.runs_z < -kArtefactWhiteZ || lag1_z > kArtefactWhiteZ)) return "";
  return "with the " + fit.effect + " correction the residual is still structured (runs z " +
         fmt(d.runs_z) + ", lag-1 autocorrelation " + fmt(d.lag1_autocorr) + " = " + fmt(lag1_z) +
         " s.d. of white noise; 3σ limits −3 and 3): a correction stripped from "
         "the material must explain the residual; the material without it is off by " +
         fmt(delivered_rmse(fit.model, tests)) + " Pa (base " + fmt(base_rmse_pa) + " Pa)";
}

}  // namespace

namespace detail {

HeldOutVerdict held_out_verdict(const std::vector<double>& candidate,
                                const std::vector<double>& base, const std::vector<int>& n,
                                const std::vector<bool>& use) {
  HeldOutVerdict v;
  double sc = 0, sb = 0, sum_log = 0;
  int nn = 0, n_log = 0;
  bool failed = false;
  for (size_t i = 0; i < candidate.size() && i < base.size() && i < n.size(); ++i) {
    if (!use[i]) continue;
    const double a = candidate[i], b = base[i];
    if (!(std::isfinite(a) && std::isfinite(b) && a > 0 && b > 0)) {
      failed = true;
      continue;
    }
    sum_log += std::log(a / b);
    ++n_log;
    sc += a * a * n[i];
    sb += b * b * n[i];
    nn += n[i];
  }
  if (failed) {
    v.ratio = std::numeric_limits<double>::infinity();
    v.failure = "a held-out test could not be predicted (fit failed or outside the model's range)";
    return v;
  }
  if (n_log == 0) return v;
  v.ratio = std::exp(sum_log / n_log);
  v.pooled_candidate_pa = std::sqrt(sc / nn);
  v.pooled_base_pa = std::sqrt(sb / nn);
  if (!(v.ratio <= kMaxHeldOutRatio)) {
    v.failure = "held-out RMSE ratio to base " + fmt(v.ratio) + " > " + fmt(kMaxHeldOutRatio) +
                " (pooled " + fmt(v.pooled_candidate_pa) + " Pa vs " + fmt(v.pooled_base_pa) +
                " Pa)";
  } else if (n_log == 2 && !(v.pooled_candidate_pa < v.pooled_base_pa)) {
    // With two tests the geometric mean can pass while the pooled error is worse (one test much
    // better, the other much worse): both must favour the candidate. Not with three or more,
    // where the pooled error lets one extrapolated test decide alone (Treloar: the uniaxial test
    // to λ 7.6 predicted from the other two modes, docs/calibration.md §4.1).
    v.failure = "pooled held-out RMSE " + fmt(v.pooled_candidate_pa) +
                " Pa is not below the base's " + fmt(v.pooled_base_pa) + " Pa (ratio to base " +
                fmt(v.ratio) + ")";
  }
  return v;
}

}  // namespace detail

Result<Fit> fit_model(const std::vector<TestData>& tests, const std::string& effect,
                      const Options& options, const CancelFn& cancel) {
  if (auto v = validate(tests, options); !v) return v.error();
  const auto mr3 = detail::mr3_bounds(options, tests);
  const std::string fibre = tests.front().orientation;
  const Space s = detail::make_space(effect, tests, options, mr3, fibre);
  auto f =
      detail::fit_space(s, tests, options, {s.x0}, std::max(0, options.multistart - 1), cancel);
  if (!f) return f.error();
  return f.value().fit;
}

Result<Fit> fit_model_fe(const std::vector<TestData>& tests, const StripSpecimen& strip,
                         const Options& options, const CancelFn& cancel) {
  if (auto v = validate(tests, options); !v) return v.error();
  if (options.base_model != "mooney-rivlin-3")  // the strip's shell material is MR3
    return Error{"invalid_model", "the FE strip fit takes base_model mooney-rivlin-3 only"};
  for (std::size_t i = 0; i < tests.size(); ++i) {
    if (tests[i].mode != Mode::uniaxial)
      return Error{"invalid_model", "/tests/" + std::to_string(i) +
                                        "/mode: the FE strip fit takes uniaxial tests only"};
  }
  const auto mr3 = detail::mr3_bounds(options, tests);
  Space s = detail::make_space("none", tests, options, mr3, "");
  s.simulator = [strip](const Model& m, const TestData& t) {
    return strip_nominal_stress(m, strip, t.stretch);
  };
  auto f =
      detail::fit_space(s, tests, options, {s.x0}, std::max(0, options.multistart - 1), cancel);
  if (!f) return f.error();
  return f.value().fit;
}

Result<Report> calibrate(const std::vector<TestData>& tests, const Options& o,
                         const ProgressFn& progress, const CancelFn& cancel) {
  if (auto v = validate(tests, o); !v) return v.error();
  auto report_progress = [&](double f, const std::string& stage) {
    if (progress) progress(std::min(1.0, std::max(0.0, f)), stage);
  };
  Report rep;
  const bool loto = o.held_out && tests.size() >= 2;
  for (const auto& t : tests) {
    const double lm = *std::max_element(t.stretch.begin(), t.stretch.end());
    if (lm < kMinPeakStretch) {
      rep.warnings.push_back("test '" + t.name + "' barely stretches (largest stretch " + fmt(lm) +
                             "): is the column strain (λ − 1) rather than stretch?");
    }
  }

  // The stress level as a shear modulus, 2 c_ref: outside the range of soft solids a unit is
  // probably wrong (kPa numbers declared as MPa give ×1000).
  {
    const double mu = 2.0 * detail::data_scales(tests, "").c_ref_pa;
    if (mu > kMaxShearModulusPa || mu < kMinShearModulusPa) {
      const bool high = mu > kMaxShearModulusPa;
      rep.warnings.push_back(
          "unit_magnitude: the data's stress level is that of a shear modulus of about " + fmt(mu) +
          " Pa (2 P/P_neo-Hooke at each test's peak), " +
          (high ? "above the 30 MPa of the stiffest soft solids: is the stress in kPa (or Pa) "
                  "but declared as MPa (or kPa)?"
                : "below the 10 Pa of the softest gels: is the stress in kPa or MPa but "
                  "declared as Pa?") +
          " The fit and the material follow the numbers as given");
    }
  }
  rep.range = calibrated_range(tests);
  rep.noise_estimate_pa = noise_estimate(tests);

  // 1. Base MR3, widening an upper bound the fit ends on (unless the user set that bound).
  report_progress(0.0, "base");
  auto mr3 = detail::mr3_bounds(o, tests);
  auto base_fit = fit_base_widening(tests, o, mr3, &rep.notes, cancel);
  if (!base_fit) return base_fit.error();
  const FitOutcome base = std::move(base_fit.value());
  rep.mr3_bounds = mr3;
  rep.base = base.fit;
  // Still on a default MR3 upper bound after every widening: the bounds, not the data, set the
  // base fit, so no candidate can be judged against it.
  std::string base_pinned;
  for (const auto& p : base.fit.params) {
    if (!o.bounds.count(p.name) && !p.fixed && is_derived_upper(p.name) && mr3.count(p.name) &&
        p.value >= mr3.at(p.name).upper * (1.0 - 1e-4)) {
      base_pinned += (base_pinned.empty() ? "" : ", ") + p.name + " = " + fmt(p.value) + " Pa";
    }
  }
  if (!base_pinned.empty()) {
    rep.warnings.push_back("the base fit ends on its bounds (" + base_pinned +
                           "): check the units of stress and stretch; no candidate is accepted "
                           "against a base fit limited by its bounds");
  }
  std::vector<double> base_loto;
  std::vector<Fold> folds;  // the base of each fold: its candidates' bounds and start
  if (loto) {
    report_progress(0.1, "base held-out");
    auto h = leave_one_out("none", tests, o, "", folds, cancel);
    if (!h) return h.error();
    base_loto = h.value();
    rep.base.held_out_test_rmse_pa = base_loto;
    rep.base.stats.held_out_rmse_pa =
        pooled(tests, base_loto, std::vector<bool>(tests.size(), true));
  }

  // 2. Diagnose and nominate.
  rep.diagnostics = detail::diagnose(tests, rep.base);
  std::vector<std::pair<std::string, std::string>> todo;  // effect, why
  if (o.auto_effects) {
    for (const auto& e : effect_names()) {
      auto it = rep.diagnostics.nominated.find(e);
      if (it != rep.diagnostics.nominated.end()) todo.emplace_back(e, it->second);
    }
    if (todo.empty()) {
      rep.no_candidate_reason =
          "auto: the base residual is not structured (runs z " + fmt(rep.diagnostics.runs_z) +
          " ≥ −2, lag-1 autocorrelation " + fmt(rep.diagnostics.lag1_autocorr) +
          " ≤ 0.3), so no effect was nominated and none was fitted; \"none\" means \"not "
          "tried\" here, not \"tried and rejected\"";
      rep.notes.push_back(rep.no_candidate_reason);
    }
  } else {
    for (const auto& e : o.effects) todo.emplace_back(e, "requested");
    if (todo.empty()) rep.no_candidate_reason = "effects: [] (the base model alone was asked for)";
  }

  // 3. Fit each candidate.
  std::vector<std::pair<double, std::string>> unexplained_artefacts;  // AIC, why
  // A step of the forward selection: each effect of `todo` added to `prev` (the base at the first
  // step), fitted, and judged against `prev` with the guards above. Its candidates are appended
  // to rep.candidates and their states to `states`.
  std::vector<StepState> states;
  auto run_step = [&](const std::vector<std::pair<std::string, std::string>>& todo,
                      const StepState& prev, double p0, double p1) -> Result<Ok> {
    const size_t n_todo = todo.size();
    const Fit& pfit = *prev.fit;
    const bool first = prev.label.empty();
    // The chain so far with the variant of each effect: a first step keeps its variant apart
    // (make_space's last argument), a chain label carries them all ("a@v+b@w").
    const std::string prev_key = prev.label.find('+') == std::string::npos && !prev.variant.empty()
                                     ? prev.label + "@" + prev.variant
                                     : prev.label;
    for (size_t c = 0; c < n_todo; ++c) {
      const std::string& effect = todo[c].first;
      report_progress(p0 + (p1 - p0) * c / std::max<size_t>(1, n_todo),
                      "candidate " + (first ? "" : prev.label + "+") + effect);
      if (const std::string why = not_applicable(effect, tests, rep.diagnostics); !why.empty()) {
        rep.notes.push_back(effect + " not fitted: " + why);
        continue;
      }
      // Variants: the fibre orientation (anisotropy), the form (strain_stiffening: exponential
      // or Gent). Each is fitted and judged; the accepted one with the lowest AIC is kept.
      std::vector<std::string> variants = {""};
      if (effect == "anisotropy") {
        variants.clear();
        for (const auto& t : tests) {
          // A fibre needs a named axis: tests without an orientation are never the fibre tests.
          if (!t.orientation.empty() &&
              std::find(variants.begin(), variants.end(), t.orientation) == variants.end()) {
            variants.push_back(t.orientation);
          }
        }
      } else if (effect == "strain_stiffening") {
        variants = {"", "gent"};
      }
      std::optional<Candidate> chosen;
      std::optional<StepState> chosen_state;
      rep.candidates_tried.push_back(first ? effect : prev.label + "+" + effect);
      for (const auto& variant : variants) {
        // The candidate's MR3 part gets exactly the previous step's final bounds: extra room for
        // it alone would let ΔAIC measure the bounds rather than the effect.
        const auto& cmr3 = prev.mr3;
        const Options& po = prev.o;
        // A chain step fits "prev+effect@variant" (fit.cpp, make_space), prev with its own
        // variants (a Gent stiffening stays Gent when viscoelasticity is added); the first step
        // the effect alone with its variant.
        const std::string label =
            first ? effect : prev_key + "+" + effect + (variant.empty() ? "" : "@" + variant);
        const std::string sv = first ? variant : "";
        const Space s = detail::make_space(first ? effect : label, tests, po, cmr3, sv);
        std::vector<double> base_mr3;
        for (int j = 0; j < nbase(o); ++j) base_mr3.push_back(base.fit.params[j].value);
        auto starts = fit_starts(s, base_mr3, cmr3);
        if (!first) {  // from the previous optimum, the new effect at its initial guess and neutral
          std::vector<double> a = prev.x, b = prev.x;
          for (size_t j = prev.x.size(); j < s.x0.size(); ++j) {
            a.push_back(s.x0[j]);
            b.push_back(s.neutral[j]);
          }
          starts.insert(starts.begin(), {a, b});
        }
        auto f = detail::fit_space(s, tests, po, starts, n_random_starts(effect, o), cancel);
        if (!f) {
          if (f.error().code == "cancelled") return f.error();
          rep.notes.push_back(effect + " fit failed: " + f.error().message);
          continue;
        }
        FitOutcome best = std::move(f.value());
        // A derived bound (the code set it from the data: the MR3 upper bounds, the stiffening's
        // k1 and k2 upper bounds) that the candidate ends on is widened ×10 and the candidate
        // refitted from its optimum, at most kMaxDerivedWidenings times. The base is not refitted:
        // it ends inside its bounds (else base_pinned), so more room leaves its optimum where it
        // is, and ΔAIC still measures the effect. Bounds the user gave and physical limits stay.
        auto cmr3_w = cmr3;
        Options oc = po;
        std::set<std::string> not_binding;
        if (base_pinned.empty()) {
          auto w = widen_derived(first ? effect : label, sv, tests, oc, cmr3_w, std::move(best),
                                 not_binding, &rep.notes, cancel);
          if (!w) return w.error();
          best = std::move(w.value());
        }
        Candidate cand;
        cand.fit = best.fit;
        cand.delta_aic = cand.fit.stats.aic - pfit.stats.aic;
        cand.delta_bic = cand.fit.stats.bic - pfit.stats.bic;
        double ho_base = kNaN;
        detail::HeldOutVerdict held_out;
        std::string no_held_out_why = !o.held_out ? "held_out: false" : "one test";
        const double improvement = cand.fit.stats.rmse_pa > 0
                                       ? pfit.stats.rmse_pa / cand.fit.stats.rmse_pa
                                       : std::numeric_limits<double>::infinity();
        // A chain step's held-out fits (one chain fit per fold) are run only for a candidate that
        // passes the in-sample guards: the others are rejected whatever they give.
        const bool in_sample_ok =
            cand.delta_aic <= kMaxDeltaAic && cand.delta_bic < 0 && improvement >= kMinImprovement;
        if (!first && !in_sample_ok) no_held_out_why = "not computed: rejected in sample";
        if (loto && (first || in_sample_ok)) {
          no_held_out_why = "no orientation has two tests";
          std::vector<bool> use(tests.size(), true);
          if (effect == "anisotropy") {
            // A test alone in its orientation leaves the fibre unidentified without it.
            for (size_t i = 0; i < tests.size(); ++i) {
              int same = 0;
              for (const auto& t : tests) same += t.orientation == tests[i].orientation;
              use[i] = same >= 2;
            }
          }
          if (std::count(use.begin(), use.end(), true) > 0) {
            auto h = leave_one_out(first ? effect : label, tests, po, sv, folds, cancel);
            if (!h) return h.error();
            cand.fit.held_out_test_rmse_pa = h.value();
            std::vector<int> npts;
            for (const auto& t : tests) npts.push_back(static_cast<int>(t.stretch.size()));
            held_out = detail::held_out_verdict(h.value(), prev.loto, npts, use);
            cand.fit.stats.held_out_rmse_pa = held_out.pooled_candidate_pa;
            ho_base = held_out.pooled_base_pa;
            cand.held_out_base_rmse_pa = ho_base;
            cand.held_out_ratio = held_out.ratio;
          }
        }
        std::vector<std::string> fails;
        if (!(cand.delta_aic <= kMaxDeltaAic)) {
          fails.push_back("ΔAIC " + fmt(cand.delta_aic) + " > −10");
        }
        if (!(cand.delta_bic < 0)) fails.push_back("ΔBIC " + fmt(cand.delta_bic) + " ≥ 0");
        if (!(improvement >= kMinImprovement)) {
          fails.push_back("RMSE improves only ×" + fmt(improvement));
        }
        const double ho = cand.fit.stats.held_out_rmse_pa;
        if (!held_out.failure.empty()) fails.push_back(held_out.failure);
        if (!base_pinned.empty()) fails.emplace_back("the base fit ends on its bounds");
        for (auto& why : bound_or_artefact_problems(cand.fit, tests, o, not_binding)) {
          fails.push_back(std::move(why));
        }
        if (is_measurement_effect(effect)) {
          std::string why = artefact_unexplained(cand.fit, tests, pfit.stats.rmse_pa);
          if (!why.empty()) {
            // Said again in `warnings` when it would otherwise have been selected.
            if (fails.empty()) unexplained_artefacts.emplace_back(cand.fit.stats.aic, why);
            fails.push_back(std::move(why));
          }
        }
        cand.accepted = fails.empty();
        if (cand.accepted) {
          cand.reason = "ΔAIC " + fmt(cand.delta_aic) + ", ΔBIC " + fmt(cand.delta_bic) +
                        ", RMSE ×" + fmt(improvement) + " better" +
                        (std::isfinite(cand.held_out_ratio)
                             ? ", held-out RMSE ratio to " +
                                   std::string(first ? "base " : "the previous step ") +
                                   fmt(cand.held_out_ratio) + " (pooled " + fmt(ho) + " Pa vs " +
                                   fmt(ho_base) + " Pa)"
                             : ", no held-out error (" + no_held_out_why + ")");
        } else {
          std::string r;
          for (const auto& fl : fails) r += (r.empty() ? "" : "; ") + fl;
          cand.reason = r;
        }
        if (!variant.empty()) cand.reason = "variant " + variant + ": " + cand.reason;
        cand.reason = todo[c].second + " -> " + cand.reason;
        const bool better =
            !chosen || (cand.accepted && !chosen->accepted) ||
            (cand.accepted == chosen->accepted && cand.fit.stats.aic < chosen->fit.stats.aic);
        if (better) {
          chosen = std::move(cand);
          chosen_state =
              StepState{nullptr, label, best.x, oc, cmr3_w, chosen->fit.held_out_test_rmse_pa, sv};
        }
      }
      if (chosen) {
        rep.candidates.push_back(std::move(*chosen));
        states.push_back(std::move(*chosen_state));
      }
    }
    return Ok{};
  };
  StepState base_state{&rep.base, "", base.x, o, mr3, base_loto, ""};
  if (auto st = run_step(todo, base_state, 0.15, 0.6); !st) return st.error();

  // 4. Select: the accepted candidate with the lowest AIC. Then forward selection: while the
  // chain's residual is still structured with an error above 1.5× the noise, each remaining
  // candidate is added to the chain and judged against it with the same guards; the accepted
  // one with the lowest AIC extends the chain. At most kMaxChain effects.
  const auto best_accepted = [&](size_t from) {
    int k = -1;
    for (size_t i = from; i < rep.candidates.size(); ++i) {
      const auto& c = rep.candidates[i];
      if (c.accepted && (k < 0 || c.fit.stats.aic < rep.candidates[k].fit.stats.aic)) {
        k = static_cast<int>(i);
      }
    }
    return k;
  };
  int sel_i = best_accepted(0);
  const auto add_step = [&](int i, const std::string& effect) {
    const Candidate& c = rep.candidates[i];
    rep.selected_effects.push_back(effect);
    rep.steps.push_back({effect, c.fit.stats.rmse_pa, c.delta_aic, c.reason});
  };
  if (sel_i >= 0) add_step(sel_i, rep.candidates[sel_i].fit.effect);
  while (sel_i >= 0 && static_cast<int>(rep.selected_effects.size()) < kMaxChain) {
    const Fit prev_fit = rep.candidates[sel_i].fit;
    const Diagnostics d = detail::diagnose(tests, prev_fit);
    if (!(d.structured && prev_fit.stats.rmse_pa > kUnexplainedNoiseFactor * rep.noise_estimate_pa))
      break;
    const auto in_chain = [&](const std::string& e) {
      if (std::find(rep.selected_effects.begin(), rep.selected_effects.end(), e) !=
          rep.selected_effects.end())
        return true;
      // strain_stiffening and anisotropy share k1 and k2: never both.
      const bool ss = e == "strain_stiffening" || e == "anisotropy";
      for (const auto& c : rep.selected_effects) {
        if (ss && (c == "strain_stiffening" || c == "anisotropy")) return true;
      }
      return false;
    };
    std::vector<std::pair<std::string, std::string>> next;
    const std::string chain = detail::join_chain(rep.selected_effects);
    if (o.auto_effects) {
      for (const auto& e : effect_names()) {
        auto it = d.nominated.find(e);
        if (it != d.nominated.end() && !in_chain(e)) {
          next.emplace_back(e, "residual of " + chain + ": " + it->second);
        }
      }
    } else {
      for (const auto& e : o.effects) {
        if (!in_chain(e)) next.emplace_back(e, "requested, on top of " + chain);
      }
    }
    if (next.empty()) break;
    StepState st = states[sel_i];
    st.fit = &prev_fit;
    const size_t from = rep.candidates.size();
    if (auto r = run_step(next, st, 0.6, 0.95); !r) return r.error();
    const int k = best_accepted(from);
    if (k < 0) break;
    sel_i = k;
    add_step(k, detail::split_chain(rep.candidates[k].fit.effect).back());
  }
  const Candidate* sel = sel_i >= 0 ? &rep.candidates[sel_i] : nullptr;
  rep.error_before_pa = rep.base.stats.rmse_pa;
  if (sel) {
    rep.selected_effect = rep.selected_effects.front();
    rep.model = sel->fit.model;
    rep.error_after_pa = sel->fit.stats.rmse_pa;
  } else {
    rep.selected_effect = "none";
    rep.model = rep.base.model;
    rep.error_after_pa = rep.base.stats.rmse_pa;
  }
  rep.improvement_factor = rep.error_after_pa > 0 ? rep.error_before_pa / rep.error_after_pa : 1.0;
  rep.material = without_measurement(rep.model);

  // 5. Re-check: the selected model's residual, and the material the solver actually gets.
  const Fit& sel_fit = sel ? sel->fit : rep.base;
  rep.selected_diagnostics = sel ? detail::diagnose(tests, sel_fit) : rep.diagnostics;
  rep.selected_diagnostics.nominated.clear();
  // Structure alone is not enough: a residual the size of the noise (an error after within
  // 1.5× the noise estimate) leaves nothing a material could explain.
  rep.residual_unexplained = rep.selected_diagnostics.structured &&
                             rep.error_after_pa > kUnexplainedNoiseFactor * rep.noise_estimate_pa;
  if (rep.residual_unexplained) {
    rep.warnings.push_back(
        "residual_unexplained: the residual of the selected model (" + rep.selected_effect +
        ") is still structured (runs z " + fmt(rep.selected_diagnostics.runs_z) +
        ", lag-1 autocorrelation " + fmt(rep.selected_diagnostics.lag1_autocorr) +
        ") and its RMSE " + fmt(rep.error_after_pa) + " Pa is " +
        fmt(rep.error_after_pa / std::max(rep.noise_estimate_pa, 1e-300)) +
        " × the noise estimate " + fmt(rep.noise_estimate_pa) +
        " Pa: part of the data is not explained by the base model or any tried effect (an "
        "artefact such as a drift, or a behaviour outside the vocabulary)");
  }
  for (const auto& [aic, why] : unexplained_artefacts) {
    if (aic < sel_fit.stats.aic) {
      rep.warnings.push_back(
          "a measurement correction that lowers the AIC by " + fmt(rep.base.stats.aic - aic) +
          " was rejected: " + why +
          "; it stands in for a behaviour that no tried effect describes (e.g. a softening)");
    }
  }
  rep.delivered_material_error_pa =
      delivered_rmse(rep.material, tests, &rep.delivered_test_rmse_pa);
  if (rep.material.effect != rep.model.effect ||
      rep.material.more_effects != rep.model.more_effects) {
    std::string removed;
    for (const auto& e : rep.selected_effects) {
      if (is_measurement_effect(e)) removed += (removed.empty() ? "" : " and ") + e;
    }
    rep.notes.push_back("the material delivered to the solver excludes the " + removed +
                        " correction; its error against the data is " +
                        fmt(rep.delivered_material_error_pa) + " Pa (with the correction " +
                        fmt(rep.error_after_pa) + " Pa)");
  }
  // Identifiability of the selected fit: an interval spanning zero for a parameter that is not
  // on its bound, or two parameters correlated beyond 0.99.
  {
    std::string why;
    const auto& ps = sel_fit.params;
    for (const auto& p : ps) {
      if (!p.at_bound && p.ci95_lower < 0 && p.ci95_upper > 0) {
        why += (why.empty() ? "" : "; ") + p.name + " = " + fmt(p.value) + " ± " +
               fmt(1.96 * p.std_error) + " (95 %) spans zero";
      }
    }
    for (size_t i = 0; i < ps.size() && i < sel_fit.correlation.size(); ++i) {
      for (size_t j = i + 1; j < ps.size() && j < sel_fit.correlation[i].size(); ++j) {
        if (std::abs(sel_fit.correlation[i][j]) > 0.99) {
          why += (why.empty() ? "" : "; ") + ps[i].name + " and " + ps[j].name + " correlated " +
                 fmt(sel_fit.correlation[i][j]);
        }
      }
    }
    if (!why.empty()) {
      rep.warnings.push_back("identifiability: " + why +
                             ": these data do not determine them separately (add a test of "
                             "another mode, or fix one by a bound)");
    }
  }
  // 6. Bootstrap intervals and the prediction band of the selected fit (bootstrap.cpp).
  if (o.bootstrap_resamples > 0) {
    report_progress(0.95, "bootstrap");
    const StepState& st = sel_i >= 0 ? states[sel_i] : base_state;
    const Space s =
        detail::make_space(st.label.empty() ? "none" : st.label, tests, st.o, st.mr3, st.variant);
    Fit& f = sel_i >= 0 ? rep.candidates[sel_i].fit : rep.base;
    auto b = detail::bootstrap(s, tests, o, st.x, f, cancel);
    if (!b) return b.error();
    rep.bootstrap = std::move(b.value());
  }
  // The shell's effect materials build on the MR3 membrane (colonsim/material_effects.hpp), so a
  // material with an effect on another base is refused by an insertion job: say so here.
  if (rep.material.base_model != "mooney-rivlin-3" &&
      (rep.material.effect != "none" || !rep.material.more_effects.empty())) {
    std::string chain = rep.material.effect;
    for (const auto& e : rep.material.more_effects) chain += "+" + e;
    rep.warnings.push_back(
        "shell_material: the delivered material (" + rep.material.base_model + " with " + chain +
        ") cannot run in an insertion job: the shell's effect materials add their terms to the "
        "mooney-rivlin-3 membrane only; calibrate with base_model mooney-rivlin-3 to use the "
        "effect in the shell, or with effects \"none\" for the " +
        rep.material.base_model + " base alone");
  }
  if (std::isfinite(sel_fit.stats.r2) && sel_fit.stats.r2 < 0) {
    rep.warnings.push_back("the final fit has R² = " + fmt(sel_fit.stats.r2) +
                           " < 0: it is worse than the mean of the data");
  }
  if (o.base_model == "mooney-rivlin-3" && rep.material.c10_pa == 0 && rep.material.c01_pa == 0 &&
      rep.material.c11_pa == 0) {
    rep.warnings.push_back(
        "the delivered material has C10 = C01 = C11 = 0: it carries no stress in the base "
        "model; check the stretch and stress columns and their units");
  }
  report_progress(1.0, "done");
  return rep;
}

}  // namespace colonsim::calibration
