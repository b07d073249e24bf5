#pragma once
// Parameter sets of each effect on the he2019 base, shared by the effects tests.
// "gent" is strain_stiffening in its Gent form (jm > 0); "a+b" is a chain of effects.
#include <array>
#include <string>
#include <vector>

#include "colonsim/calibration.hpp"

namespace effect_test {

/// Samples a piecewise-linear stretch history (6 knots of (t s, stretch)) every 10 ms over
/// [0, 1.6] s into t.t_s / t.stretch; the stress column is zero.
inline void sample_history(colonsim::calibration::TestData& t,
                           const std::array<std::array<double, 2>, 6>& knots) {
  for (int k = 0; k <= 160; ++k) {
    const double tk = 0.01 * k;
    int i = 0;
    while (i < 4 && tk > knots[i + 1][0]) ++i;
    const double f = (tk - knots[i][0]) / (knots[i + 1][0] - knots[i][0]);
    t.t_s.push_back(tk);
    t.stretch.push_back(knots[i][1] + f * (knots[i + 1][1] - knots[i][1]));
  }
  t.stress_pa.assign(t.t_s.size(), 0.0);
}

/// One effect, or a chain "a+b" (each effect's parameters as alone; "gent" is strain_stiffening
/// in its Gent form), in Model::effect then Model::more_effects.
inline colonsim::calibration::Model model(const std::string& effects) {
  colonsim::calibration::Model m;  // he2019 base
  std::vector<std::string> chain;
  std::string rest = effects;
  for (std::size_t at; (at = rest.find('+')) != std::string::npos; rest = rest.substr(at + 1))
    chain.push_back(rest.substr(0, at));
  chain.push_back(rest);
  for (std::size_t i = 0; i < chain.size(); ++i) {
    const std::string& effect = chain[i];
    const std::string name = effect == "gent" ? "strain_stiffening" : effect;
    if (i == 0)
      m.effect = name;
    else
      m.more_effects.push_back(name);
    if (effect == "strain_stiffening") {
      m.k1_pa = 60e3;  // Pa
      m.k2 = 1.5;
    } else if (effect == "gent") {
      m.k1_pa = 40e3;  // Pa
      m.jm = 2.5;
    } else if (effect == "anisotropy") {
      m.k1_pa = 120e3;  // Pa
      m.k2 = 0.5;
      m.fibre_orientation = "axial";
    } else if (effect == "mullins") {
      m.mullins_r = 1.8;
      m.mullins_m_pa = 8e3;  // Pa
    } else if (effect == "viscoelastic") {
      m.prony_g = {0.35, 0.25};
      m.prony_tau_s = {0.04, 0.6};  // s
    }
  }
  return m;
}

}  // namespace effect_test
