// Membrane effect materials (colonsim/material_effects.hpp): every stress against finite
// differences of its energy, every tangent against finite differences of its stress, and the
// viscoelastic response against its two limits and its relaxation recursion, for one effect and
// for chains. References: the energies of material_effects.hpp (FD of W; for Mullins the
// pseudo-energy at fixed W_max, Ogden & Roxburgh 1999), and the closed-form relaxation
// S(t) = eta S_e (g_inf + sum g_i exp(-t/tau_i)) after a step strain (Fung 1981; eta = 1 without
// Mullins).
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "colonsim/material_effects.hpp"

using colonsim::EffectMaterial;
using colonsim::MaterialEffect;

namespace {

/// One effect's parameters, or a chain "a+b" of them (the same parameters as alone).
EffectMaterial make(const std::string& names) {
  EffectMaterial m;  // MR3 base he2019
  std::string rest = names;
  for (bool last = false; !last;) {
    const std::size_t at = rest.find('+');
    last = at == std::string::npos;
    const std::string name = rest.substr(0, at);
    if (!last) rest = rest.substr(at + 1);
    if (name == "stiffening") {
      m.effects.push_back(MaterialEffect::kStrainStiffening);
      m.k1_pa = 50e3;
      m.k2 = 2.0;
    } else if (name == "gent") {
      m.effects.push_back(MaterialEffect::kStrainStiffening);
      m.k1_pa = 50e3;
      m.jm = 3.0;
    } else if (name == "anisotropy") {
      m.effects.push_back(MaterialEffect::kAnisotropy);
      m.k1_pa = 100e3;
      m.k2 = 5.0;
    } else if (name == "mullins") {
      m.effects.push_back(MaterialEffect::kMullins);
      m.mullins_r = 2.0;
      m.mullins_m_pa = 5e3;
    } else if (name == "viscoelastic") {
      m.effects.push_back(MaterialEffect::kViscoelastic);
      m.prony_g = {0.3, 0.2};
      m.prony_tau_s = {0.05, 1.0};
    }
  }
  return m;
}

/// Deformed states (C11, C22, C12): uniaxial-like, biaxial, sheared, compressed across a fibre.
const std::vector<Eigen::Vector3d> kStates = {
    {1.44, 0.84, 0.05}, {1.21, 1.30, -0.20}, {1.05, 0.95, 0.30}, {2.10, 0.60, 0.15}};
const double kFibre[2] = {0.8, 0.6};

/// Voigt strain e = ((C11-1)/2, (C22-1)/2, C12) -> C.
Eigen::Vector3d c_of(const Eigen::Vector3d& e) {
  return {1.0 + 2.0 * e(0), 1.0 + 2.0 * e(1), e(2)};
}
Eigen::Vector3d e_of(const Eigen::Vector3d& c) {
  return {0.5 * (c(0) - 1.0), 0.5 * (c(1) - 1.0), c(2)};
}

struct Out {
  bool ok = false;
  double w = 0.0;
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  Eigen::Matrix3d d = Eigen::Matrix3d::Zero();
};

/// Response at strain e with a fixed history `state` and step dt.
Out at(const EffectMaterial& m, const Eigen::Vector3d& e, const std::vector<double>& state,
       double dt) {
  Out o;
  const Eigen::Vector3d c = c_of(e);
  double s[3], d[9];
  const double* st = state.empty() ? nullptr : state.data();
  o.ok =
      colonsim::effect_membrane_response(m, c(0), c(1), c(2), kFibre, st, dt, nullptr, o.w, s, d);
  o.s = Eigen::Vector3d(s[0], s[1], s[2]);
  o.d = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d);
  return o;
}

