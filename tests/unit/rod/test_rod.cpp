// Discrete elastic rod kernels: section constants, energies against finite differences.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include <Eigen/Eigenvalues>

#include "colonsim/integrator.hpp"
#include "colonsim/rod.hpp"

using namespace colonsim;
using namespace colonsim::rod;
using Eigen::Vector3d;

TEST(RodSection, StiffnessesFollowFromDiameterAndMaterial) {
  ScopeSpec s;  // SDC 13.3 mm, E 16 MPa, ν 0.3, ρ 2944
  const Section sec = section_of(s);
  const double d = 13.3e-3, pi = std::numbers::pi;
  EXPECT_NEAR(sec.ea_n, 16e6 * pi * d * d / 4, 1e-9);
  EXPECT_NEAR(sec.ei_nm2, 16e6 * pi * std::pow(d, 4) / 64, 1e-12);
  // GJ = E/(2(1+ν)) · π d⁴/32 = EI / (1+ν) for a circle.
  EXPECT_NEAR(sec.gj_nm2, sec.ei_nm2 / 1.3, 1e-12);
  EXPECT_NEAR(sec.wave_speed_m_s, std::sqrt(16e6 / 2944.0), 1e-12);
}

TEST(RodDiscretisation, MassSumsToCylinderPlusHemisphere) {
  ScopeSpec s;
  Rod r = make_straight_rod(s, Vector3d::Zero(), Vector3d::UnitX(), 5e-3);
  double m = 0;
  for (double mi : r.mass) m += mi;
  const double a = r.section.area_m2, rr = r.section.radius_m;
  const double ref = 2944.0 * (a * (0.5 - rr) + 2.0 / 3.0 * std::numbers::pi * rr * rr * rr);
  EXPECT_NEAR(m, ref, 1e-12);
  EXPECT_NEAR((r.x0.back() - r.x0.front()).norm() + rr, 0.5, 1e-12);
}

namespace {
template <class F>
Vector3d fd_grad(F energy, Vector3d& x, double h = 1e-7) {
  Vector3d g;
  for (int k = 0; k < 3; ++k) {
    const double x0 = x[k];
    x[k] = x0 + h;
    const double ep = energy();
    x[k] = x0 - h;
    const double em = energy();
    x[k] = x0;
    g[k] = (ep - em) / (2 * h);
  }
  return g;
}
}  // namespace

TEST(RodKernels, StretchGradientMatchesFiniteDifferences) {
  Vector3d x0(0.01, -0.02, 0.003), x1(0.018, -0.015, 0.0);
  Vector3d g0, g1;
  stretch_energy(x0, x1, 0.007, 2000.0, &g0, &g1);
  auto e = [&] { return stretch_energy(x0, x1, 0.007, 2000.0); };
  EXPECT_LT((fd_grad(e, x0) - g0).norm(), 1e-6 * g0.norm());
  EXPECT_LT((fd_grad(e, x1) - g1).norm(), 1e-6 * g1.norm());
}

TEST(RodKernels, BendGradientMatchesFiniteDifferences) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    Vector3d x0(0, 0, 0), x1(0.005, 0, 0), x2(0.01, 0, 0);
    x0 += 2e-3 * Vector3d(u(rng), u(rng), u(rng));
    x2 += 2e-3 * Vector3d(u(rng), u(rng), u(rng));
    Vector3d g0, g1, g2;
    bend_energy(x0, x1, x2, 0.005, 0.02, &g0, &g1, &g2);
    auto e = [&] { return bend_energy(x0, x1, x2, 0.005, 0.02); };
    const double scale = g0.norm() + g1.norm() + g2.norm();
    EXPECT_LT((fd_grad(e, x0, 1e-8) - g0).norm(), 1e-5 * scale);
    EXPECT_LT((fd_grad(e, x1, 1e-8) - g1).norm(), 1e-5 * scale);
    EXPECT_LT((fd_grad(e, x2, 1e-8) - g2).norm(), 1e-5 * scale);
    // Translation invariance: the forces sum to zero.
    EXPECT_LT((g0 + g1 + g2).norm(), 1e-12 * scale);
  }
}

