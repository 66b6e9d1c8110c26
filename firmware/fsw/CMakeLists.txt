# The flight software: one executive that runs the flight cycle over either transport,
# the telemetry downlink; and the flight computer's process.
add_library(flexarm_fsw STATIC
  executive.cpp
  lcm_link.cpp
  image_cycle.cpp
  can_link.cpp
  can_flight_computer.cpp
  telemetry_link.cpp
  firmware_app.cpp)
target_include_directories(flexarm_fsw PUBLIC "${PROJECT_SOURCE_DIR}/firmware")
target_link_libraries(flexarm_fsw PUBLIC flexarm_cycle flexarm_config flexarm_lcm_bus flexarm_can)

add_executable(flexarm_firmware firmware_main.cpp)
target_link_libraries(flexarm_firmware PRIVATE flexarm_fsw)
# Where the tools and tests have always found it.
set_target_properties(flexarm_firmware PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/firmware")
