# Literate, runnable walkthroughs; each writes a report a person reads. Each is also a test.
file(GLOB PROPRIO_NOTEBOOKS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/[0-9]*.cpp)
foreach(src ${PROPRIO_NOTEBOOKS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE ${PROPRIO_WARNINGS})
  target_link_libraries(${name} PRIVATE proprio_experiments)
  if(PROPRIO_BUILD_TESTS)
    add_test(NAME notebooks.${name}
             COMMAND ${name} ${CMAKE_CURRENT_BINARY_DIR}/out/${name})
  endif()
endforeach()
