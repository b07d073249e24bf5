#pragma once
// Generator of synthetic homogeneous tests on the he2019 wall (He, Bai & Zhou 2019;
// docs/reproduction.md, "Tissue"): a protocol in time, the response of a known model, and seeded
// Gaussian noise. Deterministic on every platform (splitmix64 + Box–Muller, no <random>
// distributions).
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "colonsim/calibration.hpp"

namespace colonsim::calibration::synthetic {

class Rng {
 public:
  explicit Rng(uint64_t seed) : s_(seed) {}
  double uniform() {  // (0, 1)
    uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (static_cast<double>(z >> 11) + 0.5) / 9007199254740992.0;
  }
  double normal() {
    const double u = uniform(), v = uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(6.283185307179586 * v);
  }

 private:
  uint64_t s_;
};

/// A stretch history: (t_s, stretch) pairs, built segment by segment.
struct Protocol {
  std::vector<double> t_s{0.0};
  std::vector<double> stretch{1.0};
  /// Linear ramp to `target` at |rate| (1/s), sampled every `dt_s`.
  Protocol& ramp(double target, double rate, double dt_s) {
    const double l0 = stretch.back(), t0 = t_s.back();
    const double dur = std::abs(target - l0) / rate;
    const int n = std::max(1, static_cast<int>(std::ceil(dur / dt_s)));
    for (int i = 1; i <= n; ++i) {
      t_s.push_back(t0 + dur * i / n);
      stretch.push_back(l0 + (target - l0) * i / n);
    }
    return *this;
  }
  Protocol& hold(double dur_s, double dt_s) {
    const double l0 = stretch.back(), t0 = t_s.back();
    const int n = std::max(1, static_cast<int>(std::ceil(dur_s / dt_s)));
    for (int i = 1; i <= n; ++i) {
      t_s.push_back(t0 + dur_s * i / n);
      stretch.push_back(l0);
    }
    return *this;
  }
};

/// The he2019 wall (docs/reproduction.md, "Tissue") with `effect` set on top.
inline Model he2019() {
  return Model{};
}

/// A test of `model` under `p`, plus noise of standard deviation noise_rel × max|P|.
inline TestData make_test(const std::string& name, Mode mode, const std::string& orientation,
                          const Protocol& p, const Model& model, double noise_rel, Rng& rng,
                          bool with_time = true) {
  TestData t;
  t.name = name;
  t.mode = mode;
  t.orientation = orientation;
  t.has_time = true;
  t.t_s = p.t_s;
  t.stretch = p.stretch;
  auto sim = simulate(model, t);
  t.stress_pa = sim ? sim.value() : std::vector<double>(p.t_s.size(), 0.0);
  double pmax = 0;
  for (double v : t.stress_pa) pmax = std::max(pmax, std::abs(v));
  for (double& v : t.stress_pa) v += noise_rel * pmax * rng.normal();
  if (!with_time) {
    t.has_time = false;
    for (size_t i = 0; i < t.t_s.size(); ++i) t.t_s[i] = static_cast<double>(i);
  }
  return t;
}

}  // namespace colonsim::calibration::synthetic
