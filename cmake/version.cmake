# Writes the version header at build time, so the commit a binary reports is the one it was
# built from. Run as: cmake -DSOURCE_DIR= -DIN= -DOUT= -DPROJECT_VERSION= -P version.cmake
# The commit: `git rev-parse` in SOURCE_DIR (with "-dirty" when tracked files differ from it),
# else the environment's COLONSIM_GIT_COMMIT (container builds have no .git), else "unknown".
# configure_file leaves OUT untouched when its text is unchanged: no needless rebuilds.
execute_process(COMMAND git rev-parse --short=12 HEAD
  WORKING_DIRECTORY ${SOURCE_DIR}
  OUTPUT_VARIABLE COLONSIM_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE
  ERROR_QUIET RESULT_VARIABLE git_rc)
if(git_rc EQUAL 0 AND NOT COLONSIM_GIT_COMMIT STREQUAL "")
  execute_process(COMMAND git diff-index --quiet HEAD --
    WORKING_DIRECTORY ${SOURCE_DIR} RESULT_VARIABLE dirty_rc ERROR_QUIET)
  if(dirty_rc EQUAL 1)
    string(APPEND COLONSIM_GIT_COMMIT "-dirty")
  endif()
elseif(DEFINED ENV{COLONSIM_GIT_COMMIT} AND NOT "$ENV{COLONSIM_GIT_COMMIT}" STREQUAL "")
  set(COLONSIM_GIT_COMMIT "$ENV{COLONSIM_GIT_COMMIT}")
else()
  set(COLONSIM_GIT_COMMIT "unknown")
endif()
configure_file(${IN} ${OUT} @ONLY)
