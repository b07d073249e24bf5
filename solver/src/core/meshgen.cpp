#include <cmath>
#include <algorithm>
#include <cstdint>

#include "colonsim/shell.hpp"

namespace colonsim {

namespace {
constexpr double kPi = 3.14159265358979323846;

void add_plate_sets(TriMesh& m, double lx, double ly) {
  const double tol = 1e-9 * std::max(lx, ly);
  auto& left = m.node_sets["left"];
  auto& right = m.node_sets["right"];
  auto& bottom = m.node_sets["bottom"];
  auto& top = m.node_sets["top"];
  auto& boundary = m.node_sets["boundary"];
  auto& interior = m.node_sets["interior"];
  for (int i = 0; i < static_cast<int>(m.x.size()); ++i) {
    const Vec3& p = m.x[i];
    const bool l = p.x()<tol, r = p.x()> lx - tol, b = p.y()<tol, t = p.y()> ly - tol;
    if (l) left.push_back(i);
    if (r) right.push_back(i);
    if (b) bottom.push_back(i);
    if (t) top.push_back(i);
    (l || r || b || t ? boundary : interior).push_back(i);
  }
}
}  // namespace

TriMesh make_plate_mesh(double lx, double ly, int nx, int ny, PlatePattern pattern) {
  TriMesh m;
  nx = std::max(1, nx);
  ny = std::max(1, ny);
  if (pattern == PlatePattern::kStructured) {
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) m.x.emplace_back(lx * i / nx, ly * j / ny, 0.0);
    auto id = [&](int i, int j) { return i + j * (nx + 1); };
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        m.tri.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
        m.tri.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
      }
  } else {
    std::vector<std::vector<int>> col(nx + 1);
    const double hy = ly / ny;
    for (int i = 0; i <= nx; ++i) {
      const double x = lx * i / nx;
      auto add = [&](double y) {
        col[i].push_back(static_cast<int>(m.x.size()));
        m.x.emplace_back(x, y, 0.0);
      };
      if (i % 2 == 0) {
        for (int j = 0; j <= ny; ++j) add(hy * j);
      } else {
        add(0.0);
        for (int j = 0; j < ny; ++j) add(hy * (j + 0.5));
        add(ly);
      }
    }
    for (int i = 0; i < nx; ++i) {
      const auto& A = col[i];
      const auto& B = col[i + 1];
      std::size_t a = 0, b = 0;
      while (a + 1 < A.size() || b + 1 < B.size()) {
        const bool adv_a =
            b + 1 >= B.size() ||
            (a + 1 < A.size() && m.x[A[a + 1]].y() <= m.x[B[b + 1]].y() + 1e-12 * ly);
        if (adv_a) {
          m.tri.push_back({A[a], B[b], A[a + 1]});
          ++a;
        } else {
          m.tri.push_back({A[a], B[b], B[b + 1]});
          ++b;
        }
      }
    }
  }
  add_plate_sets(m, lx, ly);
  return m;
}

TriMesh make_cylinder_mesh(double radius, double length, int n_circ, int n_axial) {
  TriMesh m;
  n_circ = std::max(3, n_circ);
  n_axial = std::max(1, n_axial);
  for (int k = 0; k <= n_axial; ++k) {
    const double z = length * k / n_axial, off = 0.5 * (k % 2);
    for (int j = 0; j < n_circ; ++j) {
      const double th = 2.0 * kPi * (j + off) / n_circ;
      m.x.emplace_back(radius * std::cos(th), radius * std::sin(th), z);
    }
  }
  auto id = [&](int k, int j) { return k * n_circ + ((j % n_circ) + n_circ) % n_circ; };
  for (int k = 0; k < n_axial; ++k)
    for (int j = 0; j < n_circ; ++j) {
      if (k % 2 == 0) {
        m.tri.push_back({id(k, j), id(k, j + 1), id(k + 1, j)});
        m.tri.push_back({id(k + 1, j), id(k, j + 1), id(k + 1, j + 1)});
      } else {
        m.tri.push_back({id(k, j), id(k + 1, j + 1), id(k + 1, j)});
        m.tri.push_back({id(k, j), id(k, j + 1), id(k + 1, j + 1)});
      }
    }
  for (int j = 0; j < n_circ; ++j) {
    m.node_sets["end0"].push_back(id(0, j));
    m.node_sets["end1"].push_back(id(n_axial, j));
    m.node_sets["mid"].push_back(id(n_axial / 2, j));
  }
  return m;
}

void distort_interior(TriMesh& mesh, double h, double amplitude, unsigned seed) {
  std::uint64_t s = 0x9E3779B97F4A7C15ull ^ seed;
  auto next = [&]() {  // splitmix64, uniform in [-1, 1)
    s += 0x9E3779B97F4A7C15ull;
    std::uint64_t z = s;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return 2.0 * static_cast<double>(z >> 11) / 9007199254740992.0 - 1.0;
  };
  const auto it = mesh.node_sets.find("interior");
  if (it == mesh.node_sets.end()) return;
  for (int i : it->second) {
    const double dx = next(), dy = next();
    mesh.x[i].x() += amplitude * h * dx;
    mesh.x[i].y() += amplitude * h * dy;
  }
}

}  // namespace colonsim