/// Largest relative errors of S against FD of W and of D against FD of S (central, h = 1e-6).
std::pair<double, double> fd_errors(const EffectMaterial& m, const Eigen::Vector3d& c,
                                    const std::vector<double>& state) {
  const Eigen::Vector3d e = e_of(c);
  const Out o = at(m, e, state, 0.0);
  EXPECT_TRUE(o.ok);
  const double h = 1e-6;
  Eigen::Vector3d s_fd;
  Eigen::Matrix3d d_fd;
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d ep = e, em = e;
    ep(k) += h;
    em(k) -= h;
    const Out p = at(m, ep, state, 0.0), q = at(m, em, state, 0.0);
    s_fd(k) = (p.w - q.w) / (2 * h);
    d_fd.col(k) = (p.s - q.s) / (2 * h);
  }
  return {(o.s - s_fd).norm() / o.s.norm(), (o.d - d_fd).norm() / o.d.norm()};
}

}  // namespace

TEST(EffectMaterialFd, ElasticEffectsStressAndTangentMatchFiniteDifferences) {
  for (const std::string name : {"none", "stiffening", "gent", "anisotropy"}) {
    const EffectMaterial m = make(name);
    double es = 0, ed = 0;
    for (const auto& c : kStates) {
      const auto [a, b] = fd_errors(m, c, {});
      es = std::max(es, a);
      ed = std::max(ed, b);
    }
    std::printf("%-12s max rel FD error: S %.2e  D %.2e\n", name.c_str(), es, ed);
    EXPECT_LT(es, 1e-6) << name;
    EXPECT_LT(ed, 1e-6) << name;
  }
}

TEST(EffectMaterialFd, EffectsAddToTheMr3BaseWhereTheyShould) {
  // The fibre is slack under compression along it (I4 < 1): the response is the MR3 base.
  const EffectMaterial base = make("none"), fib = make("anisotropy"), st = make("stiffening");
  const Eigen::Vector3d compress_fibre = e_of({0.8, 1.2, 0.0});
  const double a = kFibre[0], b = kFibre[1];
  const Eigen::Vector3d c = c_of(compress_fibre);
  ASSERT_LT(a * a * c(0) + b * b * c(1) + 2 * a * b * c(2), 1.0);
  EXPECT_NEAR((at(fib, compress_fibre, {}, 0).s - at(base, compress_fibre, {}, 0).s).norm(), 0.0,
              1e-12);
  // Stiffening adds stress at large strain, none to first order at small strain.
  const Eigen::Vector3d big = e_of(kStates[3]), small(1e-4, -0.5e-4, 0.0);
  EXPECT_GT(at(st, big, {}, 0).s(0), 1.05 * at(base, big, {}, 0).s(0));
  EXPECT_NEAR(at(st, small, {}, 0).s(0), at(base, small, {}, 0).s(0),
              1e-3 * std::abs(at(base, small, {}, 0).s(0)));
  // Gent beyond its limit is an error, not a number.
  EffectMaterial g = make("gent");
  g.jm = 0.2;
  EXPECT_FALSE(at(g, big, {}, 0).ok);
}

TEST(EffectMaterialFd, MullinsStressIsTheDerivativeOfThePseudoEnergyAtFixedPeak) {
  const EffectMaterial m = make("mullins");
  const EffectMaterial base = make("none");
  double es = 0, ed = 0;
  for (const auto& c : kStates) {
    const Out elastic = at(base, e_of(c), {}, 0.0);
    // Below an earlier peak (unloading / reloading) and on the virgin curve (peak below W).
    for (double peak : {1.5 * elastic.w + 2e3, 0.5 * elastic.w}) {
      const auto [a, b] = fd_errors(m, c, {peak});
      es = std::max(es, a);
      ed = std::max(ed, b);
      const Out o = at(m, e_of(c), {peak}, 0.0);
      if (peak > elastic.w) {
        const double eta = 1.0 - std::erf((peak - elastic.w) / m.mullins_m_pa) / m.mullins_r;
        EXPECT_NEAR((o.s - eta * elastic.s).norm(), 0.0, 1e-12 * elastic.s.norm());
        EXPECT_LT(o.s.norm(), elastic.s.norm());
      } else {
        EXPECT_NEAR((o.s - elastic.s).norm(), 0.0, 1e-12 * elastic.s.norm());
        EXPECT_NEAR(o.w, elastic.w, 1e-9 * elastic.w);
      }
    }
  }
  std::printf("mullins      max rel FD error: S %.2e  D %.2e\n", es, ed);
  EXPECT_LT(es, 1e-6);
  EXPECT_LT(ed, 1e-6);
}

