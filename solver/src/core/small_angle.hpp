#pragma once
// atan2 with a short series for small angles (the shell's hinge angle changes per step).
#include <cmath>

namespace colonsim::kernels {

/// atan2(y, x). For |y| <= x / 64 (|angle| < 0.9 deg, the common case of a hinge angle change
/// per step) the series atan t = t - t^3/3 + ... + t^13/13, t = y/x, whose remainder
/// t^15/15 < 2^-90 t is below round-off; otherwise std::atan2.
inline double angle_of(double y, double x) {
  if (x > 0.0 && std::abs(y) <= 0.015625 * x) {
    const double t = y / x, z = t * t;
    const double p = 1.0 / 13.0 * z - 1.0 / 11.0;  // Horner from the t^13 term down to t
    return t + t * z * (-1.0 / 3.0 + z * (1.0 / 5.0 + z * (-1.0 / 7.0 + z * (1.0 / 9.0 + z * p))));
  }
  return std::atan2(y, x);
}

}  // namespace colonsim::kernels
