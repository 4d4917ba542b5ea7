# A downstream project: finds the installed proprio package and links proprio::core; a second
# executable registers its own solver through proprio::solvers.
cmake_minimum_required(VERSION 3.16)
project(proprio_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(proprio REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE proprio::core proprio::experiments)
add_executable(solver_consumer solver_consumer.cpp)
target_link_libraries(solver_consumer PRIVATE proprio::core proprio::solvers)
