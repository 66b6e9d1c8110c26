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

# In-process closed loop (controller + plant, no transport): the reference for the SIL.
add_library(flexarm_closed_loop STATIC closed_loop.cpp)
target_include_directories(flexarm_closed_loop PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexarm_closed_loop PUBLIC flexarm_plant flexarm_config)

# The run of flexarm_sim and of its Python module (configuration, gain, loop, messages).
add_library(flexarm_sim_run STATIC sim_run.cpp)
target_link_libraries(flexarm_sim_run PUBLIC flexarm_closed_loop flexarm_lcm_bus)
add_executable(flexarm_sim sim_main.cpp)
target_link_libraries(flexarm_sim PRIVATE flexarm_sim_run)

# The spacecraft-arm process of the SIL (LCM), which also writes the run's event log.
# Its parts in a library, so that tests (tests/fuzz) drive them as the process does.
add_library(flexarm_plant_sil_lib STATIC lcm_plant_node.cpp can_arm_nodes.cpp sil_args.cpp)
target_include_directories(flexarm_plant_sil_lib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(flexarm_plant_sil_lib PUBLIC flexarm_plant flexarm_lcm_bus flexarm_can)
add_executable(flexarm_plant_sil sil_main.cpp)
target_link_libraries(flexarm_plant_sil PRIVATE flexarm_plant_sil_lib)
