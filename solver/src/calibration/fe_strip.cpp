// The FE strip of the FE-in-the-loop fit (colonsim/calibration.hpp, StripSpecimen): our shell
// element's membrane on a plate mesh, solved statically by Newton.
//   Forces: ShellBody::element_forces (the solver's element, f_a = -V P g_a).
//   Stiffness (for Newton only): K_ab = V (B_a^T D B_b + (g_a^T S g_b) I), B_a = [F1^T g_a1;
//   F2^T g_a2; F1^T g_a2 + F2^T g_a1], F = (F1 F2), D = dS/dE (colonsim/material.hpp).
#include <algorithm>
#include <cmath>
#include <numeric>

#include <Eigen/Dense>

#include "colonsim/calibration.hpp"
#include "colonsim/shell.hpp"

namespace colonsim::calibration {

namespace {

struct StripSolver {
  colonsim::Model model;
  std::shared_ptr<ShellBody> shell;
  TriMesh mesh;
  MooneyRivlin3 mat;
  std::vector<int> dof;       ///< (n_free) 2 node + axis (0 x, 1 y) of each free DOF
  std::vector<char> right;    ///< (n_nodes) on the moving grip
  std::vector<char> gripped;  ///< (n_nodes) on either grip
  double length = 0.0;

  std::vector<Vec3> forces(const std::vector<Vec3>& x) const {
    std::vector<Vec3> f(x.size(), Vec3::Zero());
    for (std::size_t e = 0; e < shell->num_elements(); ++e) {
      Vec3 fe[3];
      shell->element_forces(e, x, fe);
      for (int a = 0; a < 3; ++a) f[shell->elements()[e].n[a]] += fe[a];
    }
    return f;
  }

  /// Dense K over the free DOFs; false if an element is inverted.
  bool stiffness(const std::vector<Vec3>& x, Eigen::MatrixXd& k) const {
    const int nn = static_cast<int>(x.size());
    std::vector<int> map(static_cast<std::size_t>(2 * nn), -1);
    for (std::size_t i = 0; i < dof.size(); ++i) map[dof[i]] = static_cast<int>(i);
    k.setZero(static_cast<Eigen::Index>(dof.size()), static_cast<Eigen::Index>(dof.size()));
    for (const MembraneRef& r : shell->elements()) {
      const double* di = r.dinv;
      const Vec3 e1 = x[r.n[1]] - x[r.n[0]], e2 = x[r.n[2]] - x[r.n[0]];
      const Vec3 f1 = e1 * di[0] + e2 * di[2], f2 = e1 * di[1] + e2 * di[3];
      double w, s[3], d[9];
      if (!membrane_response(mat, f1.squaredNorm(), f2.squaredNorm(), f1.dot(f2), w, s, d))
        return false;
      const Eigen::Matrix3d dm = Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d);
      const double g[3][2] = {{-di[0] - di[2], -di[1] - di[3]}, {di[0], di[1]}, {di[2], di[3]}};
      Eigen::Matrix3d b[3];
      for (int a = 0; a < 3; ++a) {
        b[a].row(0) = f1.transpose() * g[a][0];
        b[a].row(1) = f2.transpose() * g[a][1];
        b[a].row(2) = f1.transpose() * g[a][1] + f2.transpose() * g[a][0];
      }
      for (int a = 0; a < 3; ++a) {
        for (int c = 0; c < 3; ++c) {
          const double geo = g[a][0] * (s[0] * g[c][0] + s[2] * g[c][1]) +
                             g[a][1] * (s[2] * g[c][0] + s[1] * g[c][1]);
          const Eigen::Matrix3d kac =
              r.vol * (b[a].transpose() * dm * b[c] + geo * Eigen::Matrix3d::Identity());
          for (int i = 0; i < 2; ++i) {
            const int p = map[2 * r.n[a] + i];
            if (p < 0) continue;
            for (int j = 0; j < 2; ++j) {
              const int q = map[2 * r.n[c] + j];
              if (q >= 0) k(p, q) += kac(i, j);
            }
          }
        }
      }
    }
    return true;
  }

  Eigen::VectorXd residual(const std::vector<Vec3>& f) const {
    Eigen::VectorXd r(static_cast<Eigen::Index>(dof.size()));
    for (std::size_t i = 0; i < dof.size(); ++i)
      r(static_cast<Eigen::Index>(i)) = f[dof[i] / 2](dof[i] % 2);
    return r;
  }

