# Performance benchmarks, run by `colonsim bench`, kept out of ctest.
file(GLOB_RECURSE COLONSIM_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(colonsim_bench STATIC ${COLONSIM_BENCH_SOURCES})
add_library(colonsim::bench ALIAS colonsim_bench)
target_include_directories(colonsim_bench PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_SOURCE_DIR}/solver/src)
# colonsim::jobs: the convergence module builds the study's job specs and scales their step with
# the study's own functions (jobs/study.hpp).
target_link_libraries(colonsim_bench PUBLIC colonsim::solver nlohmann_json::nlohmann_json
  PRIVATE colonsim::jobs OpenMP::OpenMP_CXX)
