# The deterministic generator of the project's own humanoid (URDF + link covers). Its output is
# committed under models/proprio_humanoid; `cmake --build . --target regenerate_models` rewrites it.
file(GLOB PROPRIO_GENERATOR_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/generator/*.cpp)
add_executable(proprio_model_generator ${PROPRIO_GENERATOR_SOURCES})
target_compile_options(proprio_model_generator PRIVATE ${PROPRIO_WARNINGS})
target_link_libraries(proprio_model_generator PRIVATE Eigen3::Eigen)
add_custom_target(regenerate_models
  COMMAND proprio_model_generator ${CMAKE_CURRENT_SOURCE_DIR}/proprio_humanoid
  COMMENT "Regenerating models/proprio_humanoid")
