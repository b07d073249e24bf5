// FE cross-check (issue 7): a base MR3 fitted to measured data (mouse large intestine), and an
// MR3 + strain_stiffening fitted to a he2019-like curve, run through our own shell element
// (colonsim/shell.hpp, with colonsim/material_effects.hpp for the effect) on a strip in uniaxial
// tension, reproduce the analytic calibration curve P(λ) to 1e-4 relative (the CST is exact for
// the homogeneous strip: 1e-12 is reached). The strip is solved statically by Newton on the free
// in-plane degrees of freedom from a non-homogeneous start.
#include <cmath>
#include <fstream>
#include <sstream>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "colonsim/calibration.hpp"
#include "colonsim/jobs/calibration_io.hpp"
#include "colonsim/material_effects.hpp"
#include "colonsim/shell.hpp"
#include "unit/calibration/synthetic.hpp"

namespace cal = colonsim::calibration;
using colonsim::Vec3;

namespace {

cal::Model fitted_mouse_base() {
  std::ifstream in(std::string(COLONSIM_SHARED_DIR) +
                   "/data/measured/mouse_gi/large_intestine.csv");
  std::stringstream ss;
  ss << in.rdbuf();
  nlohmann::json body = {
      {"tests",
       {{{"name", "mouse"},
         {"mode", "uniaxial"},
         {"csv", ss.str()},
         {"columns", {{"time", "Time"}, {"strain", "Strain"}, {"stress", "Stress"}}},
         {"units", {{"time", "s"}, {"strain", "%"}, {"stress", "MPa"}}}}}},
      {"effects", nlohmann::json::array()}};
  auto p = colonsim::jobs::parse_calibration_request(body);
  EXPECT_TRUE(p.ok());
  auto r = colonsim::jobs::run_calibration(p.request);
  EXPECT_TRUE(r.ok());
  auto m = colonsim::jobs::model_from_report(r.value());
  EXPECT_TRUE(m.ok());
  return m.ok() ? m.value() : cal::Model{};
}

/// Nominal stress (Pa) of an FE strip L × W × t stretched to λ along x; left edge x = 0,
/// right edge x = λL, lateral edges free, node 0 pinned in y.
double fe_strip_stress(const cal::Model& m, double stretch) {
  const double lx = 0.03, ly = 0.01, t = 0.002;
  const int nx = 6, ny = 3;
  colonsim::TriMesh mesh =
      colonsim::make_plate_mesh(lx, ly, nx, ny, colonsim::PlatePattern::kStructured);
  colonsim::ShellParams sp;
  sp.material = colonsim::MooneyRivlin3{m.c10_pa, m.c01_pa, m.c11_pa};
  if (m.effect != "none") {
    auto em = colonsim::effect_material_from_spec(cal::to_material_spec(m, "strip"));
    EXPECT_TRUE(em.ok());
    if (em.ok()) sp.effect = em.value();
  }
  sp.thickness_m = t;
  sp.bending_scale = 0.0;
  colonsim::Model model;
  auto body = colonsim::ShellBody::add_to(model, mesh, sp);
  EXPECT_TRUE(body.ok());
  if (!body.ok()) return NAN;
  const auto& shell = *body.value();
  const int n = static_cast<int>(mesh.x.size()), off = shell.first_node();
  std::vector<char> left(n, 0), right(n, 0);
  for (int i : mesh.node_sets.at("left")) left[i] = 1;
  for (int i : mesh.node_sets.at("right")) right[i] = 1;
  // Free DOF: x of nodes not on the left or right edge, y of every node but one pinned.
  std::vector<std::pair<int, int>> dof;  // (node, axis)
  int pinned = mesh.node_sets.at("left").front();
  for (int i = 0; i < n; ++i) {
    if (!left[i] && !right[i]) dof.emplace_back(i, 0);
    if (i != pinned) dof.emplace_back(i, 1);
  }
  std::vector<Vec3> x = model.nodes.x0;
  for (int i = 0; i < n; ++i) {
    const Vec3 X = mesh.x[i];
    // Start: stretched along x without lateral contraction, plus a wobble of the interior.
    x[off + i] =
        Vec3(stretch * X.x() + (left[i] || right[i] ? 0.0 : 2e-4 * std::sin(7.0 * i)), X.y(), 0.0);
  }
  auto forces = [&](const std::vector<Vec3>& xs) {
    std::vector<Vec3> f(model.nodes.size(), Vec3::Zero());
    for (std::size_t e = 0; e < shell.num_elements(); ++e) {
      Vec3 fe[3];
      shell.element_forces(e, xs, fe);
      for (int a = 0; a < 3; ++a) f[shell.elements()[e].n[a]] += fe[a];
    }
    return f;
  };
  auto residual = [&](const std::vector<Vec3>& xs) {
    const auto f = forces(xs);
    Eigen::VectorXd r(dof.size());
    for (std::size_t k = 0; k < dof.size(); ++k) r(k) = f[off + dof[k].first](dof[k].second);
    return r;
  };
  const double f_scale = cal::nominal_stress(m, stretch, 1.0 / std::sqrt(stretch), false) * ly * t;
  for (int it = 0; it < 30; ++it) {
    const Eigen::VectorXd r = residual(x);
    if (r.norm() < 1e-10 * f_scale) break;
    Eigen::MatrixXd jac(dof.size(), dof.size());
    const double h = 1e-8;
    for (std::size_t k = 0; k < dof.size(); ++k) {
      auto xp = x, xm = x;
      xp[off + dof[k].first](dof[k].second) += h;
      xm[off + dof[k].first](dof[k].second) -= h;
      jac.col(k) = (residual(xp) - residual(xm)) / (2 * h);
    }
    const Eigen::VectorXd dq = jac.fullPivLu().solve(-r);
    for (std::size_t k = 0; k < dof.size(); ++k) x[off + dof[k].first](dof[k].second) += dq(k);
  }
  EXPECT_LT(residual(x).norm(), 1e-6 * f_scale) << "Newton did not converge at λ " << stretch;
  // Reaction on the right edge: the grips pull with −(internal force).
  const auto f = forces(x);
  double reaction = 0;
  for (int i : mesh.node_sets.at("right")) reaction -= f[off + i].x();
  return reaction / (ly * t);
}

}  // namespace

