// Membrane materials with calibration effects, one or a chain (colonsim/material_effects.hpp).
#include "colonsim/material_effects.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace colonsim {

namespace {

constexpr double kSqrtPi = 1.77245385090551602729;
constexpr double kJv[3] = {2.0, 2.0, 1.0};  // S = J dW/dc, c = (C11, C22, C12 once)

/// f(x) = k1/(2 k2) [exp(k2 x^2) - 1], f' = k1 x e^{k2 x^2}, f'' = k1 (1 + 2 k2 x^2) e^{k2 x^2};
/// k1 x^2/2 as k2 -> 0. The same functions as solver/src/calibration/model.cpp.
void exp_term(double k1, double k2, double x, double& f, double& f1, double& f2) {
  const double e = std::exp(k2 * x * x);
  f = std::abs(k2) < 1e-12 ? 0.5 * k1 * x * x : k1 / (2.0 * k2) * std::expm1(k2 * x * x);
  f1 = k1 * x * e;
  f2 = k1 * (1.0 + 2.0 * k2 * x * x) * e;
}

/// Gent: f = -(k1 jm/2) ln(1 - x/jm), f' = (k1/2)/(1 - x/jm), f'' = (k1/(2 jm))/(1 - x/jm)^2.
bool gent_term(double k1, double jm, double x, double& f, double& f1, double& f2) {
  if (!(x < jm)) return false;
  const double a = 1.0 - x / jm;
  f = -0.5 * k1 * jm * std::log1p(-x / jm);
  f1 = 0.5 * k1 / a;
  f2 = 0.5 * k1 / (jm * a * a);
  return true;
}

/// Adds a term f(x) of x = g . c + x0 (gradient g, Hessian h over c = (C11, C22, C12)) to w, s,
/// D: s += J f' g, D += J (f'' g g^T + f' h) J.
void add_term(double f, double f1, double f2, const double g[3], const double (*h)[3], double& w,
              double s[3], double* d) {
  w += f;
  for (int k = 0; k < 3; ++k) s[k] += kJv[k] * f1 * g[k];
  if (d == nullptr) return;
  for (int p = 0; p < 3; ++p)
    for (int q = 0; q < 3; ++q)
      d[3 * p + q] += kJv[p] * kJv[q] * (f2 * g[p] * g[q] + (h != nullptr ? f1 * h[p][q] : 0.0));
}

/// U = C^1/2 of a 2x2 SPD C (Voigt u11, u22, u12): U = (C + sqrt(det C) I)/sqrt(tr C + 2 sqrt det).
void sqrt_c(double c11, double c22, double c12, double u[3]) {
  const double sd = std::sqrt(c11 * c22 - c12 * c12);
  const double k = 1.0 / std::sqrt(c11 + c22 + 2.0 * sd);
  u[0] = (c11 + sd) * k;
  u[1] = (c22 + sd) * k;
  u[2] = c12 * k;
}

/// Biot T = sym(U S) (Voigt tensor components 11, 22, 12).
void biot_from_pk2(const double u[3], const double s[3], double t[3]) {
  t[0] = u[0] * s[0] + u[2] * s[2];
  t[1] = u[2] * s[2] + u[1] * s[1];
  t[2] = 0.5 * (u[2] * (s[0] + s[1]) + (u[0] + u[1]) * s[2]);
}

/// S from U S + S U = 2 T (U SPD): s12 (u11 + u22) det U/(u11 u22) = 2 T12 - u12 (T11/u11 +
/// T22/u22), s11 = (T11 - u12 s12)/u11, s22 = (T22 - u12 s12)/u22.
void pk2_from_biot(const double u[3], const double t[3], double s[3]) {
  const double du = u[0] * u[1] - u[2] * u[2];
  s[2] = (2.0 * t[2] - u[2] * (t[0] / u[0] + t[1] / u[1])) * (u[0] * u[1]) / ((u[0] + u[1]) * du);
  s[0] = (t[0] - u[2] * s[2]) / u[0];
  s[1] = (t[1] - u[2] * s[2]) / u[1];
}

}  // namespace

bool EffectMaterial::has(MaterialEffect e) const {
  return std::find(effects.begin(), effects.end(), e) != effects.end();
}

int EffectMaterial::num_state() const {
  int n = 0;
  if (has(MaterialEffect::kMullins)) n += 1;
  if (has(MaterialEffect::kViscoelastic)) n += 10 + 3 * static_cast<int>(prony_g.size());
  return n;
}