TEST(RodKernels, BendEnergyMatchesEulerBernoulliForSmallAngle) {
  // Two segments turning through φ: E → EI φ² / (2 l̄) as φ → 0.
  const double phi = 1e-3, l = 0.005, ei = 0.02;
  Vector3d x0(-l, 0, 0), x1(0, 0, 0), x2(l * std::cos(phi), l * std::sin(phi), 0);
  const double e = bend_energy(x0, x1, x2, l, ei);
  EXPECT_NEAR(e, ei * phi * phi / (2 * l), 1e-6 * ei * phi * phi / (2 * l));
}

TEST(RodKernels, TotalForceIsMinusEnergyGradient) {
  ScopeSpec s;
  s.length_m = 0.05;
  Rod r = make_straight_rod(s, Vector3d::Zero(), Vector3d::UnitX(), 5e-3);
  std::vector<Vector3d> x = r.x0;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1e-3, 1e-3);
  for (auto& p : x) p += Vector3d(u(rng), u(rng), u(rng));
  std::vector<Vector3d> f(x.size(), Vector3d::Zero());
  elastic_energy(r, x, &f);
  for (size_t i = 0; i < x.size(); ++i) {
    auto e = [&] { return elastic_energy(r, x); };
    const Vector3d g = fd_grad(e, x[i], 1e-8);
    EXPECT_LT((g + f[i]).norm(), 1e-5 * (f[i].norm() + 1e-3)) << i;
  }
}

namespace {
/// Exact central-difference limit 2 / omega_max of a free rod at positions x: omega_max^2 the
/// largest eigenvalue of M^-1 K, K by central differences of the assembled RodForces; and the
/// integrator's step from RodForces' per-item bounds (kmax), without the safety factor.
std::pair<double, double> rod_steps(const Rod& r, const std::vector<Vector3d>& x) {
  auto eval = [&](const std::vector<Vector3d>& xx) {
    Model m;
    const int body = m.add_body("scope");
    const int first = m.add_nodes(body, r.x0, r.mass);
    m.forces.push_back(std::make_shared<RodForces>(r, body, first));
    m.nodes.x = xx;
    Integrator it(m, IntegratorSettings{});
    EXPECT_TRUE(it.initialize().ok());
    return std::make_pair(it.nodal_forces(), it.stable_dt() / IntegratorSettings{}.dt_safety);
  };
  const int n = static_cast<int>(x.size());
  Eigen::MatrixXd k(3 * n, 3 * n);
  const double h = 1e-9;  // m
  for (int j = 0; j < 3 * n; ++j) {
    auto xp = x, xm = x;
    xp[j / 3][j % 3] += h;
    xm[j / 3][j % 3] -= h;
    const auto fp = eval(xp).first, fm = eval(xm).first;
    for (int i = 0; i < 3 * n; ++i) k(i, j) = -(fp[i / 3][i % 3] - fm[i / 3][i % 3]) / (2 * h);
  }
  k = 0.5 * (k + k.transpose()).eval();
  Eigen::VectorXd minv(3 * n);
  for (int i = 0; i < 3 * n; ++i) minv(i) = 1.0 / std::sqrt(r.mass[i / 3]);
  const Eigen::MatrixXd a = minv.asDiagonal() * k * minv.asDiagonal();
  const double w2 = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(a).eigenvalues().maxCoeff();
  return {2.0 / std::sqrt(w2), eval(x).second};
}
}  // namespace

