# One ctest test per GoogleTest test suite (issue 25). gtest_discover_tests makes one process per
# test, so a suite's SetUpTestSuite (a whole simulation in PaperSim, MultiRun, ...) and the robots'
# loading ran again for every test of the suite. One process per suite runs each once, and keeps
# the suites apart in parallel ctest runs.
#
#   proprio_add_gtest_suites(<target> [TIMEOUT s])   (in a CMakeLists.txt)
#
# After each build of <target>, this file runs in script mode (-P) with EXE, OUT and TIMEOUT: it
# lists the executable's tests and writes OUT with one add_test per suite
# (`<exe> --gtest_filter=<Suite>.*`), named after the suite. A ctest run before the target was
# built gets one failing test that says so.

if(CMAKE_SCRIPT_MODE_FILE)
  execute_process(COMMAND "${EXE}" --gtest_list_tests OUTPUT_VARIABLE listing
                  RESULT_VARIABLE rc ERROR_VARIABLE err TIMEOUT 120)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "proprio_gtest_suites: '${EXE} --gtest_list_tests' failed (${rc}): ${err}")
  endif()
  string(REPLACE "\n" ";" lines "${listing}")
  set(script "")
  set(count 0)
  foreach(line IN LISTS lines)
    # Suite lines start in the first column and end with a dot (a typed or parameterized suite may
    # be followed by a comment); test lines are indented; gtest_main's banner has no dot at its end.
    if(line MATCHES "^([A-Za-z0-9_/]+)\\.( .*)?$")
      set(suite "${CMAKE_MATCH_1}")
      string(APPEND script
             "add_test([==[${suite}]==] [==[${EXE}]==] [==[--gtest_filter=${suite}.*]==])\n"
             "set_tests_properties([==[${suite}]==] PROPERTIES TIMEOUT ${TIMEOUT})\n")
      math(EXPR count "${count} + 1")
    endif()
  endforeach()
  if(count EQUAL 0)
    message(FATAL_ERROR "proprio_gtest_suites: '${EXE}' lists no test suite")
  endif()
  file(WRITE "${OUT}" "${script}")
  return()
endif()

function(proprio_add_gtest_suites target)
  cmake_parse_arguments(arg "" "TIMEOUT" "" ${ARGN})
  if(NOT arg_TIMEOUT)
    set(arg_TIMEOUT 900)
  endif()
  set(base "${CMAKE_CURRENT_BINARY_DIR}/${target}_suites")
  add_custom_command(TARGET ${target} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:${target}> -DOUT=${base}.cmake
            -DTIMEOUT=${arg_TIMEOUT} -P ${PROJECT_SOURCE_DIR}/cmake/proprio_gtest_suites.cmake
    BYPRODUCTS ${base}.cmake
    VERBATIM)
  file(WRITE "${base}_include.cmake"
       "if(EXISTS [==[${base}.cmake]==])\n"
       "  include([==[${base}.cmake]==])\n"
       "else()\n"
       "  add_test([==[${target}_NOT_BUILT]==] [==[${target}_NOT_BUILT]==])\n"
       "endif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${base}_include.cmake")
endfunction()