TEST(EffectMaterialFd, ViscoelasticInstantaneousAndLongTermLimitsAndRelaxation) {
  const EffectMaterial m = make("viscoelastic"), base = make("none");
  const int ns = m.num_state();
  ASSERT_EQ(ns, 16);
  double worst_inst = 0, worst_relax = 0;
  for (const auto& c : kStates) {
    const Out el = at(base, e_of(c), {}, 0.0);
    // Instantaneous: a step from the virgin state with dt = 0 is the elastic response, whose
    // stress is the FD derivative of W_e (checked above for "none").
    std::vector<double> s0(ns, 0.0), s1(ns, 0.0), s2(ns, 0.0);
    double w, s[3];
    ASSERT_TRUE(colonsim::effect_membrane_response(m, c(0), c(1), c(2), kFibre, s0.data(), 0.0,
                                                   s1.data(), w, s, nullptr));
    worst_inst =
        std::max(worst_inst, (Eigen::Vector3d(s[0], s[1], s[2]) - el.s).norm() / el.s.norm());
    // Stress work of the instantaneous step = trapezoid of (0, S_e) over (0, E).
    EXPECT_NEAR(w, 0.5 * el.s.dot(e_of(c)), 1e-12 * std::abs(el.w) + 1e-9);
    // Hold: S(t) = S_e (g_inf + sum g_i exp(-t/tau_i)), in steps of 0.01 s to t = 2 s.
    double t = 0.0;
    for (int k = 0; k < 200; ++k) {
      const double dt = 0.01;
      t += dt;
      ASSERT_TRUE(colonsim::effect_membrane_response(m, c(0), c(1), c(2), kFibre, s1.data(), dt,
                                                     s2.data(), w, s, nullptr));
      s1.swap(s2);
      const double g = 1.0 - 0.5 + 0.3 * std::exp(-t / 0.05) + 0.2 * std::exp(-t / 1.0);
      worst_relax = std::max(worst_relax,
                             (Eigen::Vector3d(s[0], s[1], s[2]) - g * el.s).norm() / el.s.norm());
    }
    // Long term: g_inf S_e.
    ASSERT_TRUE(colonsim::effect_membrane_response(m, c(0), c(1), c(2), kFibre, s1.data(), 1e4,
                                                   s2.data(), w, s, nullptr));
    EXPECT_NEAR((Eigen::Vector3d(s[0], s[1], s[2]) - 0.5 * el.s).norm(), 0.0, 1e-12 * el.s.norm());
    // No strain change during the hold: no stress work.
    EXPECT_NEAR(w, 0.5 * el.s.dot(e_of(c)), 1e-9 * std::abs(el.w) + 1e-9);
  }
  std::printf("viscoelastic instantaneous rel error %.2e, relaxation rel error %.2e\n", worst_inst,
              worst_relax);
  EXPECT_LT(worst_inst, 1e-12);
  EXPECT_LT(worst_relax, 1e-12);
}

