// Bounded multi-start least squares with Ceres 2.1, and parameter covariance from J^T J.
#include <algorithm>
#include <cmath>
#include <random>

#include <Eigen/Dense>
#include <ceres/ceres.h>

#include "calibration/internal.hpp"

namespace colonsim::calibration::detail {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double mode_i1(Mode mode, double l) {
  const double l2 = lateral_stretch(mode, l);
  const double l3 = 1.0 / (l * l2);
  return l * l + l2 * l2 + l3 * l3 - 3.0;
}

/// Residuals (model − measured)/scale over every test; Jacobian by central differences in x.
/// A robust loss ρ acts per point: r̃ = sign(r) sqrt(ρ(r²)), so Σ r̃² = Σ ρ(r²) (Ceres' own
/// LossFunction would act on the whole block, i.e. on the total cost).
///   huber  ρ(s) = s (s ≤ c²), 2c sqrt(s) − c² otherwise;  cauchy  ρ(s) = c² ln(1 + s/c²).
class StressCost final : public ceres::CostFunction {
 public:
  StressCost(const Space& space, const std::vector<TestData>& tests, double scale, int n,
             const std::string& loss = "none", double loss_scale = 1.0)
      : space_(space), tests_(tests), scale_(scale), loss_(loss), c_(loss_scale) {
    set_num_residuals(n);
    mutable_parameter_block_sizes()->push_back(static_cast<int>(space.xname.size()));
  }

  bool residuals(const double* x, double* r) const {
    const Model m = space_.model(x);
    int k = 0;
    for (const auto& t : tests_) {
      auto sim = space_.simulator ? space_.simulator(m, t) : simulate(m, t);
      if (!sim) return false;
      const double sw = std::sqrt(t.weight);  // Σ w r² (TestData::weight)
      for (size_t i = 0; i < t.stretch.size(); ++i) {
        r[k++] = robust(sw * (sim.value()[i] - t.stress_pa[i]) / scale_);
      }
    }
    return true;
  }

  [[nodiscard]] double robust(double r) const {
    if (loss_ == "none") return r;
    const double s = r * r, c2 = c_ * c_;
    const double rho =
        loss_ == "huber" ? (s <= c2 ? s : 2.0 * c_ * std::sqrt(s) - c2) : c2 * std::log1p(s / c2);
    return std::copysign(std::sqrt(rho), r);
  }

  bool Evaluate(double const* const* parameters, double* r, double** jac) const override {
    const int nx = static_cast<int>(space_.xname.size());
    const double* x = parameters[0];
    if (!residuals(x, r)) return false;
    if (jac == nullptr || jac[0] == nullptr) return true;
    const int n = num_residuals();
    std::vector<double> xp(x, x + nx), rp(n), rm(n);
    for (int j = 0; j < nx; ++j) {
      const double h = 1e-6 * std::max(1.0, std::abs(x[j]));
      xp[j] = x[j] + h;
      if (!residuals(xp.data(), rp.data())) return false;
      xp[j] = x[j] - h;
      if (!residuals(xp.data(), rm.data())) return false;
      xp[j] = x[j];
      for (int i = 0; i < n; ++i) jac[0][i * nx + j] = (rp[i] - rm[i]) / (2.0 * h);
    }
    return true;
  }

 private:
  const Space& space_;
  const std::vector<TestData>& tests_;
  double scale_;
  std::string loss_;
  double c_;
};

class CancelCallback final : public ceres::IterationCallback {
 public:
  explicit CancelCallback(const CancelFn& cancel) : cancel_(cancel) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& /*s*/) override {
    return cancel_ && cancel_() ? ceres::SOLVER_ABORT : ceres::SOLVER_CONTINUE;
  }

 private:
  const CancelFn& cancel_;
};

double clampd(double v, double lo, double hi) {
  return std::min(hi, std::max(lo, v));
}

}  // namespace

