# The numerical core: no I/O, HTTP, SQL or threads of its own (OpenMP in the integrator only).
# Each folder under src/ is one module; its .cpp files are picked up by glob.
file(GLOB_RECURSE COLONSIM_SOLVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(colonsim_solver STATIC ${COLONSIM_SOLVER_SOURCES})
add_library(colonsim::solver ALIAS colonsim_solver)
target_include_directories(colonsim_solver
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(colonsim_solver PUBLIC Eigen3::Eigen PRIVATE OpenMP::OpenMP_CXX Ceres::ceres)
# Vectorised shell kernels: function clones for x86-64-v4 (AVX-512), x86-64-v3 (AVX2) and the
# x86-64 baseline, picked at load time (target_clones), so one binary runs on any x86-64 CPU.
# No fused multiply-add (the lanes round as the scalar reference kernels do); sqrt without errno
# and comparisons without trap semantics (no value changes) so that the loops vectorise.
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/core/shell_simd.cpp PROPERTIES
  COMPILE_OPTIONS "-ffp-contract=off;-fno-math-errno;-fno-trapping-math")
