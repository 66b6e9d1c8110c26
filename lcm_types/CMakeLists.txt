# LCM message types of package `flexarm`, generated at build time with the wheel's lcm-gen:
#   C++ headers:    ${FLEXARM_LCM_CPP_DIR}/flexarm/<type>.hpp   (#include <flexarm/<type>.hpp>)
#   Python modules: ${FLEXARM_LCM_PY_DIR}/flexarm/<type>.py      (from flexarm import <type>)
# Consumers link the INTERFACE target flexarm_lcm_types (include dir + LCM + generation
# dependency). The generated dirs are exported to the parent scope as FLEXARM_LCM_CPP_DIR
# and FLEXARM_LCM_PY_DIR (and cached, so they are visible from every directory).
#
# Plain add_custom_command instead of lcm_wrap_types(): one lcm-gen call for all files,
# and the output dirs are wiped first so a removed type leaves no stale module behind
# (lcm-gen only ever appends to the Python package's __init__.py).

set(FLEXARM_LCM_GEN_DIR "${CMAKE_BINARY_DIR}/lcm_gen")
set(FLEXARM_LCM_CPP_DIR "${FLEXARM_LCM_GEN_DIR}/cpp" CACHE INTERNAL "Generated LCM C++ headers")
set(FLEXARM_LCM_PY_DIR "${FLEXARM_LCM_GEN_DIR}/python" CACHE INTERNAL "Generated LCM Python modules")

set(_types sensor_sample_t actuator_cmd_t ctrl_telemetry_t timing_telemetry_t plant_truth_t
           ctrl_telemetry_batch_t timing_batch_t
           run_control_t run_info_t can_frame_t mode_event_t)

set(_lcm_files "")
set(_outputs "${FLEXARM_LCM_PY_DIR}/flexarm/__init__.py")
foreach(_t IN LISTS _types)
  list(APPEND _lcm_files "${CMAKE_CURRENT_SOURCE_DIR}/${_t}.lcm")
  list(APPEND _outputs "${FLEXARM_LCM_CPP_DIR}/flexarm/${_t}.hpp"
                       "${FLEXARM_LCM_PY_DIR}/flexarm/${_t}.py")
endforeach()

add_custom_command(
  OUTPUT ${_outputs}
  COMMAND ${CMAKE_COMMAND} -E rm -rf "${FLEXARM_LCM_CPP_DIR}" "${FLEXARM_LCM_PY_DIR}"
  COMMAND ${CMAKE_COMMAND} -E make_directory "${FLEXARM_LCM_CPP_DIR}" "${FLEXARM_LCM_PY_DIR}"
  COMMAND "${FLEXARM_LCM_GEN}" --cpp --cpp-std=c++11 --cpp-hpath "${FLEXARM_LCM_CPP_DIR}"
          --python --ppath "${FLEXARM_LCM_PY_DIR}" ${_lcm_files}
  DEPENDS ${_lcm_files} "${FLEXARM_LCM_GEN}"
  COMMENT "lcm-gen: flexarm LCM types -> C++ and Python"
  VERBATIM)

# Part of `all`, so the Python modules exist even when nothing C++ uses a type yet.
add_custom_target(flexarm_lcm_gen ALL DEPENDS ${_outputs})

add_library(flexarm_lcm_types INTERFACE)
add_dependencies(flexarm_lcm_types flexarm_lcm_gen)
# SYSTEM: generated code is not held to the project's -Werror warning set.
target_include_directories(flexarm_lcm_types SYSTEM INTERFACE "${FLEXARM_LCM_CPP_DIR}")
target_link_libraries(flexarm_lcm_types INTERFACE flexarm_lcm)

# Java types for lcm-spy (optional: only where a JDK is installed). lcm-spy decodes the
# messages with them: CLASSPATH=${FLEXARM_LCM_JAR} lcm-spy (see docs/sil.md).
find_package(Java 11 COMPONENTS Development QUIET)
find_file(FLEXARM_LCM_JAVA_JAR lcm.jar PATHS "${FLEXARM_LCM_PREFIX}/share/java" NO_DEFAULT_PATH)
if(Java_FOUND AND FLEXARM_LCM_JAVA_JAR)
  set(_java_dir "${FLEXARM_LCM_GEN_DIR}/java")
  set(FLEXARM_LCM_JAR "${CMAKE_BINARY_DIR}/flexarm_lcmtypes.jar" CACHE INTERNAL "Java LCM types for lcm-spy")
  add_custom_command(
    OUTPUT "${FLEXARM_LCM_JAR}"
    COMMAND ${CMAKE_COMMAND} -E rm -rf "${_java_dir}"
    COMMAND ${CMAKE_COMMAND} -E make_directory "${_java_dir}/src" "${_java_dir}/classes"
    COMMAND "${FLEXARM_LCM_GEN}" --java --jpath "${_java_dir}/src" ${_lcm_files}
    COMMAND "${Java_JAVAC_EXECUTABLE}" -nowarn -cp "${FLEXARM_LCM_JAVA_JAR}" -d "${_java_dir}/classes"
            "${_java_dir}/src/flexarm/*.java"
    COMMAND "${Java_JAR_EXECUTABLE}" cf "${FLEXARM_LCM_JAR}" -C "${_java_dir}/classes" .
    DEPENDS ${_lcm_files} "${FLEXARM_LCM_GEN}"
    COMMENT "lcm-gen: flexarm LCM types -> Java (for lcm-spy)")
  add_custom_target(flexarm_lcm_java ALL DEPENDS "${FLEXARM_LCM_JAR}")
else()
  message(STATUS "flexarm: no JDK: lcm-spy will show channels but not decode them")
endif()
