#!/usr/bin/env python3
"""A he2019-like calibration request (docs/calibration.md, "Table I with a calibrated material").

Uniaxial curve of the he2019 MR3 (He, Bai & Zhou 2019; docs/reproduction.md, "Tissue") plus k1/(2 k2)[exp(k2 (I1-3)^2) - 1] with k2 = 0.5
and k1 solved so that the tangent dP/dλ is 2.50 MPa at 60 % strain (the paper's measured value;
the tangent at 10 % is then 0.360 MPa, also the paper's): k1 = 18.39 kPa. λ 1 -> 1.6 in 61 points,
Gaussian noise of 0.1 % of the peak stress (a mean of 8 specimens), seed 7, with the generator of
tests/unit/calibration/synthetic.hpp (splitmix64 + Box-Muller), so that the verification test
test_fe_strip_crosscheck.cpp sees the same data.

Usage: make_he2019_like_request.py > request.json   (env K2, NOISE override the defaults)
       colonsim calibrate --request request.json --json > report.json
"""
import json
import math
import os
import sys

MASK = (1 << 64) - 1


class Rng:
    def __init__(self, seed):
        self.s = seed

    def uniform(self):
        self.s = (self.s + 0x9E3779B97F4A7C15) & MASK
        z = self.s
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        z ^= z >> 31
        return ((z >> 11) + 0.5) / 9007199254740992.0

    def normal(self):
        u, v = self.uniform(), self.uniform()
        return math.sqrt(-2.0 * math.log(u)) * math.cos(6.283185307179586 * v)


C10, C01, C11 = 652.01, 42.8e3, 219.1e3
K2 = float(os.environ.get("K2", "0.5"))
NOISE = float(os.environ.get("NOISE", "0.001"))


def stress(l, k1):
    """Uniaxial nominal stress P = W1 dI1/dλ + W2 dI2/dλ (solver/src/calibration/model.cpp)."""
    l2 = 1.0 / math.sqrt(l)
    l3 = 1.0 / (l * l2)
    i1 = l * l + l2 * l2 + l3 * l3
    i2 = 1 / l**2 + 1 / l2**2 + 1 / l3**2
    w1 = C10 + C11 * (i2 - 3) + k1 * (i1 - 3) * math.exp(K2 * (i1 - 3) ** 2)
    w2 = C01 + C11 * (i1 - 3)
    return w1 * 2 * (l - l3 * l3 / l) + w2 * (-2 / l**3 + 2 / (l3 * l3 * l))


def tangent(l, k1, h=1e-6):
    return (stress(l + h, k1) - stress(l - h, k1)) / (2 * h)


lo, hi = 0.0, 1e7
for _ in range(200):
    k1 = 0.5 * (lo + hi)
    lo, hi = (lo, k1) if tangent(1.6, k1) > 2.5e6 else (k1, hi)
sys.stderr.write(f"k2 {K2} k1 {k1:.1f} Pa; tangent {tangent(1.1, k1):.4g} Pa at 10 %, "
                 f"{tangent(1.6, k1):.4g} Pa at 60 %\n")
lam = [1.0 + 0.01 * i for i in range(61)]
p = [stress(l, k1) for l in lam]
pmax = max(abs(v) for v in p)
rng = Rng(7)
p = [v + NOISE * pmax * rng.normal() for v in p]
csv = "stretch,nominal_stress_Pa\n" + "".join(f"{l:.6f},{v:.6f}\n" for l, v in zip(lam, p))
json.dump({"tests": [{"name": "he2019_like", "mode": "uniaxial", "csv": csv,
                      "columns": {"stretch": "stretch", "stress": "nominal_stress_Pa"},
                      "units": {"stress": "Pa"}}],
           "effects": "auto"}, sys.stdout, indent=1)
sys.stdout.write("\n")