const char* effect_name(MaterialEffect e) {
  switch (e) {
    case MaterialEffect::kStrainStiffening:
      return "strain_stiffening";
    case MaterialEffect::kAnisotropy:
      return "anisotropy";
    case MaterialEffect::kViscoelastic:
      return "viscoelastic";
    case MaterialEffect::kMullins:
      return "mullins";
    case MaterialEffect::kNone:
      break;
  }
  return "none";
}

Result<EffectMaterial> effect_material_from_spec(const MaterialSpec& spec) {
  EffectMaterial m;
  m.base = MooneyRivlin3{spec.c10_pa, spec.c01_pa, spec.c11_pa};
  auto bad = [](const std::string& what) {
    return Error{"invalid_model", "material effect: " + what};
  };
  auto finite_nonneg = [](double v) { return std::isfinite(v) && v >= 0.0; };
  for (const std::string& e : spec.effects) {
    MaterialEffect k = MaterialEffect::kNone;
    if (e == "strain_stiffening") {
      k = MaterialEffect::kStrainStiffening;
    } else if (e == "anisotropy") {
      k = MaterialEffect::kAnisotropy;
    } else if (e == "viscoelastic") {
      k = MaterialEffect::kViscoelastic;
    } else if (e == "mullins") {
      k = MaterialEffect::kMullins;
    } else if (e != "none") {
      return bad("unknown effect '" + e +
                 "' (slack, compliance and offset never reach the solver)");
    }
    if (k == MaterialEffect::kNone) continue;  // "none" in a list adds nothing
    if (m.has(k)) return bad(std::string("effect '") + effect_name(k) + "' is given twice");
    m.effects.push_back(k);
  }
  if (m.has(MaterialEffect::kStrainStiffening) && m.has(MaterialEffect::kAnisotropy))
    return bad("strain_stiffening and anisotropy share k1_pa and k2: not both in one material");
  if (m.has(MaterialEffect::kStrainStiffening) || m.has(MaterialEffect::kAnisotropy)) {
    if (!finite_nonneg(spec.k1_pa) || !finite_nonneg(spec.k2))
      return bad("k1_pa and k2 must be finite and >= 0");
    m.k1_pa = spec.k1_pa;
    m.k2 = spec.k2;
  }
  if (m.has(MaterialEffect::kStrainStiffening)) {
    if (!finite_nonneg(spec.jm)) return bad("jm must be finite and >= 0");
    m.jm = spec.jm;
  }
  if (m.has(MaterialEffect::kAnisotropy)) {
    if (spec.fibre_axis == "axial") {
      m.fibre_axis = FibreAxis::kAxial;
    } else if (spec.fibre_axis == "circumferential") {
      m.fibre_axis = FibreAxis::kCircumferential;
    } else {
      return bad("fibre_axis must be \"axial\" or \"circumferential\"");
    }
  }
  if (m.has(MaterialEffect::kViscoelastic)) {
    if (spec.prony_g.empty() || spec.prony_g.size() != spec.prony_tau_s.size())
      return bad("prony_g and prony_tau_s must be non-empty and of equal length");
    double sum = 0.0;
    for (std::size_t i = 0; i < spec.prony_g.size(); ++i) {
      if (!finite_nonneg(spec.prony_g[i])) return bad("prony_g must be >= 0");
      if (!(std::isfinite(spec.prony_tau_s[i]) && spec.prony_tau_s[i] > 0.0))
        return bad("prony_tau_s must be > 0");
      sum += spec.prony_g[i];
    }
    if (!(sum < 1.0)) return bad("sum of prony_g must be < 1");
    m.prony_g = spec.prony_g;
    m.prony_tau_s = spec.prony_tau_s;
  }
  if (m.has(MaterialEffect::kMullins)) {
    if (!(std::isfinite(spec.mullins_r) && spec.mullins_r >= 1.0))
      return bad("mullins_r must be >= 1");
    if (!(std::isfinite(spec.mullins_m_pa) && spec.mullins_m_pa > 0.0))
      return bad("mullins_m_pa must be > 0");
    m.mullins_r = spec.mullins_r;
    m.mullins_m_pa = spec.mullins_m_pa;
  }
  return m;
}

double small_strain_modulus_pa(const EffectMaterial& m) {
  double e = 6.0 * (m.base.c10_pa + m.base.c01_pa);
  if (m.has(MaterialEffect::kStrainStiffening) && m.jm > 0.0) e += 3.0 * m.k1_pa;
  return e;
}

