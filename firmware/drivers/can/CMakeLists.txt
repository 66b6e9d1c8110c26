# Virtual CAN transport (docs/can.md): the DBC files are the single source of the frame layout.
# At build time cantools generates the C pack/unpack code of each DBC (static lib
# flexarm_can_codec) and `tools/flexarm can codegen` the C++ metadata header (ids, E2E data ids,
# cycles in ticks, heartbeat slots, bit rates, signal ranges) and the conversions between
# SensorSample / ActuatorCommand and the codec's frames (the DBC's FlexarmField attributes,
# included by can_messages.cpp); flexarm_can is the C++ on top:
# E2E, bus timing, message conversions, the udp_multicast and SocketCAN backends.

set(FLEXARM_CAN_GENERATED_DIR "${CMAKE_BINARY_DIR}/generated/can")
set(_can_codec_sources)
foreach(_db flexarm flexarm_classic)
  add_custom_command(
    OUTPUT "${FLEXARM_CAN_GENERATED_DIR}/${_db}.c" "${FLEXARM_CAN_GENERATED_DIR}/${_db}.h"
    COMMAND "${CMAKE_COMMAND}" -E make_directory "${FLEXARM_CAN_GENERATED_DIR}"
    COMMAND "${FLEXARM_PYTHON}" -m cantools generate_c_source --use-round --database-name ${_db}
            --output-directory "${FLEXARM_CAN_GENERATED_DIR}" "${CMAKE_CURRENT_SOURCE_DIR}/${_db}.dbc"
    DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${_db}.dbc"
    COMMENT "CAN codec from ${_db}.dbc (cantools generate_c_source)"
    VERBATIM)
  list(APPEND _can_codec_sources "${FLEXARM_CAN_GENERATED_DIR}/${_db}.c")
endforeach()

set(_can_meta_header "${FLEXARM_CAN_GENERATED_DIR}/flexarm_can_dbc.hpp")
set(_can_frames_inc "${FLEXARM_CAN_GENERATED_DIR}/flexarm_can_frames.inc")
add_custom_command(
  OUTPUT "${_can_meta_header}" "${_can_frames_inc}"
  COMMAND "${FLEXARM_PYTHON}" "${PROJECT_SOURCE_DIR}/tools/flexarm" can codegen --header "${_can_meta_header}"
          --frames "${_can_frames_inc}"
  DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/flexarm.dbc" "${CMAKE_CURRENT_SOURCE_DIR}/flexarm_classic.dbc"
          "${PROJECT_SOURCE_DIR}/tools/flexarm_py/can/dbc.py" "${PROJECT_SOURCE_DIR}/tools/flexarm_py/commands/can.py"
          "${PROJECT_SOURCE_DIR}/firmware/core/interfaces.hpp"
  COMMENT "CAN metadata header and frame conversions from the DBC files"
  VERBATIM)

# The generated C, with the project's warning set as far as it applies to C (it is clean there).
add_library(flexarm_can_codec STATIC ${_can_codec_sources})
set_target_properties(flexarm_can_codec PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(flexarm_can_codec PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                       -Wno-sign-conversion -Wcast-align -Wnull-dereference -Werror)
target_include_directories(flexarm_can_codec PUBLIC "${FLEXARM_CAN_GENERATED_DIR}")
target_link_libraries(flexarm_can_codec PUBLIC flexarm_options m)

add_library(flexarm_can STATIC
  e2e.cpp
  bus_timing.cpp
  can_messages.cpp
  posix_can_bus.cpp
  udp_multicast_bus.cpp
  socketcan_bus.cpp
  fault_injector.cpp
  error_confinement.cpp
  can_link_json.cpp
  "${_can_meta_header}"
  "${_can_frames_inc}")
target_include_directories(flexarm_can PUBLIC "${PROJECT_SOURCE_DIR}/firmware" "${FLEXARM_CAN_GENERATED_DIR}")
target_link_libraries(flexarm_can PUBLIC flexarm_can_codec flexarm_platform)
