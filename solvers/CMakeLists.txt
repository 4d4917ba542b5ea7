# Solvers of the distribution problem behind proprio::mc::Solver, by name: Ipopt and Ceres.
# Their headers stay in src/; the public interface is proprio::multicontact's.
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
find_package(Ceres REQUIRED)
file(GLOB PROPRIO_SOLVERS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(proprio_solvers SHARED ${PROPRIO_SOLVERS_SOURCES})
add_library(proprio::solvers ALIAS proprio_solvers)
set_target_properties(proprio_solvers PROPERTIES EXPORT_NAME solvers)
target_include_directories(proprio_solvers
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_options(proprio_solvers PRIVATE ${PROPRIO_WARNINGS})
target_link_libraries(proprio_solvers PUBLIC proprio::multicontact
  PRIVATE PkgConfig::IPOPT Ceres::ceres)
install(TARGETS proprio_solvers EXPORT proprioTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
