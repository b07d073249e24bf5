# libFuzzer target for the job-spec parser and the request-validation layer (clang only).
# Standalone:  cmake -S fuzz -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++
# From the top: -DCOLONSIM_FUZZ=ON with CMAKE_CXX_COMPILER=clang++.
cmake_minimum_required(VERSION 3.25)
if(NOT CMAKE_PROJECT_NAME OR CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  project(colonsim_fuzz LANGUAGES CXX)
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  find_package(nlohmann_json 3.10 REQUIRED)
  find_package(SQLite3 REQUIRED)
  find_package(Eigen3 3.3 REQUIRED NO_MODULE)
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "fuzz/ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++")
endif()
get_filename_component(COLONSIM_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)
file(GLOB COLONSIM_FUZZ_MATERIALS ${COLONSIM_ROOT}/solver/src/core/material*.cpp)  # a material's checks
add_executable(fuzz_spec fuzz_spec.cpp ${COLONSIM_FUZZ_MATERIALS}
  ${COLONSIM_ROOT}/jobs/src/spec.cpp ${COLONSIM_ROOT}/jobs/src/study.cpp
  ${COLONSIM_ROOT}/jobs/src/robustness.cpp
  ${COLONSIM_ROOT}/jobs/src/store.cpp ${COLONSIM_ROOT}/jobs/src/sqlite_db.cpp
  ${COLONSIM_ROOT}/solver/src/geometry/centerline.cpp  # the spec's geometry check
  ${COLONSIM_ROOT}/solver/src/calibration/model.cpp  # base models of a material
  ${COLONSIM_ROOT}/solver/src/calibration/shell_effect.cpp
  ${COLONSIM_ROOT}/solver/src/geometry/tube_mesh.cpp)
target_include_directories(fuzz_spec PRIVATE ${COLONSIM_ROOT}/jobs/include ${COLONSIM_ROOT}/jobs/src
  ${COLONSIM_ROOT}/solver/src
  ${COLONSIM_ROOT}/solver/include)
target_compile_options(fuzz_spec PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)
target_link_options(fuzz_spec PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(fuzz_spec PRIVATE nlohmann_json::nlohmann_json SQLite::SQLite3 Eigen3::Eigen)
