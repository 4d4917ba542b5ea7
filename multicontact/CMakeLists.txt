# The multi-contact estimator: branch analysis, the distribution problem with its exact
# derivatives, the solver interface, contact tracking. It knows no solver library.
file(GLOB PROPRIO_MULTICONTACT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(proprio_multicontact SHARED ${PROPRIO_MULTICONTACT_SOURCES})
add_library(proprio::multicontact ALIAS proprio_multicontact)
set_target_properties(proprio_multicontact PROPERTIES EXPORT_NAME multicontact)
target_include_directories(proprio_multicontact
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_options(proprio_multicontact PRIVATE ${PROPRIO_WARNINGS})
target_link_libraries(proprio_multicontact PUBLIC proprio::core)
install(TARGETS proprio_multicontact EXPORT proprioTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
