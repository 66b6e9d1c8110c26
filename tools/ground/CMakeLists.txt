# Ground tools in C++: they read a run's log, never fly. `tools/flexarm replay` runs this one.
add_executable(flexarm_replay replay_main.cpp replay_log.cpp replay_config.cpp replay_compare.cpp replay_report.cpp)
target_link_libraries(flexarm_replay PRIVATE flexarm_config flexarm_lcm_bus flexarm_can)
set_target_properties(flexarm_replay PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/firmware")
# The Cortex-M7 image's commands through the CAN codec (`tools/flexarm pil replay` of a CAN run).
add_executable(flexarm_pil_can_commands pil_can_commands.cpp)
target_link_libraries(flexarm_pil_can_commands PRIVATE flexarm_can flexarm_platform flexarm_options)
set_target_properties(flexarm_pil_can_commands PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/firmware")
# The Cortex-M7 image's policy record of a run's [safety] (`tools/flexarm pil replay`, `pil run`).
add_executable(flexarm_pil_policy pil_policy.cpp)
target_link_libraries(flexarm_pil_policy PRIVATE flexarm_config flexarm_cycle flexarm_platform flexarm_options)
set_target_properties(flexarm_pil_policy PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/firmware")
