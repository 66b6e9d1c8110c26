# Onboard model shared with the plant (same equations, nominal parameters).
add_library(flexarm_model STATIC
  model/arm_model.cpp
  model/inverse_kinematics.cpp)
target_include_directories(flexarm_model PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexarm_model PUBLIC Eigen3::Eigen flexarm_options)

# Validated TOML configuration (init time only).
add_library(flexarm_config STATIC
  config/command_line.cpp
  config/config_reader.cpp
  config/scenario_config.cpp)
target_include_directories(flexarm_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexarm_config PUBLIC Eigen3::Eigen tomlplusplus::tomlplusplus flexarm_options)

# AVSC gain: designed offline from FLEXARM_GAINS_CONFIG by `tools/flexarm gains` and compiled in.
set(FLEXARM_GENERATED_DIR "${CMAKE_BINARY_DIR}/generated")
set(_gain_header "${FLEXARM_GENERATED_DIR}/avsc_gain_generated.hpp")
set(_gain_json "${FLEXARM_GENERATED_DIR}/avsc_gain.json")
add_custom_command(
  OUTPUT "${_gain_header}" "${_gain_json}"
  COMMAND "${FLEXARM_PYTHON}" "${PROJECT_SOURCE_DIR}/tools/flexarm" gains --config "${FLEXARM_GAINS_CONFIG}"
          --out "${_gain_json}" --header "${_gain_header}"
  DEPENDS "${FLEXARM_GAINS_CONFIG}" "${PROJECT_SOURCE_DIR}/tools/flexarm_py/gains.py"
          "${PROJECT_SOURCE_DIR}/tools/flexarm_py/cmd_gains.py"
  COMMENT "AVSC LQR gain from ${FLEXARM_GAINS_CONFIG}"
  VERBATIM)
add_custom_target(flexarm_avsc_gain DEPENDS "${_gain_header}")

# The control laws and the composite controller (the flight code of the loop).
add_library(flexarm_control STATIC
  control/onboard_model.cpp
  control/switching_law.cpp
  control/sliding_mode_laws.cpp
  control/grasp_force_loop.cpp
  control/avsc.cpp
  control/composite_controller.cpp
  config/controller_config.cpp)
add_dependencies(flexarm_control flexarm_avsc_gain)
target_include_directories(flexarm_control PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} "${FLEXARM_GENERATED_DIR}")
target_link_libraries(flexarm_control PUBLIC flexarm_model flexarm_config)

# LCM message conversions (header-only).
add_library(flexarm_io INTERFACE)
target_include_directories(flexarm_io INTERFACE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexarm_io INTERFACE flexarm_control flexarm_lcm_types)

# The firmware's executives (rate groups): over LCM, and as the flight computer on the arm's
# CAN bus; the LCM wrapper, the telemetry downlink, the transport configuration.
add_library(flexarm_executive STATIC
  io/lcm_bus.cpp
  io/transport_config.cpp
  io/can_backend.cpp
  io/can_stats_json.cpp
  app/telemetry_link.cpp
  app/executive.cpp
  app/can_flight_computer.cpp)
target_include_directories(flexarm_executive PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexarm_executive PUBLIC flexarm_io flexarm_can)

# The flight computer's process.
add_executable(flexarm_firmware app/firmware_main.cpp)
target_link_libraries(flexarm_firmware PRIVATE flexarm_executive)

# Replay of a recorded run's samples through the controller step (`tools/flexarm replay`).
add_executable(flexarm_replay app/replay_main.cpp)
target_link_libraries(flexarm_replay PRIVATE flexarm_executive)

# Virtual CAN transport: DBC, generated codec, E2E, bus timing, udp_multicast / SocketCAN (docs/can.md).
add_subdirectory(can)
