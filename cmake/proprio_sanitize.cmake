# Sanitized builds, each in its own build folder:
#   cmake -S . -B build-asan -DPROPRIO_SANITIZE=address,undefined   (gcc or clang; every target)
#   cmake -S . -B build-asan -DCMAKE_CXX_COMPILER=clang++ -DPROPRIO_FUZZ=ON   (the same, with the
#     fuzz harnesses of tests/fuzz: tests/ci/sanitized.sh)
# Both keep the project's rule on NDEBUG (never defined: Debian's Simbody is built without it).
set(PROPRIO_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address,undefined")
set(PROPRIO_SANITIZE_OPT_FLAGS "-O1;-g1" CACHE STRING
    "Optimization and debug flags of sanitized builds (after the build type's)")
option(PROPRIO_FUZZ "Build the libFuzzer harnesses of tests/fuzz (needs clang)" OFF)
set(PROPRIO_FUZZ_COVERAGE "readers" CACHE STRING
    "With PROPRIO_FUZZ: libFuzzer's coverage instrumentation on the readers the harnesses drive (readers) or on every target (all)")
set_property(CACHE PROPRIO_FUZZ_COVERAGE PROPERTY STRINGS all readers)

if(PROPRIO_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "PROPRIO_FUZZ=ON needs clang (-DCMAKE_CXX_COMPILER=clang++), not "
                        "${CMAKE_CXX_COMPILER_ID}")
  endif()
  # The harness executables add -fsanitize=fuzzer; the sources the fuzzers read through (or every
  # target: PROPRIO_FUZZ_COVERAGE) get libFuzzer's coverage instrumentation.
  if(PROPRIO_SANITIZE STREQUAL "")
    set(PROPRIO_SANITIZE "address,undefined")
  endif()
  if(PROPRIO_FUZZ_COVERAGE STREQUAL "all")
    add_compile_options(-fsanitize=fuzzer-no-link)
  elseif(NOT PROPRIO_FUZZ_COVERAGE STREQUAL "readers")
    message(FATAL_ERROR "PROPRIO_FUZZ_COVERAGE must be 'all' or 'readers', not '${PROPRIO_FUZZ_COVERAGE}'")
  endif()
endif()

# proprio_fuzz_instrument(<source>...), in the CMakeLists.txt of the target that compiles them:
# with PROPRIO_FUZZ and PROPRIO_FUZZ_COVERAGE=readers (the default), these sources get
# -fsanitize=fuzzer-no-link (coverage feedback for the fuzzers: edge counters, comparison tracing,
# indirect calls): the readers the harnesses drive and what they call to validate
# (tests/fuzz/README.md). The rest is still built with ASan+UBSan and runs under the fuzzers all
# the same, without guiding them. PROPRIO_FUZZ_COVERAGE=all instruments every target, for a long
# fuzzing campaign: the comparison tracing is a call per compare, and it made the sanitized suite
# 1.47x slower (issue 25: the sum of the suites' times, both at -O2).
function(proprio_fuzz_instrument)
  if(PROPRIO_FUZZ AND PROPRIO_FUZZ_COVERAGE STREQUAL "readers")
    set_property(SOURCE ${ARGN} APPEND PROPERTY COMPILE_OPTIONS -fsanitize=fuzzer-no-link)
  endif()
endfunction()

if(NOT PROPRIO_SANITIZE STREQUAL "")
  # Stop at the first undefined-behaviour report instead of printing and going on, so a ctest
  # fails on it; keep frames for readable stacks.
  # PROPRIO_SANITIZE_OPT_FLAGS (-O1 -g1 by default; tests/ci/sanitized.sh passes -O2 -g1 to clang)
  # come after CMAKE_CXX_FLAGS_<CONFIG>'s and so win: the usual sanitizer trade between compile
  # time, run time and readable stacks.
  add_compile_options(-fsanitize=${PROPRIO_SANITIZE} -fno-sanitize-recover=all
                      -fno-omit-frame-pointer ${PROPRIO_SANITIZE_OPT_FLAGS})
  add_link_options(-fsanitize=${PROPRIO_SANITIZE})
  message(STATUS "proprio: sanitizers ${PROPRIO_SANITIZE}")
endif()

# gcc 12 with -fsanitize=address warns -Wmaybe-uninitialized inside libstdc++'s std::regex (the
# NFA's std::function moves, bits/regex_automaton.h); GCC's manual says the address sanitizer can
# give such false warnings. Only the files that use <regex> turn it off, and only in sanitized gcc
# builds (set_source_files_properties(... COMPILE_OPTIONS "${PROPRIO_SANITIZE_REGEX_FLAGS}")).
set(PROPRIO_SANITIZE_REGEX_FLAGS "")
if(NOT PROPRIO_SANITIZE STREQUAL "" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(PROPRIO_SANITIZE_REGEX_FLAGS -Wno-maybe-uninitialized)
endif()
