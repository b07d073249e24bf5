#pragma once
// Triangle surface mesh of a shell mid-surface. Shared by geometry (which builds it) and the
// shell element (which consumes it).
#include <array>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace colonsim {

struct TriMesh {
  std::vector<Eigen::Vector3d> x;                     ///< (n_nodes) reference positions, m
  std::vector<std::array<int, 3>> tri;                ///< (n_tri) node indices, counter-clockwise
                                                      ///< seen from the side the normal points to
  std::map<std::string, std::vector<int>> node_sets;  ///< named node sets, sorted indices
};

}  // namespace colonsim
