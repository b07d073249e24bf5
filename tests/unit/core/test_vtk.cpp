// VTK serialization: counts, connectivity and fields of a stretched patch.
#include <gtest/gtest.h>

#include "colonsim/vtk.hpp"

namespace colonsim {
namespace {

int count(const std::string& s, const std::string& what) {
  int n = 0;
  for (auto p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

TEST(Vtk, ShellFrameHasEveryPointCellAndFieldAndPvdListsFrames) {
  Model model;
  model.add_body("other");
  model.add_nodes(0, {Vec3::Zero()}, {1.0});  // the shell does not start at node 0
  TriMesh mesh = make_plate_mesh(0.02, 0.01, 2, 1, PlatePattern::kStructured);
  auto sb = ShellBody::add_to(model, mesh, ShellParams{}).value();
  for (std::size_t i = 1; i < model.nodes.size(); ++i) model.nodes.x[i].x() *= 1.25;
  const std::string v = vtu_shell_frame(*sb, model.nodes);
  EXPECT_NE(v.find("NumberOfPoints=\"6\" NumberOfCells=\"4\""), std::string::npos);
  EXPECT_EQ(count(v, "Name=\""), 8);  // connectivity offsets types + 1 point + 4 cell arrays
  EXPECT_NE(v.find("\n0 1 4\n"), std::string::npos);  // local ids
  EXPECT_NE(v.find("\n1.25\n"), std::string::npos);   // max_stretch of a uniform stretch
  const std::string p = pvd_collection({{0.0, "f0.vtu"}, {0.5, "f1.vtu"}});
  EXPECT_EQ(count(p, "<DataSet "), 2);
  EXPECT_NE(p.find("timestep=\"0.5\""), std::string::npos);
}

}  // namespace
}  // namespace colonsim
