# Installs the build tree into a scratch prefix, builds the consumer project against it with
# find_package(proprio), runs it on the project's robot and checks its output.
set(prefix ${WORK_DIR}/prefix)
file(REMOVE_RECURSE ${WORK_DIR})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix}
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "cmake --install failed: ${rc}")
endif()
# A sanitized build's libraries need the consumer linked with the same runtime, and built by the
# same compiler: Eigen's inline allocation functions differ between gcc and clang under ASan (gcc
# defines __SANITIZE_ADDRESS__, which turns off Eigen's malloc-is-aligned path), and a consumer's
# copy of one, preempting the library's, freed a block the other had offset (issue 25).
set(flags -DCMAKE_CXX_COMPILER=${CXX_COMPILER})
if(SANITIZE)
  list(APPEND flags -DCMAKE_CXX_FLAGS=-fsanitize=${SANITIZE})
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/install/consumer -B ${WORK_DIR}/build
                        -DCMAKE_PREFIX_PATH=${prefix} ${flags}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "configuring the consumer failed:\n${out}\n${err}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK_DIR}/build
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "building the consumer failed:\n${out}\n${err}")
endif()
execute_process(COMMAND ${WORK_DIR}/build/consumer ${URDF}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "dof 37 nv 43")
  message(FATAL_ERROR "the consumer printed '${out}' '${err}' (exit ${rc}), expected 'dof 37 nv 43'")
endif()
set(consumer_out "${out}")
execute_process(COMMAND ${WORK_DIR}/build/solver_consumer ${URDF}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "solvers ceres consumer_gauss_newton ipopt"
   OR NOT out MATCHES "consumer_gauss_newton converged found" OR NOT out MATCHES "ceres converged found")
  message(FATAL_ERROR "the solver consumer printed '${out}' '${err}' (exit ${rc}), expected the "
                      "three solvers listed and both finding the contact")
endif()
message(STATUS "installed package works: ${consumer_out} ${out}")