TEST(EffectMaterialFd, ViscoelasticCycleDissipatesAndWritingTheNextStateDoesNotChangeTheResponse) {
  // Load to C = kStates[0] and back to C = I in 100 steps over 0.2 s: the stress work at the end
  // (no elastic energy left at C = I) is the dissipation, > 0.
  const EffectMaterial m = make("viscoelastic");
  const int ns = m.num_state();
  std::vector<double> st(ns, 0.0), nx(ns, 0.0);
  const Eigen::Vector3d e_max = e_of(kStates[0]);
  double w = 0, s[3];
  for (int k = 1; k <= 100; ++k) {
    const double f = k <= 50 ? k / 50.0 : (100 - k) / 50.0;
    const Eigen::Vector3d c = c_of(f * e_max);
    // With and without writing the next state (nullptr) the response is the same.
    double w2, s2[3];
    colonsim::effect_membrane_response(m, c(0), c(1), c(2), kFibre, st.data(), 0.002, nullptr, w2,
                                       s2, nullptr);
    ASSERT_TRUE(colonsim::effect_membrane_response(m, c(0), c(1), c(2), kFibre, st.data(), 0.002,
                                                   nx.data(), w, s, nullptr));
    EXPECT_EQ(w, w2);
    st.swap(nx);
  }
  std::printf("viscoelastic cycle: dissipated %.4g J/m^3, residual S11 %.4g Pa\n", w, s[0]);
  EXPECT_GT(w, 0.0);
  EXPECT_LT(s[0], 0.0);  // back at C = I after a fast cycle the QLV stress is compressive
}

TEST(EffectMaterialFd, ResponseIsObjectiveUnderARotationOfTheReferenceFrame) {
  // C' = R^T C R, a' = R^T a (the same material, another element frame): S' = R^T S R.
  const double th = 0.7;
  Eigen::Matrix2d r;
  r << std::cos(th), -std::sin(th), std::sin(th), std::cos(th);
  for (const std::string name :
       {"stiffening", "anisotropy", "mullins", "viscoelastic", "viscoelastic+stiffening",
        "mullins+viscoelastic", "anisotropy+mullins+viscoelastic"}) {
    const EffectMaterial m = make(name);
    const int ns = m.num_state();
    std::vector<double> sa(ns, 0.0), sb(ns, 0.0), na(ns, 0.0), nb(ns, 0.0);
    const Eigen::Vector2d a(kFibre[0], kFibre[1]);
    const Eigen::Vector2d ar = r.transpose() * a;
    const double fr[2] = {ar(0), ar(1)};
    double worst = 0.0;
    for (int k = 0; k < 30; ++k) {
      const Eigen::Vector3d cv = c_of(std::abs(std::sin(0.2 * k)) * e_of(kStates[k % 4]));
      Eigen::Matrix2d c;
      c << cv(0), cv(2), cv(2), cv(1);
      const Eigen::Matrix2d cr = r.transpose() * c * r;
      double w1, w2, s1[3], s2[3];
      ASSERT_TRUE(colonsim::effect_membrane_response(m, c(0, 0), c(1, 1), c(0, 1), kFibre,
                                                     ns ? sa.data() : nullptr, 0.01,
                                                     ns ? na.data() : nullptr, w1, s1, nullptr));
      ASSERT_TRUE(colonsim::effect_membrane_response(m, cr(0, 0), cr(1, 1), cr(0, 1), fr,
                                                     ns ? sb.data() : nullptr, 0.01,
                                                     ns ? nb.data() : nullptr, w2, s2, nullptr));
      sa.swap(na);
      sb.swap(nb);
      Eigen::Matrix2d S1, S2;
      S1 << s1[0], s1[2], s1[2], s1[1];
      S2 << s2[0], s2[2], s2[2], s2[1];
      worst = std::max(worst, (r.transpose() * S1 * r - S2).norm() / (S1.norm() + 1.0));
      EXPECT_NEAR(w1, w2, 1e-9 * (std::abs(w1) + 1.0)) << name;
    }
    EXPECT_LT(worst, 1e-10) << name;
  }
}