  /// Newton from x (grips already placed); true when |f_free| < tol.
  bool solve(std::vector<Vec3>& x, double tol) const {
    for (int it = 0; it < 40; ++it) {
      const auto f = forces(x);
      const Eigen::VectorXd r = residual(f);
      if (r.allFinite() && r.norm() < tol) return true;
      Eigen::MatrixXd k;
      if (!r.allFinite() || !stiffness(x, k)) return false;
      const Eigen::VectorXd dq = k.ldlt().solve(r);  // K dq = f (f = -dW/dx)
      if (!dq.allFinite()) return false;
      // Backtracking on |f|: the full step unless it makes the residual worse.
      double step = 1.0;
      for (int ls = 0; ls < 8; ++ls) {
        std::vector<Vec3> xt = x;
        for (std::size_t i = 0; i < dof.size(); ++i)
          xt[dof[i] / 2](dof[i] % 2) += step * dq(static_cast<Eigen::Index>(i));
        const Eigen::VectorXd rt = residual(forces(xt));
        if ((rt.allFinite() && rt.norm() < r.norm()) || ls == 7) {
          x = std::move(xt);
          break;
        }
        step *= 0.5;
      }
    }
    return residual(forces(x)).norm() < tol;
  }
};

}  // namespace

Result<std::vector<double>> strip_nominal_stress(const Model& m, const StripSpecimen& sp,
                                                 const std::vector<double>& stretch) {
  if (!(sp.length_m > 0 && sp.width_m > 0 && sp.thickness_m > 0) || sp.elements_along < 1 ||
      sp.elements_across < 1)
    return Error{"invalid_model", "strip dimensions and element counts must be positive"};
  StripSolver s;
  s.mat = MooneyRivlin3{m.c10_pa, m.c01_pa, m.c11_pa};
  s.length = sp.length_m;
  s.mesh = make_plate_mesh(sp.length_m, sp.width_m, sp.elements_along, sp.elements_across,
                           PlatePattern::kStructured);
  ShellParams par;
  par.material = s.mat;
  par.thickness_m = sp.thickness_m;
  par.bending_scale = 0.0;
  auto body = ShellBody::add_to(s.model, s.mesh, par);
  if (!body) return body.error();
  s.shell = body.value();
  if (s.shell->first_node() != 0) return Error{"invalid_model", "FE strip: unexpected node offset"};
  const int nn = static_cast<int>(s.mesh.x.size());
  std::vector<char> left(static_cast<std::size_t>(nn), 0);
  s.right.assign(static_cast<std::size_t>(nn), 0);
  for (int i : s.mesh.node_sets.at("left")) left[i] = 1;
  for (int i : s.mesh.node_sets.at("right")) s.right[i] = 1;
  const int pinned = s.mesh.node_sets.at("left").front();
  for (int i = 0; i < nn; ++i) {
    const bool grip = left[i] || s.right[i];
    if (!grip) s.dof.push_back(2 * i);
    if (!(sp.clamped && grip) && !(!sp.clamped && i == pinned)) s.dof.push_back(2 * i + 1);
  }
  // Order of solution: by stretch, each solve starting from the previous one scaled.
  std::vector<std::size_t> order(stretch.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return stretch[a] < stretch[b]; });
  std::vector<double> out(stretch.size(), 0.0);
  std::vector<Vec3> x = s.model.nodes.x0;  // mesh node i is global i (one body)
  double l_prev = 1.0;
  const double e0 = 6.0 * (m.c10_pa + m.c01_pa);
  for (std::size_t k : order) {
    const double l = stretch[k];
    if (!(l > 0.0)) return Error{"invalid_model", "non-positive stretch"};
    // Predictor: the previous displacement scaled to the new grip stretch (first: affine).
    const bool first = std::abs(l_prev - 1.0) < 1e-12;
    const double a = first ? 0.0 : (l - 1.0) / (l_prev - 1.0);
    for (int i = 0; i < nn; ++i) {
      const Vec3& X = s.model.nodes.x0[i];
      x[i] = first ? Vec3(l * X.x(), sp.clamped ? X.y() : X.y() / std::sqrt(l), X.z())
                   : Vec3(X + a * (x[i] - X));
      if (left[i]) x[i].x() = 0.0;
      if (s.right[i]) x[i].x() = l * sp.length_m;
      if (sp.clamped && (left[i] || s.right[i])) x[i].y() = X.y();
    }
    const double tol = 1e-10 * std::max(e0, 1.0) * sp.width_m * sp.thickness_m;
    if (!s.solve(x, tol))
      return Error{"invalid_model",
                   "FE strip: Newton did not converge at stretch " + std::to_string(l)};
    const auto f = s.forces(x);
    double reaction = 0.0;
    for (int i = 0; i < nn; ++i)
      if (s.right[i]) reaction -= f[i].x();
    out[k] = reaction / (sp.width_m * sp.thickness_m);
    l_prev = l;
  }
  return out;
}

}  // namespace colonsim::calibration
