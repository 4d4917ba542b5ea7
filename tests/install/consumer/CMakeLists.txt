# A downstream project: finds the installed proprio package, links proprio::core and, for the
# multi-contact part, proprio::multicontact and proprio::solvers (it registers a solver of its own).
cmake_minimum_required(VERSION 3.16)
project(proprio_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(proprio REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE proprio::core proprio::experiments proprio::multicontact
                                       proprio::solvers)