TEST(EffectMaterialFd, FromSpecValidatesParameters) {
  colonsim::MaterialSpec s;
  s.effects = {"viscoelastic"};
  s.prony_g = {0.6, 0.5};
  s.prony_tau_s = {1.0, 2.0};
  EXPECT_FALSE(colonsim::effect_material_from_spec(s).ok());  // sum g >= 1
  s.prony_g = {0.6, 0.2};
  auto ok = colonsim::effect_material_from_spec(s);
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ(ok.value().num_state(), 16);
  s.effects = {"mullins"};
  s.mullins_r = 0.5;
  s.mullins_m_pa = 1e3;
  EXPECT_FALSE(colonsim::effect_material_from_spec(s).ok());
  s.effects = {"anisotropy"};
  s.fibre_axis = "radial";
  EXPECT_FALSE(colonsim::effect_material_from_spec(s).ok());
  s.effects = {"slack"};
  EXPECT_FALSE(colonsim::effect_material_from_spec(s).ok());
  s.effects = {"strain_stiffening"};
  s.k1_pa = 1e4;
  s.jm = 2.0;
  auto g = colonsim::effect_material_from_spec(s);
  ASSERT_TRUE(g.ok());
  EXPECT_NEAR(colonsim::small_strain_modulus_pa(g.value()), 6 * (652.01 + 42.8e3) + 3e4, 1e-9);
}

// A chain from the job's MaterialSpec: kept in its order, every effect's parameters checked, the
// history sized per effect (mullins 1 + viscoelastic 10 + 3 n); a repeated effect, stiffening with
// anisotropy (shared k1, k2) or a measurement effect is refused.
TEST(EffectMaterialFd, FromSpecTakesAChainInItsOrder) {
  colonsim::MaterialSpec s;
  s.effects = {"viscoelastic", "mullins"};
  s.prony_g = {0.3, 0.2};
  s.prony_tau_s = {0.5, 20.0};
  s.mullins_r = 2.0;
  s.mullins_m_pa = 1e3;
  auto vm = colonsim::effect_material_from_spec(s);
  ASSERT_TRUE(vm.ok()) << vm.error().message;
  ASSERT_EQ(vm.value().effects.size(), 2u);
  EXPECT_EQ(vm.value().effects[0], MaterialEffect::kViscoelastic);
  EXPECT_EQ(vm.value().effects[1], MaterialEffect::kMullins);
  EXPECT_EQ(vm.value().num_state(), 1 + 16);
  EXPECT_EQ(vm.value().viscoelastic_offset(), 1);
  s.mullins_r = 0.5;  // the second effect's parameters are checked too
  EXPECT_FALSE(colonsim::effect_material_from_spec(s).ok());
  s.mullins_r = 2.0;
  s.effects = {"viscoelastic", "strain_stiffening"};
  s.k1_pa = 5e3;
  s.k2 = 2.0;
  auto vs = colonsim::effect_material_from_spec(s);
  ASSERT_TRUE(vs.ok()) << vs.error().message;
  EXPECT_EQ(vs.value().num_state(), 16);
  EXPECT_DOUBLE_EQ(vs.value().k1_pa, 5e3);
  s.effects = {"viscoelastic", "viscoelastic"};
  EXPECT_FALSE(colonsim::effect_material_from_spec(s).ok());
  s.effects = {"strain_stiffening", "anisotropy"};
  s.fibre_axis = "axial";
  EXPECT_FALSE(colonsim::effect_material_from_spec(s).ok());
  s.effects = {"mullins", "offset"};
  EXPECT_FALSE(colonsim::effect_material_from_spec(s).ok());
  s.effects = {};
  auto none = colonsim::effect_material_from_spec(s);
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none.value().effects.empty());
  EXPECT_EQ(none.value().num_state(), 0);
}

