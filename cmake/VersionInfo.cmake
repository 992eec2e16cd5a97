# Writes OUTPUT from app/version.cc.in with the version and the source tree's git commit. Run at
# every build (cmake -P); the file is rewritten only when its content changes, so an unchanged
# commit recompiles nothing.
#   -DSOURCE_DIR=... -DINPUT=.../version.cc.in -DOUTPUT=.../version.cc -DVICAL_VERSION=x.y.z
set(VICAL_COMMIT "unknown")
find_package(Git QUIET)
if(GIT_FOUND AND EXISTS "${SOURCE_DIR}/.git")
  execute_process(COMMAND "${GIT_EXECUTABLE}" rev-parse --short=10 HEAD WORKING_DIRECTORY "${SOURCE_DIR}"
                  OUTPUT_VARIABLE _commit OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _rc ERROR_QUIET)
  if(_rc EQUAL 0)
    set(VICAL_COMMIT "${_commit}")
    execute_process(COMMAND "${GIT_EXECUTABLE}" diff --quiet HEAD -- WORKING_DIRECTORY "${SOURCE_DIR}"
                    RESULT_VARIABLE _dirty ERROR_QUIET)
    if(NOT _dirty EQUAL 0)
      set(VICAL_COMMIT "${VICAL_COMMIT}-dirty")
    endif()
  endif()
endif()
configure_file("${INPUT}" "${OUTPUT}" @ONLY)