DataScales data_scales(const std::vector<TestData>& tests, const std::string& fibre_orientation) {
  DataScales s;
  double pmin = 0.0, pmax = 0.0, amax = 0.0;
  s.l_max = 1.0;
  s.i1_max = 0.0;
  s.i4_fibre_max = 0.0;
  s.t_total_s = 0.0;
  s.dt_min_s = std::numeric_limits<double>::infinity();
  for (const auto& t : tests) {
    for (size_t i = 0; i < t.stretch.size(); ++i) {
      pmin = std::min(pmin, t.stress_pa[i]);
      pmax = std::max(pmax, t.stress_pa[i]);
      amax = std::max(amax, std::abs(t.stress_pa[i]));
      s.l_max = std::max(s.l_max, t.stretch[i]);
      s.i1_max = std::max(s.i1_max, mode_i1(t.mode, t.stretch[i]));
      if (t.orientation == fibre_orientation) {
        s.i4_fibre_max = std::max(s.i4_fibre_max, t.stretch[i] * t.stretch[i] - 1.0);
      }
      if (i > 0 && t.has_time) s.dt_min_s = std::min(s.dt_min_s, t.t_s[i] - t.t_s[i - 1]);
    }
    if (t.has_time && !t.t_s.empty()) s.t_total_s = std::max(s.t_total_s, t.t_s.back() - t.t_s[0]);
  }
  s.p_max_pa = amax > 0 ? amax : 1.0;
  s.p_range_pa = pmax - pmin > 0 ? pmax - pmin : s.p_max_pa;
  s.l_max = std::max(s.l_max, 1.0 + 1e-3);
  s.i1_max = std::max(s.i1_max, 1e-3);
  s.i4_fibre_max = std::max(s.i4_fibre_max, 1e-3);
  if (!(s.t_total_s > 0)) s.t_total_s = 1.0;
  if (!std::isfinite(s.dt_min_s) || s.dt_min_s <= 0) s.dt_min_s = s.t_total_s / 100.0;
  s.w_ref_pa = s.p_max_pa * (s.l_max - 1.0);
  Model nh;
  nh.c10_pa = 1.0;
  nh.c01_pa = 0.0;
  nh.c11_pa = 0.0;
  double c_ref = 0.0;
  for (const auto& t : tests) {
    if (t.stress_pa.empty()) continue;
    // The first point nearest a quarter of the test's extension: a secant below the
    // stiffening of the upper range, above the noise of the toe.
    const double lmax = *std::max_element(t.stretch.begin(), t.stretch.end());
    const double target = 1.0 + 0.25 * (lmax - 1.0);
    size_t k = 0;
    for (size_t i = 1; i < t.stretch.size(); ++i) {
      if (std::abs(t.stretch[i] - target) < std::abs(t.stretch[k] - target)) k = i;
    }
    const double l = t.stretch[k];
    const double pnh = std::abs(nominal_stress(nh, l, lateral_stretch(t.mode, l), false));
    if (pnh > 1e-9) c_ref = std::max(c_ref, std::abs(t.stress_pa[k]) / pnh);
  }
  s.c_ref_pa = c_ref > 0 ? c_ref : s.p_max_pa;
  return s;
}

std::map<std::string, Bound> mr3_bounds(const Options& o, const std::vector<TestData>& tests) {
  // Paper's bounds (He, Bai & Zhou 2019): C10, C01 in [0, 0.06 MPa], C11 in [0, 2.5 MPa]. When the
  // data's stress level c_ref exceeds 10× the C10 bound (stiff rubbers, or a stress unit ×1000),
  // all three are multiplied by the power of ten that puts the C10 bound at 10 c_ref or above.
  if (o.base_model != "mooney-rivlin-3") {  // the other base models (model.cpp, base_defaults)
    std::map<std::string, Bound> b;
    for (const auto& p : base_defaults(o.base_model, data_scales(tests, ""))) {
      auto it = o.bounds.find(p.name);
      b[p.name] = it != o.bounds.end() ? it->second : Bound{p.lower, p.upper};
    }
    return b;
  }
  const double c_ref = data_scales(tests, "").c_ref_pa;
  double f = 1.0;
  if (c_ref > 0.6e6) {
    while (0.06e6 * f < 10.0 * c_ref && f < 1e12) f *= 10.0;
  }
  std::map<std::string, Bound> b = {
      {"c10_pa", {0.0, 0.06e6 * f}}, {"c01_pa", {0.0, 0.06e6 * f}}, {"c11_pa", {0.0, 2.5e6 * f}}};
  for (auto& [k, v] : b) {
    auto it = o.bounds.find(k);
    if (it != o.bounds.end()) v = it->second;
  }
  return b;
}