// Mullins on a stiffened or fibre-reinforced elastic response: eta uses the whole elastic energy
// W_e (MR3 + the stiffening or fibre term, as calibration::simulate), and S = 2 dW~/dC of the
// pseudo-energy at fixed W_max (Ogden & Roxburgh 1999), the tangent dS/dE too (FD, h = 1e-6).
TEST(EffectMaterialFd, ChainedMullinsIsTheDerivativeOfItsPseudoEnergyOverTheWholeElasticEnergy) {
  for (const std::string elastic : {"stiffening", "gent", "anisotropy"}) {
    const EffectMaterial m = make(elastic + "+mullins"), el = make(elastic);
    ASSERT_EQ(m.num_state(), 1);
    double es = 0, ed = 0, worst_eta = 0;
    for (const auto& c : kStates) {
      const Out e = at(el, e_of(c), {}, 0.0);
      for (double peak : {1.5 * e.w + 2e3, 0.5 * e.w}) {
        const auto [a, b] = fd_errors(m, c, {peak});
        es = std::max(es, a);
        ed = std::max(ed, b);
        const double wmax = std::max(peak, e.w);
        const double eta = 1.0 - std::erf((wmax - e.w) / m.mullins_m_pa) / m.mullins_r;
        const Out o = at(m, e_of(c), {peak}, 0.0);
        worst_eta = std::max(worst_eta, (o.s - eta * e.s).norm() / e.s.norm());
      }
    }
    std::printf("%-10s+mullins max rel FD error: S %.2e  D %.2e; S vs eta S_e %.2e\n",
                elastic.c_str(), es, ed, worst_eta);
    EXPECT_LT(es, 1e-6) << elastic;
    EXPECT_LT(ed, 1e-6) << elastic;
    EXPECT_LT(worst_eta, 1e-12) << elastic;
  }
  // W_max records the whole elastic energy, stiffening term included (not the MR3 part).
  const EffectMaterial sm = make("stiffening+mullins"), st = make("stiffening");
  const Eigen::Vector3d& c3 = kStates[3];
  double w_pk, w_pk_mr3, w, sv[3];
  ASSERT_TRUE(
      colonsim::elastic_membrane_response(st, c3(0), c3(1), c3(2), kFibre, w_pk, sv, nullptr));
  ASSERT_TRUE(colonsim::elastic_membrane_response(make("none"), c3(0), c3(1), c3(2), kFibre,
                                                  w_pk_mr3, sv, nullptr));
  ASSERT_GT(w_pk, 1.05 * w_pk_mr3);
  std::vector<double> h0 = {0.0}, h1 = {0.0};
  ASSERT_TRUE(colonsim::effect_membrane_response(sm, c3(0), c3(1), c3(2), kFibre, h0.data(), 0.0,
                                                 h1.data(), w, sv, nullptr));
  EXPECT_EQ(h1[0], w_pk);
}

