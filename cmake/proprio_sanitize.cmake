# Sanitized builds, each in its own build folder:
#   cmake -S . -B build-asan -DPROPRIO_SANITIZE=address,undefined   (gcc or clang; every target)
#   cmake -S . -B build-fuzz -DCMAKE_CXX_COMPILER=clang++ -DPROPRIO_FUZZ=ON   (tests/fuzz)
# Both keep the project's rule on NDEBUG (never defined: Debian's Simbody is built without it).
set(PROPRIO_SANITIZE "" CACHE STRING "Sanitizers for every target, e.g. address,undefined")
option(PROPRIO_FUZZ "Build the libFuzzer harnesses of tests/fuzz (needs clang)" OFF)

if(PROPRIO_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "PROPRIO_FUZZ=ON needs clang (-DCMAKE_CXX_COMPILER=clang++), not "
                        "${CMAKE_CXX_COMPILER_ID}")
  endif()
  # Every library gets coverage instrumentation; the harness executables add -fsanitize=fuzzer.
  if(PROPRIO_SANITIZE STREQUAL "")
    set(PROPRIO_SANITIZE "address,undefined")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

if(NOT PROPRIO_SANITIZE STREQUAL "")
  # Stop at the first undefined-behaviour report instead of printing and going on, so a ctest
  # fails on it; keep frames for readable stacks.
  add_compile_options(-fsanitize=${PROPRIO_SANITIZE} -fno-sanitize-recover=all
                      -fno-omit-frame-pointer)
  add_link_options(-fsanitize=${PROPRIO_SANITIZE})
  message(STATUS "proprio: sanitizers ${PROPRIO_SANITIZE}")
endif()
