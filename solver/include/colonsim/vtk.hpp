#pragma once
// VTK XML output (ParaView) serialized to strings: solver/ does no I/O, the caller writes files.
#include <string>
#include <utility>
#include <vector>

#include "colonsim/model.hpp"
#include "colonsim/shell.hpp"

namespace colonsim {

/// One ASCII .vtu frame (UnstructuredGrid, triangles) of a shell body at the current state:
/// points x (m); point data "displacement_m" (x - x0, m); cell data "max_stretch",
/// "min_stretch" (1), "cauchy_max_pa", "cauchy_min_pa" (Pa) from ShellBody::element_fields.
std::string vtu_shell_frame(const ShellBody& body, const NodeArrays& nodes);

/// A .pvd collection: one (time s, .vtu file name relative to the .pvd) entry per frame.
std::string pvd_collection(const std::vector<std::pair<double, std::string>>& frames);

}  // namespace colonsim