TEST(RodForces, StableStepBoundIsBelowTheExactCentralDifferenceLimit) {
  // The step the integrator takes for the rod comes from RodForces' bounds (2 EA/l per segment,
  // 16/3 EI/l^3 per hinge); it must not exceed the exact limit of the chain, straight or bent,
  // and not be needlessly small. Segments of 2 mm (bending sets the step) and 6 mm (axial).
  for (double seg : {2e-3, 6e-3}) {
    ScopeSpec s;
    s.length_m = 8 * seg + 0.5 * s.diameter_m;  // 8 segments, 9 nodes
    const Rod r = make_straight_rod(s, Vector3d::Zero(), Vector3d::UnitX(), seg);
    ASSERT_EQ(r.x0.size(), 9u);
    std::vector<Vector3d> bent = r.x0;  // an arc turning 0.1 rad per segment, lengths kept
    for (std::size_t i = 1; i < bent.size(); ++i) {
      const double th = 0.1 * static_cast<double>(i - 1), l = r.rest_length[i - 1];
      bent[i] = bent[i - 1] + l * Vector3d(std::cos(th), 0.0, std::sin(th));
    }
    for (const std::vector<Vector3d>* x :
         {&r.x0, static_cast<const std::vector<Vector3d>*>(&bent)}) {
      const auto [exact, est] = rod_steps(r, *x);
      EXPECT_LE(est, exact) << seg;
      EXPECT_GE(est, 0.3 * exact) << seg;
      std::printf("segment %.0f mm: bound %.4g s, exact %.4g s (%.3f)\n", seg * 1e3, est, exact,
                  est / exact);
    }
    // critical_dt(): the closed-form limit of the uniform chain (axial l/c, bending
    // l^2 / (2 sqrt(EI/rho A))) against the exact one of the straight chain; the end nodes' half
    // masses and the tip mass shift it by at most a few per cent.
    const double exact = rod_steps(r, r.x0).first;
    EXPECT_NEAR(critical_dt(r) / exact, 1.0, 0.1) << seg;
  }
}

TEST(RodForces, AssembledForcesAreMinusTheGradientOfTheAssembledEnergy) {
  // The contributor the runs use (slots, sign, gather) against the FD-checked elastic_energy,
  // and its own energy against central differences (reference: f = -dE/dx).
  ScopeSpec s;
  s.length_m = 0.05;
  const Rod r = make_straight_rod(s, Vector3d::Zero(), Vector3d::UnitX(), 5e-3);
  std::vector<Vector3d> x = r.x0;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1e-3, 1e-3);
  for (auto& p : x) p += Vector3d(u(rng), u(rng), u(rng));
  auto assembled = [&](const std::vector<Vector3d>& xx) {
    Model m;
    const int body = m.add_body("scope");
    const int first = m.add_nodes(body, r.x0, r.mass);
    m.forces.push_back(std::make_shared<RodForces>(r, body, first));
    m.nodes.x = xx;
    IntegratorSettings st;
    st.chunk = 3;  // several chunks, so the gather crosses chunk boundaries
    Integrator it(m, st);
    EXPECT_TRUE(it.initialize().ok());
    return std::make_pair(it.nodal_forces(), it.energies().internal_total());
  };
  const auto [f, e] = assembled(x);
  std::vector<Vector3d> fref(x.size(), Vector3d::Zero());
  const double eref = elastic_energy(r, x, &fref);
  EXPECT_NEAR(e, eref, 1e-12 * eref);
  double fmax = 0;
  for (const auto& v : fref) fmax = std::max(fmax, v.norm());
  ASSERT_GT(fmax, 0.0);
  for (std::size_t i = 0; i < x.size(); ++i) {
    EXPECT_LT((f[i] - fref[i]).norm(), 1e-12 * fmax) << i;
    Vector3d g;
    for (int k = 0; k < 3; ++k) {
      const double h = 1e-8;  // m
      auto xp = x, xm = x;
      xp[i][k] += h;
      xm[i][k] -= h;
      g[k] = (assembled(xp).second - assembled(xm).second) / (2 * h);
    }
    EXPECT_LT((g + f[i]).norm(), 1e-5 * (f[i].norm() + 1e-3)) << i;
  }
}
