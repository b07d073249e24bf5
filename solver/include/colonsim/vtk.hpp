#pragma once
// VTK XML output (ParaView) serialized to strings: solver/ does no I/O, the caller writes files.
// Inputs in SI (m, Pa); the files in mm and kPa, like the tool's other output.
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "colonsim/model.hpp"
#include "colonsim/result.hpp"
#include "colonsim/shell.hpp"

namespace colonsim {

/// One .vtu frame (UnstructuredGrid, triangles; binary: raw appended Float32, Int32 cells) of a
/// shell body at the current state, in the units of the rest of the tool's output: points x
/// (mm); point data "displacement_mm" (x - x0, mm); cell data "max_stretch", "min_stretch" (1),
/// "cauchy_max_kpa", "cauchy_min_kpa" (kPa) from ShellBody::element_fields.
std::string vtu_shell_frame(const ShellBody& body, const NodeArrays& nodes);

/// One .vtu frame of line segments (e.g. the scope), binary like vtu_shell_frame: points x
/// (mm), point data "displacement_mm" (x - x0, mm), VTK_LINE cells. x0_m, x_m: (n × 3) m flat;
/// segments: (n_seg × 2).
std::string vtu_line_frame(const std::vector<double>& x0_m, const std::vector<double>& x_m,
                           const std::vector<int>& segments);

/// A .pvd collection: one (time s, .vtu file name relative to the .pvd) entry per frame.
std::string pvd_collection(const std::vector<std::pair<double, std::string>>& frames);

/// Frames of a shell surface known only by its reference nodes and triangles (e.g. the colon
/// mesh a run reports): builds a membrane-only ShellBody of `params` once (bending does not enter
/// the fields) and serializes frames at given positions with vtu_shell_frame.
class ShellVtkSeries {
 public:
  /// x0_m: (n × 3) m flat reference positions; triangles: (n_tri × 3) node ids.
  /// Errors: "invalid_model" (degenerate triangle, bad ids or parameters).
  static Result<ShellVtkSeries> create(const std::vector<double>& x0_m,
                                       const std::vector<int>& triangles, ShellParams params);
  /// .vtu of the surface at x_m ((n × 3) m flat, same node order as x0_m).
  [[nodiscard]] std::string frame(const std::vector<double>& x_m) const;

 private:
  NodeArrays nodes_;
  std::shared_ptr<ShellBody> body_;
};

}  // namespace colonsim