Space make_space(const std::string& effect, const std::vector<TestData>& tests, const Options& o,
                 const std::map<std::string, Bound>& mr3, const std::string& fibre_orientation) {
  // One block of coordinates per effect of the chain ("a+b", each "name" or "name@variant").
  std::vector<std::pair<std::string, std::string>> chain;
  if (effect != "none") {
    if (effect.find('+') == std::string::npos && effect.find('@') == std::string::npos) {
      chain.emplace_back(effect, fibre_orientation);
    } else {
      for (const auto& el : split_chain(effect)) {
        const auto at = el.find('@');
        chain.emplace_back(el.substr(0, at), at == std::string::npos ? "" : el.substr(at + 1));
      }
    }
  }
  std::string fibre_tests = fibre_orientation;
  for (const auto& [e, variant] : chain) {
    if (e == "anisotropy") fibre_tests = variant;
  }
  const DataScales d = data_scales(tests, fibre_tests);
  Space s;
  s.effect = effect;
  // Internal coordinate: linear x = v / scale, or log x = log10 v. `add` takes SI values.
  struct Coord {
    bool log;
    double scale;
  };
  auto coords = std::make_shared<std::vector<Coord>>();
  auto add = [&](const std::string& name, double lo, double hi, double init, bool log) {
    auto b = o.bounds.find(name);
    if (b != o.bounds.end()) {
      lo = b->second.lower;
      hi = b->second.upper;
    }
    auto in = o.initial.find(name);
    if (in != o.initial.end()) init = in->second;
    auto fx = o.fixed.find(name);  // held: lo = hi, out of the fit (fit_space)
    if (fx != o.fixed.end()) lo = hi = init = fx->second;
    init = clampd(init, lo, hi);
    double scale = 1.0;
    if (log) {
      lo = std::log10(lo);
      hi = std::log10(hi);
      init = std::log10(init);
    } else {
      scale = std::max(std::abs(lo), std::abs(hi));
      if (!(scale > 0)) scale = 1.0;
      lo /= scale;
      hi /= scale;
      init /= scale;
    }
    coords->push_back({log, scale});
    s.is_log.push_back(log);
    s.xscale.push_back(scale);
    s.xname.push_back(name);
    s.lo.push_back(lo);
    s.hi.push_back(hi);
    s.x0.push_back(init);
  };
  auto val = [coords](const double* x, int i) {
    const Coord& c = (*coords)[i];
    return c.log ? std::pow(10.0, x[i]) : x[i] * c.scale;
  };
  // The base model's block. MR3: the paper's initial guess (He, Bai & Zhou 2019): C10 = C01 = 0.03
  // MPa, C11 = 1.25 MPa; the others: base_defaults (model.cpp).
  std::vector<BaseDefault> bd;
  if (o.base_model == "mooney-rivlin-3") {
    bd = {{"c10_pa", "Pa", mr3.at("c10_pa").lower, mr3.at("c10_pa").upper, 0.03e6},
          {"c01_pa", "Pa", mr3.at("c01_pa").lower, mr3.at("c01_pa").upper, 0.03e6},
          {"c11_pa", "Pa", mr3.at("c11_pa").lower, mr3.at("c11_pa").upper, 1.25e6}};
  } else {
    bd = base_defaults(o.base_model, d);
    for (auto& p : bd) {
      if (mr3.count(p.name)) {
        p.lower = mr3.at(p.name).lower;
        p.upper = mr3.at(p.name).upper;
      }
    }
  }
  const int nb = static_cast<int>(bd.size());
  s.n_base = nb;
  for (const auto& p : bd) {
    add(p.name, p.lower, p.upper, p.initial, p.log);
    s.pname.push_back(p.name);
    s.punit.push_back(p.unit);
  }
  auto base_values = [val, nb](const double* x) {
    std::vector<double> v(nb);
    for (int i = 0; i < nb; ++i) v[i] = val(x, i);
    return v;
  };
  auto base = [base_values, bm = o.base_model](const double* x) {
    return base_model_of(bm, base_values(x));
  };
  std::function<std::vector<double>(const double*)> extra = [](const double*) {
    return std::vector<double>{};
  };
  std::function<void(Model&, const double*)> set = [](Model&, const double*) {};

  s.neutral = s.x0;
  std::vector<std::string> names;
  for (const auto& [e, variant] : chain) {
    names.push_back(e);
    const int b0 = static_cast<int>(s.xname.size());
    std::function<std::vector<double>(const double*)> cur_extra = [](const double*) {
      return std::vector<double>{};
    };
    std::function<void(Model&, const double*)> cur_set = [](Model&, const double*) {};
    if (e == "viscoelastic") {
      const double tau_lo = std::max(0.5 * d.dt_min_s, 1e-4), tau_hi = 2.0 * d.t_total_s;
      add("g_total", 0.0, kGTotalMax, 0.4, false);
      add("g_share", 0.0, 1.0, 0.5, false);
      add("tau1_s", tau_lo, tau_hi, std::sqrt(tau_lo * tau_hi) / 3.0, true);
      add("tau_ratio", 3.0, 1000.0, 30.0, true);
      auto prony = [val, b0](const double* x) {
        const double g = val(x, b0 + 0), sh = val(x, b0 + 1), t1 = val(x, b0 + 2),
                     ratio = val(x, b0 + 3);
        return std::vector<double>{g * sh, t1, g * (1.0 - sh), t1 * ratio};
      };
      cur_set = [prony](Model& m, const double* x) {
        const auto p = prony(x);
        m.prony_g = {p[0], p[2]};
        m.prony_tau_s = {p[1], p[3]};
      };
      cur_extra = prony;
      s.pname.insert(s.pname.end(), {"g1", "tau1_s", "g2", "tau2_s"});
      s.punit.insert(s.punit.end(), {"1", "s", "1", "s"});
    } else if (e == "strain_stiffening" && variant == "gent") {
      // Gent form: the limit jm of I1 − 3 lies beyond the largest I1 − 3 in the data.
      add("k1_pa", 0.0, 10.0 * d.p_max_pa, 0.05 * d.p_max_pa, false);
      add("jm", 1.01 * d.i1_max, 1000.0 * d.i1_max, 3.0 * d.i1_max, true);
      cur_set = [val, b0](Model& m, const double* x) {
        m.k1_pa = val(x, b0 + 0);
        m.jm = val(x, b0 + 1);
      };
      cur_extra = [val, b0](const double* x) {
        return std::vector<double>{val(x, b0 + 0), val(x, b0 + 1)};
      };
      s.pname.insert(s.pname.end(), {"k1_pa", "jm"});
      s.punit.insert(s.punit.end(), {"Pa", "1"});
    } else if (e == "strain_stiffening" || e == "anisotropy") {
      const double xmax = e == "anisotropy" ? d.i4_fibre_max : d.i1_max;
      add("k1_pa", 0.0, 20.0 * d.p_max_pa / xmax, 0.1 * d.p_max_pa / xmax, false);
      add("k2", 0.0, 20.0 / (xmax * xmax), 0.5 / (xmax * xmax), false);
      cur_set = [val, b0, variant, e](Model& m, const double* x) {
        m.k1_pa = val(x, b0 + 0);
        m.k2 = val(x, b0 + 1);
        if (e == "anisotropy") m.fibre_orientation = variant;
      };
      cur_extra = [val, b0](const double* x) {
        return std::vector<double>{val(x, b0 + 0), val(x, b0 + 1)};
      };
      s.pname.insert(s.pname.end(), {"k1_pa", "k2"});
      s.punit.insert(s.punit.end(), {"Pa", "1"});
    } else if (e == "mullins") {
      add("mullins_r", 1.01, 50.0, 2.0, false);
      add("mullins_m_pa", 1e-4 * d.w_ref_pa, 10.0 * d.w_ref_pa, 0.1 * d.w_ref_pa, true);
      cur_set = [val, b0](Model& m, const double* x) {
        m.mullins_r = val(x, b0 + 0);
        m.mullins_m_pa = val(x, b0 + 1);
      };
      cur_extra = [val, b0](const double* x) {
        return std::vector<double>{val(x, b0 + 0), val(x, b0 + 1)};
      };
      s.pname.insert(s.pname.end(), {"mullins_r", "mullins_m_pa"});
      s.punit.insert(s.punit.end(), {"1", "Pa"});
    } else if (e == "slack") {
      add("slack_stretch", 0.95, 1.0 + 0.5 * (d.l_max - 1.0), 1.0 + 0.05 * (d.l_max - 1.0), false);
      cur_set = [val, b0](Model& m, const double* x) { m.slack_stretch = val(x, b0 + 0); };
      cur_extra = [val, b0](const double* x) { return std::vector<double>{val(x, b0 + 0)}; };
      s.pname.push_back("slack_stretch");
      s.punit.push_back("1");
    } else if (e == "compliance") {
      // K_ref = P_max/(λ_max − 1): at K = K_ref the grips would take the whole measured
      // extension at the peak (λ = 1), so K below it is impossible for P > 0.
      const double k_ref = d.p_max_pa / (d.l_max - 1.0);
      add("series_modulus_pa", k_ref, 1e4 * k_ref, 5.0 * k_ref, true);
      cur_set = [val, b0](Model& m, const double* x) { m.series_modulus_pa = val(x, b0 + 0); };
      cur_extra = [val, b0](const double* x) { return std::vector<double>{val(x, b0 + 0)}; };
      s.pname.push_back("series_modulus_pa");
      s.punit.push_back("Pa");
    } else if (e == "offset") {
      // A zero offset of the load cell: at most half the measured stress range either way.
      add("offset_pa", -0.5 * d.p_range_pa, 0.5 * d.p_range_pa, 0.0, false);
      cur_set = [val, b0](Model& m, const double* x) { m.offset_pa = val(x, b0 + 0); };
      cur_extra = [val, b0](const double* x) { return std::vector<double>{val(x, b0 + 0)}; };
      s.pname.push_back("offset_pa");
      s.punit.push_back("Pa");
    }
    s.neutral.resize(s.xname.size());
    for (size_t j = b0; j < s.xname.size(); ++j) s.neutral[j] = s.x0[j];
    if (e == "viscoelastic" || e == "strain_stiffening" || e == "anisotropy") {
      s.neutral[b0] = s.lo[b0];  // g_total = 0, k1 = 0
    } else if (e == "mullins" || e == "compliance") {
      s.neutral[b0] = s.hi[b0];  // r = 50, K = 1e4 K_ref
    } else if (e == "slack") {
      s.neutral[b0] = clampd(1.0 / (*coords)[b0].scale, s.lo[b0], s.hi[b0]);  // λ0 = 1
    } else if (e == "offset") {
      s.neutral[b0] = 0.0;  // P0 = 0
    }
    set = [set, cur_set](Model& m, const double* x) {
      set(m, x);
      cur_set(m, x);
    };
    extra = [extra, cur_extra](const double* x) {
      auto v = extra(x);
      const auto w = cur_extra(x);
      v.insert(v.end(), w.begin(), w.end());
      return v;
    };
  }
  s.effect = chain.size() > 1 ? join_chain(names) : effect;
  s.model = [base, set, names](const double* x) {
    Model m = base(x);
    m.effect = names.empty() ? "none" : names[0];
    m.more_effects.assign(names.begin() + (names.empty() ? 0 : 1), names.end());
    set(m, x);
    return m;
  };
  s.values = [base_values, extra](const double* x) {
    std::vector<double> v = base_values(x);
    const auto e = extra(x);
    v.insert(v.end(), e.begin(), e.end());
    return v;
  };
  return s;
}