// The viscoelastic part of a chain after a step strain, held: the closed-form Prony relaxation of
// QLV (Fung 1981), S(t) = eta S_e (g_inf + sum g_i exp(-t/tau_i)), with S_e the elastic stress of
// the chain's elastic part (FD-checked above) and eta = 1 - erf((W_max - W_e)/m)/r (Ogden &
// Roxburgh 1999) the Mullins factor of a material preloaded to W_max and rested at C = I (QLV
// history zero), eta = 1 without Mullins or from the virgin state. 200 steps of 0.01 s.
TEST(EffectMaterialFd, ChainedViscoelasticRelaxesByItsPronySeriesAfterAStepStrain) {
  struct Case {
    std::string chain, elastic;
    bool preloaded;
  };
  const Case cases[] = {{"viscoelastic+stiffening", "stiffening", false},
                        {"gent+viscoelastic", "gent", false},
                        {"anisotropy+viscoelastic", "anisotropy", false},
                        {"mullins+viscoelastic", "none", false},
                        {"mullins+viscoelastic", "none", true},
                        {"stiffening+mullins+viscoelastic", "stiffening", true}};
  for (const Case& k : cases) {
    const EffectMaterial m = make(k.chain), el = make(k.elastic);
    const bool mullins = m.has(MaterialEffect::kMullins);
    const int ns = m.num_state();
    ASSERT_EQ(ns, (mullins ? 1 : 0) + 16) << k.chain;
    double worst = 0.0, eta_min = 1.0;
    for (const auto& c : kStates) {
      const Out e = at(el, e_of(c), {}, 0.0);
      std::vector<double> s1(ns, 0.0), s2(ns, 0.0);
      double eta = 1.0;
      if (mullins && k.preloaded) {
        s1[0] = 1.5 * e.w + 2e3;  // an earlier peak above W_e
        eta = 1.0 - std::erf((s1[0] - e.w) / m.mullins_m_pa) / m.mullins_r;
      }
      eta_min = std::min(eta_min, eta);
      double w, s[3];
      // The step (dt = 0 from the rest state), then the hold.
      ASSERT_TRUE(colonsim::effect_membrane_response(m, c(0), c(1), c(2), kFibre, s1.data(), 0.0,
                                                     s2.data(), w, s, nullptr));
      s1.swap(s2);
      worst = std::max(worst, (Eigen::Vector3d(s[0], s[1], s[2]) - eta * e.s).norm() / e.s.norm());
      double t = 0.0;
      for (int i = 0; i < 200; ++i) {
        t += 0.01;
        ASSERT_TRUE(colonsim::effect_membrane_response(m, c(0), c(1), c(2), kFibre, s1.data(), 0.01,
                                                       s2.data(), w, s, nullptr));
        s1.swap(s2);
        const double g = 0.5 + 0.3 * std::exp(-t / 0.05) + 0.2 * std::exp(-t / 1.0);
        worst = std::max(worst,
                         (Eigen::Vector3d(s[0], s[1], s[2]) - g * eta * e.s).norm() / e.s.norm());
      }
      if (mullins) {
        EXPECT_NEAR(s1[0], std::max(e.w, k.preloaded ? 1.5 * e.w + 2e3 : 0.0), 1e-12 * e.w);
      }
    }
    std::printf("%-32s %-9s step-strain relaxation vs Prony closed form: rel %.2e (eta >= %.3f)\n",
                k.chain.c_str(), k.preloaded ? "preload" : "virgin", worst, eta_min);
    EXPECT_LT(worst, 1e-12) << k.chain;
    if (k.preloaded) {
      EXPECT_LT(eta_min, 0.95) << k.chain;  // the case tests a real softening
    }
  }
}

// The composition does not depend on the list order (the engine's: elastic, mullins,
// viscoelastic): a history gives the same bits for either order of a chain.
TEST(EffectMaterialFd, ChainCompositionDoesNotDependOnTheListOrder) {
  for (const auto& [a, b] : std::vector<std::pair<std::string, std::string>>{
           {"viscoelastic+mullins", "mullins+viscoelastic"},
           {"viscoelastic+stiffening", "stiffening+viscoelastic"},
           {"viscoelastic+mullins+gent", "gent+mullins+viscoelastic"}}) {
    const EffectMaterial ma = make(a), mb = make(b);
    const int ns = ma.num_state();
    ASSERT_EQ(ns, mb.num_state());
    std::vector<double> sa(ns, 0.0), sb(ns, 0.0), na(ns, 0.0), nb(ns, 0.0);
    for (int k = 0; k < 40; ++k) {
      const Eigen::Vector3d c = c_of(std::abs(std::sin(0.15 * k)) * e_of(kStates[k % 4]));
      double w1, w2, s1[3], s2[3];
      ASSERT_TRUE(colonsim::effect_membrane_response(ma, c(0), c(1), c(2), kFibre, sa.data(), 0.02,
                                                     na.data(), w1, s1, nullptr));
      ASSERT_TRUE(colonsim::effect_membrane_response(mb, c(0), c(1), c(2), kFibre, sb.data(), 0.02,
                                                     nb.data(), w2, s2, nullptr));
      sa.swap(na);
      sb.swap(nb);
      EXPECT_EQ(w1, w2) << a;
      for (int i = 0; i < 3; ++i) EXPECT_EQ(s1[i], s2[i]) << a;
    }
  }
}
