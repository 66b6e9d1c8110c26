# Fuzz harnesses (docs/fuzzing.md): one per input the processes take from outside, each a
# fuzz_one() in harness_<name>.cpp (fuzz_target.hpp).
#  - Every tree (gcc is enough): fuzz_seeds_<name> runs the committed corpus once; the test
#    fuzz_seeds.<name> fails if a seed is no longer accepted, fuzz_regressions.<name> if a
#    regression input of a fixed bug crashes again (under ASan in build/asan).
#  - The clang tree (FLEXARM_FUZZ=ON, build/fuzz): fuzz_<name> is the libFuzzer binary, and the
#    test fuzz.<name> fuzzes it for FLEXARM_FUZZ_SECONDS over its seeds, failing on any crash,
#    leak, sanitizer report or violated property.

set(FLEXARM_FUZZ_HARNESSES lcm_sample lcm_command udp_datagram can_frames config cli)
set(FLEXARM_FUZZ_SECONDS 12 CACHE STRING "Seconds of each bounded fuzz test (build/fuzz)")
set(_corpus "${CMAKE_CURRENT_SOURCE_DIR}/corpus")
set(_regressions "${CMAKE_CURRENT_SOURCE_DIR}/regressions")

foreach(_h IN LISTS FLEXARM_FUZZ_HARNESSES)
  if(FLEXARM_FUZZ)
    set(_exe fuzz_${_h})
    add_executable(${_exe} harness_${_h}.cpp libfuzzer_entry.cpp)
    target_link_options(${_exe} PRIVATE -fsanitize=fuzzer)
  else()
    set(_exe fuzz_seeds_${_h})
    add_executable(${_exe} harness_${_h}.cpp seed_check_main.cpp)
  endif()
  target_link_libraries(${_exe} PRIVATE flexarm_fsw flexarm_plant_sil_lib)
  target_include_directories(${_exe} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  set_target_properties(${_exe} PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/fuzz")

  if(FLEXARM_FUZZ)
    # New inputs go to the build tree's corpus; the committed seeds (and regressions) are read only.
    set(_work "${CMAKE_BINARY_DIR}/fuzz/corpus/${_h}")
    file(MAKE_DIRECTORY "${_work}")
    set(_dirs "${_work}" "${_corpus}/${_h}")
    if(IS_DIRECTORY "${_regressions}/${_h}")
      list(APPEND _dirs "${_regressions}/${_h}")
    endif()
    # -close_fd_mask=3: the code's own stdout/stderr (usage texts, config errors) silenced;
    # libFuzzer's and the sanitizers' reports still go to the log.
    add_test(NAME fuzz.${_h}
      COMMAND ${_exe} -max_total_time=${FLEXARM_FUZZ_SECONDS} -timeout=10 -rss_limit_mb=2048
              -close_fd_mask=3 -print_final_stats=1 -artifact_prefix=${CMAKE_BINARY_DIR}/fuzz/crash-${_h}-
              ${_dirs})
    set_tests_properties(fuzz.${_h} PROPERTIES LABELS "fuzz" TIMEOUT 120)
  else()
    add_test(NAME fuzz_seeds.${_h} COMMAND ${_exe} --accept "${_corpus}/${_h}")
    set_tests_properties(fuzz_seeds.${_h} PROPERTIES LABELS "fuzz_seeds")
    if(IS_DIRECTORY "${_regressions}/${_h}")
      add_test(NAME fuzz_regressions.${_h} COMMAND ${_exe} --replay "${_regressions}/${_h}")
      set_tests_properties(fuzz_regressions.${_h} PROPERTIES LABELS "fuzz_seeds")
    endif()
  endif()
endforeach()
