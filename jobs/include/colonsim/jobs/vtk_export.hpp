#pragma once
// ParaView series of a run (the colon's triangles with displacement, stretch and stress, the
// scope's segments) as named files, written by `colonsim run` into DIR/vtk/ and served by the
// daemon as one ZIP (GET /jobs/{id}/vtk). No Eigen in this header: server units that include
// httplib may include it.
#include <string>
#include <utility>
#include <vector>

#include "colonsim/job_spec.hpp"
#include "colonsim/result.hpp"
#include "colonsim/run.hpp"

namespace colonsim::jobs {

class Store;

/// (file name, bytes) in the order they are written.
using NamedFiles = std::vector<std::pair<std::string, std::string>>;

/// The series, in one folder: colon_NNNN.vtu, scope_NNNN.vtu per frame (binary, mm and kPa:
/// colonsim/vtk.hpp) and colon.pvd, scope.pvd listing them. The
/// stresses are those of the spec's MR3 wall law without calibration effects. Errors:
/// "invalid_model" (a mesh the shell cannot build), "no_frames".
Result<NamedFiles> vtk_series(const JobSpec& spec, const MeshInfo& mesh,
                              const std::vector<Frame>& frames);

/// A ZIP archive of `files`, stored without compression (PKWARE APPNOTE 6.3.x §4.3: local
/// headers, central directory, end record; CRC-32 of each file). Names must be under 64 KiB.
std::string zip_store(const NamedFiles& files);

/// The series of a stored simulation job as a ZIP (vtk_series under job-<id>-vtk/) from its
/// stored mesh and frames (mm in the store, converted back to m for the serializer). Errors:
/// "invalid_spec" (stored spec no longer parses), "no_mesh", "no_frames", "invalid_model".
Result<std::string> job_vtk_zip(Store& store, std::int64_t id);

}  // namespace colonsim::jobs
