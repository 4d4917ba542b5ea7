cmake_minimum_required(VERSION 3.16)
project(proprio VERSION 0.1.0 LANGUAGES CXX)

# Simbody 3.7's headers do not compile as C++20.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()
# Debian's Simbody is built without NDEBUG and its State layout depends on it: translation units
# that include Simbody headers must never see -DNDEBUG. Optimize, but keep assertions' macro off
# the command line for every build type.
foreach(cfg RELEASE RELWITHDEBINFO MINSIZEREL)
  string(REPLACE "-DNDEBUG" "" CMAKE_CXX_FLAGS_${cfg} "${CMAKE_CXX_FLAGS_${cfg}}")
endforeach()
# Line tables only (-g1): backtraces and profiles keep their files and lines, and the build is
# about a third faster than with full debug info (-g: 82 s against 53 s for plant.cpp alone, issue
# 25). -DPROPRIO_DEBUG_INFO=-g brings variables back for a debugger.
set(PROPRIO_DEBUG_INFO "-g1" CACHE STRING "Debug-info flag of the RelWithDebInfo build")
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O2 ${PROPRIO_DEBUG_INFO}")

option(PROPRIO_BUILD_TESTS "Build the tests" ON)
option(PROPRIO_BUILD_BENCHMARKS "Build the benchmarks" ON)
# The libraries' sources compiled in a few combined translation units each (CMake's unity build):
# Simbody's, Eigen's and the JSON/YAML headers are parsed and their templates instantiated once per
# batch instead of once per file. The tests stay one file per executable.
option(PROPRIO_UNITY_BUILD "Unity-build the libraries (faster from scratch)" ON)

include(GNUInstallDirs)
set(CMAKE_INSTALL_RPATH "\$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Simbody REQUIRED)
find_package(fcl REQUIRED)
find_package(assimp REQUIRED)
find_package(urdfdom REQUIRED)
find_package(Qhull REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

set(PROPRIO_WARNINGS -Wall -Wextra)
# PROPRIO_SANITIZE=address,undefined and PROPRIO_FUZZ=ON (tests/fuzz): see the file.
include(cmake/proprio_sanitize.cmake)

# Where the project's own robot model lives, for tests and default scenarios.
set(PROPRIO_MODELS_DIR ${CMAKE_CURRENT_SOURCE_DIR}/models)
# Shared test data from outside the repository (never copied in).
set(PROPRIO_SHARED_DIR ${CMAKE_CURRENT_SOURCE_DIR}/../shared CACHE PATH "Shared test data folder")

if(PROPRIO_BUILD_TESTS)
  enable_testing()
endif()

add_subdirectory(core)
add_subdirectory(multicontact)
add_subdirectory(solvers)
add_subdirectory(models)
add_subdirectory(experiments)
add_subdirectory(notebooks_cpp)
if(PROPRIO_UNITY_BUILD)
  set_target_properties(proprio_core proprio_solvers proprio_experiments
                        PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
  # Its two Eigen-heavy files (the estimator, the problem's derivatives) share little: two batches
  # keep both cores busy while everything else waits for it.
  set_target_properties(proprio_multicontact PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 2)
  # gcc takes a unity batch's included .cpp files for headers and warns that a class of one uses
  # a type from its anonymous namespace (-Wsubobject-linkage); each file is still included once.
  foreach(lib proprio_core proprio_multicontact proprio_solvers proprio_experiments)
    target_compile_options(${lib} PRIVATE $<$<CXX_COMPILER_ID:GNU>:-Wno-subobject-linkage>)
  endforeach()
endif()

if(PROPRIO_BUILD_TESTS)
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()

include(CMakePackageConfigHelpers)
configure_package_config_file(cmake/proprioConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/proprioConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/proprio)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/proprioConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(EXPORT proprioTargets NAMESPACE proprio:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/proprio)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/proprioConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/proprioConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/proprio)
