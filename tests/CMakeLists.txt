# Tests mirror the source tree. Convention (no edits needed to add a test):
#   tests/unit/<module>/test_*.cpp          -> label "unit"
#   tests/verification/<module>/test_*.cpp  -> label "verification"
#   tests/integration/test_*.cpp            -> label "integration" (real daemon on 127.0.0.1)
#   tests/integration/*.test.sh             -> label "integration"
#   tests/browser/*.test.mjs                -> label "browser" (playwright-core + /usr/bin/chromium)
# Each .cpp is its own GoogleTest executable, linked against every project library.
find_package(GTest REQUIRED)
include(GoogleTest)

function(colonsim_add_gtest src label)
  get_filename_component(name ${src} NAME_WE)
  get_filename_component(dir ${src} DIRECTORY)
  get_filename_component(module ${dir} NAME)
  set(target ${label}_${module}_${name})
  add_executable(${target} ${src})
  target_link_libraries(${target} PRIVATE colonsim::server colonsim::jobs colonsim::solver
    colonsim::bench GTest::gtest GTest::gtest_main OpenMP::OpenMP_CXX)
  target_include_directories(${target} PRIVATE ${CMAKE_SOURCE_DIR}/solver/src ${CMAKE_SOURCE_DIR}/jobs/src
    ${CMAKE_SOURCE_DIR}/tests)
  target_compile_definitions(${target} PRIVATE
    COLONSIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    COLONSIM_BINARY="$<TARGET_FILE:colonsim>"
    COLONSIM_SHARED_DIR="${CMAKE_SOURCE_DIR}/../shared")
  add_dependencies(${target} colonsim)
  gtest_discover_tests(${target} PROPERTIES LABELS ${label} DISCOVERY_TIMEOUT 60)
endfunction()

foreach(label unit verification integration)
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${label}/test_*.cpp)
  foreach(src ${srcs})
    colonsim_add_gtest(${src} ${label})
  endforeach()
endforeach()

file(GLOB integration_scripts CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/integration/*.test.sh)
foreach(script ${integration_scripts})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME integration_${name} COMMAND bash ${script} $<TARGET_FILE:colonsim>)
  set_tests_properties(integration_${name} PROPERTIES LABELS integration TIMEOUT 900)
endforeach()

find_program(NODE_EXECUTABLE node)
file(GLOB browser_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/browser/*.test.mjs)
foreach(t ${browser_tests})
  get_filename_component(name ${t} NAME_WE)
  add_test(NAME browser_${name} COMMAND ${NODE_EXECUTABLE} ${t} $<TARGET_FILE:colonsim>)
  set_tests_properties(browser_${name} PROPERTIES LABELS browser TIMEOUT 600
    ENVIRONMENT "NODE_PATH=${CMAKE_SOURCE_DIR}/node_modules;COLONSIM_ARTIFACTS=${CMAKE_BINARY_DIR}/test-artifacts")
endforeach()
