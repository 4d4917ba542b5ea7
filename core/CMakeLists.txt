file(GLOB PROPRIO_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(proprio_core SHARED ${PROPRIO_CORE_SOURCES})
add_library(proprio::core ALIAS proprio_core)
set_target_properties(proprio_core PROPERTIES EXPORT_NAME core OUTPUT_NAME proprio_core)
target_include_directories(proprio_core
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src ${Simbody_INCLUDE_DIR} ${urdfdom_INCLUDE_DIRS})
target_compile_options(proprio_core PRIVATE ${PROPRIO_WARNINGS})
set_source_files_properties(src/urdf_loader.cpp PROPERTIES COMPILE_OPTIONS
                            "${PROPRIO_SANITIZE_REGEX_FLAGS}")
# CPodes' vector loops give Simbody's bits only as separate multiplies and adds.
set_source_files_properties(src/cpodes_vector_ops.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off
                            SKIP_UNITY_BUILD_INCLUSION ON)
# What the URDF and sensor-log fuzzers read through (tests/fuzz).
proprio_fuzz_instrument(src/urdf_loader.cpp src/mesh_loader.cpp src/convex_hull.cpp
                        src/robot_model.cpp src/sensor_log.cpp)
# tinyxml (a dependency of liburdfdom-dev) gives the URDF loader line numbers for its errors.
target_link_libraries(proprio_core
  PUBLIC Eigen3::Eigen
  PRIVATE ${Simbody_LIBRARIES} fcl assimp::assimp ${urdfdom_LIBRARIES} Qhull::qhullcpp
          Qhull::qhull_r tinyxml nlohmann_json::nlohmann_json Threads::Threads ${CMAKE_DL_LIBS})
install(TARGETS proprio_core EXPORT proprioTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
