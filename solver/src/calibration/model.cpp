// Constitutive kernels and homogeneous-test simulation (colonsim/calibration.hpp).
#include <algorithm>
#include <cctype>
#include <cmath>

#include "calibration/internal.hpp"
#include "colonsim/calibration.hpp"

namespace colonsim::calibration {

namespace {

/// f(x) = k1/(2 k2) [exp(k2 x²) − 1] and its derivatives f' = k1 x e^{k2 x²},
/// f'' = k1 (1 + 2 k2 x²) e^{k2 x²}; limit k1 x²/2 as k2 → 0.
double exp_energy(double k1, double k2, double x) {
  if (std::abs(k2) < 1e-12) return 0.5 * k1 * x * x;
  return k1 / (2.0 * k2) * std::expm1(k2 * x * x);
}
double exp_energy_d1(double k1, double k2, double x) {
  return k1 * x * std::exp(k2 * x * x);
}
double exp_energy_d2(double k1, double k2, double x) {
  return k1 * (1.0 + 2.0 * k2 * x * x) * std::exp(k2 * x * x);
}

/// Gent (1996) limited extensibility: f = −(k1 jm/2) ln(1 − x/jm), f' = (k1/2)/(1 − x/jm),
/// f'' = (k1/(2 jm))/(1 − x/jm)²; NaN at or beyond the limit x ≥ jm.
double gent_energy(double k1, double jm, double x) {
  return x < jm ? -0.5 * k1 * jm * std::log1p(-x / jm) : std::nan("");
}
double gent_d1(double k1, double jm, double x) {
  return x < jm ? 0.5 * k1 / (1.0 - x / jm) : std::nan("");
}
double gent_d2(double k1, double jm, double x) {
  return x < jm ? 0.5 * k1 / (jm * (1.0 - x / jm) * (1.0 - x / jm)) : std::nan("");
}
double stiff_energy(const Model& m, double x) {
  return m.jm > 0 ? gent_energy(m.k1_pa, m.jm, x) : exp_energy(m.k1_pa, m.k2, x);
}
double stiff_d1(const Model& m, double x) {
  return m.jm > 0 ? gent_d1(m.k1_pa, m.jm, x) : exp_energy_d1(m.k1_pa, m.k2, x);
}
double stiff_d2(const Model& m, double x) {
  return m.jm > 0 ? gent_d2(m.k1_pa, m.jm, x) : exp_energy_d2(m.k1_pa, m.k2, x);
}

bool stiffening_on(const Model& m) {
  return has_effect(m, "strain_stiffening");
}
bool fibre_on(const Model& m, bool fibre) {
  return fibre && has_effect(m, "anisotropy");
}

}  // namespace

bool has_effect(const Model& m, const std::string& effect) {
  return m.effect == effect ||
         std::find(m.more_effects.begin(), m.more_effects.end(), effect) != m.more_effects.end();
}

std::string to_string(Mode mode) {
  switch (mode) {
    case Mode::uniaxial:
      return "uniaxial";
    case Mode::equibiaxial:
      return "equibiaxial";
    case Mode::pure_shear:
      return "pure_shear";
  }
  return "uniaxial";
}

std::optional<Mode> mode_from_string(const std::string& name) {
  if (name == "uniaxial") return Mode::uniaxial;
  if (name == "equibiaxial") return Mode::equibiaxial;
  if (name == "pure_shear") return Mode::pure_shear;
  return std::nullopt;
}

double lateral_stretch(Mode mode, double stretch) {
  switch (mode) {
    case Mode::uniaxial:
      return 1.0 / std::sqrt(stretch);
    case Mode::equibiaxial:
      return stretch;
    case Mode::pure_shear:
      return 1.0;
  }
  return 1.0;
}

const std::vector<std::string>& effect_names() {
  static const std::vector<std::string> kNames = {
      "viscoelastic", "strain_stiffening", "mullins", "anisotropy",
      "slack",        "compliance",        "offset"};
  return kNames;
}

bool is_effect_name(const std::string& name) {
  const auto& n = effect_names();
  return std::find(n.begin(), n.end(), name) != n.end();
}

bool is_measurement_effect(const std::string& name) {
  return name == "slack" || name == "compliance" || name == "offset";
}

const std::vector<std::string>& base_model_names() {
  static const std::vector<std::string> kNames = {"mooney-rivlin-3", "yeoh-3", "ogden-1", "ogden-2",
                                                  "ogden-3",         "gent",   "hgo"};
  return kNames;
}

bool is_base_model(const std::string& name) {
  const auto& n = base_model_names();
  return std::find(n.begin(), n.end(), name) != n.end();
}

std::vector<std::pair<std::string, std::string>> base_parameters(const std::string& b) {
  if (b == "mooney-rivlin-3") return {{"c10_pa", "Pa"}, {"c01_pa", "Pa"}, {"c11_pa", "Pa"}};
  if (b == "yeoh-3") return {{"c10_pa", "Pa"}, {"c20_pa", "Pa"}, {"c30_pa", "Pa"}};
  if (b == "gent") return {{"mu_pa", "Pa"}, {"jm_gent", "1"}};
  if (b == "hgo")
    return {{"c10_pa", "Pa"}, {"k1_fibre_pa", "Pa"}, {"k2_fibre", "1"}, {"fibre_angle_rad", "1"}};
  if (b == "ogden-1" || b == "ogden-2" || b == "ogden-3") {
    std::vector<std::pair<std::string, std::string>> out;
    for (int p = 1; p <= b.back() - '0'; ++p) {
      out.push_back({"mu" + std::to_string(p) + "_pa", "Pa"});
      out.push_back({"alpha" + std::to_string(p), "1"});
    }
    return out;
  }
  return {};
}

BaseMaterial base_material(const Model& m) {
  const auto& v = m.base_params;
  const std::size_t n = base_parameters(m.base_model).size();
  if (m.base_model == "mooney-rivlin-3" || n == 0 || v.size() != n)
    return MooneyRivlin3{m.c10_pa, m.c01_pa, m.c11_pa};
  if (m.base_model == "yeoh-3") return Yeoh3{v[0], v[1], v[2]};
  if (m.base_model == "gent") return Gent{v[0], v[1]};
  if (m.base_model == "hgo") return HolzapfelGasserOgden{v[0], v[1], v[2], v[3]};
  Ogden o;
  o.n = static_cast<int>(n / 2);
  for (int p = 0; p < o.n; ++p) {
    o.mu_pa[p] = v[2 * p];
    o.alpha[p] = v[2 * p + 1];
  }
  return o;
}

namespace {
bool is_mr3(const Model& m) {
  return std::holds_alternative<MooneyRivlin3>(base_material(m));
}
}  // namespace

double strain_energy(const Model& m, double l1, double l2, bool fibre) {
  const double l3 = 1.0 / (l1 * l2);
  const double i1 = l1 * l1 + l2 * l2 + l3 * l3;
  double w = 0.0;
  if (is_mr3(m)) {
    const double i2 = 1.0 / (l1 * l1) + 1.0 / (l2 * l2) + 1.0 / (l3 * l3);
    w = m.c10_pa * (i1 - 3.0) + m.c01_pa * (i2 - 3.0) + m.c11_pa * (i1 - 3.0) * (i2 - 3.0);
  } else {
    w = principal_energy(base_material(m), l1, l2);
  }
  if (stiffening_on(m)) w += stiff_energy(m, i1 - 3.0);
  if (fibre_on(m, fibre)) {
    const double x = l1 * l1 - 1.0;
    if (x > 0.0) w += exp_energy(m.k1_pa, m.k2, x);
  }
  return w;
}

double nominal_stress(const Model& m, double l1, double l2, bool fibre) {
  const double l3 = 1.0 / (l1 * l2);
  const double i1 = l1 * l1 + l2 * l2 + l3 * l3;
  // ∂I1/∂λ1 = 2(λ1 − λ3²/λ1), ∂I2/∂λ1 = −2λ1⁻³ + 2λ3⁻²/λ1 (λ3 = 1/(λ1λ2)).
  const double di1 = 2.0 * (l1 - l3 * l3 / l1);
  double p = 0.0;
  if (is_mr3(m)) {
    const double i2 = 1.0 / (l1 * l1) + 1.0 / (l2 * l2) + 1.0 / (l3 * l3);
    const double w1 = m.c10_pa + m.c11_pa * (i2 - 3.0);
    const double w2 = m.c01_pa + m.c11_pa * (i1 - 3.0);
    const double di2 = -2.0 / (l1 * l1 * l1) + 2.0 / (l3 * l3 * l1);
    p = w1 * di1 + w2 * di2;
  } else {
    p = principal_nominal_stress(base_material(m), l1, l2);
  }
  if (stiffening_on(m)) p += stiff_d1(m, i1 - 3.0) * di1;
  if (fibre_on(m, fibre)) {
    const double x = l1 * l1 - 1.0;
    if (x > 0.0) p += exp_energy_d1(m.k1_pa, m.k2, x) * 2.0 * l1;
  }
  return p;
}

double uniaxial_tangent(const Model& m, double l) {
  if (!is_mr3(m)) {  // the other base models: a central difference of the closed form
    const double h = 1e-6 * l;
    return (detail::elastic_stress(m, Mode::uniaxial, l + h, false) -
            detail::elastic_stress(m, Mode::uniaxial, l - h, false)) /
           (2.0 * h);
  }
  // P = 2(λ − λ⁻²)(W1 + W2/λ); I1 = λ² + 2/λ, I2 = 2λ + λ⁻²; I1' = 2a, I2' = 2a/λ.
  const double a = l - 1.0 / (l * l);
  const double da = 1.0 + 2.0 / (l * l * l);
  const double i1 = l * l + 2.0 / l, i2 = 2.0 * l + 1.0 / (l * l);
  const double di1 = 2.0 * a, di2 = 2.0 * a / l;
  double w1 = m.c10_pa + m.c11_pa * (i2 - 3.0);
  double dw1 = m.c11_pa * di2;
  const double w2 = m.c01_pa + m.c11_pa * (i1 - 3.0);
  const double dw2 = m.c11_pa * di1;
  if (stiffening_on(m)) {
    w1 += stiff_d1(m, i1 - 3.0);
    dw1 += stiff_d2(m, i1 - 3.0) * di1;
  }
  const double b = w1 + w2 / l;
  const double db = dw1 + dw2 / l - w2 / (l * l);
  return 2.0 * (da * b + a * db);
}

const std::vector<std::pair<std::string, std::string>>& orientation_vocabulary() {
  // Label -> solver fibre axis (docs/calibration.md §6). Compared after trim and lower case.
  static const std::vector<std::pair<std::string, std::string>> kVocabulary = {
      {"longitudinal", "axial"},
      {"axial", "axial"},
      {"circumferential", "circumferential"},
      {"hoop", "circumferential"}};
  return kVocabulary;
}

std::optional<std::string> orientation_axis(const std::string& label) {
  std::string l;
  for (char c : label) {
    if (!std::isspace(static_cast<unsigned char>(c))) {
      l += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    }
  }
  for (const auto& [name, axis] : orientation_vocabulary()) {
    if (l == name) return axis;
  }
  return std::nullopt;
}

namespace detail {

bool fibre_test(const Model& m, const std::string& orientation) {
  if (!has_effect(m, "anisotropy") || m.fibre_orientation.empty()) return false;
  if (orientation == m.fibre_orientation) return true;
  const auto a = orientation_axis(orientation), b = orientation_axis(m.fibre_orientation);
  return a && b && *a == *b;
}

/// The lateral stretch λ2 at load stretch λ: the mode's (calibration.hpp) except for an HGO base
/// in uniaxial tension, whose fibre off the load axis breaks the symmetry λ2 = λ3: there λ2
/// solves P22 = ∂Ŵ/∂λ2 = 0 (bisection; ∂Ŵ/∂λ2 increases with λ2).
double lateral_of(const Model& m, Mode mode, double l) {
  if (mode != Mode::uniaxial || m.base_model != "hgo" || m.base_params.size() != 4)
    return lateral_stretch(mode, l);
  const double th = m.base_params[3];
  if (std::abs(std::sin(th)) < 1e-12) return lateral_stretch(mode, l);  // fibre along the load
  HolzapfelGasserOgden swapped{m.base_params[0], m.base_params[1], m.base_params[2],
                               0.5 * 3.14159265358979323846 - th};
  auto p2 = [&](double l2) { return principal_nominal_stress(swapped, l2, l); };
  double lo = 0.1 / std::sqrt(std::max(l, 1.0)), hi = 10.0 / std::sqrt(std::min(l, 1.0));
  if (!(p2(lo) < 0.0) || !(p2(hi) > 0.0)) return lateral_stretch(mode, l);
  for (int it = 0; it < 80 && hi - lo > 1e-15 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (p2(mid) > 0.0 ? hi : lo) = mid;
  }
  return 0.5 * (lo + hi);
}

/// Elastic stress along the load at true stretch λ.
double elastic_stress(const Model& m, Mode mode, double l, bool fibre) {
  return nominal_stress(m, l, lateral_of(m, mode, l), fibre);
}

/// The model a test sees: an HGO base's fibre angle measured from the test's load axis (axis 2
/// for a circumferential test, θ → π/2 − θ).
Model oriented(const Model& m, const std::string& orientation) {
  if (m.base_model != "hgo" || m.base_params.size() != 4) return m;
  const auto axis = orientation_axis(orientation);
  if (!axis || *axis != "circumferential") return m;
  Model o = m;
  o.base_params[3] = 0.5 * 3.14159265358979323846 - m.base_params[3];
  return o;
}

/// Solves λ + P(λ)/K = λ_meas for λ (compliance), safeguarded Newton on a bracket.
double true_stretch_compliance(const Model& m, Mode mode, double lm, bool fibre) {
  const double k = m.series_modulus_pa;
  if (!(k < std::numeric_limits<double>::infinity())) return lm;
  double lo = std::min(1.0, lm), hi = std::max(1.0, lm);
  auto g = [&](double l) { return l + elastic_stress(m, mode, l, fibre) / k - lm; };
  double x = lm;
  double gx = g(x);
  for (int it = 0; it < 60 && std::abs(gx) > 1e-13; ++it) {
    if (gx > 0)
      hi = x;
    else
      lo = x;
    const double h = 1e-7 * std::max(1.0, std::abs(x));
    const double slope = (g(x + h) - g(x - h)) / (2.0 * h);
    double xn = slope > 0 ? x - gx / slope : 0.5 * (lo + hi);
    if (!(xn > lo && xn < hi)) xn = 0.5 * (lo + hi);
    x = xn;
    gx = g(x);
    if (hi - lo < 1e-14) break;
  }
  return x;
}

std::vector<BaseDefault> base_defaults(const std::string& b, const DataScales& d) {
  const double c = d.c_ref_pa, x = d.i1_max;
  std::vector<BaseDefault> out;
  if (b == "yeoh-3") {
    out = {{"c10_pa", "Pa", 0.0, 100.0 * c, c},
           {"c20_pa", "Pa", -10.0 * c / x, 100.0 * c / x, 0.0},
           {"c30_pa", "Pa", 0.0, 100.0 * c / (x * x), 0.0}};
  } else if (b == "gent") {
    out = {{"mu_pa", "Pa", 0.0, 200.0 * c, 2.0 * c},
           {"jm_gent", "1", 1.01 * x, 1000.0 * x, 10.0 * x, true}};
  } else if (b == "hgo") {
    const double x4 = std::max(d.l_max * d.l_max - 1.0, 1e-3);  // I4 − 1 of a fibre on the load
    out = {{"c10_pa", "Pa", 0.0, 100.0 * c, 0.5 * c},
           {"k1_fibre_pa", "Pa", 0.0, 20.0 * d.p_max_pa / x4, 0.1 * d.p_max_pa / x4},
           {"k2_fibre", "1", 0.0, 20.0 / (x4 * x4), 0.5 / (x4 * x4)},
           {"fibre_angle_rad", "1", 0.0, 0.5 * 3.14159265358979323846, 0.0}};
  } else if (b == "ogden-1" || b == "ogden-2" || b == "ogden-3") {
    const int n = b.back() - '0';
    const double alpha0[3] = {2.0, 6.0, -2.0};
    for (int p = 0; p < n; ++p) {
      const std::string k = std::to_string(p + 1);
      out.push_back({"mu" + k + "_pa", "Pa", 0.0, 200.0 * c, 2.0 * c / n});
      if (p < 2)
        out.push_back({"alpha" + k, "1", 0.5, 30.0, alpha0[p]});
      else
        out.push_back({"alpha" + k, "1", -30.0, -0.5, alpha0[p]});
    }
  }
  return out;
}

std::string base_options_error(const Options& o) {
  if (!is_base_model(o.base_model)) {
    std::string names;
    for (const auto& n : base_model_names()) names += (names.empty() ? "" : ", ") + n;
    return "unknown base model '" + o.base_model + "' (one of " + names + ")";
  }
  static const std::vector<std::string> kEffectParams = {
      "g_total", "g_share",   "tau1_s",       "tau_ratio",     "k1_pa",     "k2",
      "jm",      "mullins_r", "mullins_m_pa", "slack_stretch", "offset_pa", "series_modulus_pa"};
  std::vector<std::string> known = kEffectParams;
  for (const auto& [n, u] : base_parameters(o.base_model)) known.push_back(n);
  for (const auto& [n, v] : o.fixed) {
    if (std::find(known.begin(), known.end(), n) == known.end())
      return "fixed parameter '" + n + "' is not a parameter of " + o.base_model +
             " or of an effect";
    if (!std::isfinite(v)) return "fixed parameter '" + n + "' is not finite";
  }
  return "";
}

Model base_model_of(const std::string& b, const std::vector<double>& v) {
  Model m;
  m.base_model = b;
  if (b == "mooney-rivlin-3") {
    m.c10_pa = v.at(0);
    m.c01_pa = v.at(1);
    m.c11_pa = v.at(2);
  } else {
    m.base_params = v;
    m.c10_pa = m.c01_pa = m.c11_pa = 0.0;
  }
  return m;
}

}  // namespace detail

Result<std::vector<double>> simulate(const Model& model, const TestData& test) {
  const Model m = detail::oriented(model, test.orientation);
  const size_t n = test.stretch.size();
  std::vector<double> out(n, 0.0);
  const bool fibre = detail::fibre_test(m, test.orientation);
  std::vector<double> lam(n), pe(n);
  for (size_t i = 0; i < n; ++i) {
    double l = test.stretch[i];
    const bool slack = has_effect(m, "slack");
    if (slack) l = l / m.slack_stretch;
    if (has_effect(m, "compliance")) l = detail::true_stretch_compliance(m, test.mode, l, fibre);
    if (!(l > 0.0)) return Error{"invalid_model", "non-positive stretch"};
    lam[i] = l;
    pe[i] = (slack && l < 1.0) ? 0.0 : detail::elastic_stress(m, test.mode, l, fibre);
  }
  out = pe;
  if (has_effect(m, "mullins")) {
    double wmax = 0.0;
    const double r = m.mullins_r, mm = m.mullins_m_pa;
    for (size_t i = 0; i < n; ++i) {
      const double w = strain_energy(m, lam[i], detail::lateral_of(m, test.mode, lam[i]), fibre);
      wmax = std::max(wmax, w);
      const double eta = 1.0 - std::erf((wmax - w) / mm) / r;
      out[i] = eta * pe[i];
    }
    pe = out;
  }
  if (has_effect(m, "viscoelastic") && test.has_time) {
    const size_t nt = std::min(m.prony_g.size(), m.prony_tau_s.size());
    double ginf = 1.0;
    for (size_t j = 0; j < nt; ++j) ginf -= m.prony_g[j];
    std::vector<double> q(nt);
    for (size_t j = 0; j < nt; ++j) q[j] = m.prony_g[j] * pe[0];
    out[0] = pe[0];
    for (size_t i = 1; i < n; ++i) {
      const double dt = test.t_s[i] - test.t_s[i - 1];
      const double dp = pe[i] - pe[i - 1];
      double p = ginf * pe[i];
      for (size_t j = 0; j < nt; ++j) {
        const double x = dt / m.prony_tau_s[j];
        const double decay = std::exp(-x);
        const double avg = x > 1e-8 ? -std::expm1(-x) / x : 1.0 - 0.5 * x;
        q[j] = decay * q[j] + m.prony_g[j] * avg * dp;
        p += q[j];
      }
      out[i] = p;
    }
  }
  if (has_effect(m, "offset")) {
    for (double& v : out) v += m.offset_pa;
  }
  for (double v : out) {
    if (!std::isfinite(v)) return Error{"invalid_model", "stress is not finite"};
  }
  return out;
}

Model without_measurement(const Model& model) {
  Model m = model;
  std::vector<std::string> chain = {m.effect};
  chain.insert(chain.end(), m.more_effects.begin(), m.more_effects.end());
  std::vector<std::string> kept;
  for (const auto& e : chain) {
    if (e != "none" && !is_measurement_effect(e)) kept.push_back(e);
  }
  m.effect = kept.empty() ? "none" : kept[0];
  m.more_effects.assign(kept.begin() + (kept.empty() ? 0 : 1), kept.end());
  return m;
}

Result<std::vector<double>> predict(const Model& model, const Protocol& protocol) {
  const Model m = without_measurement(model);
  TestData t;
  t.mode = protocol.mode;
  t.orientation = protocol.orientation;
  t.stretch = protocol.stretch;
  t.has_time = !protocol.t_s.empty();
  t.t_s = protocol.t_s;
  if (!t.has_time) {
    t.t_s.resize(t.stretch.size());
    for (size_t i = 0; i < t.t_s.size(); ++i) t.t_s[i] = static_cast<double>(i);
  }
  if (t.t_s.size() != t.stretch.size()) {
    return Error{"invalid_model", "t_s and stretch differ in length"};
  }
  return simulate(m, t);
}

MaterialSpec to_material_spec(const Model& model, const std::string& name) {
  const Model material = without_measurement(model);
  MaterialSpec s;
  s.name = name;
  s.model = material.base_model;
  if (material.base_model != "mooney-rivlin-3") s.base_params = material.base_params;
  s.c10_pa = material.c10_pa;
  s.c01_pa = material.c01_pa;
  s.c11_pa = material.c11_pa;
  // The chain in its order, with every effect's fields set (the shell composes them).
  if (material.effect != "none") s.effects.push_back(material.effect);
  s.effects.insert(s.effects.end(), material.more_effects.begin(), material.more_effects.end());
  if (has_effect(material, "viscoelastic")) {
    s.prony_g = material.prony_g;
    s.prony_tau_s = material.prony_tau_s;
  }
  if (has_effect(material, "strain_stiffening") || has_effect(material, "anisotropy")) {
    s.k1_pa = material.k1_pa;
    s.k2 = material.k2;
    s.jm = has_effect(material, "strain_stiffening") ? material.jm : 0.0;
    // An unknown label gives an empty axis, which the solver refuses (never a silent guess).
    if (has_effect(material, "anisotropy")) {
      s.fibre_axis = orientation_axis(material.fibre_orientation).value_or("");
    }
  }
  if (has_effect(material, "mullins")) {
    s.mullins_r = material.mullins_r;
    s.mullins_m_pa = material.mullins_m_pa;
  }
  return s;
}

}  // namespace colonsim::calibration
