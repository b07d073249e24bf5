#pragma once
// The pressurised open tube shared by verification (inflation, vibration, thread identity) and
// the shell benchmark (docs/solver.md). Private to solver/ (and bench/).
#include <functional>
#include <memory>

#include "colonsim/model.hpp"
#include "colonsim/result.hpp"
#include "colonsim/shell.hpp"

namespace colonsim::core {

enum class TubeEnds {
  kFixed,      ///< both end rings fully fixed
  kAxialHeld,  ///< both end rings held along the axis only (lambda_z = 1)
};

struct TubeModel {
  TriMesh mesh;                      ///< make_cylinder_mesh(radius, length, n_circ, n_axial)
  Model model;                       ///< the shell body (+ the pressure load when given)
  std::shared_ptr<ShellBody> shell;  ///< the tube wall
  std::vector<int> mid;              ///< global ids of the ring nearest mid-length
};

/// Open tube on the z axis, mid-surface radius `radius_m`, length `length_m`, n_circ nodes per
/// ring and n_axial + 1 rings, wall `params`; a follower internal pressure p(t) (Pa) on every
/// triangle when `pressure_pa` is set; end rings constrained per `ends`.
Result<TubeModel> make_tube(double radius_m, double length_m, int n_circ, int n_axial,
                            const ShellParams& params, std::function<double(double)> pressure_pa,
                            TubeEnds ends);

/// m, mean radial displacement sqrt(x^2 + y^2) - radius_m of the nodes `ids`.
double mean_radial_displacement(const NodeArrays& nodes, const std::vector<int>& ids,
                                double radius_m);

}  // namespace colonsim::core
