include(proprio_gtest_suites)
# One test executable per test file: tests/<part>/test_<name>.cpp -> proprio_test_<part>_<name>;
# one ctest test per GoogleTest suite (cmake/proprio_gtest_suites.cmake).
file(GLOB PROPRIO_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/test_*.cpp)
# support/test_support.cpp is the helpers' source, not a test file.
list(FILTER PROPRIO_TEST_SOURCES EXCLUDE REGEX "/support/[^/]*$")
file(GLOB PROPRIO_TEST_SUPPORT CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/support/*.cpp)
add_library(proprio_test_support STATIC ${PROPRIO_TEST_SUPPORT})
target_include_directories(proprio_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(proprio_test_support PUBLIC proprio::core GTest::gtest)
target_compile_options(proprio_test_support PRIVATE ${PROPRIO_WARNINGS})
target_compile_definitions(proprio_test_support PUBLIC
  PROPRIO_MODELS_DIR="${PROPRIO_MODELS_DIR}"
  PROPRIO_SHARED_DIR="${PROPRIO_SHARED_DIR}"
  PROPRIO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  PROPRIO_CLI="$<TARGET_FILE:proprio>")
foreach(src ${PROPRIO_TEST_SOURCES})
  get_filename_component(part ${src} DIRECTORY)
  get_filename_component(part ${part} NAME)
  get_filename_component(name ${src} NAME_WE)
  string(REGEX REPLACE "^test_" "" name ${name})
  set(exe proprio_test_${part}_${name})
  add_executable(${exe} ${src})
  target_compile_options(${exe} PRIVATE ${PROPRIO_WARNINGS})
  target_link_libraries(${exe} PRIVATE proprio_test_support proprio_experiments proprio_solvers
                                       GTest::gtest_main)
  add_dependencies(${exe} proprio)
  proprio_add_gtest_suites(${exe} TIMEOUT 900)
endforeach()
target_compile_definitions(proprio_test_models_generator PRIVATE PROPRIO_MODEL_GENERATOR="$<TARGET_FILE:proprio_model_generator>")
add_dependencies(proprio_test_models_generator proprio_model_generator)
set_source_files_properties(models/test_generator.cpp PROPERTIES COMPILE_OPTIONS
                            "${PROPRIO_SANITIZE_REGEX_FLAGS}")

# The fuzz harnesses' regression inputs replayed in every build; the libFuzzer executables
# themselves with -DPROPRIO_FUZZ=ON.
add_subdirectory(fuzz)

# find_package(proprio) after `cmake --install` gives proprio::core and friends.
add_test(NAME install.find_package_and_link
  COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_check
          -DURDF=${PROPRIO_MODELS_DIR}/proprio_humanoid/urdf/proprio_humanoid.urdf
          -DSANITIZE=${PROPRIO_SANITIZE} -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/install/check_install.cmake)
set_tests_properties(install.find_package_and_link PROPERTIES TIMEOUT 600)

# .clang-format is applied to all code.
find_program(CLANG_FORMAT clang-format)
if(CLANG_FORMAT)
  add_test(NAME format.clang_format COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_format.sh
                                            ${PROJECT_SOURCE_DIR})
endif()

# view.html's browser test saves its screenshots here.
target_compile_definitions(proprio_test_experiments_view PRIVATE
  PROPRIO_VIEW_TEST_OUTPUT_DIR="${CMAKE_CURRENT_BINARY_DIR}/view")
# Soak (issue 11): one hour of simulated pushes, about 6 min of one core (342 s user on
# 2026-12-18). Labelled `soak`: the default suite skips it with `ctest -LE soak`, CI runs it with
# `ctest -L soak`.
add_executable(proprio_soak_observer ${CMAKE_CURRENT_SOURCE_DIR}/soak/soak_observer.cpp)
target_compile_options(proprio_soak_observer PRIVATE ${PROPRIO_WARNINGS})
target_link_libraries(proprio_soak_observer PRIVATE proprio_test_support proprio_experiments
                                            GTest::gtest_main)
add_test(NAME soak.observer_one_hour COMMAND proprio_soak_observer)
# COST: ctest starts it first, so on a fresh clone (no timings of an earlier run) it does not run
# alone at the end while the other core idles.
set_tests_properties(soak.observer_one_hour PROPERTIES LABELS soak TIMEOUT 1800 COST 10000)
# A sanitized build (tests/ci/sanitized.sh) runs a shorter soak, labelled `soak_short`, through
# the environment variable the soak reads; empty (every other build) keeps the full hour.
set(PROPRIO_SOAK_SECONDS "" CACHE STRING "Simulated seconds of the soak (empty: 3600)")
if(NOT PROPRIO_SOAK_SECONDS STREQUAL "")
  set_tests_properties(soak.observer_one_hour PROPERTIES LABELS "soak;soak_short"
                       ENVIRONMENT PROPRIO_SOAK_SECONDS=${PROPRIO_SOAK_SECONDS})
endif()