TEST(FeCrossCheck, FittedBaseModelOnShellStripMatchesAnalyticCurveWithin1e4) {
  const cal::Model m = fitted_mouse_base();
  ASSERT_GT(m.c10_pa + m.c01_pa, 0.0);
  for (double l : {1.1, 1.3, 1.6, 1.9}) {
    const double analytic =
        cal::nominal_stress(m, l, cal::lateral_stretch(cal::Mode::uniaxial, l), false);
    const double fe = fe_strip_stress(m, l);
    std::printf("λ %.2f  FE %.6g Pa  analytic %.6g Pa  rel %.2e\n", l, fe, analytic,
                std::abs(fe - analytic) / analytic);
    EXPECT_NEAR(fe, analytic, 1e-4 * analytic) << "λ " << l;
  }
}

namespace {

/// A he2019-like uniaxial curve: the he2019 MR3 plus k1/(2k2)[exp(k2 (I1-3)^2) - 1] with k1 =
/// 18.39 kPa, k2 = 0.5, which has the paper's measured tangents, 0.360 MPa at 10 % and 2.50 MPa at
/// 60 % strain (He, Bai & Zhou 2019; docs/reproduction.md, "Tissue"), λ 1 -> 1.6 in 61 points, 0.1
/// % noise (seed 7): the data set of the Table I study in docs/calibration.md.
cal::TestData he2019_like_curve() {
  cal::Model truth;
  truth.effect = "strain_stiffening";
  truth.k1_pa = 18392.2;
  truth.k2 = 0.5;
  cal::synthetic::Rng rng(7);
  cal::synthetic::Protocol p;
  p.ramp(1.6, 0.01, 1.0);
  return cal::synthetic::make_test("he2019_like", cal::Mode::uniaxial, "", p, truth, 0.001, rng,
                                   false);
}

}  // namespace

TEST(FeCrossCheck, FittedStrainStiffeningOnShellStripMatchesAnalyticCurveWithin1e4) {
  auto fit = cal::fit_model({he2019_like_curve()}, "strain_stiffening", cal::Options{});
  ASSERT_TRUE(fit.ok());
  const cal::Model m = fit.value().model;
  ASSERT_EQ(m.effect, "strain_stiffening");
  ASSERT_GT(m.k1_pa, 0.0);
  cal::Model base = m;
  base.effect = "none";
  for (double l : {1.1, 1.3, 1.6}) {
    const double analytic =
        cal::nominal_stress(m, l, cal::lateral_stretch(cal::Mode::uniaxial, l), false);
    const double fe = fe_strip_stress(m, l);
    const double without = cal::nominal_stress(base, l, 1.0 / std::sqrt(l), false);
    std::printf(
        "strain_stiffening λ %.2f  FE %.6g Pa  analytic %.6g Pa  rel %.2e  (effect %.1f %%)\n", l,
        fe, analytic, std::abs(fe - analytic) / analytic, 100.0 * (analytic - without) / analytic);
    EXPECT_NEAR(fe, analytic, 1e-4 * analytic) << "λ " << l;
  }
  // The effect is not negligible at 60 %, so the check can tell it from the base alone.
  EXPECT_GT(cal::nominal_stress(m, 1.6, 1.0 / std::sqrt(1.6), false),
            1.02 * cal::nominal_stress(base, 1.6, 1.0 / std::sqrt(1.6), false));
}
