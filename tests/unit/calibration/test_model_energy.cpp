// Every model's stress against finite differences of its energy, and the history and
// measurement models against their defining relations.
#include <cmath>

#include <gtest/gtest.h>

#include "colonsim/calibration.hpp"

namespace cal = colonsim::calibration;
using cal::Mode;

namespace {

cal::Model model(const std::string& effect) {
  cal::Model m;  // he2019
  m.effect = effect;
  if (effect == "strain_stiffening" || effect == "anisotropy") {
    m.k1_pa = 50e3;
    m.k2 = 2.0;
    m.fibre_orientation = std::string(1, 'L');
  }
  if (effect == "gent") {
    m.effect = "strain_stiffening";
    m.k1_pa = 50e3;
    m.jm = 8.0;
  }
  if (effect == "mullins") {
    m.mullins_r = 2.0;
    m.mullins_m_pa = 10e3;
  }
  return m;
}

/// Central difference of Ŵ(λ1, λ2) in λ1, 4th order.
double fd_stress(const cal::Model& m, double l1, double l2, bool fibre) {
  const double h = 1e-4;
  auto w = [&](double x) { return cal::strain_energy(m, x, l2, fibre); };
  return (-w(l1 + 2 * h) + 8 * w(l1 + h) - 8 * w(l1 - h) + w(l1 - 2 * h)) / (12 * h);
}

}  // namespace

TEST(CalibrationModels, NominalStressIsEnergyDerivativeForEveryModelAndMode) {
  for (const std::string effect : {"none", "strain_stiffening", "gent", "anisotropy"}) {
    const cal::Model m = model(effect);
    for (Mode mode : {Mode::uniaxial, Mode::equibiaxial, Mode::pure_shear}) {
      for (bool fibre : {false, true}) {
        for (double l : {1.02, 1.1, 1.3, 1.6, 2.0}) {
          const double l2 = cal::lateral_stretch(mode, l);
          const double p = cal::nominal_stress(m, l, l2, fibre);
          const double fd = fd_stress(m, l, l2, fibre);
          EXPECT_NEAR(p, fd, 1e-7 * std::abs(fd) + 1e-6)
              << effect << " " << cal::to_string(mode) << " fibre " << fibre << " λ " << l;
        }
      }
    }
  }
}

TEST(CalibrationModels, UniaxialTangentMatchesDerivativeOfStress) {
  for (const std::string effect : {"none", "strain_stiffening", "gent"}) {
    const cal::Model m = model(effect);
    for (double l : {1.0, 1.1, 1.6, 2.5}) {
      const double h = 1e-5;
      auto p = [&](double x) {
        return cal::nominal_stress(m, x, cal::lateral_stretch(Mode::uniaxial, x), false);
      };
      const double fd = (p(l + h) - p(l - h)) / (2 * h);
      EXPECT_NEAR(cal::uniaxial_tangent(m, l), fd, 1e-6 * std::abs(fd)) << effect << " " << l;
    }
  }
}

TEST(CalibrationModels, UniaxialPathIsTractionFreeLaterally) {
  // For isotropic W, σ22 − σ33 = 2W1(λ2² − λ3²) − 2W2(λ2⁻² − λ3⁻²) = 0 when λ2 = λ3:
  // so ∂Ŵ/∂λ2 = 0 along the uniaxial path, and P11 = dŴ/dλ along it.
  const cal::Model m = model("strain_stiffening");
  for (double l : {1.1, 1.5, 2.0}) {
    const double l2 = cal::lateral_stretch(Mode::uniaxial, l), h = 1e-5;
    const double dw2 =
        (cal::strain_energy(m, l, l2 + h, false) - cal::strain_energy(m, l, l2 - h, false)) /
        (2 * h);
    EXPECT_NEAR(dw2, 0.0, 1e-4 * cal::nominal_stress(m, l, l2, false));
    auto psi = [&](double x) {
      return cal::strain_energy(m, x, cal::lateral_stretch(Mode::uniaxial, x), false);
    };
    EXPECT_NEAR((psi(l + h) - psi(l - h)) / (2 * h), cal::nominal_stress(m, l, l2, false),
                1e-6 * cal::nominal_stress(m, l, l2, false));
  }
}

