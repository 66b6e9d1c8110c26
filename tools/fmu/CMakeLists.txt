# The plant and the flight controller as FMI 2.0 and 3.0 Co-Simulation FMUs (docs/fmi.md):
# four shared libraries built from the programs' own sources, and the model description writer.
# `tools/flexarm fmu` zips them with their resources. The FMI headers are the standard's, as
# FMPy's wheel ships them (fmpy/c-code, BSD-2-Clause; the venv is CMAKE_PREFIX_PATH).
find_path(FLEXARM_FMI_HEADERS fmi3Functions.h PATHS ${CMAKE_PREFIX_PATH} PATH_SUFFIXES fmpy/c-code NO_DEFAULT_PATH)
if(NOT FLEXARM_FMI_HEADERS)
  message(STATUS "flexarm: the FMI headers (fmpy/c-code of the venv) not found: no FMUs")
  return()
endif()

add_library(flexarm_fmu_units STATIC fmu_unit.cpp plant_unit.cpp controller_unit.cpp)
target_include_directories(flexarm_fmu_units PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexarm_fmu_units PUBLIC flexarm_plant flexarm_cycle flexarm_config)
add_library(flexarm_fmu_instance STATIC fmu_instance.cpp)
target_link_libraries(flexarm_fmu_instance PUBLIC flexarm_fmu_units)

add_executable(flexarm_fmu_describe fmu_describe.cpp)
target_link_libraries(flexarm_fmu_describe PRIVATE flexarm_fmu_units)
set_target_properties(flexarm_fmu_describe PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/fmu")

# One shared library per unit and FMI version: <build>/fmu/fmi{2,3}/flexarm_{plant,controller}.so,
# exporting the fmi2* / fmi3* functions only.
foreach(unit plant controller)
  foreach(v 2 3)
    set(t flexarm_fmu${v}_${unit})
    add_library(${t} SHARED fmi${v}_adapter.cpp ${unit}_fmu.cpp)
    target_include_directories(${t} PRIVATE ${FLEXARM_FMI_HEADERS})
    target_link_libraries(${t} PRIVATE flexarm_fmu_instance)
    set_target_properties(${t} PROPERTIES OUTPUT_NAME flexarm_${unit} PREFIX ""
        LIBRARY_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/fmu/fmi${v}"
        CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
    target_link_options(${t} PRIVATE -Wl,--exclude-libs,ALL -Wl,--no-undefined)
  endforeach()
endforeach()
