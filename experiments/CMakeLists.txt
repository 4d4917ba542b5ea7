# The experiment runner (run, replay, metrics, plots) as a library, and the `proprio` command.
file(GLOB PROPRIO_EXPERIMENTS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(proprio_experiments SHARED ${PROPRIO_EXPERIMENTS_SOURCES})
add_library(proprio::experiments ALIAS proprio_experiments)
# view.html's template (HTML, CSS and the page's JavaScript), embedded as a string literal.
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/view_page.inc
  COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_CURRENT_SOURCE_DIR}/src/view_page.html
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/generated/view_page.inc
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/view_page.html ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
  COMMENT "Embedding view_page.html")
target_sources(proprio_experiments PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated/view_page.inc)
target_include_directories(proprio_experiments PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
set_target_properties(proprio_experiments PROPERTIES EXPORT_NAME experiments)
target_include_directories(proprio_experiments
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
         $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_options(proprio_experiments PRIVATE ${PROPRIO_WARNINGS})
# What the scenario fuzzer reads through (tests/fuzz).
proprio_fuzz_instrument(src/scenario.cpp)
target_compile_definitions(proprio_experiments PRIVATE PROPRIO_MODELS_DIR="${PROPRIO_MODELS_DIR}")
target_link_libraries(proprio_experiments PUBLIC proprio::core proprio::multicontact proprio::solvers
  PRIVATE yaml-cpp nlohmann_json::nlohmann_json)

add_executable(proprio cli/main.cpp)
target_compile_options(proprio PRIVATE ${PROPRIO_WARNINGS})
target_link_libraries(proprio PRIVATE proprio_experiments CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(proprio PRIVATE PROPRIO_MODELS_DIR="${PROPRIO_MODELS_DIR}")

# The standing-push table (issue 8): both robots, both postures, stabilizer on and off.
add_executable(proprio_push_table tools/push_table.cpp)
target_compile_options(proprio_push_table PRIVATE ${PROPRIO_WARNINGS})
target_link_libraries(proprio_push_table PRIVATE proprio_experiments)
target_compile_definitions(proprio_push_table PRIVATE PROPRIO_SHARED_DIR="${PROPRIO_SHARED_DIR}")

file(GLOB PROPRIO_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench/*.cpp)
if(PROPRIO_BUILD_BENCHMARKS AND PROPRIO_BENCH_SOURCES)
  find_package(benchmark REQUIRED)
  add_executable(proprio_benchmarks ${PROPRIO_BENCH_SOURCES})
  target_compile_options(proprio_benchmarks PRIVATE ${PROPRIO_WARNINGS})
  target_link_libraries(proprio_benchmarks PRIVATE proprio_experiments proprio_solvers
                                           benchmark::benchmark)
  target_compile_definitions(proprio_benchmarks PRIVATE PROPRIO_MODELS_DIR="${PROPRIO_MODELS_DIR}")
endif()

install(TARGETS proprio_experiments EXPORT proprioTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS proprio RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
