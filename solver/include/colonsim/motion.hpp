#pragma once
// The proximal velocity profile's kinematics, header-only: the job spec's boundary
// (jobs/src/spec.cpp, its /motion warning) uses them without linking the scenario (the fuzz
// build compiles spec.cpp without the solver's scene).
#include <algorithm>
#include <vector>

#include "colonsim/job_spec.hpp"

namespace colonsim::scenario {

/// Velocity of a piecewise-linear profile at t (m/s); held at the last point's value after it,
/// and at the first point's value before it.
inline double motion_velocity(const std::vector<MotionPoint>& p, double t_s) {
  if (p.empty()) return 0.0;
  if (t_s <= p.front().t_s) return p.front().velocity_m_s;
  for (std::size_t i = 0; i + 1 < p.size(); ++i) {
    if (t_s < p[i + 1].t_s) {
      const double a = (t_s - p[i].t_s) / (p[i + 1].t_s - p[i].t_s);
      return (1 - a) * p[i].velocity_m_s + a * p[i + 1].velocity_m_s;
    }
  }
  return p.back().velocity_m_s;
}

/// Advance ∫₀ᵗ v dt (m), exact for the piecewise-linear profile.
inline double motion_advance(const std::vector<MotionPoint>& p, double t_s) {
  if (p.empty() || t_s <= 0.0) return 0.0;
  double x = 0.0;
  // Before the first point: constant first velocity from t = 0.
  const double t0 = std::min(t_s, std::max(0.0, p.front().t_s));
  x += p.front().velocity_m_s * t0;
  for (std::size_t i = 0; i + 1 < p.size(); ++i) {
    const double a = std::max(p[i].t_s, 0.0), b = std::min(p[i + 1].t_s, t_s);
    if (b <= a) continue;
    x += 0.5 * (motion_velocity(p, a) + motion_velocity(p, b)) * (b - a);
  }
  if (t_s > p.back().t_s) x += p.back().velocity_m_s * (t_s - std::max(p.back().t_s, 0.0));
  return x;
}

}  // namespace colonsim::scenario