std::array<double, 2> fibre_in_element_frame(const Eigen::Vector3d& d, const Eigen::Vector3d& t1,
                                             const Eigen::Vector3d& t2) {
  const double a = d.dot(t1), b = d.dot(t2), n = std::hypot(a, b);
  if (!(n > 1e-12 * d.norm())) return {1.0, 0.0};
  return {a / n, b / n};
}

bool elastic_membrane_response(const EffectMaterial& m, double c11, double c22, double c12,
                               const double fibre[2], double& w, double s[3], double* tangent) {
  if (!membrane_response(m.base, c11, c22, c12, w, s, tangent)) return false;
  if (m.has(MaterialEffect::kStrainStiffening)) {
    // x = I1 - 3, I1 = tr C + 1/d: g = grad tr - grad d / d^2, h = 2 gd gd^T/d^3 - H_d/d^2.
    const double d = c11 * c22 - c12 * c12, id = 1.0 / d;
    const double gd[3] = {c22, c11, -2.0 * c12};
    static constexpr double hd[3][3] = {{0, 1, 0}, {1, 0, 0}, {0, 0, -2}};
    const double g[3] = {1.0 - gd[0] * id * id, 1.0 - gd[1] * id * id, -gd[2] * id * id};
    double h[3][3];
    for (int p = 0; p < 3; ++p)
      for (int q = 0; q < 3; ++q) h[p][q] = 2.0 * gd[p] * gd[q] * id * id * id - hd[p][q] * id * id;
    const double x = c11 + c22 + id - 3.0;
    double f, f1, f2;
    if (m.jm > 0.0) {
      if (!gent_term(m.k1_pa, m.jm, x, f, f1, f2)) return false;
    } else {
      exp_term(m.k1_pa, m.k2, x, f, f1, f2);
    }
    add_term(f, f1, f2, g, h, w, s, tangent);
  } else if (m.has(MaterialEffect::kAnisotropy)) {
    // x = I4 - 1, I4 = a1^2 C11 + a2^2 C22 + 2 a1 a2 C12 (linear in c: no Hessian).
    const double a1 = fibre[0], a2 = fibre[1];
    const double g[3] = {a1 * a1, a2 * a2, 2.0 * a1 * a2};
    const double x = g[0] * c11 + g[1] * c22 + g[2] * c12 - 1.0;
    if (x > 0.0) {
      double f, f1, f2;
      exp_term(m.k1_pa, m.k2, x, f, f1, f2);
      add_term(f, f1, f2, g, nullptr, w, s, tangent);
    }
  }
  return std::isfinite(w);
}

