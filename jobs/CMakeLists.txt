# The SQLite store, the queue, the workers and the job-spec parser. Uses solver/.
file(GLOB_RECURSE COLONSIM_JOBS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(colonsim_jobs STATIC ${COLONSIM_JOBS_SOURCES})
add_library(colonsim::jobs ALIAS colonsim_jobs)
target_include_directories(colonsim_jobs
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(colonsim_jobs PUBLIC colonsim::solver nlohmann_json::nlohmann_json
  SQLite::SQLite3 spdlog::spdlog Threads::Threads)
