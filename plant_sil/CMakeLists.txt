# Truth model of the SIL: plant dynamics, sensors, configuration.
add_library(flexarm_plant STATIC
  plant.cpp
  sensors.cpp
  plant_config.cpp)
target_include_directories(flexarm_plant PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexarm_plant PUBLIC flexarm_model flexarm_config)

# Open-loop driver behind `tools/flexarm plant`.
add_executable(flexarm_plant_open open_loop_main.cpp)
target_link_libraries(flexarm_plant_open PRIVATE flexarm_plant)

# In-process closed loop (the flight cycle + plant, no transport): the reference for the SIL.
add_library(flexarm_closed_loop STATIC closed_loop.cpp)
target_include_directories(flexarm_closed_loop PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexarm_closed_loop PUBLIC flexarm_plant flexarm_cycle flexarm_config)

# The run of flexarm_sim and of its Python module (configuration, gain, loop, messages).
add_library(flexarm_sim_run STATIC sim_run.cpp)
target_link_libraries(flexarm_sim_run PUBLIC flexarm_closed_loop flexarm_lcm_bus)
add_executable(flexarm_sim sim_main.cpp)
target_link_libraries(flexarm_sim PRIVATE flexarm_sim_run)

# The same run as the Python module flexarm_native (tools/flexarm_py/runs/native_sim.py), in the
# release tree only: <build>/python/flexarm_native.*.so, for the venv's interpreter.
if(NOT FLEXARM_SANITIZE AND NOT FLEXARM_FUZZ)
  if(FLEXARM_PYTHON)
    set(Python_EXECUTABLE "${FLEXARM_PYTHON}")
  endif()
  find_package(Python 3.8 COMPONENTS Interpreter Development.Module)
  if(Python_Development.Module_FOUND)
    set(PYBIND11_FINDPYTHON ON)
    find_package(pybind11 CONFIG)
  endif()
  if(pybind11_FOUND)
    pybind11_add_module(flexarm_native NO_EXTRAS native_module.cpp)  # NO_EXTRAS: no LTO, the loop compiles as in flexarm_sim
    target_link_libraries(flexarm_native PRIVATE flexarm_sim_run)
    set_target_properties(flexarm_native PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/python")
  else()
    message(STATUS "flexarm: pybind11 or the Python headers not found (Debian packages pybind11-dev, "
                   "python3-dev): the Python module flexarm_native is not built")
  endif()
endif()

# The spacecraft-arm process of the SIL (LCM), which also writes the run's event log.
# Its parts in a library, so that tests (tests/fuzz) drive them as the process does.
add_library(flexarm_plant_sil_lib STATIC lcm_plant_node.cpp can_arm_nodes.cpp sil_args.cpp)
target_include_directories(flexarm_plant_sil_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexarm_plant_sil_lib PUBLIC flexarm_plant flexarm_lcm_bus flexarm_can)
add_executable(flexarm_plant_sil sil_main.cpp)
target_link_libraries(flexarm_plant_sil PRIVATE flexarm_plant_sil_lib)
