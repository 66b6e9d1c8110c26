# Built by the host tree (the top-level CMakeLists.txt) and by the Cortex-M7 tree
# (firmware/target/CMakeLists.txt): paths are relative to the repository, not to the project.
get_filename_component(_repo "${CMAKE_CURRENT_LIST_DIR}/../.." ABSOLUTE)

# The core's deterministic elementary functions (sin, cos, pow): no libm, the same bits on
# every IEEE-754 target (docs/determinism.md).
add_library(flexarm_reproducible_math STATIC math/reproducible_math.cpp)
target_include_directories(flexarm_reproducible_math PUBLIC "${_repo}/firmware")
target_link_libraries(flexarm_reproducible_math PUBLIC flexarm_options)

# The arm model, shared by the plant (truth parameters) and the controller (nominal ones).
add_library(flexarm_model STATIC
  model/arm_model.cpp
  model/inverse_kinematics.cpp)
target_include_directories(flexarm_model PUBLIC "${_repo}/firmware")
target_link_libraries(flexarm_model PUBLIC Eigen3::Eigen flexarm_reproducible_math flexarm_options)

# AVSC gain: designed offline from FLEXARM_GAINS_CONFIG by `tools/flexarm gains` and compiled in.
set(FLEXARM_GENERATED_DIR "${CMAKE_BINARY_DIR}/generated")
set(_gain_header "${FLEXARM_GENERATED_DIR}/avsc_gain_generated.hpp")
set(_gain_json "${FLEXARM_GENERATED_DIR}/avsc_gain.json")
add_custom_command(
  OUTPUT "${_gain_header}" "${_gain_json}"
  COMMAND "${FLEXARM_PYTHON}" "${_repo}/tools/flexarm" gains --config "${FLEXARM_GAINS_CONFIG}"
          --out "${_gain_json}" --header "${_gain_header}"
  DEPENDS "${FLEXARM_GAINS_CONFIG}" "${_repo}/config/paper.toml" "${_repo}/tools/flexarm_py/analysis/gains.py"
          "${_repo}/tools/flexarm_py/commands/gains.py"
  COMMENT "AVSC LQR gain from ${FLEXARM_GAINS_CONFIG}"
  VERBATIM)
add_custom_target(flexarm_avsc_gain DEPENDS "${_gain_header}")

# The control laws and the composite controller: the flight code of the loop. Pure: no I/O,
# no heap, no configuration parser; the controller takes a plain parameter struct.
add_library(flexarm_control STATIC
  control/onboard_model.cpp
  control/switching_law.cpp
  control/sliding_mode_laws.cpp
  control/grasp_force_loop.cpp
  control/avsc.cpp
  control/composite_controller.cpp)
add_dependencies(flexarm_control flexarm_avsc_gain)
target_include_directories(flexarm_control PUBLIC "${_repo}/firmware" PRIVATE "${FLEXARM_GENERATED_DIR}")
target_link_libraries(flexarm_control PUBLIC flexarm_model)

# The flight software's cycle (docs/sil.md, "Safety"): sample monitor, mode manager,
# controller step, output check and blend, one tick in and one tick out. Freestanding like the
# laws: every host runs it (the firmware over LCM and CAN, the in-process sim, the Cortex-M7 image).
add_library(flexarm_cycle STATIC
  cycle/sample_monitor.cpp
  cycle/mode_manager.cpp
  cycle/flight_cycle.cpp
  cycle/cycle_records.cpp)
target_include_directories(flexarm_cycle PUBLIC "${_repo}/firmware")
target_link_libraries(flexarm_cycle PUBLIC flexarm_control)
