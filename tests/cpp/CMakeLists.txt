# The gtests are test_*.cpp here; support/ holds the code they share (malloc counting, the FIFO
# of CAN frames of their in-memory buses); programs/ the programs the Python tests drive
# (flexarm_can_probe, reproducible_math_dump), which are not tests themselves.
include(GoogleTest)

# flexarm_gtest(name SOURCES ... LIBS ... [LABELS ...])
function(flexarm_gtest name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest_main flexarm_options)
  # One label: gtest_discover_tests writes the properties unquoted, so a list "cpp;no_asan"
  # would lose its second item. ctest -L / -LE take regular expressions: "cpp-no_asan"
  # matches both "cpp" and "no_asan".
  set(_label "cpp")
  foreach(_l IN LISTS ARG_LABELS)
    string(APPEND _label "-${_l}")
  endforeach()
  gtest_discover_tests(${name} PROPERTIES LABELS "${_label}" DISCOVERY_TIMEOUT 60)
endfunction()

flexarm_gtest(test_plant_physics SOURCES test_plant_physics.cpp LIBS flexarm_plant)
flexarm_gtest(test_config SOURCES test_config.cpp LIBS flexarm_plant)
flexarm_gtest(test_sensors SOURCES test_sensors.cpp LIBS flexarm_plant)
target_compile_definitions(test_config PRIVATE FLEXARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Malloc counting interposes malloc: not under ASan, which owns it.
if(NOT FLEXARM_SANITIZE)
  flexarm_gtest(test_no_allocation SOURCES test_no_allocation.cpp support/malloc_counter.cpp LIBS flexarm_sim_run
                LABELS no_asan)
  flexarm_gtest(test_executive_no_allocation SOURCES test_executive_no_allocation.cpp support/malloc_counter.cpp
                LIBS flexarm_closed_loop flexarm_fsw LABELS no_asan)
  flexarm_gtest(test_image_cycle_no_allocation SOURCES test_image_cycle_no_allocation.cpp support/malloc_counter.cpp
                LIBS flexarm_closed_loop flexarm_fsw LABELS no_asan)
endif()

flexarm_gtest(test_json_file SOURCES test_json_file.cpp LIBS flexarm_platform)
flexarm_gtest(test_stats_fields SOURCES test_stats_fields.cpp LIBS flexarm_plant_sil_lib flexarm_fsw)
flexarm_gtest(test_sample_layout SOURCES test_sample_layout.cpp LIBS flexarm_fsw)
flexarm_gtest(test_actuator_hold SOURCES test_actuator_hold.cpp LIBS flexarm_plant_sil_lib)
flexarm_gtest(test_safety SOURCES test_safety.cpp LIBS flexarm_closed_loop flexarm_fsw)
flexarm_gtest(test_lcm_lockstep SOURCES test_lcm_lockstep.cpp LIBS flexarm_fsw)
flexarm_gtest(test_flight_cycle SOURCES test_flight_cycle.cpp LIBS flexarm_closed_loop)
flexarm_gtest(test_cycle_records SOURCES test_cycle_records.cpp LIBS flexarm_closed_loop)
# SIGINT/SIGTERM end the executive at a tick boundary; the run log's writes are checked.
flexarm_gtest(test_stop_signals SOURCES test_stop_signals.cpp LIBS flexarm_closed_loop flexarm_fsw)
flexarm_gtest(test_control_laws SOURCES test_control_laws.cpp LIBS flexarm_config)
flexarm_gtest(test_onboard_model SOURCES test_onboard_model.cpp LIBS flexarm_config flexarm_plant)
flexarm_gtest(test_closed_loop SOURCES test_closed_loop.cpp LIBS flexarm_closed_loop)
flexarm_gtest(test_reproducible_math SOURCES test_reproducible_math.cpp LIBS flexarm_closed_loop)
target_compile_definitions(test_closed_loop PRIVATE FLEXARM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
flexarm_gtest(test_gain_table SOURCES test_gain_table.cpp LIBS flexarm_config)

# Virtual CAN transport (firmware/drivers/can, docs/can.md).
flexarm_gtest(test_can_e2e SOURCES test_can_e2e.cpp LIBS flexarm_can)
flexarm_gtest(test_can_bus_timing SOURCES test_can_bus_timing.cpp LIBS flexarm_can)
flexarm_gtest(test_can_messages SOURCES test_can_messages.cpp LIBS flexarm_can)
flexarm_gtest(test_can_udp_bus SOURCES test_can_udp_bus.cpp LIBS flexarm_can)
flexarm_gtest(test_can_socketcan SOURCES test_can_socketcan.cpp LIBS flexarm_can)
flexarm_gtest(test_can_faults SOURCES test_can_faults.cpp LIBS flexarm_can)
flexarm_gtest(test_can_bus_off SOURCES test_can_bus_off.cpp LIBS flexarm_can)
if(NOT FLEXARM_SANITIZE)
  flexarm_gtest(test_can_no_allocation SOURCES test_can_no_allocation.cpp support/malloc_counter.cpp LIBS flexarm_can
                LABELS no_asan)
endif()
# The flight computer on the arm's CAN bus (firmware/fsw/can_flight_computer.*) over a scripted bus.
flexarm_gtest(test_can_flight_computer SOURCES test_can_flight_computer.cpp LIBS flexarm_closed_loop flexarm_fsw)
flexarm_gtest(test_can_sync_plausibility SOURCES test_can_sync_plausibility.cpp LIBS flexarm_plant_sil_lib)
if(NOT FLEXARM_SANITIZE)
  flexarm_gtest(test_can_fc_no_allocation SOURCES test_can_fc_no_allocation.cpp support/malloc_counter.cpp
                LIBS flexarm_closed_loop flexarm_fsw LABELS no_asan)
endif()
# The C++ end of the Python interop tests (tests/py/test_can_*.py).
add_executable(flexarm_can_probe programs/can_probe.cpp)
target_link_libraries(flexarm_can_probe PRIVATE flexarm_can flexarm_options)
# The C++ end of tests/py/test_reproducible_math.py: the core's elementary functions, bits in, bits out.
add_executable(reproducible_math_dump programs/reproducible_math_dump.cpp)
target_link_libraries(reproducible_math_dump PRIVATE flexarm_reproducible_math flexarm_options)

# The FMUs through their C interface (tools/fmu, docs/fmi.md), when the FMI headers were found.
if(TARGET flexarm_fmu_units)
  foreach(t test_fmu_api test_fmu_no_allocation)
    if(t STREQUAL test_fmu_no_allocation)
      if(FLEXARM_SANITIZE)
        continue()
      endif()
      flexarm_gtest(${t} SOURCES ${t}.cpp support/malloc_counter.cpp LIBS flexarm_fmu_units flexarm_closed_loop ${CMAKE_DL_LIBS}
                    LABELS no_asan)
    else()
      flexarm_gtest(${t} SOURCES ${t}.cpp LIBS flexarm_fmu_units flexarm_closed_loop ${CMAKE_DL_LIBS})
    endif()
    target_include_directories(${t} PRIVATE ${FLEXARM_FMI_HEADERS})
    target_compile_definitions(${t} PRIVATE FLEXARM_FMU_DIR="${PROJECT_BINARY_DIR}/fmu")
    add_dependencies(${t} flexarm_fmu2_plant flexarm_fmu3_plant flexarm_fmu2_controller flexarm_fmu3_controller)
  endforeach()
endif()
