#pragma once
// atan2 with a short series for small angles (the shell's hinge angle changes per step).
#include <cmath>

namespace colonsim::kernels {

/// atan2(y, x). For |y| <= x / 64 (|angle| < 0.9 deg, the common case of a hinge angle change
/// per step) the series atan t = t - t^3/3 + ... + t^13/13, t = y/x, whose remainder
/// t^15/15 < 2^-90 t is below round-off; otherwise std::atan2.
/// True where angle_of(y, x) takes the series.
inline bool angle_series_applies(double y, double x) {
  return x > 0.0 && std::abs(y) <= 0.015625 * x;
}

/// The series of angle_of, atan(y / x) for angle_series_applies(y, x). Branch-free, so that a
/// loop over several angles can run it in vector lanes (the same operations per lane).
inline double angle_series(double y, double x) {
  const double t = y / x, z = t * t;
  const double p = 1.0 / 13.0 * z - 1.0 / 11.0;  // Horner from the t^13 term down to t
  return t + t * z * (-1.0 / 3.0 + z * (1.0 / 5.0 + z * (-1.0 / 7.0 + z * (1.0 / 9.0 + z * p))));
}

inline double angle_of(double y, double x) {
  if (angle_series_applies(y, x)) return angle_series(y, x);
  return std::atan2(y, x);
}

}  // namespace colonsim::kernels
