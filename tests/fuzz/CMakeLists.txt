# Fuzz harnesses for the three readers of hand-written files: the URDF loader, the scenario parser
# and the sensor-log reader (tests/ci/fuzz.sh runs them; docs in tests/fuzz/README.md).
#
# Every build: proprio_fuzz_replay_<harness> replays regressions/<harness>/ (every crash the
# fuzzers found, kept) and the repository's own files of that kind through the harness; a ctest
# each. With -DPROPRIO_FUZZ=ON (clang): proprio_fuzz_<harness>, the libFuzzer executables.
set(PROPRIO_FUZZ_HARNESSES urdf scenario sensor_log)
set(PROPRIO_FUZZ_FIXTURES ${CMAKE_CURRENT_SOURCE_DIR}/fixtures)
set(PROPRIO_FUZZ_REPO_SEEDS_urdf ${PROPRIO_FUZZ_FIXTURES}/urdf
    ${PROPRIO_MODELS_DIR}/proprio_humanoid/urdf)
set(PROPRIO_FUZZ_REPO_SEEDS_scenario ${PROJECT_SOURCE_DIR}/experiments/paper_sim_elbows.yaml
    ${PROJECT_SOURCE_DIR}/experiments/paper_hrp4_arms.yaml)
set(PROPRIO_FUZZ_REPO_SEEDS_sensor_log "")

foreach(h ${PROPRIO_FUZZ_HARNESSES})
  foreach(kind replay fuzz)
    if(kind STREQUAL "fuzz" AND NOT PROPRIO_FUZZ)
      continue()
    endif()
    if(kind STREQUAL "fuzz")
      set(exe proprio_fuzz_${h})
      add_executable(${exe} fuzz_${h}.cpp)
      target_compile_options(${exe} PRIVATE -fsanitize=fuzzer)
      target_link_options(${exe} PRIVATE -fsanitize=fuzzer)
    else()
      set(exe proprio_fuzz_replay_${h})
      add_executable(${exe} fuzz_${h}.cpp replay_main.cpp)
    endif()
    target_compile_options(${exe} PRIVATE ${PROPRIO_WARNINGS})
    target_compile_definitions(${exe} PRIVATE PROPRIO_FUZZ_FIXTURES="${PROPRIO_FUZZ_FIXTURES}"
                                              PROPRIO_MODELS_DIR="${PROPRIO_MODELS_DIR}")
    target_link_libraries(${exe} PRIVATE proprio_experiments)
  endforeach()
  add_test(NAME fuzz.replay_${h}
           COMMAND proprio_fuzz_replay_${h} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${h}
                   ${PROPRIO_FUZZ_REPO_SEEDS_${h}})
  set_tests_properties(fuzz.replay_${h} PROPERTIES TIMEOUT 300)
endforeach()