std::vector<std::string> split_chain(const std::string& label) {
  std::vector<std::string> out;
  size_t start = 0;
  while (start <= label.size()) {
    const size_t plus = label.find('+', start);
    out.push_back(
        label.substr(start, plus == std::string::npos ? std::string::npos : plus - start));
    if (plus == std::string::npos) break;
    start = plus + 1;
  }
  return out;
}

std::string join_chain(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : "+") + n;
  return out;
}

std::vector<double> remap(const Space& from, const Space& to, const std::vector<double>& x) {
  std::vector<double> y = x;
  for (size_t j = 0; j < x.size() && j < to.xname.size(); ++j) {
    if (from.is_log[j] || to.is_log[j]) continue;
    y[j] = std::clamp(x[j] * from.xscale[j] / to.xscale[j], to.lo[j], to.hi[j]);
  }
  return y;
}

FitStats stats_of(const std::vector<TestData>& tests, const std::vector<std::vector<double>>& model,
                  int k) {
  FitStats st;
  double sse = 0, sum = 0, pmin = std::numeric_limits<double>::infinity(), pmax = -pmin;
  int n = 0;
  for (size_t t = 0; t < tests.size(); ++t) {
    for (size_t i = 0; i < tests[t].stress_pa.size(); ++i) {
      const double y = tests[t].stress_pa[i];
      const double r = y - model[t][i];
      sse += r * r;
      sum += y;
      pmin = std::min(pmin, y);
      pmax = std::max(pmax, y);
      ++n;
    }
  }
  const double mean = n ? sum / n : 0.0;
  double sst = 0;
  for (const auto& t : tests) {
    for (double y : t.stress_pa) sst += (y - mean) * (y - mean);
  }
  st.n_points = n;
  st.n_params = k;
  st.sse_pa2 = sse;
  st.rmse_pa = n ? std::sqrt(sse / n) : 0.0;
  st.nrmse = pmax > pmin ? st.rmse_pa / (pmax - pmin) : kNaN;
  st.r2 = sst > 0 ? 1.0 - sse / sst : kNaN;
  const double ll = n * std::log(std::max(sse / std::max(n, 1), 1e-300));
  st.aic = ll + 2.0 * k;
  st.bic = ll + k * std::log(std::max(n, 1));
  return st;
}

