# HTTP and JSON mapping, and the colonsim command line. Uses jobs/ and solver/.
# Translation units that include httplib.h must not include Eigen or Ceres (resolv.h defines _res).
file(GLOB_RECURSE COLONSIM_SERVER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
list(REMOVE_ITEM COLONSIM_SERVER_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/src/main.cpp)
# The version header is written at build time (cmake/version.cmake), not at configure time, so
# the commit that --version, /version and bench report follows incremental rebuilds.
set(COLONSIM_VERSION_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/colonsim/version.hpp)
add_custom_target(colonsim_version
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
    -DIN=${CMAKE_CURRENT_SOURCE_DIR}/src/version.hpp.in -DOUT=${COLONSIM_VERSION_HEADER}
    -DPROJECT_VERSION=${PROJECT_VERSION} -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${COLONSIM_VERSION_HEADER}
  COMMENT "Version header"
  VERBATIM)
# Debian builds cpp-httplib as a shared library with OpenSSL, zlib and brotli enabled; the
# header's class layouts depend on those macros, so consumers must define them too.
find_library(COLONSIM_HTTPLIB_LIBRARY cpp-httplib REQUIRED)
target_compile_definitions(colonsim_httplib INTERFACE CPPHTTPLIB_OPENSSL_SUPPORT
  CPPHTTPLIB_ZLIB_SUPPORT CPPHTTPLIB_BROTLI_SUPPORT)
target_link_libraries(colonsim_httplib INTERFACE ${COLONSIM_HTTPLIB_LIBRARY})
# The static files' brotli encodings are made by the server at its own quality (api_static.cpp);
# libbrotli-dev comes with libcpp-httplib-dev.
find_library(COLONSIM_BROTLIENC_LIBRARY brotlienc REQUIRED)
# The OpenAPI document, embedded at configure time (re-run when the file changes).
set(COLONSIM_OPENAPI_FILE ${CMAKE_SOURCE_DIR}/api_schema/openapi.json)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${COLONSIM_OPENAPI_FILE})
file(READ ${COLONSIM_OPENAPI_FILE} COLONSIM_OPENAPI_JSON)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/src/openapi.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/colonsim/openapi.hpp @ONLY)
add_library(colonsim_server STATIC ${COLONSIM_SERVER_SOURCES})
add_library(colonsim::server ALIAS colonsim_server)
add_dependencies(colonsim_server colonsim_version)
target_include_directories(colonsim_server
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_definitions(colonsim_server PUBLIC
  COLONSIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_link_libraries(colonsim_server PRIVATE ${COLONSIM_BROTLIENC_LIBRARY})
target_link_libraries(colonsim_server PUBLIC colonsim::jobs colonsim::solver colonsim_httplib
  colonsim::bench CLI11::CLI11 spdlog::spdlog nlohmann_json::nlohmann_json)

add_executable(colonsim ${CMAKE_CURRENT_SOURCE_DIR}/src/main.cpp)
target_link_libraries(colonsim PRIVATE colonsim::server OpenMP::OpenMP_CXX)