bool effect_membrane_response(const EffectMaterial& m, double c11, double c22, double c12,
                              const double fibre[2], const double* state_old, double dt_s,
                              double* state_new, double& w, double s[3], double* tangent) {
  const bool mullins = m.has(MaterialEffect::kMullins);
  const bool visco = m.has(MaterialEffect::kViscoelastic);
  // 1. Elastic: MR3 plus the chain's stiffening or fibre term.
  if (!elastic_membrane_response(m, c11, c22, c12, fibre, w, s, tangent)) {
    w = std::numeric_limits<double>::infinity();
    return false;
  }
  if (!mullins && !visco) return true;
  // 2. Mullins on the elastic response (W_e, S_e, D_e): history block [0] = W_max.
  if (mullins) {
    const double we = w;
    const double wmax_old = state_old[0];
    const double wmax = std::max(wmax_old, we);
    const double mm = m.mullins_m_pa, r = m.mullins_r;
    const double z = (wmax - we) / mm;
    const double eta = 1.0 - std::erf(z) / r;
    w = eta * we + (1.0 - eta) * wmax - mm / (r * kSqrtPi) * (-std::expm1(-z * z));
    if (tangent != nullptr) {
      // D = eta D_e + (d eta/dW_e) S_e S_e^T, d eta/dW_e = 2 exp(-z^2)/(r m sqrt(pi)) below W_max.
      const double deta = we < wmax_old ? 2.0 * std::exp(-z * z) / (r * mm * kSqrtPi) : 0.0;
      for (int p = 0; p < 3; ++p)
        for (int q = 0; q < 3; ++q)
          tangent[3 * p + q] = eta * tangent[3 * p + q] + deta * s[p] * s[q];
    }
    for (int k = 0; k < 3; ++k) s[k] *= eta;
    if (state_new != nullptr) state_new[0] = wmax;
    if (!visco) return std::isfinite(w);
  }
  // 3. Viscoelastic on the instantaneous stress S_i (elastic, or after Mullins). History block
  // at viscoelastic_offset(): T_i,old (0..2), Q_i (3 + 3i ..), E_old (3 + 3n ..), S_old
  // (6 + 3n ..), stress work (9 + 3n), with E = ((C11 - 1)/2, (C22 - 1)/2, C12).
  const int off = m.viscoelastic_offset();
  const double* vs_old = state_old + off;
  double* vs_new = state_new != nullptr ? state_new + off : nullptr;
  const std::size_t n = m.prony_g.size();
  const double* ti_old = vs_old;
  const double* q_old = vs_old + 3;
  const double* e_old = vs_old + 3 + 3 * n;
  const double* s_old = vs_old + 6 + 3 * n;
  const double work_old = vs_old[9 + 3 * n];
  double u[3], ti[3];
  sqrt_c(c11, c22, c12, u);
  biot_from_pk2(u, s, ti);
  double ginf = 1.0;
  for (double g : m.prony_g) ginf -= g;
  double t[3] = {ginf * ti[0], ginf * ti[1], ginf * ti[2]};
  double q_buf[3];
  for (std::size_t i = 0; i < n; ++i) {
    const double x = std::max(0.0, dt_s) / m.prony_tau_s[i];
    const double decay = std::exp(-x);
    const double avg = x > 1e-8 ? -std::expm1(-x) / x : 1.0 - 0.5 * x;
    for (int k = 0; k < 3; ++k) {
      q_buf[k] = decay * q_old[3 * i + k] + m.prony_g[i] * avg * (ti[k] - ti_old[k]);
      t[k] += q_buf[k];
    }
    if (vs_new != nullptr)
      for (int k = 0; k < 3; ++k) vs_new[3 + 3 * i + k] = q_buf[k];
  }
  pk2_from_biot(u, t, s);
  const double e[3] = {0.5 * (c11 - 1.0), 0.5 * (c22 - 1.0), c12};
  double work = work_old;
  for (int k = 0; k < 3; ++k) work += 0.5 * (s_old[k] + s[k]) * (e[k] - e_old[k]);
  w = work;
  if (vs_new != nullptr) {
    for (int k = 0; k < 3; ++k) {
      vs_new[k] = ti[k];
      vs_new[3 + 3 * n + k] = e[k];
      vs_new[6 + 3 * n + k] = s[k];
    }
    vs_new[9 + 3 * n] = work;
  }
  return std::isfinite(w) && std::isfinite(s[0] + s[1] + s[2]);
}

void EffectField::init(const EffectMaterial& m, std::vector<std::array<double, 2>> fibre,
                       std::size_t n_elem) {
  active_ = true;
  mat_ = m;
  ns_ = static_cast<std::size_t>(m.num_state());
  fibre_.assign(2 * n_elem, 0.0);
  for (std::size_t e = 0; e < n_elem; ++e) {
    const auto a = e < fibre.size() ? fibre[e] : std::array<double, 2>{1.0, 0.0};
    fibre_[2 * e] = a[0];
    fibre_[2 * e + 1] = a[1];
  }
  state_.assign(n_elem * ns_, 0.0);
  trial_.assign(n_elem * ns_, 0.0);
  zero_.assign(std::max<std::size_t>(ns_, 1), 0.0);
  t_state_ = t_trial_ = 0.0;
  has_trial_ = false;
}

void EffectField::begin_evaluation(double t_s) {
  if (!has_trial_) {
    t_state_ = t_s;  // the virgin state holds up to the first evaluation
  } else if (t_s > t_trial_) {
    state_.swap(trial_);
    t_state_ = t_trial_;
  }
  t_trial_ = t_s;
  has_trial_ = true;
}

EffectPoint EffectField::trial(std::size_t e) {
  EffectPoint p;
  p.material = &mat_;
  p.fibre = &fibre_[2 * e];
  p.state_old = ns_ > 0 ? &state_[e * ns_] : zero_.data();
  p.state_new = ns_ > 0 ? &trial_[e * ns_] : nullptr;
  p.dt_s = std::max(0.0, t_trial_ - t_state_);
  return p;
}

EffectPoint EffectField::committed(std::size_t e) const {
  EffectPoint p;
  p.material = &mat_;
  p.fibre = &fibre_[2 * e];
  p.state_old = ns_ > 0 ? &state_[e * ns_] : zero_.data();
  p.state_new = nullptr;
  p.dt_s = 0.0;
  return p;
}

std::size_t EffectField::memory_bytes() const {
  return sizeof(double) * (fibre_.size() + state_.size() + trial_.size());
}

}  // namespace colonsim
