#pragma once
// Vectorised shell kernels (the fast path of ShellBody, shell.cpp): the hinge angles and the
// Mooney-Rivlin (MR3) membrane with its bending at the current stretch, on struct-of-arrays data,
// evaluated 4 (AVX2) or 8 (AVX-512) elements at a time by `#pragma omp simd` loops. Each entry
// point is compiled for x86-64-v4, x86-64-v3 and the x86-64 baseline (GCC target_clones); the
// loader picks the best one the CPU has, so the binary runs on a CPU without AVX-512 or AVX2.
//
// Every lane runs the floating-point operations of the scalar reference kernels of shell.cpp
// (membrane_kernel, hessian_bound, kernels::response and kernels::bending_ratio for MR3,
// dihedral) in the same order, and this file is compiled with -ffp-contract=off: the fast path
// gives the reference path's values bit for bit (test_shell_simd checks it). Private to solver/.
#include <cstddef>
#include <vector>

namespace colonsim::simd {

/// Hinges as struct of arrays (n hinges): edge nodes n[0], n[1], wings n[2], n[3] (global ids),
/// cos and sin of the reference dihedral angle.
struct HingeSoA {
  std::vector<int> n[4];
  std::vector<double> cos0, sin0;
};

/// Per-hinge outputs of hinge_angles (n hinges, arrays with the stride below).
/// g: grad theta, component k of node j of hinge h at g[(4 k + j) n + h] (rad/m).
struct HingeOut {
  std::size_t n = 0;
  double* dth = nullptr;  ///< rad, theta - theta0 in (-pi, pi]
  double* g = nullptr;    ///< (12 n) rad/m
  double* g2 = nullptr;   ///< rad^2/m^2, sum_j |grad_j theta|^2
  char* bad = nullptr;    ///< 1 = degenerate or not finite
  double* ay = nullptr;   ///< scratch (n): atan2 arguments, for the lanes that need atan2
  double* ax = nullptr;
};

/// Hinges [b, e) at positions x (3 doubles per node): as dihedral() in shell.cpp.
void hinge_angles(const HingeSoA& h, std::size_t b, std::size_t e, const double* x,
                  const HingeOut& out);

/// Triangles as struct of arrays (n triangles): nodes, Dm^-1 (row-major), A0 t0, the stiffness
/// bound's reference factors (MembraneBound a, b, c, lam), bending: hinge ids of the 3 edges
/// (a free edge points at the padding hinge whose angle change and |grad|^2 are 0), s_b A G
/// (00, 11, 22, 01, 02, 12) and its eigenvalue bound.
struct TriSoA {
  std::vector<int> n[3];
  std::vector<double> dinv[4], vol, ka, kb, kc, klam;
  std::vector<int> hinge[3];
  std::vector<double> g[6], gmax;
};

/// MR3 constants (Pa).
struct Mr3 {
  double c10, c01, c11;
};

/// Per-triangle outputs (n triangles). f: membrane nodal forces (with -W0 grad s of the bending),
/// component k of node a of triangle t at f[(3 k + a) n + t] (N); mu: moments s mu0, edge k at
/// mu[k n + t] (N m); w: membrane + bending energy (J); km, kb: eigenvalue bounds (N/m, written
/// when want_k); bad: 1 = inverted or collapsed.
struct TriOut {
  std::size_t n = 0;
  double* f = nullptr;
  double* mu = nullptr;
  double* w = nullptr;
  double* km = nullptr;
  double* kb = nullptr;
  char* bad = nullptr;
};

/// Triangles [b, e): MR3 membrane (material `mem`), bending moments from the hinges' angle
/// changes dth and |grad theta|^2 g2 (n_hinge + 1 entries, the last one 0), scaled by the MR3
/// bending ratio of `bend` at the triangle's stretch; as ShellBody::compute_phase(1).
void mr3_triangles(const TriSoA& t, const Mr3& mem, const Mr3& bend, bool want_k, std::size_t b,
                   std::size_t e, const double* x, const double* dth, const double* g2,
                   const TriOut& out);

/// The instruction set the loader selected for the entry points above: "x86-64-v4" (AVX-512),
/// "x86-64-v3" (AVX2) or "x86-64" (SSE2).
const char* isa();

}  // namespace colonsim::simd
