# The numerical core: no I/O, HTTP, SQL or threads of its own (OpenMP in the integrator only).
# Each folder under src/ is one module; its .cpp files are picked up by glob.
file(GLOB_RECURSE COLONSIM_SOLVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(colonsim_solver STATIC ${COLONSIM_SOLVER_SOURCES})
add_library(colonsim::solver ALIAS colonsim_solver)
target_include_directories(colonsim_solver
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(colonsim_solver PUBLIC Eigen3::Eigen PRIVATE OpenMP::OpenMP_CXX Ceres::ceres)