Result<FitOutcome> fit_space(const Space& space, const std::vector<TestData>& tests,
                             const Options& o, std::vector<std::vector<double>> starts,
                             int n_random, const CancelFn& cancel, const FitLimits& limits) {
  const int nx = static_cast<int>(space.xname.size());
  int n = 0;
  for (const auto& t : tests) n += static_cast<int>(t.stretch.size());
  if (n <= nx) {
    return Error{"invalid_model", std::to_string(n) + " data points for " + std::to_string(nx) +
                                      " parameters: a fit needs more points than parameters"};
  }
  const DataScales d = data_scales(tests, "");
  const double scale = d.p_max_pa;

  std::mt19937_64 rng(o.seed * 7919u + static_cast<unsigned>(nx) * 31u +
                      std::hash<std::string>{}(space.effect) % 1000u);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  for (int r = 0; r < n_random; ++r) {
    std::vector<double> x(nx);
    const std::vector<double>& base = starts.empty() ? space.x0 : starts.front();
    for (int j = 0; j < nx; ++j) {
      // MR3 coordinates stay at the first start (they are well determined); effect ones roam.
      x[j] = (j < space.n_base && !starts.empty())
                 ? base[j]
                 : space.lo[j] + u01(rng) * (space.hi[j] - space.lo[j]);
    }
    starts.push_back(x);
  }
  if (starts.empty()) starts.push_back(space.x0);

  // One bounded Levenberg–Marquardt solve from x in the box [lo, hi]; coordinates with
  // lo == hi are held fixed. false: x could not be evaluated.
  struct Solve {
    bool ok = false;
    bool cancelled = false;
    double cost = std::numeric_limits<double>::infinity();
    int iterations = 0;
    bool converged = false;
  };
  auto solve = [&](std::vector<double>& x, const std::vector<double>& lo,
                   const std::vector<double>& hi) {
    Solve out;
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    auto* cost = new StressCost(space, tests, scale, n, o.loss, o.loss_scale);
    std::vector<int> fixed;
    for (int j = 0; j < nx; ++j) {
      if (!(hi[j] > lo[j])) fixed.push_back(j);
    }
    {
      std::vector<double> r(n);
      const bool ok = cost->residuals(x.data(), r.data());
      if (!ok || static_cast<int>(fixed.size()) == nx) {
        delete cost;
        // Nothing to solve for: the cost of x itself (Ceres' ½ Σ r²).
        out.ok = ok;
        out.cost = 0.0;
        for (double v : r) out.cost += 0.5 * v * v;
        out.converged = ok;
        return out;
      }
    }
    problem.AddResidualBlock(cost, nullptr, x.data());
    for (int j = 0; j < nx; ++j) {
      if (hi[j] > lo[j]) {
        problem.SetParameterLowerBound(x.data(), j, lo[j]);
        problem.SetParameterUpperBound(x.data(), j, hi[j]);
      }
    }
    if (!fixed.empty()) problem.SetManifold(x.data(), new ceres::SubsetManifold(nx, fixed));
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_QR;
    so.max_num_iterations = limits.max_iterations;
    so.function_tolerance = 1e-12;
    so.gradient_tolerance = 1e-14;
    so.parameter_tolerance = 1e-12;
    so.num_threads = 1;
    so.logging_type = ceres::SILENT;
    CancelCallback cb(cancel);
    so.callbacks.push_back(&cb);
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    out.cancelled = summary.termination_type == ceres::USER_FAILURE;
    out.ok = std::isfinite(summary.final_cost);
    out.cost = summary.final_cost;
    out.iterations = static_cast<int>(summary.iterations.size());
    out.converged = summary.termination_type == ceres::CONVERGENCE;
    return out;
  };

  double best_cost = std::numeric_limits<double>::infinity();
  std::vector<double> best;
  int best_iter = 0;
  bool best_conv = false;
  std::vector<std::vector<double>> tried;
  for (auto x : starts) {
    if (cancel && cancel()) return Error{"cancelled", "calibration cancelled"};
    for (int j = 0; j < nx; ++j) x[j] = clampd(x[j], space.lo[j], space.hi[j]);
    // The fit is deterministic: a start equal to an earlier one (the base's random starts keep
    // the MR3 coordinates of the first) would give the same optimum.
    if (std::find(tried.begin(), tried.end(), x) != tried.end()) continue;
    tried.push_back(x);
    const Solve s = solve(x, space.lo, space.hi);
    if (s.cancelled) return Error{"cancelled", "calibration cancelled"};
    if (s.ok && s.cost < best_cost) {
      best_cost = s.cost;
      best = x;
      best_iter = s.iterations;
      best_conv = s.converged;
    }
  }
  // Active-set polish of the best start. Ceres projects each step onto the box, so when the
  // Gauss–Newton step points out of the box in coordinates correlated with the others the solve
  // stops short of the constrained optimum (Treloar uniaxial + pure shear: SSE 3.9 % high; one
  // VHB relaxation test: ×100, on a corner). Hold fixed the coordinates on a bound whose
  // gradient points outward (the KKT condition holds there), free the others, solve; repeat
  // while the cost falls. Each result is kept only if it lowers the cost.
  const StressCost polish_cost(space, tests, scale, n, o.loss, o.loss_scale);
  for (int round = 0; round < 4 && !best.empty(); ++round) {
    std::vector<double> r(n), jac(static_cast<size_t>(n) * nx);
    const double* xs[] = {best.data()};
    double* js[] = {jac.data()};
    if (!polish_cost.Evaluate(xs, r.data(), js)) break;
    std::vector<double> lo = space.lo, hi = space.hi;
    bool any_bound = false;
    for (int j = 0; j < nx; ++j) {
      double g = 0;  // ∂(½ Σ r²)/∂x_j
      for (int i = 0; i < n; ++i) g += jac[static_cast<size_t>(i) * nx + j] * r[i];
      const double tol = 1e-6 * std::max(1.0, space.hi[j] - space.lo[j]);
      const bool at_lo = best[j] <= space.lo[j] + tol, at_hi = best[j] >= space.hi[j] - tol;
      any_bound |= at_lo || at_hi;
      if ((at_lo && g >= 0) || (at_hi && g <= 0)) lo[j] = hi[j] = best[j];
    }
    if (!any_bound) break;
    const double before = best_cost;
    std::vector<double> x = best;
    const Solve s = solve(x, lo, hi);
    if (s.cancelled) return Error{"cancelled", "calibration cancelled"};
    if (s.ok && s.cost < best_cost) {
      best_cost = s.cost;
      best = x;
      best_iter += s.iterations;
      best_conv = s.converged;
    }
    if (!(best_cost < before * (1.0 - 1e-9))) break;
  }
  if (best.empty()) return Error{"invalid_model", "no start of the fit could be evaluated"};

  FitOutcome out;
  out.x = best;
  Fit& f = out.fit;
  f.effect = space.effect;
  f.model = space.model(best.data());
  for (const auto& t : tests) {
    auto sim = space.simulator ? space.simulator(f.model, t) : simulate(f.model, t);
    if (!sim) return sim.error();
    f.model_pa.push_back(sim.value());
  }
  int n_fixed = 0;  // held coordinates (Options::fixed) are not parameters of the fit
  for (int j = 0; j < nx; ++j) n_fixed += space.hi[j] > space.lo[j] ? 0 : 1;
  f.stats = stats_of(tests, f.model_pa, nx - n_fixed);
  f.stats.iterations = best_iter;
  f.stats.converged = best_conv;
  for (size_t t = 0; t < tests.size(); ++t) {
    f.test_rmse_pa.push_back(stats_of({tests[t]}, {f.model_pa[t]}, 0).rmse_pa);
  }

  // Covariance of x: s² (JᵀJ)⁻¹ with s² = SSE/(n − k) on the normalised residuals; mapped to
  // the reported parameters by the delta method, C_p = T C_x Tᵀ, T = ∂p/∂x.
  StressCost cost(space, tests, scale, n, o.loss, o.loss_scale);
  std::vector<double> r(n), jac(static_cast<size_t>(n) * nx);
  const double* params[] = {best.data()};
  double* jacs[] = {jac.data()};
  std::vector<double> values = space.values(best.data());
  const int np = static_cast<int>(values.size());
  std::vector<double> sd(np, kNaN);
  std::vector<bool> at_bound(np, false);
  Eigen::MatrixXd tm(np, nx);
  std::vector<double> xp = best;
  for (int j = 0; j < nx; ++j) {
    const double h = 1e-6 * std::max(1.0, std::abs(best[j]));
    xp[j] = best[j] + h;
    const auto vp = space.values(xp.data());
    xp[j] = best[j] - h;
    const auto vm = space.values(xp.data());
    xp[j] = best[j];
    for (int i = 0; i < np; ++i) tm(i, j) = (vp[i] - vm[i]) / (2.0 * h);
  }
  for (int i = 0; i < np; ++i) {
    for (int j = 0; j < nx; ++j) {
      const double tol = 1e-6 * std::max(1.0, space.hi[j] - space.lo[j]);
      const bool on = space.hi[j] > space.lo[j] &&
                      (best[j] <= space.lo[j] + tol || best[j] >= space.hi[j] - tol);
      if (on && std::abs(tm(i, j)) > 0) at_bound[i] = true;
    }
  }
  if (limits.covariance && cost.Evaluate(params, r.data(), jacs)) {
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> jm(
        jac.data(), n, nx);
    for (int j = 0; j < nx; ++j)  // a held coordinate carries no uncertainty
      if (!(space.hi[j] > space.lo[j])) jm.col(j).setZero();
    double sse = 0;
    for (double v : r) sse += v * v;
    const double s2 = sse / std::max(1, n - (nx - n_fixed));
    const Eigen::MatrixXd jtj = jm.transpose() * jm;
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(jtj, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const auto& sv = svd.singularValues();
    const double cutoff = 1e-12 * (sv.size() ? sv(0) : 0.0);
    bool singular = false;
    Eigen::VectorXd inv(sv.size());
    for (int i = 0; i < sv.size(); ++i) {
      if (sv(i) > cutoff && sv(i) > 0)
        inv(i) = 1.0 / sv(i);
      else {
        inv(i) = 0.0;
        singular = true;
      }
    }
    const Eigen::MatrixXd cx = s2 * svd.matrixV() * inv.asDiagonal() * svd.matrixU().transpose();
    // Pooled within-test lag-1 autocorrelation of the residual: AR(1) noise of coefficient ρ
    // inflates the variance of a least-squares estimate by about (1 + ρ)/(1 − ρ).
    double num = 0, den = 0;
    int k0 = 0;
    for (const auto& t : tests) {
      const int nt = static_cast<int>(t.stretch.size());
      for (int i = 0; i < nt; ++i) {
        den += r[k0 + i] * r[k0 + i];
        if (i + 1 < nt) num += r[k0 + i] * r[k0 + i + 1];
      }
      k0 += nt;
    }
    const double rho = den > 0 ? std::clamp(num / den, 0.0, 0.99) : 0.0;
    f.residual_lag1 = den > 0 ? num / den : 0.0;
    const double inflation = (1.0 + rho) / (1.0 - rho);
    const Eigen::MatrixXd cp = inflation * (tm * cx * tm.transpose());
    (void)singular;  // with the pseudo-inverse the error is a lower bound
    for (int i = 0; i < np; ++i) {
      if (cp(i, i) >= 0) sd[i] = std::sqrt(cp(i, i));
    }
    f.correlation.assign(np, std::vector<double>(np, kNaN));
    for (int i = 0; i < np; ++i) {
      for (int j = 0; j < np; ++j) {
        const double d = cp(i, i) * cp(j, j);
        if (d > 0) f.correlation[i][j] = cp(i, j) / std::sqrt(d);
      }
    }
  }
  for (int i = 0; i < np; ++i) {
    Param p;
    p.name = space.pname[i];
    p.unit = space.punit[i];
    p.value = values[i];
    p.std_error = sd[i];
    p.ci95_lower = values[i] - 1.96 * sd[i];
    p.ci95_upper = values[i] + 1.96 * sd[i];
    p.at_bound = at_bound[i];
    p.fixed = o.fixed.count(p.name) > 0;
    // Reported bounds: the internal box mapped through T's dominant coordinate.
    int jmax = 0;
    for (int j = 1; j < nx; ++j) {
      if (std::abs(tm(i, j)) > std::abs(tm(i, jmax))) jmax = j;
    }
    std::vector<double> lo = best, hi = best;
    lo[jmax] = space.lo[jmax];
    hi[jmax] = space.hi[jmax];
    const double a = space.values(lo.data())[i], b = space.values(hi.data())[i];
    p.lower = std::min(a, b);
    p.upper = std::max(a, b);
    f.params.push_back(p);
  }
  return out;
}

}  // namespace colonsim::calibration::detail