TEST(CalibrationModels, MullinsStressIsEtaTimesEnergyDerivative) {
  // Ogden–Roxburgh: P = η ∂W0/∂λ at fixed η, η = 1 − erf((W_max − W0)/m)/r.
  const cal::Model m = model("mullins");
  cal::Protocol p;
  const std::vector<double> path = {1.0, 1.2, 1.4, 1.3, 1.2, 1.3, 1.4, 1.5};
  for (size_t i = 0; i < path.size(); ++i) {
    p.t_s.push_back(static_cast<double>(i));
    p.stretch.push_back(path[i]);
  }
  auto s = cal::predict(m, p);
  ASSERT_TRUE(s.ok());
  double wmax = 0;
  for (size_t i = 0; i < path.size(); ++i) {
    const double l = path[i], l2 = cal::lateral_stretch(Mode::uniaxial, l);
    const double w = cal::strain_energy(m, l, l2, false);
    wmax = std::max(wmax, w);
    const double eta = 1.0 - std::erf((wmax - w) / m.mullins_m_pa) / m.mullins_r;
    EXPECT_NEAR(s.value()[i], eta * fd_stress(m, l, l2, false),
                1e-6 * std::abs(s.value()[i]) + 1e-6);
    if (w >= wmax) {
      EXPECT_NEAR(s.value()[i], cal::nominal_stress(m, l, l2, false), 1e-9);
    }
  }
  EXPECT_LT(s.value()[5],
            cal::nominal_stress(m, 1.3, cal::lateral_stretch(Mode::uniaxial, 1.3), false));
}

TEST(CalibrationModels, QlvMatchesConvolutionIntegral) {
  // P(t) = ∫ G(t − s) dPe/ds ds at constant stretch rate, by fine trapezoidal quadrature.
  cal::Model m;
  m.effect = "viscoelastic";
  m.prony_g = {0.3, 0.2};
  m.prony_tau_s = {0.5, 5.0};
  cal::Protocol p;
  const double rate = 0.1;
  for (int i = 0; i <= 50; ++i) {
    p.t_s.push_back(0.1 * i);
    p.stretch.push_back(1.0 + rate * 0.1 * i);
  }
  auto s = cal::predict(m, p);
  ASSERT_TRUE(s.ok());
  auto pe = [&](double t) {
    const double l = 1.0 + rate * t;
    return cal::nominal_stress(m, l, cal::lateral_stretch(Mode::uniaxial, l), false);
  };
  const double t = 5.0;
  const int n = 20000;
  double integral = 0;
  for (int k = 0; k < n; ++k) {
    const double sm = t * (k + 0.5) / n, ds = t / n;
    double g = 1.0;
    for (size_t j = 0; j < 2; ++j)
      g -= m.prony_g[j] * (1.0 - std::exp(-(t - sm) / m.prony_tau_s[j]));
    integral += g * (pe(sm + 0.5 * ds) - pe(sm - 0.5 * ds));
  }
  EXPECT_NEAR(s.value().back(), integral, 2e-3 * integral);
}

TEST(CalibrationModels, ComplianceAndSlackMapTheMeasuredStretch) {
  cal::Model c;
  c.effect = "compliance";
  c.series_modulus_pa = 2e6;
  cal::TestData t;
  for (int i = 0; i <= 10; ++i) {
    t.t_s.push_back(i);
    t.stretch.push_back(1.0 + 0.06 * i);
  }
  t.stress_pa.assign(t.t_s.size(), 0.0);
  auto s = cal::simulate(c, t);
  ASSERT_TRUE(s.ok());
  cal::Model base;
  for (size_t i = 0; i < t.stretch.size(); ++i) {
    // λ_meas = λ + P(λ)/K, with P the base material's stress at the true stretch λ.
    const double lt = t.stretch[i] - s.value()[i] / c.series_modulus_pa;
    EXPECT_NEAR(cal::nominal_stress(base, lt, cal::lateral_stretch(Mode::uniaxial, lt), false),
                s.value()[i], 1e-6 * s.value()[i] + 1e-6);
  }
  cal::Model sl;
  sl.effect = "slack";
  sl.slack_stretch = 1.1;
  auto q = cal::simulate(sl, t);
  ASSERT_TRUE(q.ok());
  EXPECT_EQ(q.value()[1], 0.0);  // λ_meas = 1.06 < λ0: slack
  const double lt = t.stretch[5] / 1.1;
  EXPECT_NEAR(q.value()[5],
              cal::nominal_stress(base, lt, cal::lateral_stretch(Mode::uniaxial, lt), false), 1e-9);
}

TEST(CalibrationModels, MaterialSpecCarriesTheMaterialEffectOnly) {
  cal::Model m = model("anisotropy");
  m.fibre_orientation = "circumferential";
  auto s = cal::to_material_spec(m, "calibration:x");
  EXPECT_EQ(s.effects, std::vector<std::string>{"anisotropy"});
  EXPECT_EQ(s.fibre_axis, "circumferential");
  EXPECT_DOUBLE_EQ(s.k1_pa, 50e3);
  cal::Model c;
  c.effect = "compliance";
  EXPECT_TRUE(cal::to_material_spec(c, "x").effects.empty());
}
